"""The fitness of a run on the robot, by the evolution package's own formula (:func:`evolve.fitness.score`).

The GA scores a :class:`simulator.EvaluationResult`: per epoch, the event counts and the per-step terms
(``proximity_sum``, ``front_steps``, ``holding_steps``...). On a robot a judge has the events and, from the
barrier, the steps spent holding; the terms that need the target's position (near, front, graspable,
proximity) are unknown and set to 0. That *observable* fitness is computed the same way for the
simulator's run in a comparison, so the two columns compare like with like; the simulator's full fitness
is reported beside it.

The weights are the genome's (its provenance records the run's ``fitness_weights``), else the defaults.

A genome evolved for Floreano & Mondada's obstacle avoidance (provenance ``fitness_kind``
``"obstacle_avoidance"``) is scored by :func:`evolve.fitness.obstacle_avoidance` instead, from the terms
``wheel_speed_sum``, ``wheel_difference_sum``, ``ir_max_sum``, ``avoidance_sum``
(:data:`simulator.sim.AVOIDANCE_TERMS`). The robot measures all of them with the simulator's definitions
(:mod:`harness.cycle` sums them per epoch): V and dv from the commanded states' speeds over the motor table's
highest |speed|, i the highest of s0..s7 (raw / 1023 clipped) of the reading the command was computed from. A
cycle that runs no network (a procedure, a failed reading) adds nothing; a simulated procedure step adds V = dv =
0 and its i, so the two agree where no procedure runs (the obstacle world runs none).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

__all__ = [
    "UNOBSERVABLE_TERMS",
    "fitness_kind_of",
    "fitness_weights_of",
    "observed_result",
    "score_result",
    "observable",
]

#: Per-step terms a judge on the robot cannot measure (they need the target's position).
UNOBSERVABLE_TERMS: tuple[str, ...] = ("near_steps", "front_steps", "graspable_steps", "proximity_sum", "blocked_steps")


def fitness_weights_of(provenance: Optional[Mapping[str, Any]]) -> tuple[Any, str]:
    """The :class:`evolve.config.FitnessWeights` of a genome's provenance, or the defaults; and which."""
    from evolve.config import FitnessWeights
    from evolve.errors import ConfigError

    data = (provenance or {}).get("fitness_weights")
    if isinstance(data, Mapping):
        try:
            return FitnessWeights.from_dict(data, "provenance.fitness_weights"), "the genome's fitness weights"
        except ConfigError:
            pass
    return FitnessWeights(), "the default fitness weights"


def fitness_kind_of(provenance: Optional[Mapping[str, Any]]) -> str:
    """The fitness kind a genome was evolved for: its provenance's ``fitness_kind``, else ``"paper"``."""
    kind = (provenance or {}).get("fitness_kind")
    return kind if isinstance(kind, str) else "paper"


def observed_result(
    per_epoch_events: Sequence[Mapping[str, int]],
    holding_steps: Sequence[int],
    busy_steps: Sequence[int],
    steps: int,
    seed: int = 0,
    *,
    avoidance: Optional[Sequence[Mapping[str, float]]] = None,
) -> Any:
    """A one-robot :class:`simulator.EvaluationResult` of what a judge saw, epoch by epoch; ``avoidance`` the
    obstacle-avoidance sums of each epoch (:data:`simulator.sim.AVOIDANCE_TERMS`; missing: 0)."""
    from harness.judge import EVENT_KINDS
    from simulator.layout import ACC_TERMS
    from simulator.sim import AVOIDANCE_TERMS, EvaluationResult

    n = max(1, len(per_epoch_events))
    events = np.zeros((1, n, len(EVENT_KINDS)), dtype=np.int64)
    for e, counts in enumerate(per_epoch_events):
        events[0, e] = [int(counts.get(k, 0)) for k in EVENT_KINDS]
    terms = {name: np.zeros((1, n)) for name in ACC_TERMS}
    terms["holding_steps"][0, : len(holding_steps)] = holding_steps
    terms["busy_steps"][0, : len(busy_steps)] = busy_steps
    for e, sums in enumerate(avoidance or ()):
        for name in AVOIDANCE_TERMS:
            terms[name][0, e] = float(sums.get(name, 0.0))
    return EvaluationResult(events=events, terms=terms, epochs=n, steps=steps, seed=seed)


def observable(result: Any) -> Any:
    """A copy of a simulator result with the terms a robot judge cannot measure set to 0."""
    from simulator.sim import EvaluationResult

    terms = {k: (np.zeros_like(v) if k in UNOBSERVABLE_TERMS else v.copy()) for k, v in result.terms.items()}
    return EvaluationResult(
        events=result.events.copy(), terms=terms, epochs=result.epochs, steps=result.steps, seed=result.seed
    )


def score_result(result: Any, provenance: Optional[Mapping[str, Any]]) -> dict[str, Any]:
    """``{"value", "components", "weights", "note"}`` of robot 0 of ``result`` by :func:`evolve.fitness.score`
    (the paper's fitness), or ``{"value", "kind", "measures", "note"}`` by
    :func:`evolve.fitness.obstacle_avoidance` for a genome evolved for it (:func:`fitness_kind_of`)."""
    from evolve.fitness import obstacle_avoidance, score

    if fitness_kind_of(provenance) == "obstacle_avoidance":
        fit = obstacle_avoidance(result)
        keys = ("speed", "difference", "ir_max", "avoidance")
        return {
            "value": float(fit.total[0]),
            "kind": "obstacle_avoidance",
            "measures": {k: float(fit.measures[k][0]) for k in keys if k in fit.measures},
            "note": "evolve.fitness.obstacle_avoidance (Floreano & Mondada 1994): the per-step mean of "
            "V (1 - sqrt(dv)) (1 - i), from the commanded wheel speeds and the IR readings",
        }
    weights, which = fitness_weights_of(provenance)
    fit = score(result, weights)
    return {
        "value": float(fit.total[0]),
        "components": {k: float(v[0]) for k, v in fit.contributions.items()},
        "weights": weights.to_dict(),
        "note": f"evolve.fitness.score with {which}; unknown on the robot and set to 0: "
        f"{', '.join(UNOBSERVABLE_TERMS)}",
    }
