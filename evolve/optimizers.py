"""The optimizers of a replicate behind one interface: the paper's GA, CMA-ES, the OpenAI-ES.

Each replicate has one :class:`Search`. Per generation, :class:`evolve.run.Run` calls, in this order:

1. :func:`evolve.ga.evaluation_seed` (the simulator seed of the generation, from the replicate's generator);
2. :meth:`Search.ask` -> the genes of the generation, and :meth:`Search.weights` -> their parameters;
3. the evaluation (the same :class:`~evolve.evaluator.Evaluator` for every optimizer) and the fitness;
4. :meth:`Search.tell` (the fitness, higher is better) -> the next generation;
5. :meth:`Search.checkpoint` -> a JSON-safe dict; :func:`restore` rebuilds the search from it.

Every draw comes from the replicate's one ``numpy.random.Generator`` (:func:`evolve.ga.replicate_generator`), so
the same seed gives the same files, and a resumed run draws what an uninterrupted one draws.

* :class:`GASearch`: :mod:`evolve.ga` exactly as before (genes uint8; ``ask`` draws nothing, ``tell`` selects
  and mutates). Its checkpoint is the population and the generator's state.
* :class:`CMASearch`: ``cma.CMAEvolutionStrategy`` (Hansen's ``cma`` package) with ``randn`` drawing from the
  replicate's generator; it maximises the fitness by telling ``cma`` its negative. The package keeps its state
  in Python objects that only pickle can save; a checkpoint instead keeps the fitness of every generation so
  far (JSON), and :func:`restore` rebuilds the strategy by replaying: a new strategy from the same seed is
  asked and told those fitness values, generation by generation, without evaluating anything (the updates
  are deterministic given the samples and their fitness), which brings it, and the generator, to exactly
  the state of the uninterrupted run. The checkpoint also keeps the mean, sigma and the generator's state,
  and the replay is checked against them.
* :class:`OpenAIESSearch`: the OpenAI-ES as evorobotpy2's ``openaies.py`` runs it (docs/evolution.md,
  "OpenAI-ES"): mirrored samples ``centre +- noise_std * eps``, centred ranks in [-0.5, 0.5], the gradient
  ``sum_i (u(+eps_i) - u(-eps_i)) eps_i / popsize``, optional weight decay, Adam. Its checkpoint is the
  centre, Adam's moments and step count, and the generator's state.
"""

from __future__ import annotations

import abc
import math
import warnings
from typing import Any, Optional, Union

import numpy as np

from evolve import ga
from evolve.config import CMAConfig, GAConfig, OpenAIESConfig
from evolve.errors import CheckpointError, EvolveError
from evolve.genome import GENE_MAX, decode_genes

__all__ = ["Search", "GASearch", "CMASearch", "OpenAIESSearch", "start", "restore", "optimizer_kind"]

OptimizerConfig = Union[CMAConfig, OpenAIESConfig, None]


def optimizer_kind(optimizer: OptimizerConfig) -> str:
    """``"ga"`` (None), ``"cma"`` or ``"openai-es"``."""
    if optimizer is None:
        return "ga"
    if isinstance(optimizer, CMAConfig):
        return "cma"
    if isinstance(optimizer, OpenAIESConfig):
        return "openai-es"
    raise EvolveError(f"unknown optimizer settings {type(optimizer).__name__}")


class Search(abc.ABC):
    """One replicate's optimizer state (see the module docstring)."""

    kind = "search"

    def __init__(self, generation: int, rng: np.random.Generator, n_parameters: int) -> None:
        self.generation = int(generation)
        self.rng = rng
        self.n_parameters = int(n_parameters)

    @property
    @abc.abstractmethod
    def population(self) -> int:
        """Individuals per generation."""

    @abc.abstractmethod
    def ask(self) -> np.ndarray:
        """The genes of the current generation, (population, n_parameters)."""

    def weights(self, genes: np.ndarray) -> np.ndarray:
        """The parameters of ``genes`` (real genes are the parameters)."""
        return np.asarray(genes, dtype=np.float64)

    @abc.abstractmethod
    def tell(self, fitness: np.ndarray) -> None:
        """The fitness of the asked genes (higher is better): move to the next generation."""

    @abc.abstractmethod
    def checkpoint(self) -> dict[str, Any]:
        """The JSON-safe state after :meth:`tell` (see :func:`restore`)."""

    def _check_fitness(self, fitness: np.ndarray) -> np.ndarray:
        f = np.asarray(fitness, dtype=np.float64)
        if f.shape != (self.population,) or not np.all(np.isfinite(f)):
            raise EvolveError(f"fitness must be {self.population} finite values, got shape {f.shape}")
        return f


class GASearch(Search):
    """The paper's GA (:mod:`evolve.ga`): the draws exactly as before the optimizers were added."""

    kind = "ga"

    def __init__(self, config: GAConfig, population: ga.Population, n_parameters: int) -> None:
        super().__init__(population.generation, population.rng, n_parameters)
        self.config = config
        self.genes = population.genes

    @property
    def population(self) -> int:
        return self.config.population

    def ask(self) -> np.ndarray:
        return self.genes

    def weights(self, genes: np.ndarray) -> np.ndarray:
        return decode_genes(genes, self.config.weight_range)

    def tell(self, fitness: np.ndarray) -> None:
        self.genes = ga.reproduce(self.genes, self._check_fitness(fitness), self.rng, self.config)
        self.generation += 1

    def checkpoint(self) -> dict[str, Any]:
        return {"rng": ga.generator_state(self.rng), "genes": self.genes.astype(int).tolist()}


class CMASearch(Search):
    """CMA-ES through the ``cma`` package (maximising; samples from the replicate's generator)."""

    kind = "cma"

    def __init__(self, config: CMAConfig, rng: np.random.Generator, n_parameters: int) -> None:
        super().__init__(0, rng, n_parameters)
        self.config = config
        self.history: list[list[float]] = []
        self._asked: Optional[list[np.ndarray]] = None
        self._es = self._new_strategy()

    def _new_strategy(self) -> Any:
        try:
            import cma
        except ImportError:  # pragma: no cover - a dependency of the package
            raise EvolveError("optimizer cma needs the cma package: pip install cma") from None
        rng = self.rng

        def randn(*shape: int) -> np.ndarray:
            return rng.standard_normal(shape)

        options = {
            "popsize": self.config.popsize,
            "randn": randn,
            "seed": float("nan"),  # no seeding of numpy's global generator: the samples come from randn
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "verb_filenameprefix": "",
            # a fixed number of generations: none of cma's own stopping rules
            "tolfun": 0,
            "tolfunhist": 0,
            "tolx": 0,
            "tolstagnation": 10**9,
            "tolflatfitness": 10**9,
            "maxiter": 10**9,
            "maxfevals": float("inf"),
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return cma.CMAEvolutionStrategy([self.config.x0] * self.n_parameters, self.config.sigma0, options)

    @property
    def population(self) -> int:
        return self.config.popsize

    def ask(self) -> np.ndarray:
        if self._asked is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._asked = self._es.ask()
        return np.array(self._asked, dtype=np.float64)

    def tell(self, fitness: np.ndarray) -> None:
        f = self._check_fitness(fitness)
        if self._asked is None:
            raise EvolveError("tell() before ask()")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._es.tell(self._asked, [-float(v) for v in f])
        self._asked = None
        self.history.append([float(v) for v in f])
        self.generation += 1

    @property
    def mean(self) -> np.ndarray:
        return np.array(self._es.mean, dtype=np.float64)

    @property
    def sigma(self) -> float:
        return float(self._es.sigma)

    def checkpoint(self) -> dict[str, Any]:
        return {
            "rng": ga.generator_state(self.rng),
            "mean": self.mean.tolist(),
            "sigma": self.sigma,
            "fitness_history": self.history,
            "replay": "a new cma strategy from the run's seed, asked and told fitness_history generation by "
            "generation (an evaluation seed drawn before each ask), reaches this state",
        }

    def replay(self, history: list[list[float]]) -> None:
        """Bring a new strategy to the state after ``history`` (see the module docstring)."""
        for row in history:
            ga.evaluation_seed(self.rng)
            self.ask()
            self.tell(np.array(row, dtype=np.float64))


class OpenAIESSearch(Search):
    """The OpenAI-ES of evorobotpy2 (``openaies.py``): mirrored sampling, centred ranks, weight decay, Adam."""

    kind = "openai-es"
    BETA1 = 0.9
    BETA2 = 0.999
    EPSILON = 1e-8

    def __init__(
        self, config: OpenAIESConfig, rng: np.random.Generator, n_parameters: int, centre: Optional[np.ndarray] = None
    ) -> None:
        super().__init__(0, rng, n_parameters)
        self.config = config
        self.centre = rng.standard_normal(n_parameters) * config.init_std if centre is None else centre
        self.m = np.zeros(n_parameters)
        self.v = np.zeros(n_parameters)
        self._eps: Optional[np.ndarray] = None

    @property
    def population(self) -> int:
        return self.config.population

    def ask(self) -> np.ndarray:
        if self._eps is None:
            self._eps = self.rng.standard_normal((self.config.samples, self.n_parameters))
        step = self.config.noise_std * self._eps
        genes = np.empty((self.population, self.n_parameters))
        genes[0::2] = self.centre + step  # sample 2b: centre + sigma eps_b; sample 2b + 1: centre - sigma eps_b
        genes[1::2] = self.centre - step
        return genes

    def tell(self, fitness: np.ndarray) -> None:
        f = self._check_fitness(fitness)
        if self._eps is None:
            raise EvolveError("tell() before ask()")
        n = self.population
        utilities = np.empty(n)
        utilities[np.argsort(f, kind="stable")] = np.arange(n, dtype=np.float64)  # rank 0 = the worst
        utilities = utilities / (n - 1) - 0.5 if n > 1 else np.zeros(n)
        weights = utilities[0::2] - utilities[1::2]
        g = weights @ self._eps / n
        globalg = -g + self.config.weight_decay * self.centre
        t = self.generation + 1
        a = self.config.stepsize * math.sqrt(1.0 - self.BETA2**t) / (1.0 - self.BETA1**t)
        self.m = self.BETA1 * self.m + (1.0 - self.BETA1) * globalg
        self.v = self.BETA2 * self.v + (1.0 - self.BETA2) * (globalg * globalg)
        self.centre = self.centre - a * self.m / (np.sqrt(self.v) + self.EPSILON)
        self._eps = None
        self.generation = t

    def checkpoint(self) -> dict[str, Any]:
        return {
            "rng": ga.generator_state(self.rng),
            "centre": self.centre.tolist(),
            "adam_m": self.m.tolist(),
            "adam_v": self.v.tolist(),
        }


def start(ga_config: GAConfig, optimizer: OptimizerConfig, seed: int, replicate: int, n_parameters: int) -> Search:
    """Generation 0 of replicate ``replicate`` of a run seeded ``seed``."""
    rng = ga.replicate_generator(seed, replicate)
    if optimizer is None:
        genes = ga.random_genes(rng, ga_config.population, n_parameters)
        return GASearch(ga_config, ga.Population(generation=0, genes=genes, rng=rng), n_parameters)
    if isinstance(optimizer, CMAConfig):
        return CMASearch(optimizer, rng, n_parameters)
    if isinstance(optimizer, OpenAIESConfig):
        return OpenAIESSearch(optimizer, rng, n_parameters)
    raise EvolveError(f"unknown optimizer settings {type(optimizer).__name__}")


def _vector(data: Any, key: str, n: int, where: str) -> np.ndarray:
    try:
        arr = np.array(data.get(key), dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise CheckpointError(f"{where}: corrupt checkpoint ({key} must be {n} finite numbers)")
    return arr


def restore(
    data: dict[str, Any],
    generation: int,
    ga_config: GAConfig,
    optimizer: OptimizerConfig,
    seed: int,
    replicate: int,
    n_parameters: int,
    where: str = "checkpoint",
) -> Search:
    """The search of a checkpoint (``generation`` already checked against the run's generations)."""
    if optimizer is None:
        genes = data.get("genes")
        try:
            arr = np.array(genes)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.dtype.kind not in "iu" and arr.size:
            raise CheckpointError(f"{where}: corrupt checkpoint (genes are not integers)")
        if arr.shape != (ga_config.population, n_parameters) or arr.min() < 0 or arr.max() > GENE_MAX:
            raise CheckpointError(
                f"{where}: corrupt checkpoint (genes must be {ga_config.population} x {n_parameters} "
                f"integers 0..{GENE_MAX}, got shape {arr.shape})"
            )
        rng = ga.generator_from_state(data.get("rng"), where)
        pop = ga.Population(generation=generation, genes=arr.astype(np.uint8), rng=rng)
        return GASearch(ga_config, pop, n_parameters)
    saved_rng = ga.generator_from_state(data.get("rng"), where)
    if isinstance(optimizer, CMAConfig):
        history = data.get("fitness_history")
        if (
            not isinstance(history, list)
            or len(history) != generation
            or not all(isinstance(row, list) and len(row) == optimizer.popsize for row in history)
        ):
            raise CheckpointError(
                f"{where}: corrupt checkpoint (fitness_history must hold {generation} rows of "
                f"{optimizer.popsize} numbers)"
            )
        try:
            rows = [[float(v) for v in row] for row in history]
        except (TypeError, ValueError):
            raise CheckpointError(f"{where}: corrupt checkpoint (fitness_history holds a non-number)") from None
        search = CMASearch(optimizer, ga.replicate_generator(seed, replicate), n_parameters)
        try:
            search.replay(rows)
        except EvolveError as exc:
            raise CheckpointError(f"{where}: corrupt checkpoint ({exc})") from None
        mean = _vector(data, "mean", n_parameters, where)
        if (
            ga.generator_state(search.rng) != ga.generator_state(saved_rng)
            or not np.array_equal(search.mean, mean)
            or search.sigma != data.get("sigma")
        ):
            raise CheckpointError(
                f"{where}: replaying fitness_history does not reach the checkpoint's mean, sigma and generator "
                "state (another cma version, or the file was edited)"
            )
        return search
    if isinstance(optimizer, OpenAIESConfig):
        search = OpenAIESSearch(optimizer, saved_rng, n_parameters, centre=_vector(data, "centre", n_parameters, where))
        search.m = _vector(data, "adam_m", n_parameters, where)
        search.v = _vector(data, "adam_v", n_parameters, where)
        if np.any(search.v < 0):
            raise CheckpointError(f"{where}: corrupt checkpoint (adam_v must be >= 0)")
        search.generation = generation
        return search
    raise EvolveError(f"unknown optimizer settings {type(optimizer).__name__}")
