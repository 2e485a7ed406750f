"""The replication's robot stage: every individual for several lives on the mock robot, several robots at once.

Life k of an individual starts its epochs where the simulator's life with seed ``S + k`` starts them (the
harness's placement rule, :mod:`harness.placement`), on a mock robot with seed S (the same robot in every life).
The first ``pty_lives`` lives run over a pty - a ``khepera mock serve`` child process, the host's 100 ms loop in
scaled real time (``serve_robot``, :data:`replication.settings.RobotServer`), up to ``robots_at_once`` robots at
once, one thread each - the others in process on the mock's virtual clock (``mock://``, line rate on at the
robot's 38400 baud, as the served mock), in ``workers`` processes. A virtual-clock life is exactly repeatable
(same seeds, same counts and logs, whatever the number of processes); a pty life is close but not bit for bit
(its cycles run in real time, and the host's load moves them a little).

Logs: ``DIR/download/repNN/lifeK.csv`` and its summary ``lifeK.json`` (:mod:`harness.cyclelog`).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from evolve.report import ReplicateTest
from khepera_common.files import ensure_dir
from replication.settings import ReplicationError, ReplicationSettings, RobotServer

__all__ = ["LIFE_URL", "LifeTask", "RobotLife", "RobotTest", "run_lives", "run_virtual_life"]

LIFE_URL = "mock://?seed={seed}&line_rate=1&baud=38400"
"""The in-process mock robot of a virtual-clock life: the served mock's line (38400 baud, its start mode's)."""

_PICKUP_NAMES = ("pickup_outcome", "release_outcome")


@dataclass(frozen=True)
class LifeTask:
    """One life to run: who, which life, on which clock, where the log goes (plain values: it crosses processes)."""

    replicate: int
    life: int
    seed: int
    mock_seed: int
    genome: str
    log: str
    epochs: int
    steps: int
    clock: str  # "pty" or "virtual"
    label: str = ""
    tables: str = ""  # a table folder instead of the genome's own (its run's); "" for the genome's
    world: str = ""  # a world (name or file) instead of the genome's; "" for the genome's


@dataclass(frozen=True)
class RobotLife:
    """One life of one individual on the mock robot: the run's status, its counts and its timing."""

    life: int
    seed: int
    clock: str
    status: str
    message: str
    epochs_done: int
    steps_done: int
    truth: dict[str, int]
    judge: dict[str, int]
    fitness_truth: Optional[float]
    fitness_judge: Optional[float]
    accuracy: Optional[dict[str, Any]]
    timing: dict[str, Any]
    log: str
    summary: str

    @property
    def complete(self) -> bool:
        return self.status == "completed"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_summary(cls, task: LifeTask, summary: dict[str, Any], summary_path: str) -> "RobotLife":
        fit = summary.get("fitness") or {}
        return cls(
            life=task.life,
            seed=task.seed,
            clock=task.clock,
            status=str(summary["status"]),
            message=str(summary["message"]),
            epochs_done=int(summary["epochs_done"]),
            steps_done=int(summary["steps_done"]),
            truth=dict(summary["truth_events"] or {}),
            judge=dict(summary["judge_events"]),
            fitness_truth=(fit.get("truth") or {}).get("value"),
            fitness_judge=(fit.get("judge") or {}).get("value"),
            accuracy=summary.get("accuracy"),
            timing={
                **dict(summary.get("timing") or {}),
                # the median time from the sensor reading to the motor command reaching the robot (robot seconds)
                "sensing_to_action_median_s": (summary.get("link_delay") or {}).get("sensing_to_action_median_s"),
            },
            log=str(summary["log"]),
            summary=summary_path,
        )


@dataclass(frozen=True)
class RobotTest:
    """One replicate's best individual on the mock robot: its lives (a life that did not complete is kept and
    left out of the figures)."""

    replicate: int
    generation: int
    lives: tuple[RobotLife, ...] = field(default_factory=tuple)

    @property
    def done(self) -> list[RobotLife]:
        return [x for x in self.lives if x.complete]

    @property
    def complete(self) -> bool:
        """At least one life completed (figures are over the completed lives)."""
        return bool(self.done)

    def mean_events(self, which: str = "truth") -> dict[str, float]:
        """Events per life, the mean over the completed lives."""
        done = self.done
        if not done:
            return {}
        kinds = done[0].truth.keys() if which == "truth" else done[0].judge.keys()
        return {k: sum((x.truth if which == "truth" else x.judge)[k] for x in done) / len(done) for k in kinds}

    def as_test(self, which: str = "truth") -> ReplicateTest:
        """The mean counts as a :class:`~evolve.report.ReplicateTest` (for its metrics)."""
        return ReplicateTest(
            replicate=self.replicate, generation=self.generation, fitness=math.nan, events=self.mean_events(which)
        )

    def accuracy(self) -> dict[str, dict[str, int]]:
        """The judge's agreement with the mock, summed over the completed lives: name -> correct, total."""
        out: dict[str, dict[str, int]] = {}
        for x in self.done:
            for name, v in (x.accuracy or {}).items():
                if isinstance(v, dict) and "correct" in v and "total" in v:
                    acc = out.setdefault(name, {"correct": 0, "total": 0})
                    acc["correct"] += int(v["correct"])
                    acc["total"] += int(v["total"])
        return out

    def timing(self, clock: str = "pty") -> dict[str, Any]:
        """Cycles and overruns summed over the lives on ``clock``; median and 99th percentile of the first."""
        lives = [x for x in self.lives if x.clock == clock]
        first = lives[0].timing if lives else {}
        return {
            "lives": len(lives),
            "cycles": sum(int(x.timing.get("cycles", 0)) for x in lives),
            "overruns": sum(int(x.timing.get("overruns", 0)) for x in lives),
            "cycle_median_s": first.get("cycle_median_s"),
            "cycle_p99_s": first.get("cycle_p99_s"),
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "replicate": self.replicate,
            "generation": self.generation,
            "lives": [x.to_dict() for x in self.lives],
            "events_per_life": self.mean_events("truth"),
            "judge_events_per_life": self.mean_events("judge"),
            "accuracy": self.accuracy(),
        }


# ------------------------------------------------------------------------------------------ one life


def _run_life(task: LifeTask, robot: Any, observer: Any = None, context: Optional[dict[str, Any]] = None) -> Any:
    """Run one life on a connected mock robot; returns the :class:`RobotLife`."""
    from calibration.placement import find_supervisor
    from harness.cycle import DownloadConfig, DownloadRun
    from harness.cyclelog import CycleLog
    from harness.genome import load_harness_genome
    from harness.placement import SupervisorPlacer
    from harness.setup import tables_for_genome, world_for_genome

    g = load_harness_genome(task.genome)
    tables, tables_note = tables_for_genome(g, task.tables or None)  # default: the run's (run.json), by sha256
    world, world_note = world_for_genome(g, task.world or None)
    config = DownloadConfig(epochs=task.epochs, steps=task.steps, seed=task.seed, judge="sensors")
    if robot.gripper is None:
        raise ReplicationError(f"{robot.name}: the robot has no gripper turret; the controller needs it")
    sup = find_supervisor(robot)
    if sup is None:
        raise ReplicationError(
            f"{robot.name}: no mock supervisor found for the robot (the replication needs the mock's ground truth "
            "and placement)"
        )
    try:
        log = CycleLog(task.log)
        summary = DownloadRun(
            robot,
            g,
            tables,
            world,
            config,
            log,
            placer=SupervisorPlacer(sup),
            supervisor=sup,
            observer=observer,
            context={
                "port": robot.name,
                "clock": type(robot.link.clock).__name__,
                "reply_timeout_s": robot.link.config.reply_timeout,
                "tables_note": tables_note,
                "world_note": world_note,
                "replication": {
                    "label": task.label,
                    "replicate": task.replicate,
                    "life": task.life,
                    "clock": task.clock,
                    "mock_seed": task.mock_seed,
                },
                **(context or {}),
            },
        ).run()
    finally:
        close = getattr(sup, "close", None)
        if callable(close) and not hasattr(robot.link.port, "supervisor"):
            close()
    return RobotLife.from_summary(task, summary, str(log.summary_path))


def run_virtual_life(task: LifeTask) -> RobotLife:
    """One life on the in-process mock robot (:data:`LIFE_URL`, its virtual clock); exactly repeatable."""
    from harness.cycle import quiet_link_warnings
    from khepera_hw import Khepera

    with quiet_link_warnings(), Khepera.open(LIFE_URL.format(seed=task.mock_seed), require_gripper=True) as robot:
        return _run_life(task, robot, context={"time_scale": None})


def _ignore_sigint() -> None:  # pragma: no cover - runs in the worker processes
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Stop(Exception):
    pass


class _PtyProgress:
    """A :class:`harness.cycle.HarnessObserver` for one pty life: counts its cycles into the shared progress,
    forwards the first overrun, and stops the run (as Ctrl-C does) when the stage is being stopped."""

    def __init__(self, progress: "_Progress", task: LifeTask, stop: threading.Event) -> None:
        self.progress, self.task, self.stop = progress, task, stop

    def epoch_started(self, epoch: int, pose: Any, placement: str) -> None:
        pass

    def cycle(self, record: Any, run: Any) -> None:
        self.progress.add(1, f"rep{self.task.replicate:02d} life {self.task.life} over a pty")
        if self.stop.is_set():
            raise KeyboardInterrupt  # DownloadRun stops the robot and writes the summary

    def warn(self, message: str) -> None:
        self.progress.warn(f"rep{self.task.replicate:02d} life {self.task.life} (pty): {message}")

    def epoch_ended(self, epoch: int, run: Any) -> None:
        pass


class _Progress:
    """Cycles done in the stage, from several threads; the observer is told at most every 0.2 s."""

    def __init__(self, observer: Any, label: str, stage: str, interval: float = 0.2) -> None:
        self.observer, self.label, self.stage, self.interval = observer, label, stage, interval
        self.done = 0
        self._last = 0.0
        self._lock = threading.Lock()

    def add(self, n: int, detail: str = "", force: bool = False) -> None:
        with self._lock:
            self.done += n
            now = time.monotonic()
            if not force and now - self._last < self.interval:
                return
            self._last = now
            done = self.done
        self.observer.stage_advanced(self.label, self.stage, done, detail)

    def warn(self, message: str) -> None:
        with self._lock:
            self.observer.warn(f"{self.label} {message}")


#: pty robots started (served and connected) at once: a crowd of starting mock processes on a loaded machine
#: answers the first commands late
_STARTS_AT_ONCE = threading.BoundedSemaphore(2)
_START_ATTEMPTS = 3


def _not_started(task: LifeTask, message: str) -> RobotLife:
    return RobotLife(
        life=task.life,
        seed=task.seed,
        clock=task.clock,
        status="robot did not start",
        message=message,
        epochs_done=0,
        steps_done=0,
        truth={},
        judge={},
        fitness_truth=None,
        fitness_judge=None,
        accuracy=None,
        timing={},
        log=task.log,
        summary="",
    )


def _pty_life(task: LifeTask, serve_robot: RobotServer, time_scale: float, progress: _Progress, stop: Any) -> Any:
    """One life over a pty: the robot served and connected (up to three attempts, two robots starting at a time),
    then run; a robot that never answers is a life that did not complete, not the end of the replication."""
    from harness.cycle import quiet_link_warnings

    last = ""
    for attempt in range(_START_ATTEMPTS):
        if stop.is_set():
            raise _Stop
        with contextlib.ExitStack() as stack:
            stack.enter_context(quiet_link_warnings())
            try:
                with _STARTS_AT_ONCE:
                    robot = stack.enter_context(serve_robot(task.mock_seed, time_scale))
            except (KeyboardInterrupt, ReplicationError):
                raise
            except Exception as exc:  # noqa: BLE001 - the server or the connection: said in the life's status
                last = " ".join(str(exc).split()) or type(exc).__name__
                progress.warn(f"rep{task.replicate:02d} life {task.life} (pty): attempt {attempt + 1}: {last}")
                continue
            return _run_life(task, robot, _PtyProgress(progress, task, stop), {"time_scale": time_scale})
    return _not_started(task, f"{_START_ATTEMPTS} attempts to start the robot failed: {last}")


# ------------------------------------------------------------------------------------------ the stage


def life_tasks(
    directory: Path,
    genomes: Sequence[Path],
    settings: ReplicationSettings,
    label: str = "",
    tables: str = "",
    world: str = "",
) -> list[LifeTask]:
    """Every life of every individual: life k has placement seed S + k; the first ``pty_lives`` are pty lives.
    ``tables``, ``world``: instead of the genome's own (see :class:`LifeTask`)."""
    s = settings
    tasks = []
    for r, genome in enumerate(genomes):
        folder = ensure_dir(directory / "download" / f"rep{r:02d}", error=ReplicationError)
        for k in range(s.robot_lives):
            tasks.append(
                LifeTask(
                    replicate=r,
                    life=k,
                    seed=s.seed + k,
                    mock_seed=s.seed,
                    genome=str(genome),
                    log=str(folder / f"life{k}.csv"),
                    epochs=s.epochs,
                    steps=s.steps,
                    clock="pty" if k < s.pty_lives else "virtual",
                    label=label,
                    tables=tables,
                    world=world,
                )
            )
    return tasks


def run_lives(
    directory: Path,
    genomes: Sequence[Path],
    generations: Sequence[int],
    settings: ReplicationSettings,
    serve_robot: Optional[RobotServer],
    observer: Any,
    label: str,
    *,
    stage_virtual: str,
    stage_pty: str,
    timings: dict[str, float],
    stage: Optional[Callable[..., Any]] = None,
    tables: str = "",
    world: str = "",
) -> list[RobotTest]:
    """Run every life of every individual: the virtual-clock lives first (``settings.worker_count()`` processes),
    then the pty lives (``settings.robots_at_once`` robots at once); returns one :class:`RobotTest` per genome.

    ``stage(observer, label, name, total, timings)`` is the caller's stage context (progress and timing);
    ``tables``, ``world``: instead of each genome's own (:class:`LifeTask`).

    Raises:
        KeyboardInterrupt: Ctrl-C; every pty run under way was stopped first (motors stopped, gripper open, arm
            up) and its log and summary are kept.
    """
    s = settings
    stage = stage if stage is not None else timed_stage
    tasks = life_tasks(directory, genomes, s, label, tables, world)
    virtual = [t for t in tasks if t.clock == "virtual"]
    pty = [t for t in tasks if t.clock == "pty"]
    lives: dict[tuple[int, int], RobotLife] = {}
    if virtual:
        with stage(observer, label, stage_virtual, len(virtual) * s.life_steps, timings) as info:
            workers = max(1, min(s.worker_count(), len(virtual)))
            progress = _Progress(observer, label, stage_virtual)
            if workers == 1:
                for t in virtual:
                    lives[(t.replicate, t.life)] = run_virtual_life(t)
                    progress.add(s.life_steps, f"rep{t.replicate:02d} life {t.life}", force=True)
            else:
                ctx = multiprocessing.get_context("spawn")
                with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_ignore_sigint) as pool:
                    futures = {pool.submit(run_virtual_life, t): t for t in virtual}
                    try:
                        for fut in _as_done(futures):
                            t = futures[fut]
                            lives[(t.replicate, t.life)] = fut.result()
                            progress.add(s.life_steps, f"rep{t.replicate:02d} life {t.life}", force=True)
                    except KeyboardInterrupt:
                        pool.shutdown(wait=True, cancel_futures=True)
                        raise
            info["detail"] = f"{len(virtual)} lives on the in-process mock's virtual clock, {workers} process(es)"
    if pty:
        if serve_robot is None:
            raise ReplicationError("pty lives asked for (pty_lives > 0) but no robot server given")
        with stage(observer, label, stage_pty, len(pty) * s.life_steps, timings) as info:
            progress = _Progress(observer, label, stage_pty)
            stop = threading.Event()
            at_once = max(1, min(s.robots_at_once, len(pty)))
            with ThreadPoolExecutor(at_once, thread_name_prefix="pty-life") as pool:
                futures = {pool.submit(_pty_life, t, serve_robot, s.time_scale, progress, stop): t for t in pty}
                try:
                    for fut in _as_done(futures):
                        t = futures[fut]
                        life = fut.result()
                        lives[(t.replicate, t.life)] = life
                        if life.status == "interrupted":
                            raise KeyboardInterrupt
                except BaseException:
                    stop.set()  # the runs under way stop the robot; those not started do not start
                    wait(list(futures))
                    raise
            over = sum(int(x.timing.get("overruns", 0)) for x in lives.values() if x.clock == "pty")
            cyc = sum(int(x.timing.get("cycles", 0)) for x in lives.values() if x.clock == "pty")
            info["detail"] = (
                f"{len(pty)} lives over a pty at time scale {s.time_scale:g}, {at_once} robots at once; "
                f"{over} of {cyc} cycles overran 100 ms"
            )
    out = []
    for r, gen in enumerate(generations):
        out.append(RobotTest(r, int(gen), tuple(lives[(r, k)] for k in range(s.robot_lives))))
    for t in out:
        for x in t.lives:
            if not x.complete:
                observer.warn(f"{label} rep{t.replicate:02d} life {x.life} ({x.clock}): {x.status}: {x.message}")
    return out


@contextlib.contextmanager
def timed_stage(observer: Any, label: str, stage: str, total: int, timings: dict[str, float]) -> Any:
    """A stage for :func:`run_lives`: tells ``observer`` it started and ended, and records its seconds in
    ``timings[stage]`` and the CPU seconds this process and its finished children used meanwhile in
    ``timings["cpu: " + stage]`` (on a machine shared with other work the first grows, the second hardly)."""
    observer.stage_started(label, stage, total)
    t0, c0 = time.monotonic(), cpu_seconds()
    info = {"detail": ""}
    yield info
    timings[stage] = round(time.monotonic() - t0, 3)
    timings[f"cpu: {stage}"] = round(cpu_seconds() - c0, 3)
    observer.stage_done(label, stage, timings[stage], info["detail"])


def cpu_seconds() -> float:
    """CPU seconds (user + system) of this process and of its children that have ended."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _as_done(futures: dict[Future, LifeTask]) -> Any:
    """The futures as they complete, waking every 0.5 s so that a Ctrl-C is seen at once."""
    pending = set(futures)
    while pending:
        done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
        yield from done
