"""The GA's settings (:class:`GAConfig`) and the fitness weights (:class:`FitnessWeights`).

Every default is the paper's value where the paper gives one (section 4.2: 100 genotypes, 5 epochs of
500 actions, the best 20 make 5 copies each, 300 generations, 8 bits per parameter) and a documented
choice where it does not (mutation rate, weight range, fitness weights, evaluation seeds): see
docs/evolution.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import Any, Mapping

from evolve.errors import ConfigError
from khepera_common import checks

__all__ = [
    "GAConfig",
    "FitnessWeights",
    "CMAConfig",
    "OpenAIESConfig",
    "OPTIMIZERS",
    "SEED_MODES",
    "FITNESS_KINDS",
    "ENCODINGS",
]

OPTIMIZERS = ("ga", "cma", "openai-es")
"""The optimizers: the paper's GA (:class:`GAConfig`), CMA-ES (:class:`CMAConfig`, the ``cma`` package) and the
OpenAI evolution strategy as evorobotpy2 runs it (:class:`OpenAIESConfig`)."""
FITNESS_KINDS = ("paper", "obstacle_avoidance")
"""The fitness formulas: the paper's five components (:class:`FitnessWeights`), and Floreano & Mondada's (1994)."""
ENCODINGS = ("8bit", "real")
"""Genes: 8-bit integers decoded onto [-r, r] (the paper, the GA) or the real parameters themselves (CMA-ES,
OpenAI-ES)."""

SEED_MODES = ("shared", "individual")
"""How the individuals of a generation meet their starting positions (see :attr:`GAConfig.seed_mode`)."""


_check = checks.bind(ConfigError)


def _from_mapping(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected an object, found {type(data).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    try:
        return cls(**dict(data))
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class GAConfig:
    """Settings of the genetic algorithm (one replicate).

    Attributes:
        parents: how many of the best individuals reproduce (paper: 20).
        offspring: copies each parent makes (paper: 5); the population is ``parents * offspring``.
        generations: generations per replicate (paper: 300).
        epochs: lives per individual per generation (paper: 5).
        steps: 100 ms actions per epoch (paper: 500).
        mutation_rate: probability that each bit of a copy is flipped (default 0.02: Evorobot's 2 % figure,
            applied as flips as FARSA does; about 3.8 flips per 192-bit genome; chosen by experiment,
            docs/evolution.md).
        elitism: when True, the first copy of each parent is not mutated (Evorobot's ``elitism 1``); off
            in the paper.
        weight_range: r of the gene -> weight mapping ``w = -r + g * 2r / 255`` (Evorobot's default 5).
        seed_mode: ``"shared"`` (default): each generation draws one evaluation seed and every
            individual meets the same starting positions (a fair comparison); ``"individual"``: every
            individual meets its own (stream id = its index in the population).
        reevaluate: beyond the paper, 0 (off) by default: the best ``reevaluate`` individuals of each generation
            are tested again on ``reevaluate_lives`` fresh lives (a seed stream of their own, which leaves
            evolution's draws as they are), and the best of them on those lives is kept as the generation's
            genome and best.json (docs/evolution.md, "Re-evaluation of the best"). Selection is not changed.
        reevaluate_lives: lives (of ``epochs x steps``) of the re-evaluation (default 4).

    ``generations``, ``epochs``, ``steps``, ``seed_mode`` and the re-evaluation serve every optimizer; the
    other fields are the GA's.
    """

    parents: int = 20
    offspring: int = 5
    generations: int = 300
    epochs: int = 5
    steps: int = 500
    mutation_rate: float = 0.02
    elitism: bool = False
    weight_range: float = 5.0
    seed_mode: str = "shared"
    reevaluate: int = 0
    reevaluate_lives: int = 4

    def __post_init__(self) -> None:
        for name in ("parents", "offspring", "generations", "epochs", "steps", "reevaluate_lives"):
            object.__setattr__(self, name, _check.positive_int(name, getattr(self, name)))
        object.__setattr__(self, "reevaluate", _check.non_negative_int("reevaluate", self.reevaluate))
        object.__setattr__(
            self, "mutation_rate", _check.check_number("mutation_rate", self.mutation_rate, minimum=0.0, maximum=1.0)
        )
        object.__setattr__(
            self, "weight_range", _check.check_number("weight_range", self.weight_range, positive=True, maximum=1e6)
        )
        if not isinstance(self.elitism, bool):
            raise ConfigError(f"elitism must be true or false, got {self.elitism!r}")
        _check.one_of("seed_mode", self.seed_mode, SEED_MODES)

    @property
    def population(self) -> int:
        """Individuals per generation (``parents * offspring``; paper: 100)."""
        return self.parents * self.offspring

    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready."""
        return dataclasses.asdict(self)

    def fingerprint_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without the fields added after the first runs while they have their defaults (off),
        so that a run made before them keeps its fingerprint (and resumes)."""
        data = self.to_dict()
        if self.reevaluate == 0:
            del data["reevaluate"], data["reevaluate_lives"]
        return data

    @classmethod
    def from_dict(cls, data: Any, where: str = "ga") -> "GAConfig":
        """From :meth:`to_dict`'s output; unknown keys or bad values raise :class:`ConfigError`."""
        return _from_mapping(cls, data, where)

    def replace(self, **changes: Any) -> "GAConfig":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class FitnessWeights:
    """Weights of the fitness components (section 4.3 of the paper lists the five; it gives no values).

    Each component is measured per epoch and averaged over the epochs of a life; the fitness is the sum
    of weight x measure. The measures (docs/evolution.md, "Fitness"):

    * ``near``: mean closeness to the target on the floor, ``proximity_sum / steps`` (1 = touching, 0 =
      farther than the world's ``near_mm``);
    * ``front``: share of the steps with the target in front of the robot where the gripper can take it
      (``graspable_steps / steps``: a pick-up started then would grip it);
    * ``pickup``: pick-up attempts that gripped the target (the robot "tries to pick up the object"),
      at most one per target: per epoch ``min(pickup_success, 1 + release_outside)``, so that dropping the
      object inside and picking it up again earns nothing;
    * ``holding``: share of the steps with the target in the gripper;
    * ``release``: targets released outside the arena.

    The default weights were chosen by experiment (docs/evolution.md, "Choosing the defaults").

    The optional penalties (0 by default, as in the paper) subtract per event: ``failed_pickup``
    (``pickup_nothing``), ``release_inside``, ``wall_grasp``.
    """

    near: float = 1.0
    front: float = 5.0
    pickup: float = 5.0
    holding: float = 2.0
    release: float = 20.0
    failed_pickup: float = 0.0
    release_inside: float = 0.0
    wall_grasp: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(
                self, f.name, _check.check_number(f.name, getattr(self, f.name), minimum=0.0, maximum=1e9)
            )

    def to_dict(self) -> dict[str, float]:
        """Every weight, JSON-ready."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "fitness") -> "FitnessWeights":
        """From :meth:`to_dict`'s output; unknown keys or bad values raise :class:`ConfigError`."""
        return _from_mapping(cls, data, where)

    def replace(self, **changes: Any) -> "FitnessWeights":
        """A copy with some weights changed (validated)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class CMAConfig:
    """CMA-ES (Hansen's ``cma`` package, :mod:`evolve.optimizers`) on real-valued genes.

    Attributes:
        popsize: samples per generation (default 100, the paper's GA population, so that both spend the same
            evaluations per generation; ``cma``'s own default for 24 parameters would be 13).
        sigma0: the initial step size (default 1.0: the weights of the paper's network live in about [-5, 5]).
        x0: every parameter of the initial mean (default 0).
    """

    popsize: int = 100
    sigma0: float = 1.0
    x0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "popsize", _check.positive_int("popsize", self.popsize))
        if self.popsize < 2:
            raise ConfigError(f"popsize must be at least 2, got {self.popsize}")
        object.__setattr__(self, "sigma0", _check.check_number("sigma0", self.sigma0, positive=True))
        object.__setattr__(self, "x0", _check.check_number("x0", self.x0, minimum=-1e6, maximum=1e6))

    @property
    def population(self) -> int:
        return self.popsize

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "cma") -> "CMAConfig":
        return _from_mapping(cls, data, where)


@dataclass(frozen=True)
class OpenAIESConfig:
    """The OpenAI evolution strategy (Salimans et al. 2017) as evorobotpy2's ``openaies.py`` runs it.

    Attributes:
        samples: mirrored pairs per generation (evorobotpy2's ``sampleSize``, default 20): the population is
            ``2 * samples``.
        stepsize: Adam's step size (evorobotpy2's default 0.01).
        noise_std: standard deviation of the perturbations (evorobotpy2's ``noiseStdDev``, default 0.02).
        weight_decay: coefficient of the decay added to the gradient (``-g + weight_decay * centre``);
            evorobotpy2's ``wdecay 1`` is 0.005; default 0 (its default ``wdecay 0``).
        init_std: the initial centre is drawn from N(0, init_std^2) per parameter (default 0.1; ours:
            evorobotpy2 starts from its network's own initialisation).
    """

    samples: int = 20
    stepsize: float = 0.01
    noise_std: float = 0.02
    weight_decay: float = 0.0
    init_std: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "samples", _check.positive_int("samples", self.samples))
        object.__setattr__(self, "stepsize", _check.check_number("stepsize", self.stepsize, positive=True))
        object.__setattr__(self, "noise_std", _check.check_number("noise_std", self.noise_std, positive=True))
        object.__setattr__(
            self, "weight_decay", _check.check_number("weight_decay", self.weight_decay, minimum=0.0, maximum=1e6)
        )
        object.__setattr__(self, "init_std", _check.check_number("init_std", self.init_std, minimum=0.0, maximum=1e6))

    @property
    def population(self) -> int:
        return 2 * self.samples

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "openai-es") -> "OpenAIESConfig":
        return _from_mapping(cls, data, where)
