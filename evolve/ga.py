"""The genetic algorithm's operations (paper section 4.2), on integer genes, with one explicit Generator.

One replicate is a :class:`Population` (the genes of the current generation, the generation number and
the replicate's ``numpy.random.Generator``). Per generation, in this order (the order of the random
draws is part of the contract: a resumed run must draw exactly what an uninterrupted one draws):

1. :func:`evaluation_seed` draws the simulator seed of the generation from the generator;
2. the individuals are evaluated (:mod:`evolve.evaluator`) and scored (:mod:`evolve.fitness`);
3. :func:`reproduce`: the best ``parents`` (ties: lower index first) make ``offspring`` copies each; every
   bit of every copy flips with probability ``mutation_rate`` (one ``random`` draw per bit of the whole
   new population, whether or not elitism keeps the first copies intact).

The generator of replicate r of a run with seed S is ``PCG64(SeedSequence(S).spawn(r + 1)[r])``
(:func:`replicate_generator`), so replicate r does not depend on how many replicates the run has.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from evolve.config import GAConfig
from evolve.errors import CheckpointError, EvolveError
from evolve.genome import BITS_PER_PARAMETER, GENE_MAX, N_PARAMETERS
from khepera_common.checks import non_negative_int

__all__ = [
    "MAX_EVALUATION_SEED",
    "Population",
    "replicate_generator",
    "random_genes",
    "evaluation_seed",
    "stream_ids",
    "reevaluation_seed",
    "ranking",
    "reproduce",
    "generator_state",
    "generator_from_state",
]

MAX_EVALUATION_SEED = 2**63
"""Evaluation seeds are drawn in 0..2**63-1 (valid simulator seeds, exact in JSON and int64)."""


def replicate_generator(seed: int, replicate: int) -> np.random.Generator:
    """The generator of replicate ``replicate`` of a run seeded ``seed`` (SeedSequence(seed).spawn)."""
    seed = non_negative_int("seed", seed, error=EvolveError)
    replicate = non_negative_int("replicate", replicate, error=EvolveError)
    child = np.random.SeedSequence(seed).spawn(replicate + 1)[replicate]
    return np.random.Generator(np.random.PCG64(child))


def random_genes(rng: np.random.Generator, n: int, n_parameters: int = N_PARAMETERS) -> np.ndarray:
    """``n`` random genomes: (n, n_parameters) uint8 (the paper: 24), every gene uniform in 0..255 (generation 0)."""
    return rng.integers(0, GENE_MAX + 1, size=(n, n_parameters), dtype=np.uint8)


def evaluation_seed(rng: np.random.Generator) -> int:
    """The simulator seed of one generation, drawn from the replicate's generator."""
    return int(rng.integers(0, MAX_EVALUATION_SEED, dtype=np.int64))


def reevaluation_seed(seed: int, replicate: int, generation: int) -> int:
    """The simulator seed of the re-evaluation of generation ``generation``'s best (a stream of its own:
    ``SeedSequence(seed, spawn_key=(replicate, 1, generation))``, never drawn from the replicate's generator,
    so that evolution draws the same with and without re-evaluation)."""
    ss = np.random.SeedSequence(seed, spawn_key=(int(replicate), 1, int(generation)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def stream_ids(config: GAConfig) -> np.ndarray:
    """The simulator stream id of each individual: all 0 (``shared``) or 0..n-1 (``individual``)."""
    if config.seed_mode == "shared":
        return np.zeros(config.population, dtype=np.int64)
    return np.arange(config.population, dtype=np.int64)


def ranking(fitness: np.ndarray) -> np.ndarray:
    """Indices from the best to the worst individual; equal fitness keeps the lower index first."""
    f = np.asarray(fitness, dtype=np.float64)
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise EvolveError("fitness must be a finite 1-D array")
    return np.argsort(-f, kind="stable")


def reproduce(genes: np.ndarray, fitness: np.ndarray, rng: np.random.Generator, config: GAConfig) -> np.ndarray:
    """The next generation: truncation selection, agamic copies, per-bit flips (see the module docstring)."""
    genes = np.asarray(genes)
    if genes.ndim != 2 or genes.shape[0] != config.population or genes.dtype != np.uint8:
        raise EvolveError(
            f"genes must be a ({config.population}, n_parameters) uint8 array, got {genes.shape} {genes.dtype}"
        )
    n_parameters = genes.shape[1]
    order = ranking(fitness)
    if order.size != config.population:
        raise EvolveError(f"fitness has {order.size} values for a population of {config.population}")
    parents = genes[order[: config.parents]]
    children = np.repeat(parents, config.offspring, axis=0)
    flips = rng.random((config.population, n_parameters, BITS_PER_PARAMETER)) < config.mutation_rate
    children ^= np.packbits(flips, axis=-1, bitorder="big").reshape(config.population, n_parameters)
    if config.elitism:
        children[:: config.offspring] = parents
    return children


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's ``bit_generator.state`` (a JSON-ready dict)."""
    return rng.bit_generator.state


def generator_from_state(state: Any, where: str = "checkpoint") -> np.random.Generator:
    """A PCG64 generator restored from :func:`generator_state`; a bad state is a :class:`CheckpointError`."""
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise CheckpointError(f"{where}: generator state must be a PCG64 state")
    bg = np.random.PCG64()
    try:
        bg.state = state
    except (TypeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"{where}: invalid generator state ({exc})") from None
    return np.random.Generator(bg)


@dataclass
class Population:
    """One replicate's GA state: the genes of generation ``generation`` (not yet evaluated) and the generator."""

    generation: int
    genes: np.ndarray
    rng: np.random.Generator

    @classmethod
    def start(cls, config: GAConfig, seed: int, replicate: int, n_parameters: int = N_PARAMETERS) -> "Population":
        """Generation 0 of a replicate: random genes from the replicate's generator."""
        rng = replicate_generator(seed, replicate)
        return cls(generation=0, genes=random_genes(rng, config.population, n_parameters), rng=rng)
