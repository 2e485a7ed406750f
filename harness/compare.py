"""Simulation against robot: the same genome in the simulator, on the tables it was evolved on.

The simulator runs the genome with the robot run's epochs, steps and seed (robot stream id 0, so every
epoch starts where the robot's did: :mod:`harness.placement`). The two event tables are put side
by side - objects released outside, failed grasps, releases inside, wall grasps, wall contacts, fitness -
with the ratio robot / simulation. Both fitness values are computed the same way, by the GA's formula with
the per-step terms a robot judge cannot measure set to 0 (:mod:`harness.scoring`); the simulator's
full fitness is kept beside (``fitness_full``).

Transfer (:func:`transfer`, :func:`transfer_overall`): several lives on each side, on matched starts - robot life
k and simulated life k have the same seed, so every epoch starts at the same poses - give, per individual, robot /
simulation for objects released outside and for fitness (means per life), and over all individuals the same
ratio of the means and the floor (the weakest individual on the robot).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from harness.errors import HarnessError
from harness.genome import HarnessGenome
from harness.judge import EVENT_KINDS
from harness.scoring import observable, score_result
from simulator.tables import SimTables
from simulator.world import World

__all__ = [
    "COMPARE_ROWS",
    "Life",
    "compare_rows",
    "life_of_simulation",
    "life_of_summary",
    "ratio",
    "simulate_genome",
    "simulate_lives",
    "transfer",
    "transfer_overall",
]

#: (label, event kind or None for the fitness row).
COMPARE_ROWS: tuple[tuple[str, Optional[str]], ...] = (
    ("objects released outside", "release_outside"),
    ("failed grasps", "pickup_nothing"),
    ("releases inside", "release_inside"),
    ("wall grasps", "wall_grasp"),
    ("wall contacts", "wall_contact"),
    ("fitness", None),
)


def simulate_genome(
    genome: HarnessGenome, tables: SimTables, world: World, *, epochs: int, steps: int, seed: int
) -> dict[str, Any]:
    """The genome in the simulator: event totals, per-epoch counts and the fitness (events only)."""
    from simulator.sim import Simulator

    threshold = genome.threshold
    if threshold is not None and threshold != world.controller.threshold:
        world = world.override({"controller.threshold": threshold})
    sim = Simulator(tables, world, n_robots=1, architecture=genome.architecture)
    res = sim.evaluate(genome.weights[None, :], epochs=epochs, steps=steps, seed=seed, stream_ids=[0])
    totals = {k: int(res.events[0, :, j].sum()) for j, k in enumerate(EVENT_KINDS)}
    per_epoch = [{k: int(res.events[0, e, j]) for j, k in enumerate(EVENT_KINDS)} for e in range(epochs)]
    return {
        "tables": tables.source,
        "world": world.name,
        "epochs": epochs,
        "steps": steps,
        "seed": seed,
        "events": totals,
        "per_epoch": per_epoch,
        "terms": {k: float(v[0].sum()) for k, v in res.terms.items()},
        "fitness": score_result(observable(res), genome.provenance),
        "fitness_full": score_result(res, genome.provenance),
    }


def ratio(robot: Optional[float], sim: Optional[float]) -> Optional[float]:
    """robot / simulation, None when undefined (a missing value, or 0 in the simulation)."""
    if robot is None or sim is None or sim == 0:
        return None
    return round(float(robot) / float(sim), 4)


def compare_rows(
    robot_events: Mapping[str, int],
    sim: Mapping[str, Any],
    robot_fitness: Optional[float],
    truth_events: Optional[Mapping[str, int]] = None,
    truth_fitness: Optional[float] = None,
) -> list[dict[str, Any]]:
    """The side-by-side table: one dict per row with ``label``, ``robot``, ``truth`` (mock), ``sim``, ``ratio``."""
    rows = []
    sim_events = sim["events"]
    sim_fit = sim["fitness"].get("value") if isinstance(sim.get("fitness"), Mapping) else None
    for label, kind in COMPARE_ROWS:
        if kind is None:
            r, t, s = robot_fitness, truth_fitness, sim_fit
        else:
            r = robot_events.get(kind, 0)
            t = truth_events.get(kind, 0) if truth_events is not None else None
            s = sim_events.get(kind, 0)
        rows.append(
            {
                "label": label,
                "kind": kind,
                "robot": r,
                "truth": t,
                "sim": s,
                "ratio": ratio(r, s),
                "truth_ratio": ratio(t, s) if truth_events is not None else None,
            }
        )
    return rows


# ------------------------------------------------------------------------------------------ transfer


@dataclass(frozen=True)
class Life:
    """One life's outcome on one side (robot or simulation): its seed (the start poses), its event counts and
    its fitness (events only, :mod:`harness.scoring`; None when unknown)."""

    seed: int
    events: Mapping[str, float]
    fitness: Optional[float]

    @property
    def objects(self) -> float:
        """Objects released outside."""
        return float(self.events.get("release_outside", 0))


def life_of_summary(summary: Mapping[str, Any], which: str = "truth") -> Life:
    """The robot's side of a life from a download summary: the mock's ground truth (``which="truth"``) or the
    judge's counts (``"judge"``), with the fitness computed from the same counts."""
    if which not in ("truth", "judge"):
        raise HarnessError(f"which must be 'truth' or 'judge', got {which!r}")
    events = summary.get(f"{which}_events")
    if events is None:
        raise HarnessError(f"{summary.get('log', 'summary')}: no {which} events (ground truth needs a mock robot)")
    fit = (summary.get("fitness") or {}).get(which) or {}
    return Life(int(summary["config"]["seed"]), dict(events), fit.get("value"))


def life_of_simulation(sim: Mapping[str, Any]) -> Life:
    """The simulation's side of a life from :func:`simulate_genome`."""
    return Life(int(sim["seed"]), dict(sim["events"]), (sim.get("fitness") or {}).get("value"))


def simulate_lives(
    genome: HarnessGenome, tables: SimTables, world: World, *, epochs: int, steps: int, seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """:func:`simulate_genome` for each seed: the simulation's lives matched with the robot's (same start poses)."""
    return [simulate_genome(genome, tables, world, epochs=epochs, steps=steps, seed=int(s)) for s in seeds]


def _mean(values: Sequence[Optional[float]]) -> Optional[float]:
    if not values or any(v is None for v in values):
        return None
    return float(np.mean([float(v) for v in values if v is not None]))


def transfer(robot: Sequence[Life], sim: Sequence[Life]) -> dict[str, Any]:
    """One individual's transfer on matched starts: robot / simulation for objects out and for fitness.

    Both sides have one life per seed, the same seeds (a robot life and a simulated life with the same seed
    start every epoch at the same poses). The means are per life; the ratios are the robot's mean over the
    simulation's (None when the simulation's is 0).

    Raises:
        HarnessError: no lives, or the two sides' seeds differ.
    """
    if not robot:
        raise HarnessError("transfer: no robot lives")
    r_seeds, s_seeds = sorted(x.seed for x in robot), sorted(x.seed for x in sim)
    if r_seeds != s_seeds:
        raise HarnessError(
            f"transfer: the robot's lives (seeds {r_seeds}) and the simulation's (seeds {s_seeds}) do not start "
            "alike; give both the same seeds"
        )
    by_seed = {x.seed: x for x in sim}
    r_obj = float(np.mean([x.objects for x in robot]))
    s_obj = float(np.mean([x.objects for x in sim]))
    r_fit, s_fit = _mean([x.fitness for x in robot]), _mean([x.fitness for x in sim])
    return {
        "lives": len(robot),
        "seeds": r_seeds,
        "robot": {"objects": r_obj, "fitness": r_fit},
        "sim": {"objects": s_obj, "fitness": s_fit},
        "objects_ratio": ratio(r_obj, s_obj),
        "fitness_ratio": ratio(r_fit, s_fit),
        "per_life": [
            {
                "seed": x.seed,
                "robot_objects": x.objects,
                "sim_objects": by_seed[x.seed].objects,
                "robot_fitness": x.fitness,
                "sim_fitness": by_seed[x.seed].fitness,
            }
            for x in sorted(robot, key=lambda life: life.seed)
        ],
    }


def transfer_overall(individuals: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Over all individuals (name -> :func:`transfer`): the mean robot figure over the mean simulated one, for
    objects out and for fitness, and the floor: the weakest individual on the robot (fewest objects out per
    life; ties: the first name)."""
    if not individuals:
        raise HarnessError("transfer: no individuals")
    items = list(individuals.items())
    r_obj = float(np.mean([t["robot"]["objects"] for _, t in items]))
    s_obj = float(np.mean([t["sim"]["objects"] for _, t in items]))
    r_fit = _mean([t["robot"]["fitness"] for _, t in items])
    s_fit = _mean([t["sim"]["fitness"] for _, t in items])
    floor_name, floor = min(items, key=lambda it: it[1]["robot"]["objects"])
    return {
        "individuals": len(items),
        "robot": {"objects": r_obj, "fitness": r_fit},
        "sim": {"objects": s_obj, "fitness": s_fit},
        "objects_ratio": ratio(r_obj, s_obj),
        "fitness_ratio": ratio(r_fit, s_fit),
        "floor": {
            "individual": floor_name,
            "objects": floor["robot"]["objects"],
            "sim_objects": floor["sim"]["objects"],
            "lowest_life": min(p["robot_objects"] for _, t in items for p in t["per_life"]),
        },
    }
