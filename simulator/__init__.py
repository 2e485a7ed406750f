"""The table-driven Khepera simulator: Nolfi & Parisi's arena, sampled IR and motor
tables, the gripper's pick-up and release procedures, batches of robots in one numba kernel.

Quick start::

    from simulator import Simulator, load_tables, World
    sim = Simulator(load_tables("tables/"), World.paper(), n_robots=100)
    result = sim.evaluate(weights, epochs=5, steps=500, seed=1)    # weights: (100, 24)

See docs/simulator.md for the rules and every choice.
"""

# isort: off
import simulator.numba_cache  # noqa: F401  (first: drops a stale numba cache before anything compiled loads)

# isort: on
from simulator.controller import (
    FIXED_WEIGHTS,
    N_WEIGHTS,
    Action,
    PerceptronController,
    decode,
    forward,
    observation_from_readings,
    random_weights,
)
from simulator.errors import SimulatorError, WorldError
from simulator.events import EVENT_KINDS
from simulator.sim import INFO_FIELDS, EvaluationResult, Simulator, StepResult, Trace, world_params
from simulator.tables import SimTables, load_sam_tables, load_tables
from simulator.world import World, load_world, paper_world_path

__all__ = [
    "EVENT_KINDS",
    "FIXED_WEIGHTS",
    "INFO_FIELDS",
    "N_WEIGHTS",
    "Action",
    "EvaluationResult",
    "PerceptronController",
    "SimTables",
    "Simulator",
    "SimulatorError",
    "StepResult",
    "Trace",
    "World",
    "WorldError",
    "decode",
    "forward",
    "load_sam_tables",
    "load_tables",
    "load_world",
    "observation_from_readings",
    "paper_world_path",
    "random_weights",
    "world_params",
]
