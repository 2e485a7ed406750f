"""What a replication runs (:class:`ReplicationSettings`), its stages, and the paper's robot figures."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Callable, ContextManager, Optional

from evolve.errors import EvolveError
from khepera_common.checks import check_number, non_negative_int, positive_int

__all__ = [
    "DEFAULT_WORLDS",
    "world_name",
    "ReplicationError",
    "ReplicationSettings",
    "RobotServer",
    "PAPER_ROBOT",
    "STAGES",
    "RESULTS_FORMAT",
]

STAGES: tuple[str, ...] = ("evolution", "simulation test", "robot: virtual clock", "robot: pty", "figures")
"""The stages of :func:`replicate`, in order (the progress display and the report's timings name them); the
transfer is computed in the figures stage."""

PAPER_ROBOT: dict[str, Any] = {
    "best_released_outside": 6,
    "min_released_outside": 2,
    "best_failed_grasps_pct": 0.0,
    "best_wall_grasps": 0,
}
"""Nolfi & Parisi, section 5, on the real robot: the best individual released 6 objects outside, every
individual at least 2; the best never failed a grasp and never grasped a wall."""

RESULTS_FORMAT = "khepera-hil replication set"

RobotServer = Callable[[int, float], ContextManager[Any]]
"""``serve_robot(seed, time_scale)``: a context manager that serves a mock robot with this seed at this time
scale and yields it connected (a :class:`khepera_hw.Khepera` with its gripper, on a clock scaled by
``time_scale``, whose port's mock supervisor :func:`calibration.placement.find_supervisor` finds); on exit
it closes the connection (the driver's last ``D,0,0``) and stops the robot."""


class ReplicationError(EvolveError):
    """Bad input to the replication: a setting, a table folder, sample files, an output folder."""


# ------------------------------------------------------------------------------------------ settings


def world_name(world: str) -> str:
    """The name of a world (a packaged world's name or a world file), which names its folder in the replication.

    Raises:
        ReplicationError: the world cannot be read (one line).
    """
    from evolve.sources import resolve_world

    try:
        name = str(resolve_world(world).world.name)
    except EvolveError as exc:
        raise ReplicationError(f"--world {exc}") from None
    if not name or "/" in name or name.startswith("."):
        raise ReplicationError(f"--world {world}: its name {name!r} cannot name a folder")
    return name


def _positive_int(name: str, value: Any, hi: Optional[int] = None) -> None:
    positive_int(f"--{name}", value, hi, error=ReplicationError)


DEFAULT_EXPERIMENT = "transfer"
"""The experiment a replication evolves by default (evolve/experiments/transfer.toml)."""


def experiment_of(name: str) -> Any:
    """The :class:`evolve.experiment.Experiment` a replication's ``experiment`` names (one-line error if it cannot)."""
    from evolve.experiment import experiment_path, load_experiment
    from simulator.network import PAPER

    try:
        experiment = load_experiment(experiment_path(name))
    except EvolveError as exc:
        raise ReplicationError(f"--experiment {exc}") from None
    if (
        experiment.optimizer_kind != "ga"
        or experiment.fitness_kind != "paper"
        or experiment.controller.architecture != PAPER
        or experiment.controller.encoding != "8bit"
    ):
        raise ReplicationError(
            f"--experiment {name}: the replication evolves the paper's perceptron (8-bit genes) with the GA and "
            f"the paper's fitness kind; this one has {experiment.label} and fitness {experiment.fitness_kind!r} "
            "(run it with khepera evolve --experiment)"
        )
    return experiment


DEFAULT_WORLDS: tuple[str, ...] = ("evorobot", "paper")
"""The worlds a replication runs by default, the replication's default first: ``evorobot`` (the placement of
Nolfi's own later implementation of the experiment, Evorobot*) and ``paper`` (the paper's "a random position",
targets 20 mm clear of the walls), side by side in the report."""


@dataclass(frozen=True)
class ReplicationSettings:
    """What a replication runs.

    Attributes:
        replicates, generations: the evolution (paper: 10 x 300); every other GA setting is the paper's
            default (:class:`~evolve.config.GAConfig`), and so are the fitness weights.
        seed: S, the seed of everything: the run (replicate r: ``SeedSequence(S).spawn(r + 1)[r]``), the
            simulation test (seeds S .. S + trials - 1), the robot's start positions (life k: seed S + k) and
            the mock robot (seed S).
        workers: evolution worker processes, and the processes of the robot's virtual-clock lives (None:
            ``min(cores, replicates)``, as ``khepera evolve``).
        trials: lives per individual in the simulation test (figures are per life).
        time_scale: robot seconds per real second of the pty mock robot and of the host's 100 ms loop.
        epochs, steps: one life of the tests, in simulation and on the robot (paper: 5 x 500). The evolution
            keeps the paper's 5 x 500.
        worlds: the worlds evolved in and tested in, each a replication of its own, the first the default: a
            packaged world's name (``evorobot``: the target's centre at least 120 mm from the walls, as in
            Evorobot*; ``paper``: 20 mm) or a world file; the harness places the robot and the targets on the
            mock robot by the same world's rules.
        world: the default world (set: the first of ``worlds``); given alone (``world="paper"``), the one world
            run.
        robot_lives: lives per individual on the robot (life k starts where the simulator's seed S + k does).
        pty_lives: how many of them (the first) run over a pty in scaled real time; the others run on the
            in-process mock's virtual clock.
        robots_at_once: pty mock robots served at once (one thread of the host each).
        experiment: the experiment whose GA and fitness are evolved (a packaged name or a TOML file; its world
            is replaced by each of ``worlds``, its generations by ``generations``): ``transfer`` by default (the
            paper's, with penalties for failed pick-ups and wall grasps and the best re-evaluated on fresh lives,
            beyond the paper), ``paper`` for the paper's own GA and fitness.
    """

    replicates: int = 10
    generations: int = 300
    seed: int = 0
    workers: Optional[int] = None
    trials: int = 4
    time_scale: float = 5.0
    epochs: int = 5
    steps: int = 500
    worlds: tuple[str, ...] = DEFAULT_WORLDS
    world: Optional[str] = None
    robot_lives: int = 4
    pty_lives: int = 1
    robots_at_once: int = 5
    experiment: str = DEFAULT_EXPERIMENT

    def __post_init__(self) -> None:
        experiment_of(self.experiment)
        _positive_int("replicates", self.replicates, 100)
        _positive_int("generations", self.generations)
        _positive_int("trials", self.trials)
        _positive_int("epochs", self.epochs)
        _positive_int("steps", self.steps)
        _positive_int("lives", self.robot_lives, 100)
        _positive_int("robots-at-once", self.robots_at_once, 100)
        non_negative_int("--pty-lives", self.pty_lives, error=ReplicationError)
        if self.pty_lives > self.robot_lives:
            raise ReplicationError(
                f"--pty-lives {self.pty_lives}: more than --lives {self.robot_lives} (the pty lives are "
                "the first of the robot lives)"
            )
        if self.workers is not None:
            _positive_int("workers", self.workers)
        non_negative_int("--seed", self.seed, error=ReplicationError)
        check_number("--time-scale", self.time_scale, positive=True, error=ReplicationError)
        worlds = (self.worlds,) if isinstance(self.worlds, str) else tuple(self.worlds)
        if self.world is not None:  # one world given as ``world=`` (as before there were several)
            worlds = (self.world,) if tuple(worlds) == DEFAULT_WORLDS else worlds
            if self.world not in worlds:
                raise ReplicationError(f"--world {self.world}: not among the worlds {', '.join(worlds)}")
        if not worlds:
            raise ReplicationError("--world: give at least one world")
        object.__setattr__(self, "worlds", worlds)
        object.__setattr__(self, "world", worlds[0] if self.world is None else self.world)
        names = [world_name(w) for w in worlds]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ReplicationError(f"--world: two worlds named {dup[0]!r} (each world gets a folder by its name)")

    @property
    def life_steps(self) -> int:
        """Steps of one test life (the paper's: 2,500)."""
        return self.epochs * self.steps

    @property
    def robot_seeds(self) -> list[int]:
        """The placement seeds of the robot's lives, S .. S + robot_lives - 1 (the simulator's of the same lives)."""
        return list(range(self.seed, self.seed + self.robot_lives))

    def worker_count(self) -> int:
        """The evolution's worker processes, by ``khepera evolve``'s rule."""
        from evolve.evaluator import cores

        n = self.workers if self.workers is not None else min(cores(), self.replicates)
        return max(1, min(n, self.replicates))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["worlds"] = list(self.worlds)
        d["workers_used"] = self.worker_count()
        return d
