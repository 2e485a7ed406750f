"""The paper's replication as one call (project issue 7): evolve, test in simulation, run on the robot, report.

For one table set (:func:`prepare_replication` makes them, in ``OUT/<label>/tables/``), :func:`replicate`

a. evolves R replicates x G generations with the paper's settings, exactly as ``khepera evolve`` does
   (:class:`~evolve.run.RunSpec`, :class:`~evolve.run.Run`, :func:`~evolve.evaluator.make_evaluator`, the
   default :class:`~evolve.config.GAConfig` and :class:`~evolve.config.FitnessWeights`, seed S, workers
   ``min(cores, R)`` unless given), into ``OUT/<label>/run/``;
b. tests the best individual of each replicate's last generation in the simulator, ``trials`` lives of
   epochs x steps (:func:`evolve.report.paper_test`, simulator seeds S .. S + trials - 1; every replicate
   meets the same starting positions), into ``OUT/<label>/sim_test.json``;
c. runs each replicate's best on the mock robot, one life of epochs x steps, in the robot's 100 ms loop
   (:class:`evolve.harness.DownloadRun` with :class:`~evolve.harness_placement.SupervisorPlacer`, as
   ``khepera download --port PTY`` does on a mock: placement seed S, so epoch e starts where the
   simulator's trial 0 starts it). The robot is a mock served on a pty at a time scale; it is started and
   connected for each replicate, with seed S, by the ``serve_robot`` callable the caller gives (the command
   line's: a ``khepera mock serve`` child process, opened by the command line's one robot factory
   ``open_robot``; this package does not start processes of the command line). The logs go to
   ``OUT/<label>/download/repNN/run.csv`` and ``run.json``;
d. draws ``fitness.png``, ``components.png``, ``released.png`` (:func:`evolve.report.plot_curves`), and the
   trajectory of the best individual - the replicate that released most objects outside in the simulation
   test (ties: the lower replicate) - in simulation (``trajectory-sim.png``, :func:`simulator.plot.plot_trace`,
   simulator seed S) and on the robot (``trajectory-robot.png``, :func:`evolve.robot_plot.plot_download_log`);

and writes everything it measured to ``OUT/<label>/results.json``. :func:`replicate_report` then writes
``OUT/report.md``: how it was made, and per table set the simulation and the robot side by side with the
paper's figures (docs/replication.md).

The robot's figures are the mock's ground truth (its supervisor's events, the ``truth_events`` of the log);
the harness judge's (what a real robot's sensors would tell) are given beside.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import math
import os
import platform
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, ContextManager, Iterator, Mapping, Optional, Protocol, Sequence, Union

import numpy as np

from evolve.errors import EvolveError
from evolve.io import atomic_write_json, atomic_write_text, ensure_dir
from evolve.report import METRICS, PAPER, ReplicateTest, paper_test, plot_curves, summarise
from evolve.sources import CSV_FILES, TableSource, load_table_source

__all__ = [
    "ReplicationError",
    "ReplicationSettings",
    "TableSet",
    "Preparation",
    "RobotTest",
    "SetResult",
    "ReplicationObserver",
    "NullReplicationObserver",
    "RobotServer",
    "PAPER_ROBOT",
    "SAMPLES_ENV",
    "STAGES",
    "default_real_samples",
    "prepare_replication",
    "replicate",
    "replicate_report",
    "machine_info",
]

PathLike = Union[str, Path]

SAMPLES_ENV = "KHEPERA_SAMPLES_DIR"
"""Environment variable naming the folder of the real Evorobot sweeps (default: beside the checkout)."""

STAGES: tuple[str, ...] = ("evolution", "simulation test", "robot", "figures")
"""The stages of :func:`replicate`, in order (the progress display and the report's timings name them)."""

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


def _positive_int(name: str, value: Any, hi: Optional[int] = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1 or (hi is not None and value > hi):
        bound = f" (1..{hi})" if hi is not None else ""
        raise ReplicationError(f"--{name} must be a positive integer{bound}, got {value!r}")


@dataclass(frozen=True)
class ReplicationSettings:
    """What a replication runs.

    Attributes:
        replicates, generations: the evolution (paper: 10 x 300); every other GA setting is the paper's
            default (:class:`~evolve.config.GAConfig`), and so are the fitness weights.
        seed: S, the seed of everything: the run (replicate r: ``SeedSequence(S).spawn(r + 1)[r]``), the
            simulation test (seeds S .. S + trials - 1), the robot's start positions and the mock robot.
        workers: evolution worker processes (None: ``min(cores, replicates)``, as ``khepera evolve``).
        trials: lives per individual in the simulation test (figures are per life).
        time_scale: robot seconds per real second of the mock robot and of the host's 100 ms loop.
        epochs, steps: one life of the tests, in simulation and on the robot (paper: 5 x 500). The evolution
            keeps the paper's 5 x 500.
    """

    replicates: int = 10
    generations: int = 300
    seed: int = 0
    workers: Optional[int] = None
    trials: int = 4
    time_scale: float = 10.0
    epochs: int = 5
    steps: int = 500

    def __post_init__(self) -> None:
        _positive_int("replicates", self.replicates, 100)
        _positive_int("generations", self.generations)
        _positive_int("trials", self.trials)
        _positive_int("epochs", self.epochs)
        _positive_int("steps", self.steps)
        if self.workers is not None:
            _positive_int("workers", self.workers)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ReplicationError(f"--seed must be a non-negative integer, got {self.seed!r}")
        ts = self.time_scale
        if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not math.isfinite(ts) or ts <= 0:
            raise ReplicationError(f"--time-scale must be a finite number > 0, got {ts!r}")

    @property
    def life_steps(self) -> int:
        """Steps of one test life (the paper's: 2,500)."""
        return self.epochs * self.steps

    def worker_count(self) -> int:
        """The evolution's worker processes, by ``khepera evolve``'s rule."""
        from evolve.evaluator import cores

        n = self.workers if self.workers is not None else min(cores(), self.replicates)
        return max(1, min(n, self.replicates))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["workers_used"] = self.worker_count()
        return d


# ------------------------------------------------------------------------------------------ table sets


@dataclass(frozen=True)
class TableSet:
    """One table set of the replication: its label, the tables (copied into ``OUT/<label>/tables/``) and
    where they came from."""

    label: str
    source: TableSource
    origin: str
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "origin": self.origin, "notes": list(self.notes), **self.source.to_dict()}


@dataclass(frozen=True)
class Preparation:
    """What :func:`prepare_replication` set up: the table sets to run, and notices (a set left out, why)."""

    out: Path
    table_sets: tuple[TableSet, ...]
    notices: tuple[str, ...]


def default_real_samples() -> Path:
    """Where the real Evorobot sweeps are looked for: ``$KHEPERA_SAMPLES_DIR``, else
    ``../shared/data/evorobot-samples/salsa-farsa2/`` beside the checkout (as the tests find them)."""
    env = os.environ.get(SAMPLES_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "shared" / "data" / "evorobot-samples" / "salsa-farsa2"


_SAM_FILES = (("wall.sam", "wall"), ("small.sam", "target"))


def _check_out(out: Path, force: bool, labels: Sequence[str]) -> None:
    if out.exists() and not out.is_dir():
        raise ReplicationError(f"--out {out}: exists and is not a folder")
    taken = [p for p in [out / "report.md", *(out / lb for lb in labels)] if p.exists()]
    if taken and not force:
        raise ReplicationError(f"--out {out}: already holds a replication ({taken[0].name}); choose another --out "
                               "or pass --force to replace it")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".probe-{os.getpid()}"
        probe.write_text("", encoding="utf-8")
        probe.unlink()
    except OSError as exc:
        raise ReplicationError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    if force:
        for p in taken:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()


def prepare_replication(out: PathLike, *, tables: Optional[PathLike] = None, real_samples: Optional[PathLike] = None,
                        no_real: bool = False, force: bool = False) -> Preparation:
    """Check every input, then write the table sets into ``OUT/<label>/tables/``.

    * ``mock``: the tables calibrated from the mock robot - ``tables`` (a folder of wall.csv, target.csv and
      motor.csv) or the embedded default tables (``calibration/default_tables``, measured on the mock by
      ``make tables``), copied as they are.
    * ``real``: the real Evorobot IR sweeps ``wall.sam`` and ``small.sam`` (the target) from
      ``real_samples`` (else :func:`default_real_samples`), imported into CSV tables by
      :func:`calibration.sam.import_sam` (what ``khepera tables import-sam`` does), with the mock set's
      ``motor.csv``: Evorobot's ``motor.sam`` is computed from ideal kinematics, not measured.

    When ``real_samples`` is not given and the default folder lacks the files, the real set is left out
    with a notice (not an error); ``no_real`` leaves it out too. Anything else that is wrong - a missing
    tables folder, an incomplete set, a malformed ``.sam``, an output folder that cannot be written or that
    already holds a replication (without ``force``) - raises :class:`ReplicationError` (one line), before
    anything is written.
    """
    from calibration.sam import import_sam
    from calibration.tables import default_tables_dir

    out = Path(out)
    if no_real and real_samples is not None:
        raise ReplicationError("--no-real and --real-samples exclude each other")
    # the mock set: every file there and loadable
    if tables is not None:
        mock_dir = Path(tables)
        if not mock_dir.is_dir():
            raise ReplicationError(f"--tables {mock_dir}: table folder not found")
        origin = f"tables calibrated from the mock robot, from {mock_dir} (--tables)"
    else:
        mock_dir = default_tables_dir()
        origin = (f"the embedded default tables ({mock_dir}), measured from the mock robot by `make tables` "
                  "(the calibration routines through the driver)")
    missing = [f for f in CSV_FILES if not (mock_dir / f).is_file()]
    if missing:
        raise ReplicationError(f"{mock_dir}: missing {', '.join(missing)} (a mock table set holds "
                               f"{', '.join(CSV_FILES)})")
    load_table_source(mock_dir)  # a malformed table: one line naming the file
    # the real set: the samples, imported in memory first
    notices: list[str] = []
    imported: dict[str, Any] = {}
    samples: Optional[Path] = None
    if no_real:
        notices.append("real table set left out (--no-real)")
    else:
        samples = Path(real_samples) if real_samples is not None else default_real_samples()
        absent = [name for name, _ in _SAM_FILES if not (samples / name).is_file()]
        if absent and real_samples is not None:
            raise ReplicationError(f"--real-samples {samples}: missing {', '.join(absent)} (the real Evorobot "
                                   "sweeps wall.sam and small.sam)")
        if absent:
            notices.append(f"real table set left out: the Evorobot samples are not at {samples} "
                           f"({', '.join(absent)} missing); give them with --real-samples DIR")
            samples = None
        else:
            try:
                for name, obj in _SAM_FILES:
                    imported[obj] = import_sam(samples / name, object=obj)
            except ValueError as exc:
                raise ReplicationError(" ".join(str(exc).split())) from None
    labels = ["mock"] + (["real"] if samples is not None else [])
    _check_out(out, force, ["mock", "real"])
    sets = []
    mock_tables = ensure_dir(out / "mock" / "tables")
    for f in CSV_FILES:
        shutil.copyfile(mock_dir / f, mock_tables / f)
    mock_source = load_table_source(mock_tables, f"mock: {origin}; copied to mock/tables/")
    sets.append(TableSet("mock", mock_source, origin))
    if "real" in labels:
        assert samples is not None
        real_tables = ensure_dir(out / "real" / "tables")
        imported["wall"].save(real_tables / "wall.csv")
        imported["target"].save(real_tables / "target.csv")
        shutil.copyfile(mock_dir / "motor.csv", real_tables / "motor.csv")
        r_origin = (f"the real Evorobot IR sweeps {samples / 'wall.sam'} and {samples / 'small.sam'} (the target), "
                    "imported into CSV tables by calibration.sam.import_sam, with the mock set's motor.csv")
        note = ("Evorobot's motor.sam is not used: it is exactly linear in the wheel speeds (computed from ideal "
                "kinematics, not measured; shared/data/evorobot-samples/SOURCE.md), so the motor table is the "
                "one calibrated from the mock robot")
        real_source = load_table_source(real_tables, f"real: {r_origin}; in real/tables/")
        sets.append(TableSet("real", real_source, r_origin, (note,)))
    return Preparation(out=out, table_sets=tuple(sets), notices=tuple(notices))


# ------------------------------------------------------------------------------------------ observers


class ReplicationObserver(Protocol):
    """What a display gets from :func:`replicate` (stages of :data:`STAGES`)."""

    def stage_started(self, label: str, stage: str, total: int) -> None: ...

    def stage_advanced(self, label: str, stage: str, done: int, detail: str = "") -> None: ...

    def stage_done(self, label: str, stage: str, seconds: float, detail: str = "") -> None: ...

    def warn(self, message: str) -> None: ...


class NullReplicationObserver:
    """Shows nothing."""

    def stage_started(self, label: str, stage: str, total: int) -> None:
        pass

    def stage_advanced(self, label: str, stage: str, done: int, detail: str = "") -> None:
        pass

    def stage_done(self, label: str, stage: str, seconds: float, detail: str = "") -> None:
        pass

    def warn(self, message: str) -> None:
        pass


class _RobotProgress:
    """A :class:`evolve.harness.HarnessObserver` that forwards the cycles done (at most every 0.2 s) and the
    harness's warnings (the first overrun) to the replication's observer."""

    def __init__(self, observer: ReplicationObserver, label: str, replicate: int, done_before: int,
                 interval: float = 0.2) -> None:
        self.observer, self.label, self.replicate = observer, label, replicate
        self.done_before = done_before
        self.interval = interval
        self._last = 0.0

    def epoch_started(self, epoch: int, pose: Any, placement: str) -> None:
        pass

    def cycle(self, record: Any, run: Any) -> None:
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            self.observer.stage_advanced(self.label, "robot", self.done_before + run.steps_done,
                                         f"rep{self.replicate:02d} epoch {record.epoch + 1}, overruns {run.overruns}")

    def warn(self, message: str) -> None:
        self.observer.warn(f"{self.label} rep{self.replicate:02d}: {message}")

    def epoch_ended(self, epoch: int, run: Any) -> None:
        self.observer.stage_advanced(self.label, "robot", self.done_before + run.steps_done,
                                     f"rep{self.replicate:02d} epoch {epoch + 1} done")


# ------------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class RobotTest:
    """One replicate's best individual on the mock robot: the run's status and its counts."""

    replicate: int
    generation: int
    status: str
    message: str
    epochs_done: int
    steps_done: int
    truth: dict[str, int]
    judge: dict[str, int]
    accuracy: Optional[dict[str, Any]]
    timing: dict[str, Any]
    log: str
    summary: str

    @property
    def complete(self) -> bool:
        return self.status == "completed"

    def as_test(self, which: str = "truth") -> ReplicateTest:
        """The counts as a :class:`~evolve.report.ReplicateTest` (for its metrics)."""
        events = self.truth if which == "truth" else self.judge
        return ReplicateTest(replicate=self.replicate, generation=self.generation, fitness=math.nan,
                             events={k: float(v) for k, v in events.items()})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class SetResult:
    """Everything :func:`replicate` measured for one table set (also in ``OUT/<label>/results.json``)."""

    label: str
    directory: Path
    table_set: TableSet
    settings: ReplicationSettings
    run_dir: Path
    evolution: list[dict[str, Any]]
    sim: list[ReplicateTest]
    robot: list[RobotTest]
    best_replicate: int
    figures: list[Path]
    timings: dict[str, float] = field(default_factory=dict)
    evaluator: str = ""

    @property
    def sim_summary(self) -> dict[str, tuple[float, float, float]]:
        return summarise(self.sim)

    def robot_tests(self, which: str = "truth") -> list[ReplicateTest]:
        """The complete robot runs as tests (a run that did not complete is left out of means and ranges)."""
        return [t.as_test(which) for t in self.robot if t.complete]

    def robot_summary(self, which: str = "truth") -> dict[str, tuple[float, float, float]]:
        tests = self.robot_tests(which)
        return summarise(tests) if tests else {k: (math.nan,) * 3 for k, _ in METRICS}

    def robot_best(self) -> Optional[RobotTest]:
        """The individual that did best on the robot: most objects outside, then fewest failed grasps, then
        the lower replicate."""
        done = [t for t in self.robot if t.complete]
        if not done:
            return None

        def key(t: RobotTest) -> tuple[float, float, int]:
            failed = t.as_test().metric("failed_grasps_pct")
            return (-t.truth["release_outside"], failed if failed == failed else 0.0, t.replicate)

        return min(done, key=key)

    def to_dict(self) -> dict[str, Any]:
        s = self.settings
        return {
            "format": RESULTS_FORMAT,
            "format_version": 1,
            "label": self.label,
            "tables": self.table_set.to_dict(),
            "settings": s.to_dict(),
            "run": str(self.run_dir),
            "evaluator": self.evaluator,
            "evolution": self.evolution,
            "simulation": {
                "seeds": list(range(s.seed, s.seed + s.trials)), "trials": s.trials, "epochs": s.epochs,
                "steps": s.steps, "note": "events per life (mean over the trials)",
                "tests": [{"replicate": t.replicate, "generation": t.generation, "fitness": t.fitness,
                           "events": t.events, "metrics": _metrics(t)} for t in self.sim],
            },
            "robot": {
                "placement_seed": s.seed, "mock_seed": s.seed, "time_scale": s.time_scale, "epochs": s.epochs,
                "steps": s.steps, "judge": "sensors", "figures_from": "mock ground truth (truth_events)",
                "runs": [{**t.to_dict(), "metrics": _metrics(t.as_test()), "judge_metrics": _metrics(t.as_test("judge"))}
                         for t in self.robot],
            },
            "best_replicate": self.best_replicate,
            "figures": [str(p) for p in self.figures],
            "timings_s": self.timings,
        }


def _metrics(t: ReplicateTest) -> dict[str, Optional[float]]:
    out: dict[str, Optional[float]] = {}
    for key, _ in METRICS:
        v = t.metric(key)
        out[key] = None if v != v else v
    return out


# ------------------------------------------------------------------------------------------ the stages


@contextlib.contextmanager
def _stage(observer: ReplicationObserver, label: str, stage: str, total: int,
           timings: dict[str, float]) -> Iterator[dict[str, str]]:
    observer.stage_started(label, stage, total)
    t0 = time.monotonic()
    info = {"detail": ""}
    yield info
    timings[stage] = round(time.monotonic() - t0, 3)
    observer.stage_done(label, stage, timings[stage], info["detail"])


def _evolve(directory: Path, ts: TableSet, settings: ReplicationSettings, observer: ReplicationObserver,
            command: str, date: str) -> tuple[Any, list[Any], str]:
    from evolve import FitnessWeights, GAConfig, Run, RunSpec, make_evaluator, resolve_world

    cfg = GAConfig().replace(generations=settings.generations)
    spec = RunSpec(seed=settings.seed, replicates=settings.replicates, ga=cfg, fitness=FitnessWeights(),
                   tables=ts.source, world=resolve_world(None), date=date, command=command)
    run = Run.create(directory / "run", spec)
    evaluator = make_evaluator(spec.tables.tables, spec.world.json, spec.ga.epochs, spec.ga.steps,
                               executor="local", workers=settings.worker_count())
    described = evaluator.describe()

    def progress(rep: Any) -> None:
        observer.stage_advanced(ts.label, "evolution", rep.done_generations,
                                f"rep{rep.replicate:02d} gen {rep.generation + 1}: best {rep.best:.2f}, "
                                f"{rep.generations_per_s:.1f} gen/s")

    with evaluator:
        best = run.execute(evaluator, progress=progress)
    return run, best, described


def _robot_run(directory: Path, r: int, genome_path: Path, settings: ReplicationSettings, serve_robot: RobotServer,
               observer: ReplicationObserver, label: str, done_before: int) -> RobotTest:
    from calibration.placement import find_supervisor
    from evolve.cyclelog import CycleLog
    from evolve.harness import DownloadConfig, DownloadRun, quiet_link_warnings
    from evolve.harness_genome import load_harness_genome
    from evolve.harness_placement import SupervisorPlacer
    from evolve.harness_setup import resolve_tables, resolve_world

    g = load_harness_genome(genome_path)
    tables, tables_note = resolve_tables(g, None)  # the run's (run.json), checked by sha256
    world, world_note = resolve_world(g, None)
    config = DownloadConfig(epochs=settings.epochs, steps=settings.steps, seed=settings.seed, judge="sensors")
    folder = ensure_dir(directory / "download" / f"rep{r:02d}")
    # the driver's warnings about a safety stop on a dead line: the summary says it in one line instead
    with quiet_link_warnings(), serve_robot(settings.seed, settings.time_scale) as robot:
        if robot.gripper is None:
            raise ReplicationError(f"{robot.name}: the robot has no gripper turret; the controller needs it")
        sup = find_supervisor(robot)
        if sup is None:
            raise ReplicationError(f"{robot.name}: no mock supervisor found for the robot (the replication needs "
                                   "the mock's ground truth and placement)")
        try:
            log = CycleLog(folder / "run.csv")
            context = {"port": robot.name, "time_scale": settings.time_scale,
                       "clock": type(robot.link.clock).__name__,
                       "reply_timeout_s": robot.link.config.reply_timeout, "tables_note": tables_note,
                       "world_note": world_note, "replication": {"label": label, "replicate": r}}
            summary = DownloadRun(robot, g, tables, world, config, log, placer=SupervisorPlacer(sup),
                                  supervisor=sup, observer=_RobotProgress(observer, label, r, done_before),
                                  context=context).run()
        finally:
            close = getattr(sup, "close", None)
            if callable(close):
                close()
    if summary["status"] == "interrupted":
        raise KeyboardInterrupt
    prov = g.provenance
    return RobotTest(replicate=r, generation=int(prov.get("generation", -1)), status=summary["status"],
                     message=summary["message"], epochs_done=int(summary["epochs_done"]),
                     steps_done=int(summary["steps_done"]), truth=dict(summary["truth_events"]),
                     judge=dict(summary["judge_events"]), accuracy=summary["accuracy"], timing=summary["timing"],
                     log=str(log.path), summary=str(log.summary_path))


def replicate(out: PathLike, table_set: TableSet, settings: ReplicationSettings, serve_robot: RobotServer, *,
              observer: Optional[ReplicationObserver] = None, command: str = "",
              date: Optional[str] = None) -> SetResult:
    """Run the replication for one table set into ``OUT/<label>/`` (see the module doc); returns the results.

    Args:
        out: the replication's folder (:func:`prepare_replication` made ``OUT/<label>/tables/``).
        table_set: one of :attr:`Preparation.table_sets`.
        settings: replicates, generations, seed, trials, time scale, test epochs and steps.
        serve_robot: serves the mock robot for one replicate's run (:data:`RobotServer`).
        observer: the progress display.
        command: the command line, for the run's manifest and the report.
        date: when the replication started (ISO 8601; default now).

    Raises:
        KeyboardInterrupt: Ctrl-C; a robot run under way was stopped first (motors stopped, gripper open,
            arm up) and its log and summary are kept.
    """
    from evolve.robot_plot import plot_download_log
    from evolve.run import read_stats
    from simulator.plot import plot_trace
    from simulator.sim import Simulator

    obs: ReplicationObserver = observer if observer is not None else NullReplicationObserver()
    label = table_set.label
    directory = ensure_dir(Path(out) / label)
    date = date or _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    timings: dict[str, float] = {}
    s = settings

    with _stage(obs, label, "evolution", s.replicates * s.generations, timings) as info:
        run, best, described = _evolve(directory, table_set, s, obs, command, date)
        info["detail"] = f"{s.replicates} x {s.generations} generations; evaluator: {described}"
    evolution = [{"replicate": int(g.provenance["replicate"]), "generation": int(g.provenance["generation"]),
                  "fitness": float(g.provenance["fitness"]),
                  "released_outside_in_evolution": int(g.provenance["events"]["release_outside"]),
                  "genome": str(run.replicate_dir(k) / "best.json")} for k, g in enumerate(best)]

    with _stage(obs, label, "simulation test", s.replicates, timings) as info:
        sim_tests = paper_test(run, best, seed=s.seed, epochs=s.epochs, steps=s.steps, trials=s.trials)
        obs.stage_advanced(label, "simulation test", s.replicates)
        atomic_write_json(directory / "sim_test.json", {
            "seeds": list(range(s.seed, s.seed + s.trials)), "epochs": s.epochs, "steps": s.steps,
            "trials": s.trials, "note": "events per life: the sum over the trials divided by the trials",
            "tests": [{"replicate": t.replicate, "generation": t.generation, "fitness": t.fitness, "events": t.events,
                       "genome": evolution[k]["genome"]} for k, t in enumerate(sim_tests)]})
        info["detail"] = f"{s.trials} lives of {s.epochs} x {s.steps} steps each"
    released = [t.metric("released_outside") for t in sim_tests]
    best_rep = int(np.argmax(released))  # the first of the best on a tie

    robot: list[RobotTest] = []
    with _stage(obs, label, "robot", s.replicates * s.life_steps, timings) as info:
        for k in range(s.replicates):
            test = _robot_run(directory, k, run.replicate_dir(k) / "best.json", s, serve_robot, obs, label,
                              k * s.life_steps)
            robot.append(test)
            if not test.complete:
                obs.warn(f"{label} rep{k:02d} on the robot: {test.status}: {test.message}")
            obs.stage_advanced(label, "robot", (k + 1) * s.life_steps, f"rep{k:02d} done")
        overruns = sum(int(t.timing.get("overruns", 0)) for t in robot)
        cycles = sum(int(t.timing.get("cycles", 0)) for t in robot)
        info["detail"] = f"{overruns} of {cycles} cycles overran 100 ms at time scale {s.time_scale:g}"

    figures: list[Path] = []
    with _stage(obs, label, "figures", 5, timings) as info:
        stats = [read_stats(run.replicate_dir(k) / "stats.csv") for k in range(s.replicates)]
        figures += plot_curves(stats, directory)
        obs.stage_advanced(label, "figures", 3)
        sim = Simulator(run.spec.tables.tables, run.spec.world.world, n_robots=1)
        trace = sim.run(best[best_rep].weights, epochs=s.epochs, steps=s.steps, seed=s.seed)
        figures.append(plot_trace(trace, directory / "trajectory-sim.png",
                                  title=f"{label}: rep{best_rep:02d}'s best in simulation (seed {s.seed})"))
        obs.stage_advanced(label, "figures", 4)
        figures.append(plot_download_log(robot[best_rep].log, directory / "trajectory-robot.png",
                                         world=run.spec.world.world,
                                         title=f"{label}: rep{best_rep:02d}'s best on the mock robot "
                                               f"(ground truth, seed {s.seed})"))
        obs.stage_advanced(label, "figures", 5)
        info["detail"] = ", ".join(p.name for p in figures)

    result = SetResult(label=label, directory=directory, table_set=table_set, settings=s, run_dir=run.directory,
                       evolution=evolution, sim=sim_tests, robot=robot, best_replicate=best_rep, figures=figures,
                       timings=timings, evaluator=described)
    atomic_write_json(directory / "results.json", _json_safe(result.to_dict()))
    return result


def _json_safe(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


# ------------------------------------------------------------------------------------------ the report


def machine_info() -> dict[str, Any]:
    """The machine, for the report: cores, platform, Python, the toolkit's version."""
    from evolve import __version__
    from evolve.evaluator import cores

    return {"cores": cores(), "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(), "python": sys.version.split()[0],
            "toolkit": f"khepera-hil {__version__}"}


def _f(v: Optional[float], digits: int = 2, pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{1 if pct else digits}f}" + (" %" if pct else "")


def _cell(key: str, v: float, integer: bool = False) -> str:
    pct = key.endswith("pct")
    if integer and not pct and v == v:
        return str(int(round(v)))
    return _f(v, 2, pct)


_SHORT = {
    "released_outside": "objects released outside",
    "failed_grasps_pct": "failed grasps (% of attempts)",
    "released_inside_pct": "releases inside (% of releases)",
    "wall_grasps": "wall grasps",
    "wall_contacts": "wall contacts",
}


def _paper_robot(key: str) -> str:
    return {
        "released_outside": "best 6; every individual >= 2",
        "failed_grasps_pct": "best: 0 % (never failed)",
        "released_inside_pct": "-",
        "wall_grasps": "best: 0 (never)",
        "wall_contacts": "-",
    }[key]


def _paper_sim(key: str) -> str:
    v = PAPER[key]
    return "\"very unfrequent\"" if v is None else _cell(key, v)


def _set_section(res: SetResult) -> list[str]:
    s = res.settings
    ts = res.table_set
    life = f"{s.epochs} x {s.steps} = {s.life_steps:,} steps"
    lines = [f"## Table set `{res.label}`", ""]
    lines += [f"Tables: {ts.origin}. Files in `{res.label}/tables/`: "
              + ", ".join(f"`{n}` sha256 `{d}`" for n, d in sorted(ts.source.files.items()))
              + f"; set sha256 `{ts.source.sha256}`.", ""]
    for note in ts.notes:
        lines += [f"Note: {note}.", ""]
    lines += [f"Evolution: `{res.label}/run/` ({s.replicates} replicates x {s.generations} generations; evaluator: "
              f"{res.evaluator}). Simulation test: {s.trials} lives of {life} per individual, simulator seeds "
              f"{s.seed}..{s.seed + s.trials - 1} (`{res.label}/sim_test.json`; figures are per life, the mean over "
              f"the lives). Robot: one life of {life} on the mock robot at time scale {s.time_scale:g}, placement "
              f"seed {s.seed} (`{res.label}/download/repNN/run.csv` and `run.json`). "
              + ("" if s.life_steps == 2500 else
                 f"The paper's life is 2,500 steps (5 x 500); these figures are per life of {s.life_steps:,} steps, "
                 "not rescaled. "), ""]
    # the side-by-side table
    head = ["replicate"]
    for key, _ in METRICS:
        head += [f"{_SHORT[key]}: sim", "robot"]
    lines += ["### Simulation and robot, per replicate", "",
              "Robot figures are the mock's ground truth (its supervisor's events); simulation figures are the "
              f"mean per life over {s.trials} lives.", ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    by_rep = {t.replicate: t for t in res.robot}
    for t in res.sim:
        rt = by_rep.get(t.replicate)
        cells = [f"rep{t.replicate:02d}" + (" (best)" if t.replicate == res.best_replicate else "")]
        for key, _ in METRICS:
            cells.append(_cell(key, t.metric(key)))
            if rt is None:
                cells.append("-")
            else:
                cell = _cell(key, rt.as_test().metric(key), integer=True)
                cells.append(cell if rt.complete else f"{cell} ({rt.epochs_done}/{s.epochs} epochs: {rt.status})")
        lines.append("| " + " | ".join(cells) + " |")
    ss, rs = res.sim_summary, res.robot_summary()
    lines.append("| **mean** | " + " | ".join(f"{_cell(k, ss[k][0])} | {_cell(k, rs[k][0])}" for k, _ in METRICS) + " |")
    lines.append("| range | " + " | ".join(
        f"{_cell(k, ss[k][1])} - {_cell(k, ss[k][2])} | {_cell(k, rs[k][1], True)} - {_cell(k, rs[k][2], True)}"
        for k, _ in METRICS) + " |")
    lines.append("| paper | " + " | ".join(f"{_paper_sim(k)} | {_paper_robot(k)}" for k, _ in METRICS) + " |")
    lines.append("")
    rb = res.robot_best()
    done = [t for t in res.robot if t.complete]
    if rb is not None:
        bt = rb.as_test()
        least = min(t.truth["release_outside"] for t in done)
        lines += [f"On the robot, the best individual (most objects outside, then fewest failed grasps) is "
                  f"rep{rb.replicate:02d}: {rb.truth['release_outside']} objects released outside (paper: 6), "
                  f"failed grasps {_f(bt.metric('failed_grasps_pct'), pct=True)} (paper: never failed), "
                  f"{rb.truth['wall_grasp']} wall grasps (paper: never); every individual released at least "
                  f"{least} (paper: at least 2).", ""]
    if len(done) < len(res.robot):
        lines += [f"{len(res.robot) - len(done)} robot run(s) did not complete; they are left out of the mean and "
                  "range.", ""]
    # the judge and the timing
    lines += ["### On the robot: the harness judge beside the ground truth, and the 100 ms loop", "",
              "The judge (`--judge sensors`) is what a real robot's sensors tell (docs/harness.md); its figures are "
              "given beside the ground truth's above. Pick-up and release agreement: procedures whose judged "
              "outcome is the mock's.", ""]
    head = (["replicate", "status"] + [f"judge: {_SHORT[k]}" for k, _ in METRICS]
            + ["pick-up agreement", "release agreement", "overruns / cycles", "cycle median / p99 (ms)"])
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for rt in res.robot:
        jt = rt.as_test("judge")
        acc = rt.accuracy or {}

        def agree(name: str) -> str:
            a = acc.get(name)
            return f"{a['correct']}/{a['total']}" if isinstance(a, Mapping) and "correct" in a else "-"

        tm = rt.timing
        med = tm.get("cycle_median_s")
        p99 = tm.get("cycle_p99_s")
        cells = [f"rep{rt.replicate:02d}", rt.status] + [_cell(k, jt.metric(k), integer=True) for k, _ in METRICS]
        cells += [agree("pickup_outcome"), agree("release_outcome"), f"{tm.get('overruns', 0)} / {tm.get('cycles', 0)}",
                  f"{_f(None if med is None else med * 1000, 1)} / {_f(None if p99 is None else p99 * 1000, 1)}"]
        lines.append("| " + " | ".join(cells) + " |")
    js = res.robot_summary("judge")
    lines.append("| **mean** | | " + " | ".join(_cell(k, js[k][0]) for k, _ in METRICS) + " | | | | |")
    lines.append("")
    lines += ["### Figures", "",
              f"Best individual: rep{res.best_replicate:02d} (most objects released outside in the simulation test; "
              "ties: the lower replicate).", ""]
    for p in res.figures:
        lines.append(f"![{res.label} {p.stem}]({res.label}/{p.name})")
    lines.append("")
    return lines


def replicate_report(out: PathLike, results: Sequence[SetResult], *, command: str = "", started: str = "",
                     notices: Sequence[str] = (), total_s: Optional[float] = None,
                     machine: Optional[Mapping[str, Any]] = None) -> Path:
    """Write ``OUT/report.md`` from the results of :func:`replicate` (one per table set); returns its path."""
    if not results:
        raise ReplicationError("nothing to report: no table set was run")
    from evolve.config import FitnessWeights, GAConfig

    out = Path(out)
    s = results[0].settings
    m = dict(machine) if machine is not None else machine_info()
    ga = GAConfig().replace(generations=s.generations)
    lines = ["# Replication of Nolfi & Parisi: evolution, simulation and the (mock) robot", ""]
    lines += ["## How it was made", "",
              f"- command: `{command or 'khepera replicate'}`",
              f"- started: {started or '-'}" + (f"; total {total_s:.1f} s" if total_s is not None else ""),
              f"- machine: {m.get('cores')} cores usable ({m.get('cpu_count')} CPUs), {m.get('platform')}, "
              f"{m.get('processor')}, Python {m.get('python')}, {m.get('toolkit')}",
              f"- seed S = {s.seed}: evolution replicate r uses `SeedSequence({s.seed}).spawn(r + 1)[r]`; simulation "
              f"test seeds {s.seed}..{s.seed + s.trials - 1}; robot placement seed {s.seed} (epoch e starts where "
              f"the simulator's life {s.seed} starts it) and mock robot seed {s.seed}, a new mock for each replicate",
              f"- evolution: {s.replicates} replicates x {s.generations} generations, the paper's settings "
              f"(population {ga.population} = {ga.parents} x {ga.offspring}, {ga.epochs} x {ga.steps} steps per "
              f"life, mutation {ga.mutation_rate:g} per bit, elitism {'on' if ga.elitism else 'off'}, weight range "
              f"{ga.weight_range:g}, seed mode {ga.seed_mode}); fitness weights "
              + ", ".join(f"{k} {v:g}" for k, v in FitnessWeights().to_dict().items())
              + f"; {s.worker_count()} worker process(es)",
              f"- tests: simulation {s.trials} lives of {s.epochs} x {s.steps} steps per individual; robot one life "
              f"of {s.epochs} x {s.steps} steps of 100 ms on the mock robot served on a pty (`khepera mock serve`) "
              f"at time scale {s.time_scale:g}, judge `sensors`, placement by the mock's supervisor",
              "- table sets: " + "; ".join(f"`{r.label}` sha256 `{r.table_set.source.sha256}`" for r in results)]
    for n in notices:
        lines.append(f"- notice: {n}")
    lines += ["", "Time per stage (seconds):", ""]
    lines.append("| table set | " + " | ".join(STAGES) + " | total |")
    lines.append("|" + "---|" * (len(STAGES) + 2))
    for r in results:
        lines.append(f"| {r.label} | " + " | ".join(f"{r.timings.get(st, math.nan):.1f}" for st in STAGES)
                     + f" | {sum(r.timings.values()):.1f} |")
    lines.append("")
    overruns = sum(int(t.timing.get("overruns", 0)) for r in results for t in r.robot)
    cycles = sum(int(t.timing.get("cycles", 0)) for r in results for t in r.robot)
    lines += [f"The host's 100 ms loop at time scale {s.time_scale:g}: {overruns} of {cycles} cycles overran "
              "(details per replicate below).", ""]
    for r in results:
        lines += _set_section(r)
    if len(results) >= 2:
        head = ["", *[f"{r.label}: {side}" for r in results for side in ("sim", "robot")], "paper: sim",
                "paper: robot"]
        lines += ["## The table sets side by side", "",
                  "Means over the replicates (robot: the mock's ground truth).", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for key, _ in METRICS:
            cells = [_SHORT[key]]
            for r in results:
                cells += [_cell(key, r.sim_summary[key][0]), _cell(key, r.robot_summary()[key][0])]
            cells += [_paper_sim(key), _paper_robot(key)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
