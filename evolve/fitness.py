"""The fitness formulas: the paper's five components, weighted, plus optional penalties; and Floreano &
Mondada's (1994) obstacle avoidance.

The simulator counts everything a fitness needs per robot and epoch (:class:`simulator.EvaluationResult`:
event counts and the ``near_steps`` ... ``busy_steps`` terms); this module turns those into per-epoch
measures, weighs them with :class:`~evolve.config.FitnessWeights` and sums. Each component is kept
separately so that the statistics can show which part of the sequence a population has learnt.

:func:`obstacle_avoidance` is Floreano & Mondada's fitness, the per-step mean of ``V (1 - sqrt(dv)) (1 - i)``
(V: the wheels' mean absolute speed, dv: their difference, i: the highest IR reading, each in 0..1; the
simulator accumulates them: :data:`simulator.sim.AVOIDANCE_TERMS`), averaged over the epochs.
:func:`fitness_of` chooses by the run's fitness kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evolve.config import FitnessWeights
from evolve.errors import EvolveError

__all__ = [
    "COMPONENTS",
    "PENALTIES",
    "AVOIDANCE_MEASURES",
    "Fitness",
    "measures",
    "score",
    "obstacle_avoidance",
    "fitness_of",
]

COMPONENTS: tuple[str, ...] = ("near", "front", "pickup", "holding", "release")
"""The paper's five components (section 4.3), in its order."""
PENALTIES: tuple[str, ...] = ("failed_pickup", "release_inside", "wall_grasp")
"""Optional penalties (weight 0 by default)."""
AVOIDANCE_MEASURES: dict[str, str] = {
    "speed": "wheel_speed_sum",
    "difference": "wheel_difference_sum",
    "ir_max": "ir_max_sum",
    "avoidance": "avoidance_sum",
}
"""Floreano & Mondada's per-step measures (name -> the simulator's term): V, dv, i and V (1 - sqrt(dv)) (1 - i)."""

# measure name -> (source in the EvaluationResult, divide by the steps of an epoch?)
_SOURCES: dict[str, tuple[str, bool]] = {
    "near": ("proximity_sum", True),
    "front": ("graspable_steps", True),
    "pickup": ("pickup_success", False),
    "holding": ("holding_steps", True),
    "release": ("release_outside", False),
    "failed_pickup": ("pickup_nothing", False),
    "release_inside": ("release_inside", False),
    "wall_grasp": ("wall_grasp", False),
}


@dataclass(frozen=True)
class Fitness:
    """The fitness of a batch of individuals.

    Attributes:
        total: (n,) the fitness (sum of the contributions).
        measures: name -> (n,) unweighted per-epoch means (names :data:`COMPONENTS` + :data:`PENALTIES`).
        contributions: name -> (n,) weight x measure (penalties negative); they sum to ``total``.
    """

    total: np.ndarray
    measures: dict[str, np.ndarray]
    contributions: dict[str, np.ndarray]


def measures(result: object) -> dict[str, np.ndarray]:
    """Per-epoch means of every measure, name -> (n,), from a :class:`simulator.EvaluationResult`."""
    try:
        events, terms, steps = result.events, result.terms, result.steps  # type: ignore[attr-defined]
    except AttributeError:
        raise EvolveError(f"expected a simulator EvaluationResult, got {type(result).__name__}") from None
    from simulator.events import EVENT_KINDS

    out: dict[str, np.ndarray] = {}
    for name, (source, per_step) in _SOURCES.items():
        if source in EVENT_KINDS:
            per_epoch = events[:, :, EVENT_KINDS.index(source)].astype(np.float64)
        elif source in terms:
            per_epoch = np.asarray(terms[source], dtype=np.float64)
        else:
            raise EvolveError(f"the simulator's result has no {source!r} (needed for the {name!r} component)")
        if per_step:
            per_epoch = per_epoch / float(steps)
        if name == "pickup":  # one credit per target: the one at hand and each one released outside
            outside = events[:, :, EVENT_KINDS.index("release_outside")].astype(np.float64)
            per_epoch = np.minimum(per_epoch, 1.0 + outside)
        out[name] = per_epoch.mean(axis=1)
    return out


def score(result: object, weights: FitnessWeights) -> Fitness:
    """The fitness of every individual of an evaluation (see :class:`FitnessWeights` for the formula)."""
    if not isinstance(weights, FitnessWeights):
        raise EvolveError(f"weights must be FitnessWeights, got {type(weights).__name__}")
    m = measures(result)
    contrib: dict[str, np.ndarray] = {}
    total = np.zeros_like(m["near"])
    for name in COMPONENTS:
        contrib[name] = getattr(weights, name) * m[name]
        total = total + contrib[name]
    for name in PENALTIES:
        contrib[name] = 0.0 - getattr(weights, name) * m[name]
        total = total + contrib[name]
    return Fitness(total=total, measures=m, contributions=contrib)


def obstacle_avoidance(result: object) -> Fitness:
    """Floreano & Mondada's (1994) obstacle-avoidance fitness of every individual: the per-step mean of
    ``V (1 - sqrt(dv)) (1 - i)`` over each epoch, averaged over the epochs (0..1).

    ``measures`` holds the per-step means of V (``speed``), dv (``difference``), i (``ir_max``) and the fitness
    (``avoidance``), and the paper's measures; ``contributions`` gives the paper's components and penalties 0 (they
    are not part of this fitness, so stats.csv keeps its columns) and ``avoidance`` the whole fitness.
    """
    try:
        terms, steps = result.terms, result.steps  # type: ignore[attr-defined]
    except AttributeError:
        raise EvolveError(f"expected a simulator EvaluationResult, got {type(result).__name__}") from None
    out: dict[str, np.ndarray] = {}
    for name, source in AVOIDANCE_MEASURES.items():
        if source not in terms:
            raise EvolveError(f"the simulator's result has no {source!r} (needed for obstacle avoidance)")
        out[name] = (np.asarray(terms[source], dtype=np.float64) / float(steps)).mean(axis=1)
    total = out["avoidance"]
    paper = measures(result)
    contrib = {name: np.zeros_like(total) for name in COMPONENTS + PENALTIES}
    contrib["avoidance"] = total.copy()
    return Fitness(total=total, measures={**paper, **out}, contributions=contrib)


def fitness_of(result: object, kind: str, weights: FitnessWeights) -> Fitness:
    """The fitness of a result by kind: ``"paper"`` (:func:`score` with ``weights``) or ``"obstacle_avoidance"``."""
    if kind == "paper":
        return score(result, weights)
    if kind == "obstacle_avoidance":
        return obstacle_avoidance(result)
    raise EvolveError(f"unknown fitness kind {kind!r} (known: paper, obstacle_avoidance)")
