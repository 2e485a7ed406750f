"""The paper's world is unchanged by the optional world settings (measured noise, the noise envelope, the
action delay, the obstacle task's accumulators): the same seed gives exactly the figures the simulator gave
before they existed.

The literals below were computed with the code of commit 3c5f1b0 (before those settings), on the embedded
default tables and on the real Evorobot sweeps. They must only change when the tables or the paper's rules
change on purpose; an option that draws a random number or changes a rule while it is off fails here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from simulator import FIXED_WEIGHTS, Simulator, World, load_sam_tables, load_tables, load_world, random_weights

_GAUSS_TABLE = {
    "sensors.noise.kind": "gaussian",
    "sensors.noise.amplitude": 0.03,
    "motors.noise.kind": "table",
    "motors.noise.amplitude": 1.0,
}

# totals over 16 robots (8 x FIXED_WEIGHTS, 8 random) x 2 epochs x 400 steps, seed 7
PAPER = {
    "pickup_attempt": 204, "pickup_success": 3, "pickup_nothing": 201, "wall_grasp": 5, "release_outside": 1,
    "release_inside": 0, "wall_contact": 11, "target_displaced": 6, "near_steps": 955.0, "front_steps": 73.0,
    "graspable_steps": 41.0, "holding_steps": 463.0, "proximity_sum": 362.66224067524627,
    "blocked_steps": 1148.0, "busy_steps": 4094.0,
}  # fmt: skip
GAUSS_TABLE = {
    "pickup_attempt": 208, "pickup_success": 2, "pickup_nothing": 206, "wall_grasp": 6, "release_outside": 1,
    "release_inside": 0, "wall_contact": 11, "target_displaced": 8, "near_steps": 961.0, "front_steps": 120.0,
    "graspable_steps": 68.0, "holding_steps": 248.0, "proximity_sum": 352.032011676154, "blocked_steps": 954.0,
    "busy_steps": 4177.0,
}  # fmt: skip
SAM = {
    "pickup_attempt": 205, "pickup_success": 2, "pickup_nothing": 203, "wall_grasp": 6, "release_outside": 1,
    "release_inside": 0, "wall_contact": 9, "target_displaced": 13, "near_steps": 955.0, "front_steps": 114.0,
    "graspable_steps": 50.0, "holding_steps": 389.0, "proximity_sum": 400.1674490752355, "blocked_steps": 821.0,
    "busy_steps": 4118.0,
}  # fmt: skip
# FIXED_WEIGHTS through Simulator.run (the step-by-step path), 1 epoch x 300 steps, seed 11: the last pose
PAPER_TRACE = (182.62620177382675, 67.56386949932018, 31.823056086293274, 3)
GAUSS_TABLE_TRACE = (134.31619344937954, 314.7351110648572, 94.01121689452725, 3)


def _genomes() -> np.ndarray:
    return np.vstack([np.tile(FIXED_WEIGHTS, (8, 1)), random_weights(8, seed=2)])


def _totals(sim: Simulator) -> dict:
    res = sim.evaluate(_genomes(), epochs=2, steps=400, seed=7)
    return {k: v.sum() for k, v in res.totals().items()}


def _check(got: dict, expected: dict) -> None:
    for name, value in expected.items():
        assert got[name] == value, f"{name}: {got[name]!r} != {value!r}"


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    return load_tables(default_tables_dir)


@pytest.mark.parametrize(
    ("changes", "expected", "trace"), [({}, PAPER, PAPER_TRACE), (_GAUSS_TABLE, GAUSS_TABLE, GAUSS_TABLE_TRACE)]
)
def test_the_default_world_gives_the_figures_it_gave_before_the_options(tables, changes, expected, trace):
    sim = Simulator(tables, World.paper().override(changes))
    _check(_totals(sim), expected)
    tr = sim.run(FIXED_WEIGHTS, epochs=1, steps=300, seed=11)
    assert (float(tr.x[-1]), float(tr.y[-1]), float(tr.heading_deg[-1]), int(tr.events.sum())) == trace


@pytest.mark.parametrize("name", ["paper", "evorobot"])
def test_the_packaged_worlds_write_the_files_they_shipped_as(name):
    """New world keys at their defaults are not written, so a world's data (and the fingerprint an evolution
    run or a genome records) is what it was before they existed."""
    from simulator.world import world_path

    assert World.paper().override({}).to_dict() == json.loads(world_path("paper").read_text())
    assert load_world(name).to_dict() == json.loads(world_path(name).read_text())


@pytest.mark.real_sweeps
def test_the_real_sweeps_give_the_figures_they_gave_before_the_options(real_sweeps):
    _check(_totals(Simulator(load_sam_tables(real_sweeps), World.paper())), SAM)
