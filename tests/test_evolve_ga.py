"""GA operators, settings and the fitness formula (no simulation needed)."""

from __future__ import annotations

import numpy as np
import pytest

from evolve import ga
from evolve.config import FitnessWeights, GAConfig
from evolve.errors import CheckpointError, ConfigError, EvolveError
from evolve.fitness import COMPONENTS, PENALTIES, measures, score


def test_paper_defaults():
    cfg = GAConfig()
    assert (cfg.population, cfg.parents, cfg.offspring, cfg.generations, cfg.epochs, cfg.steps) == (
        100,
        20,
        5,
        300,
        5,
        500,
    )
    assert cfg.elitism is False and cfg.weight_range == 5.0 and cfg.seed_mode == "shared"


@pytest.mark.parametrize(
    "change, message",
    [
        ({"parents": 0}, "parents must be a positive integer"),
        ({"generations": 2.5}, "generations must be a positive integer"),
        ({"mutation_rate": 1.5}, "mutation_rate must lie in"),
        ({"mutation_rate": float("nan")}, "mutation_rate must be a finite number"),
        ({"weight_range": 0}, "weight_range must lie in"),
        ({"elitism": 1}, "elitism must be true or false"),
        ({"seed_mode": "each"}, "seed_mode must be one of shared, individual"),
    ],
)
def test_config_validation(change, message):
    with pytest.raises(ConfigError, match=message):
        GAConfig().replace(**change)


def test_config_round_trip_and_unknown_keys():
    cfg = GAConfig(generations=7, mutation_rate=0.02, elitism=True)
    assert GAConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown key 'population'"):
        GAConfig.from_dict({"population": 100})
    fw = FitnessWeights(release=3.0)
    assert FitnessWeights.from_dict(fw.to_dict()) == fw
    with pytest.raises(ConfigError, match="near must lie in"):
        FitnessWeights(near=-1.0)
    with pytest.raises(ConfigError, match="unknown key 'speed'"):
        FitnessWeights.from_dict({"speed": 1.0})


def test_replicate_generators_follow_seedsequence_spawn():
    for n in (1, 3, 10):
        children = np.random.SeedSequence(42).spawn(n)
        for r in range(n):
            expect = np.random.Generator(np.random.PCG64(children[r])).integers(0, 2**32, 5)
            assert np.array_equal(ga.replicate_generator(42, r).integers(0, 2**32, 5), expect)
    a = ga.replicate_generator(42, 0).integers(0, 2**32, 5)
    assert not np.array_equal(a, ga.replicate_generator(42, 1).integers(0, 2**32, 5))
    assert not np.array_equal(a, ga.replicate_generator(43, 0).integers(0, 2**32, 5))
    with pytest.raises(EvolveError, match="seed must be a non-negative integer"):
        ga.replicate_generator(-1, 0)


def test_initial_population_and_evaluation_seed():
    cfg = GAConfig()
    pop = ga.Population.start(cfg, 5, 0)
    assert pop.genes.shape == (100, 24) and pop.genes.dtype == np.uint8 and pop.generation == 0
    assert pop.genes.min() < 10 and pop.genes.max() > 245  # uniform over 0..255
    again = ga.Population.start(cfg, 5, 0)
    assert np.array_equal(pop.genes, again.genes)
    s = ga.evaluation_seed(pop.rng)
    assert 0 <= s < 2**63 and s == ga.evaluation_seed(again.rng)


def test_ranking_is_stable():
    assert ga.ranking(np.array([1.0, 3.0, 3.0, 2.0])).tolist() == [1, 2, 3, 0]
    with pytest.raises(EvolveError, match="finite"):
        ga.ranking(np.array([1.0, np.nan]))


def _tagged(cfg: GAConfig) -> np.ndarray:
    """Genes whose first gene is the individual's index (to trace parents)."""
    genes = np.zeros((cfg.population, 24), dtype=np.uint8)
    genes[:, 0] = np.arange(cfg.population)
    return genes


def test_truncation_selection_without_mutation():
    cfg = GAConfig(mutation_rate=0.0)
    genes = _tagged(cfg)
    fitness = np.random.default_rng(1).random(cfg.population)
    best20 = ga.ranking(fitness)[:20]
    child = ga.reproduce(genes, fitness, np.random.default_rng(0), cfg)
    assert child[:, 0].tolist() == np.repeat(best20, 5).tolist()
    assert not child[:, 1:].any()


def test_mutation_flips_bits_at_the_rate():
    cfg = GAConfig(mutation_rate=0.01)
    genes = np.zeros((100, 24), dtype=np.uint8)
    flips = 0
    rng = np.random.default_rng(3)
    for _ in range(20):
        child = ga.reproduce(genes, np.zeros(100), rng, cfg)
        flips += int(np.unpackbits(child).sum())
    bits = 20 * 100 * 192
    assert flips / bits == pytest.approx(0.01, rel=0.1)
    every = ga.reproduce(genes, np.zeros(100), rng, cfg.replace(mutation_rate=1.0))
    assert (every == 255).all()


def test_elitism_keeps_one_intact_copy_per_parent():
    cfg = GAConfig(mutation_rate=0.5, elitism=True)
    genes = np.random.default_rng(0).integers(0, 256, (100, 24)).astype(np.uint8)
    fitness = np.random.default_rng(1).random(100)
    child = ga.reproduce(genes, fitness, np.random.default_rng(2), cfg)
    parents = genes[ga.ranking(fitness)[:20]]
    assert np.array_equal(child[::5], parents)
    assert not np.array_equal(child[1::5], parents)
    # elitism changes no random draw: the mutated copies equal those of a run without it
    plain = ga.reproduce(genes, fitness, np.random.default_rng(2), cfg.replace(elitism=False))
    mask = np.ones(100, bool)
    mask[::5] = False
    assert np.array_equal(child[mask], plain[mask])


def test_reproduce_checks_shapes():
    cfg = GAConfig()
    with pytest.raises(EvolveError, match=r"\(100, n_parameters\) uint8"):
        ga.reproduce(np.zeros((10, 24), dtype=np.uint8), np.zeros(10), np.random.default_rng(0), cfg)


def test_generator_state_round_trip():
    rng = np.random.default_rng(9)
    rng.random(3)
    back = ga.generator_from_state(ga.generator_state(rng))
    assert np.array_equal(back.random(4), rng.random(4))
    with pytest.raises(CheckpointError, match="PCG64"):
        ga.generator_from_state({"bit_generator": "MT19937"})
    with pytest.raises(CheckpointError, match="invalid generator state"):
        ga.generator_from_state({"bit_generator": "PCG64", "state": {"state": "x"}})


class _Result:
    """A stand-in for simulator.EvaluationResult with hand-set counts."""

    def __init__(self, events, terms, steps):
        self.events, self.terms, self.steps = events, terms, steps


def _result():
    from simulator.events import EVENT_KINDS

    n, epochs, steps = 2, 2, 100
    ev = np.zeros((n, epochs, len(EVENT_KINDS)), dtype=np.int64)
    ev[0, :, EVENT_KINDS.index("pickup_success")] = [2, 4]
    ev[0, :, EVENT_KINDS.index("release_outside")] = [1, 3]
    ev[0, :, EVENT_KINDS.index("pickup_nothing")] = [1, 1]
    ev[1, :, EVENT_KINDS.index("release_inside")] = [2, 0]
    ev[1, :, EVENT_KINDS.index("pickup_success")] = [3, 0]  # picked, dropped inside, picked again: one target
    ev[1, :, EVENT_KINDS.index("wall_grasp")] = [0, 4]
    terms = {
        k: np.zeros((n, epochs))
        for k in (
            "near_steps",
            "front_steps",
            "graspable_steps",
            "holding_steps",
            "proximity_sum",
            "blocked_steps",
            "busy_steps",
        )
    }
    terms["proximity_sum"][0] = [20.0, 40.0]
    terms["graspable_steps"][0] = [10.0, 30.0]
    terms["front_steps"][:] = 99.0  # "in front" means within the gripper's reach: graspable, not front_steps
    terms["holding_steps"][1] = [50.0, 50.0]
    return _Result(ev, terms, steps)


def test_fitness_measures_and_contributions():
    res = _result()
    m = measures(res)
    expect = {
        "near": [0.3, 0.0],
        "front": [0.2, 0.0],
        "pickup": [3.0, 0.5],
        "release": [2.0, 0.0],
        "holding": [0.0, 0.5],
        "failed_pickup": [1.0, 0.0],
        "release_inside": [0.0, 1.0],
        "wall_grasp": [0.0, 2.0],
    }
    assert set(m) == set(expect)
    for name, values in expect.items():
        assert m[name] == pytest.approx(values), name
    w = FitnessWeights(
        near=1, front=2, pickup=3, holding=4, release=5, failed_pickup=0.5, release_inside=1, wall_grasp=0.25
    )
    f = score(res, w)
    assert f.total[0] == pytest.approx(0.3 + 0.4 + 9 + 0 + 10 - 0.5)
    assert f.total[1] == pytest.approx(1.5 + 2.0 - 1.0 - 0.5)
    for i in range(2):
        assert f.total[i] == pytest.approx(sum(f.contributions[c][i] for c in COMPONENTS + PENALTIES))
    assert (f.contributions["wall_grasp"] <= 0).all()
    with pytest.raises(EvolveError, match="EvaluationResult"):
        measures(object())
    with pytest.raises(EvolveError, match="FitnessWeights"):
        score(res, {"near": 1})
