"""Run an evolved controller on the robot: the download harness.

The host runs the genome's network (any :class:`simulator.network.Architecture`: the paper's perceptron, a
hidden layer, an Elman layer) in the robot's 100 ms control loop, paced by the link's clock
(``robot.link.clock``: virtual on ``mock://``, real and possibly scaled on a serial port or pty)::

    every 100 ms:  N  (8 IR)  ->  [O (8 ambient)]  ->  [T,1,G (barrier)]  ->  network  ->  D,l,r  ->  H
                   (D is skipped when the speeds did not change)

``O`` is read only when the network has an ``ambient*`` input; ``T,1,G`` only when the world uses the gripper
(``gripper.present``; the obstacle world does not: the network's barrier input then reads 0, as in the
simulator's world without a target, and no pick-up or release ever runs).

``H`` reads the wheels' position counters for the wall-contact judge (:meth:`harness.judge.SensorJudge.on_encoders`:
a wheel commanded to move whose counter does not follow is stalled, the robot is at a wall). It comes after
``D``, so it never delays the action; it is read every ``encoder_every`` cycles, and a due read is put off to the
next cycle when it would end past ``encoder_deadline`` of the period (at 9600 baud a cycle that sends ``D`` has no
room for it: :mod:`harness.linkbudget`). The counters are zeroed (``G,0,0``) once the robot is placed before an
epoch, so the replies stay short.

Link delay: per control cycle that sends ``D``, the robot seconds from the ``N`` reply's arrival to the ``D``
command reaching the robot (``link_delay_s``) and from the robot's reading of its sensors to it
(``sensing_to_action_s``: the age of the readings when the action starts, what a simulator's sensing-to-action
delay stands for). When the robot got a command, or sent a reply, is estimated from the transaction's round trip
split by bytes (:func:`robot_side_time`: the command's bytes are on the line first, the reply's after).

The network is :class:`simulator.network.NetworkController` - the simulator's own code, one per run, reset
(its Elman context cleared) at each epoch start - and a wheel output picks a state of the motor table the
genome was evolved on; its speed (Khepera units) is sent. Its ``holding`` input is the harness's holding
state (the barrier read against the judge's threshold).
A trigger starts a procedure that takes the simulator's number of 100 ms steps per phase
(``World.pickup`` / ``World.release``), the trigger cycle being its first step::

    pick-up:  back off (D,-v,-v)  | lower the arm (D,0,0; T,1,E,down) | close (T,1,H,1; T,1,D,1) | raise (T,1,E,up)
    release:  lower the arm (D,0,0; T,1,E,down) | open (T,1,H,1; T,1,D,0)      | raise (T,1,E,up)

(``T,1,H,1``, the arm's position as the fingers start to move, tells the judge whether the arm came down to
the floor or rests on a wall: :meth:`harness.judge.SensorJudge.on_arm`.)

A procedure cycle reads only the barrier (the network is not consulted, as in the simulator). A command
that fails (the driver gave up after its retries) is resent at the next cycle; ``max_lost_cycles``
consecutive failing cycles end the run ("robot stopped answering"), and so does a lost line at once.
Whatever ends the run (the last step, Ctrl-C, an error, a lost line) leaves the motors stopped and the
gripper open with the arm up, where the line allows it.

Scoring, placement and logs live beside: :mod:`harness.judge`, :mod:`harness.placement`,
:mod:`harness.cyclelog`. The command is ``khepera download`` (``khepera_cli/download_cmd.py``).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import logging
import math
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any, Optional, Protocol, Sequence

import numpy as np

from harness.cyclelog import CycleLog, CycleRecord
from harness.errors import HarnessError
from harness.genome import HarnessGenome
from harness.judge import (
    EVENT_KINDS,
    RELEASE_OUTSIDE,
    EventRecord,
    JudgedEvent,
    JudgeRules,
    KeySource,
    NoKeys,
    ProcedureRecord,
    SensorJudge,
    TruthRecorder,
    judge_accuracy,
    judge_agreement,
    make_judge,
)
from harness.placement import NoPlacement, Placer, StartPose, spawn_target_xy, start_poses
from harness.scoring import fitness_kind_of, observed_result, score_result
from harness.setup import motor_states
from khepera_common.checks import bind
from khepera_hw.commands import BASE, GRIPPER
from khepera_hw.errors import ConnectionLostError, KheperaError, PortError
from simulator.controller import observation_from_readings
from simulator.errors import SimulatorError
from simulator.network import OUTPUT_NAMES, NetworkController, ambient_from_readings
from simulator.sim import AVOIDANCE_TERMS
from simulator.tables import SimTables, load_tables
from simulator.world import World

__all__ = [
    "SUMMARY_FORMAT",
    "DownloadConfig",
    "PhaseStep",
    "pickup_plan",
    "release_plan",
    "HarnessObserver",
    "NullObserver",
    "DownloadRun",
    "run_download",
    "timing_stats",
    "delay_stats",
    "robot_side_time",
    "quiet_link_warnings",
]

SUMMARY_FORMAT = "khepera-hil download summary"
_PICKUP_EVENTS = ("pickup_attempt", "pickup_success", "pickup_nothing", "wall_grasp")
_RELEASE_EVENTS = ("release_outside", "release_inside")
_JUDGES = ("sensors", "operator")
_BACKOFFS = ("encoders", "speed")
_check = bind(HarnessError)
_SPEED_UNIT_S = 0.01  # a speed unit is one pulse per 10 ms (the protocol reference, section 2)
_REPLY_END = 2  # the robot ends every reply with CR LF
_DELAY_ESTIMATE = (
    "robot_side_time: a command reaches the robot, and the robot reads what a reply carries, when the command's "
    "last byte arrives - its share of the transaction's round trip split by bytes (command, then reply)"
)


@dataclass(frozen=True)
class DownloadConfig:
    """How a run goes.

    Attributes:
        epochs, steps: epochs of ``steps`` control cycles each (the paper: 5 x 500).
        seed: seed of the start poses (the simulator's rule) and of targets put back after a release outside.
        judge: ``"sensors"`` or ``"operator"`` (:mod:`harness.judge`).
        period_s: the control cycle (robot seconds).
        max_lost_cycles: this many consecutive cycles with a failed command end the run.
        settle_s: robot seconds given to the gripper to open and raise its arm before an epoch.
        rules: the judges' thresholds.
        encoder_every: read the wheels' position counters (``H``) every this many cycles for the wall-contact
            judge (0: never; the rules must then take contacts from the IR, ``contact_source="ir"``).
        encoder_deadline: a due ``H`` read is put off to the next cycle when the cycle's work so far plus the
            last ``H`` exchange's time would pass this share of the period.
        backoff: how the pick-up's back-off covers ``world.pickup.backoff_mm``: ``"encoders"`` (the default) one
            step at the speed that covers it, then, while the arm goes down, the wheels' counters say how far the
            robot really went (the motors' acceleration and a fast approach take a few mm off it) and position
            mode (``C``) goes the rest from where it stands; ``"speed"``: that one step only (open loop). With
            ``encoder_every`` 0 or a missed reading, the back-off is the step alone.
    """

    epochs: int = 5
    steps: int = 500
    seed: int = 0
    judge: str = "sensors"
    period_s: float = 0.1
    max_lost_cycles: int = 3
    settle_s: float = 1.0
    rules: JudgeRules = field(default_factory=JudgeRules)
    encoder_every: int = 1
    encoder_deadline: float = 0.9
    backoff: str = "encoders"

    def __post_init__(self) -> None:
        checked = {
            name: _check.positive_int(name, getattr(self, name)) for name in ("epochs", "steps", "max_lost_cycles")
        }
        checked["seed"] = _check.non_negative_int("seed", self.seed)
        checked["period_s"] = _check.check_number("period_s", self.period_s, positive=True)
        checked["settle_s"] = _check.check_number("settle_s", self.settle_s, minimum=0.0)
        checked["encoder_every"] = _check.non_negative_int("encoder_every", self.encoder_every)
        checked["encoder_deadline"] = _check.check_number(
            "encoder_deadline", self.encoder_deadline, positive=True, maximum=1.0
        )
        _check.one_of("judge", self.judge, _JUDGES)
        _check.one_of("backoff", self.backoff, _BACKOFFS)
        if checked["encoder_every"] == 0 and self.rules.contact_source == "encoders":
            raise HarnessError(
                "encoder_every 0 reads no encoders: the judge then needs its wall contacts from the IR "
                "(JudgeRules(contact_source='ir'))"
            )
        for name, value in checked.items():  # plain int and float (a numpy value would reach the JSON summary)
            object.__setattr__(self, name, value)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["rules"] = self.rules.as_dict()
        return d


# ------------------------------------------------------------------------------------------ procedures


@dataclass(frozen=True)
class PhaseStep:
    """One 100 ms step of a procedure: its phase name and the commands due at its start.

    Commands: ``("D", l, r)`` wheel speeds, ``("E", pos)`` arm position, ``("F", closed)`` fingers,
    ``("F?", False)`` open the fingers only if the barrier sees nothing (after a failed grasp), ``("A",)`` read
    the arm's position (for the judge), ``("B",)`` complete the back-off from the wheels' counters
    (``DownloadConfig.backoff``).
    """

    phase: str
    commands: tuple[tuple[Any, ...], ...] = ()


def pickup_plan(
    world: World,
    backoff_speed: int,
    arm_down: int,
    arm_up: int,
    read_arm: bool = True,
    complete_backoff: bool = False,
) -> list[PhaseStep]:
    """The pick-up procedure, step by step, with the simulator's step counts (``world.pickup``); ``read_arm``:
    read the arm's position for the judge as the fingers start to close; ``complete_backoff``: at the second
    step of lowering, go the rest of the back-off in position mode (``DownloadConfig.backoff``)."""
    arm: tuple[tuple[Any, ...], ...] = (("A",),) if read_arm else ()
    pu = world.pickup
    steps: list[PhaseStep] = []
    for k in range(pu.backoff_steps):
        steps.append(PhaseStep("pickup:backoff", ((("D", -backoff_speed, -backoff_speed),) if k == 0 else ())))
    complete = complete_backoff and pu.backoff_steps > 0 and pu.lower_steps >= 2
    for k in range(pu.lower_steps):
        cmds: tuple[tuple[Any, ...], ...] = ()
        if k == 0:
            cmds = (("D", 0, 0), ("E", arm_down))
        elif k == 1 and complete:
            cmds = (("B",),)
        steps.append(PhaseStep("pickup:lower", cmds))
    for k in range(pu.close_steps):
        steps.append(PhaseStep("pickup:close", arm + (("F", True),) if k == 0 else ()))
    for k in range(pu.raise_steps):
        cmds: tuple[tuple[Any, ...], ...] = ()
        if k == 0:
            cmds = (("E", arm_up),)
        elif k == 1:
            cmds = (("F?", False),)
        steps.append(PhaseStep("pickup:raise", cmds))
    if pu.lower_steps == 0:  # a degenerate world: stop and lower at the close step
        i = pu.backoff_steps
        steps[i] = PhaseStep(steps[i].phase, (("D", 0, 0), ("E", arm_down)) + steps[i].commands)
    return steps


def release_plan(world: World, arm_down: int, arm_up: int, read_arm: bool = True) -> list[PhaseStep]:
    """The release procedure, step by step, with the simulator's step counts (``world.release``)."""
    arm: tuple[tuple[Any, ...], ...] = (("A",),) if read_arm else ()
    re_ = world.release
    steps: list[PhaseStep] = []
    for k in range(re_.lower_steps):
        steps.append(PhaseStep("release:lower", (("D", 0, 0), ("E", arm_down)) if k == 0 else ()))
    for k in range(re_.open_steps):
        steps.append(PhaseStep("release:open", arm + (("F", False),) if k == 0 else ()))
    for k in range(re_.raise_steps):
        steps.append(PhaseStep("release:raise", (("E", arm_up),) if k == 0 else ()))
    if re_.lower_steps == 0:
        steps[0] = PhaseStep(steps[0].phase, (("D", 0, 0), ("E", arm_down)) + steps[0].commands)
    return steps


# ------------------------------------------------------------------------------------------ observers


class HarnessObserver(Protocol):
    """What a display gets from the run (all optional to act on)."""

    def epoch_started(self, epoch: int, pose: StartPose, placement: str) -> None: ...

    def cycle(self, record: CycleRecord, run: "DownloadRun") -> None: ...

    def warn(self, message: str) -> None: ...

    def epoch_ended(self, epoch: int, run: "DownloadRun") -> None: ...


class NullObserver:
    """Shows nothing."""

    def epoch_started(self, epoch: int, pose: StartPose, placement: str) -> None:
        pass

    def cycle(self, record: CycleRecord, run: "DownloadRun") -> None:
        pass

    def warn(self, message: str) -> None:
        pass

    def epoch_ended(self, epoch: int, run: "DownloadRun") -> None:
        pass


class _RobotSilent(Exception):
    """Consecutive cycles failed: the robot stopped answering."""


@dataclass
class _Running:
    record: ProcedureRecord
    plan: list[PhaseStep]
    k: int = 0
    backoff_from: Optional[tuple[int, int]] = None  # the wheels' counters as the back-off began


@contextlib.contextmanager
def quiet_link_warnings() -> Any:
    """Mute the driver's warnings about best-effort commands (the safety stop) that fail on a dead line.

    The harness reports what was acknowledged in the summary (``safety``) instead, in one line.
    """
    logger = logging.getLogger("khepera_hw.link")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _pct(values: Sequence[float], q: float) -> Optional[float]:
    return float(np.percentile(values, q)) if len(values) else None


def timing_stats(
    cycle_s: Sequence[float],
    work_s: Sequence[float],
    serial_s: Sequence[float],
    jitter_s: Sequence[float],
    period_s: float,
    overruns: int,
) -> dict[str, Any]:
    """Cycle-time distribution of a run (robot seconds)."""
    c = np.asarray(cycle_s, dtype=float)
    s = np.asarray(serial_s, dtype=float)
    share = (s / c)[c > 0] if c.size else np.zeros(0)
    r = lambda v: None if v is None else round(v, 6)  # noqa: E731
    return {
        "period_s": period_s,
        "cycles": int(c.size),
        "cycle_median_s": r(_pct(c, 50)),
        "cycle_p99_s": r(_pct(c, 99)),
        "cycle_max_s": r(float(c.max())) if c.size else None,
        "work_median_s": r(_pct(work_s, 50)),
        "work_p99_s": r(_pct(work_s, 99)),
        "serial_median_s": r(_pct(s, 50)),
        "serial_p99_s": r(_pct(s, 99)),
        "serial_share_median": r(float(np.median(share))) if share.size else None,
        "serial_share_mean": r(float(s.sum() / c.sum())) if c.size and c.sum() > 0 else None,
        "jitter_median_s": r(_pct(jitter_s, 50)),
        "jitter_p99_s": r(_pct(jitter_s, 99)),
        "overruns": int(overruns),
    }


def robot_side_time(t0: float, t1: float, command_bytes: int, reply_bytes: int) -> float:
    """When the robot had a whole command (and acted on it: set the speeds, read its sensors), estimated on the
    host's clock from one transaction: written at ``t0``, its reply complete at ``t1``.

    The round trip is split by bytes: the command's go first, the reply's after, each byte the same time, so
    the robot had the command at ``t0 + (t1 - t0) x command / (command + reply)``. Exact on a line that costs
    only its bytes; the robot's processing time (UNVERIFIED, 0.5 ms a command on the mock) and a USB adapter's
    latency are split the same way, an error of at most their size (better than half the round trip, which
    is off by half the difference of the two lengths: 20 ms for ``N`` at 9600 baud).
    """
    total = command_bytes + reply_bytes
    share = command_bytes / total if total > 0 else 0.5
    return t0 + (t1 - t0) * share


def delay_stats(link_s: Sequence[float], sensing_s: Sequence[float]) -> dict[str, Any]:
    """The sensing-to-action delays of a run (robot seconds): median and 95th percentile of each."""
    r = lambda v: None if v is None else round(v, 6)  # noqa: E731
    return {
        "cycles": len(link_s),
        "link_median_s": r(_pct(link_s, 50)),
        "link_p95_s": r(_pct(link_s, 95)),
        "sensing_to_action_median_s": r(_pct(sensing_s, 50)),
        "sensing_to_action_p95_s": r(_pct(sensing_s, 95)),
        "link": "from the N reply's arrival to the D command reaching the robot",
        "sensing_to_action": "from the robot reading its sensors (N) to the D command reaching it",
        "estimate": _DELAY_ESTIMATE,
    }


# ------------------------------------------------------------------------------------------ the run


class DownloadRun:
    """One run of a genome on a robot. Use :func:`run_download`, or build it and call :meth:`run`.

    Args:
        robot: a connected :class:`khepera_hw.Khepera` with its gripper.
        genome: the controller (:func:`harness.genome.load_harness_genome`).
        tables: the tables the genome was evolved on, or None: the robot needs only the genome's motor states
            (``speeds_left``/``speeds_right``, which map wheel outputs to speeds); given, its motor table must
            have the genome's states (and gives them to a genome that records none). The start poses need only
            the world's rules: without tables they come from the embedded default tables.
        world: the world (procedure step counts, arena, threshold).
        config: epochs, steps, seed, judge...
        log: the cycle log (CSV + JSON summary).
        placer: who places the robot and the target (default: nobody).
        supervisor: the mock's supervisor (ground truth), or None on a real robot.
        keys: the operator's key presses (``--judge operator``).
        observer: the live display.
        context: extra entries for the summary (port, command line...).
    """

    def __init__(
        self,
        robot: Any,
        genome: HarnessGenome,
        tables: Optional[SimTables],
        world: World,
        config: DownloadConfig,
        log: CycleLog,
        *,
        placer: Optional[Placer] = None,
        supervisor: Any = None,
        keys: Optional[KeySource] = None,
        observer: Optional[HarnessObserver] = None,
        context: Optional[dict[str, Any]] = None,
    ) -> None:
        self.uses_gripper = bool(world.gripper.present)
        self.uses_target = bool(world.target.present)
        if robot.gripper is None and self.uses_gripper:
            raise HarnessError(
                f"{robot.name}: the robot has no gripper turret; the world {world.name!r} uses it "
                "(gripper.present true)"
            )
        self.robot = robot
        self.genome = genome
        self.tables = tables
        self.world = world
        self.config = config
        self.log = log
        self.placer: Placer = placer if placer is not None else NoPlacement()
        self.supervisor = supervisor
        self.truth = TruthRecorder(supervisor) if supervisor is not None else None
        self.keys: KeySource = keys if keys is not None else NoKeys()
        self.observer: HarnessObserver = observer if observer is not None else NullObserver()
        self.context = dict(context or {})
        self.clock = robot.link.clock
        self.rules = config.rules
        self.judge: SensorJudge = make_judge(config.judge, config.rules)
        speeds_left, speeds_right = motor_states(genome, tables)
        threshold = genome.threshold if genome.threshold is not None else world.controller.threshold
        try:
            self.controller = NetworkController(
                genome.architecture,
                genome.weights,
                len(speeds_left),
                len(speeds_right),
                threshold,
                speeds_left=speeds_left,
                speeds_right=speeds_right,
            )
            # compile / load the network now, not in the first cycle
            self.controller.act(np.zeros(9), ambient=np.ones(8) if genome.architecture.needs_ambient else None)
        except SimulatorError as exc:
            raise HarnessError(f"{genome.path or 'genome'}: {exc}") from None
        self.controller.reset()
        self.needs_ambient = genome.architecture.needs_ambient
        # the obstacle-avoidance terms' speed scale: the motor table's highest |speed| (the simulator's)
        self._v_max = float(max(np.abs(speeds_left).max(), np.abs(speeds_right).max()))
        if self._v_max <= 0:
            raise HarnessError("motor states: every wheel speed is 0, so no state moves the robot")
        self.avoidance: list[dict[str, float]] = []  # per epoch: the obstacle-avoidance sums (harness.scoring)
        gs = robot.gripper.settings if robot.gripper is not None else None
        self.arm_up, self.arm_down = (gs.arm_up, gs.arm_down) if gs is not None else (0, 0)
        pu = world.pickup
        self.backoff_speed = (
            abs(robot.units.mm_s_to_speed(pu.backoff_mm / (pu.backoff_steps * config.period_s)))
            if pu.backoff_steps
            else 0
        )
        read_arm = config.rules.read_arm
        self._backoff_pulses = round(pu.backoff_mm / robot.units.mm_per_pulse)
        self.backoff_completions: list[float] = []  # mm position mode added to each completed back-off
        complete = config.backoff == "encoders" and config.encoder_every > 0
        self._pickup_plan = pickup_plan(
            world, self.backoff_speed, self.arm_down, self.arm_up, read_arm, complete_backoff=complete
        )
        self._release_plan = release_plan(world, self.arm_down, self.arm_up, read_arm)
        self._term = robot.settings.terminator_bytes
        self._rng = np.random.default_rng(config.seed)
        # the start poses follow the world's rules only (any complete table set gives the same ones)
        pose_tables = tables if tables is not None else load_tables(None)
        self.start_poses_tables = pose_tables.source
        self.starts: list[StartPose] = start_poses(pose_tables, world, config.seed, config.epochs)
        # run state
        self.epoch = 0
        self.step = 0
        self.speeds: Optional[tuple[int, int]] = None
        self.fingers_closed: Optional[bool] = None
        self.arm_is_up: Optional[bool] = None
        self.proc: Optional[_Running] = None
        self._pending: list[tuple[Any, ...]] = []
        self._last_proc: Optional[ProcedureRecord] = None
        self._replace_pending = False
        self.procedures: list[ProcedureRecord] = []
        self.judge_counts: list[Counter[str]] = []
        self.truth_counts: list[Counter[str]] = []
        self.holding_steps: list[int] = []
        self.busy_steps: list[int] = []
        self.per_epoch: list[dict[str, Any]] = []
        self.cycle_s: list[float] = []
        self.work_s: list[float] = []
        self.serial_s: list[float] = []
        self.jitter_s: list[float] = []
        self.overruns = 0
        self.lost_cycles = 0
        self.failed_commands = 0
        self._consecutive_lost = 0
        self.steps_done = 0
        # the wall-contact judge's encoder reads, and the motion commanded since the last one
        self.judge_log: list[EventRecord] = []
        self.truth_log: list[EventRecord] = []
        self.encoder_reads = 0
        self.encoder_deferred = 0
        self._enc_last: Optional[tuple[int, int]] = None  # the last reading, and when the robot took it
        self._enc_t = 0.0
        self._enc_wait = 0  # cycles since the last read
        self._h_s = 0.0  # the last H exchange's time
        self._motion = [0.0, 0.0]  # pulses commanded since the last reading
        self._motion_t: Optional[float] = None
        # link delay: the N of this cycle (its reply's arrival, the robot's reading), and the run's delays
        self._cycle_n: Optional[tuple[float, float]] = None
        self.link_delay_s: list[float] = []
        self.sensing_delay_s: list[float] = []
        self.status = "not started"
        self.message = ""
        self.safety: dict[str, Any] = {}
        self.last_record: Optional[CycleRecord] = None
        self._t_run0 = 0.0
        self._t0_unix: Optional[float] = None
        self._started = ""

    # -- the wire: each command timed and named ------------------------------------------------------
    def _send(self, rec: CycleRecord, cmd: tuple[Any, ...]) -> Any:
        """Send one command (raises the driver's error); records its name and serial time."""
        robot, g = self.robot, self.robot.gripper
        kind = cmd[0]
        clock, term = self.clock, len(self._term)
        t0 = clock.monotonic()
        try:
            if kind == "N":
                rec.commands.append("N")
                ir = robot.read_proximity()
                t1 = clock.monotonic()
                reply = len("n," + ",".join(str(v) for v in ir)) + _REPLY_END
                self._cycle_n = (t1, robot_side_time(t0, t1, 1 + term, reply))
                return ir
            if kind == "G":
                rec.commands.append("T,1,G")
                return g.read_barrier()
            if kind == "O":
                rec.commands.append("O")
                return robot.read_ambient()
            if kind == "D":
                text = f"D,{cmd[1]},{cmd[2]}"
                rec.commands.append(text)
                robot.set_speed(cmd[1], cmd[2])
                t_robot = robot_side_time(t0, clock.monotonic(), len(text) + term, 1 + _REPLY_END)
                self._accumulate(t_robot)
                self.speeds = (cmd[1], cmd[2])
                if self._cycle_n is not None and rec.link_delay_s is None:
                    rec.link_delay_s = t_robot - self._cycle_n[0]
                    rec.sensing_to_action_s = t_robot - self._cycle_n[1]
                    self.link_delay_s.append(rec.link_delay_s)
                    self.sensing_delay_s.append(rec.sensing_to_action_s)
                return None
            if kind == "C":
                rec.commands.append(f"C,{cmd[1]},{cmd[2]}")
                robot.set_position(cmd[1], cmd[2])
                self.speeds = None  # position mode: the next D is sent whatever it says
                return None
            if kind == "A":
                rec.commands.append("T,1,H,1")
                return g.read_arm_position()
            if kind == "H":
                rec.commands.append("H")
                left, right = robot.read_encoders()
                t1 = clock.monotonic()
                self._h_s = t1 - t0
                return (left, right), robot_side_time(t0, t1, 1 + term, len(f"h,{left},{right}") + _REPLY_END)
            if kind == "Z":
                rec.commands.append("G,0,0")
                robot.set_encoders(0, 0)
                t_robot = robot_side_time(t0, clock.monotonic(), len("G,0,0") + term, 1 + _REPLY_END)
                self._accumulate(t_robot)
                self._enc_last, self._enc_t = (0, 0), t_robot
                self._motion, self._motion_t = [0.0, 0.0], t_robot
                return None
            if kind == "E":
                rec.commands.append(f"T,1,E,{cmd[1]}")
                g.set_arm(cmd[1])
                self.arm_is_up = cmd[1] == self.arm_up
                return None
            if kind == "F":
                rec.commands.append(f"T,1,D,{int(cmd[1])}")
                g.set_fingers(bool(cmd[1]))
                self.fingers_closed = bool(cmd[1])
                return None
            raise HarnessError(f"internal: unknown command {cmd!r}")  # pragma: no cover
        finally:
            rec.serial_s += self.clock.monotonic() - t0

    def _accumulate(self, t: float) -> None:
        """Add the motion the current speeds command up to robot time ``t`` (pulses per wheel)."""
        if self._motion_t is not None and self.speeds is not None and t > self._motion_t:
            dt = (t - self._motion_t) / _SPEED_UNIT_S
            self._motion[0] += self.speeds[0] * dt
            self._motion[1] += self.speeds[1] * dt
        if self._motion_t is None or t > self._motion_t:
            self._motion_t = t

    def _read_encoders(self, rec: CycleRecord, start: float) -> None:
        """The wall-contact judge's ``H`` read, when due and when the cycle leaves room for it (after ``D``)."""
        cfg = self.config
        if cfg.encoder_every == 0:
            return
        self._enc_wait += 1
        if self._enc_wait < cfg.encoder_every:
            return
        if self.clock.monotonic() - start + self._h_s > cfg.encoder_deadline * cfg.period_s:
            self.encoder_deferred += 1
            return
        ok, got = self._try(rec, ("H",))
        if not ok:
            return
        (left, right), t_robot = got
        self._enc_wait = 0
        self.encoder_reads += 1
        rec.encoders = (left, right)
        if self.proc is not None and rec.phase == "pickup:backoff" and self.proc.backoff_from is None:
            self.proc.backoff_from = (left, right)
        self._accumulate(t_robot)
        if self._enc_last is not None:
            counted = (_int32(left - self._enc_last[0]), _int32(right - self._enc_last[1]))
            span = t_robot - self._enc_t
            self._judged(rec, self.judge.on_encoders(self.step, tuple(self._motion), counted, span))
        self._enc_last, self._enc_t = (left, right), t_robot
        self._motion = [0.0, 0.0]
        self._motion_t = t_robot

    def _try(self, rec: CycleRecord, cmd: tuple[Any, ...]) -> tuple[bool, Any]:
        """Send; a failure that is not a lost line is recorded in ``rec`` and returns (False, None)."""
        try:
            return True, self._send(rec, cmd)
        except (ConnectionLostError, PortError):
            raise
        except KheperaError as exc:
            self.failed_commands += 1
            rec.commands[-1] += "!"
            rec.failed = (rec.failed + "; " if rec.failed else "") + " ".join(str(exc).split())
            return False, None

    # -- one cycle -----------------------------------------------------------------------------------
    def _judged(self, rec: CycleRecord, events: list[JudgedEvent]) -> None:
        for ev in events:
            rec.judge_events.append(ev.kind)
            self.judge_log.append(EventRecord(ev.kind, self.epoch, self.step, ev.procedure))
            self.judge_counts[-1][ev.kind] += 1
            proc = (
                next((p for p in reversed(self.procedures) if p.id == ev.procedure), None)
                if ev.procedure is not None
                else None
            )
            if proc is not None:
                if ev.kind == "wall_grasp":
                    proc.judged_wall_grasp = True
                elif ev.kind in ("pickup_success", "pickup_nothing", "release_outside", "release_inside"):
                    proc.judged = ev.kind
            if ev.kind == RELEASE_OUTSIDE and self.truth is None:
                self._replace_pending = True

    def _start_procedure(self, kind: str, rec: CycleRecord, ir: Sequence[int]) -> None:
        record = ProcedureRecord(id=len(self.procedures), kind=kind, epoch=self.epoch, start_step=self.step)
        self.procedures.append(record)
        plan = self._pickup_plan if kind == "pickup" else self._release_plan
        self.proc = _Running(record, plan)
        if kind == "pickup":
            self._judged(rec, self.judge.on_pickup_start(record.id, self.step, ir))
            if self.fingers_closed is not False:
                self._pending.append(("F", False))  # ready the fingers (after a grasp that got nothing)
        else:
            self._judged(rec, self.judge.on_release_start(record.id, self.step, ir))

    def _procedure_step(self, rec: CycleRecord, barrier: Optional[int]) -> bool:
        """Run the current procedure's step; returns False if a command failed."""
        run = self.proc
        assert run is not None
        step = run.plan[run.k]
        rec.phase = step.phase
        rec.note = rec.note or f"{run.record.kind} {run.record.id} step {run.k + 1}/{len(run.plan)}"
        for cmd in step.commands:
            if cmd[0] == "F?":
                if barrier is not None and not self.rules.held(barrier):
                    self._pending.append(("F", False))
            elif cmd[0] == "D" and self.speeds == (cmd[1], cmd[2]):
                continue
            else:
                self._pending.append(cmd)
        ok = True
        while self._pending:
            cmd = self._pending[0]
            if cmd[0] == "B":
                self._pending.pop(0)
                ok = self._complete_backoff(rec, run) and ok
                continue
            sent, value = self._try(rec, cmd)
            if cmd[0] == "A":  # the judge's reading: a failed one is not resent (it would hold the procedure up)
                self._pending.pop(0)
                if sent:
                    run.record.arm = int(value)
                    self._judged(rec, self.judge.on_arm(run.record.id, self.step, int(value)))
                continue
            if not sent:
                ok = False
                break
            self._pending.pop(0)
        if run.record.kind == "release" and run.k == self.world.release.lower_steps:
            self._judged(rec, self.judge.on_release_drop(run.record.id, self.step))
        run.k += 1
        if run.k >= len(run.plan):
            run.record.end_step = self.step
            ending = self.judge.on_pickup_end if run.record.kind == "pickup" else self.judge.on_release_end
            self._judged(rec, ending(run.record.id, self.step))
            self._last_proc = run.record
            self.proc = None
        return ok

    def _complete_backoff(self, rec: CycleRecord, run: _Running) -> bool:
        """The rest of the back-off in position mode: the wheels' counters now against those as it began; a
        failed read leaves the back-off as it is (returns False), a failed ``C`` is not resent."""
        if run.backoff_from is None:
            return True
        ok, got = self._try(rec, ("H",))
        if not ok:
            return False
        (left, right), _ = got
        goal = (run.backoff_from[0] - self._backoff_pulses, run.backoff_from[1] - self._backoff_pulses)
        short = (_int32(left - goal[0]), _int32(right - goal[1]))  # pulses still to go back, per wheel
        mm = self.robot.units.mm_per_pulse
        if max(abs(short[0]), abs(short[1])) * mm < 0.5:
            self.backoff_completions.append(0.0)
            return True
        ok, _ = self._try(rec, ("C", goal[0], goal[1]))
        if ok:
            self.backoff_completions.append(0.5 * (short[0] + short[1]) * mm)
        return ok

    def _control(self, rec: CycleRecord) -> bool:
        """A controller cycle; returns False if a command failed."""
        ok, ir = self._try(rec, ("N",))
        if not ok:
            return False
        ambient = None
        if self.needs_ambient:
            ok, raw = self._try(rec, ("O",))
            if not ok:
                return False
            ambient = ambient_from_readings([int(v) for v in raw])
        if self.uses_gripper:
            ok, barrier = self._try(rec, ("G",))
            if not ok:
                return False
        else:
            barrier = None  # not read: no gripper in this world (the network's barrier input reads 0)
        ir = [int(v) for v in ir]
        holding = self.rules.held(barrier) if barrier is not None else False
        rec.ir, rec.barrier, rec.holding = ir, barrier, holding
        self._judged(rec, self.judge.on_reading(self.step, ir, barrier))
        obs = observation_from_readings(ir, holding)
        act = self.controller.act(obs, holding=holding, ambient=ambient)
        by_name = dict(zip(self.controller.architecture.outputs, act.outputs, strict=True))
        rec.outputs = [float(by_name[o]) if o in by_name else None for o in OUTPUT_NAMES]
        rec.states = (act.left_index, act.right_index)
        if self.uses_gripper and act.pickup and not holding:
            self._start_procedure("pickup", rec, ir)
            self._add_avoidance(0.0, 0.0, float(obs[:8].max()))  # a procedure step: V = dv = 0
            return self._procedure_step(rec, barrier)
        if self.uses_gripper and act.release and holding:
            self._start_procedure("release", rec, ir)
            self._add_avoidance(0.0, 0.0, float(obs[:8].max()))
            return self._procedure_step(rec, barrier)
        speeds = (int(round(act.left_speed)), int(round(act.right_speed)))
        rec.speeds = speeds
        vl, vr = act.left_speed / self._v_max, act.right_speed / self._v_max
        self._add_avoidance(0.5 * (abs(vl) + abs(vr)), 0.5 * abs(vl - vr), float(obs[:8].max()))
        if speeds != self.speeds:
            sent, _ = self._try(rec, ("D", *speeds))
            return sent
        return True

    def _add_avoidance(self, v: float, dv: float, i: float) -> None:
        """One step's obstacle-avoidance terms (the simulator's definitions: V and dv from the commanded states'
        speeds over the motor table's highest |speed|, i the highest IR of the reading the command came from)."""
        acc = self.avoidance[-1]
        acc["wheel_speed_sum"] += v
        acc["wheel_difference_sum"] += dv
        acc["ir_max_sum"] += i
        acc["avoidance_sum"] += v * (1.0 - math.sqrt(dv)) * (1.0 - i)

    def _cycle(self, scheduled: float) -> float:
        """One control cycle starting now; returns the next cycle's scheduled start."""
        clock, period = self.clock, self.config.period_s
        start = clock.monotonic()
        rec = CycleRecord(self.epoch, self.step, t_s=start - self._t_run0, jitter_s=max(0.0, start - scheduled))
        self._cycle_n = None
        if self.proc is None and not self._pending:
            ok = self._control(rec)
        elif self.uses_gripper:
            ok_g, barrier = self._try(rec, ("G",))
            rec.barrier = barrier
            if barrier is not None:
                rec.holding = self.rules.held(barrier)
            self._judged(rec, self.judge.on_reading(self.step, None, barrier))
            ok = self._procedure_step(rec, barrier) if self.proc is not None else self._flush_pending(rec)
            ok = ok and ok_g
        else:  # a world without the gripper runs no procedure: only commands a failure left pending
            ok = self._flush_pending(rec)
        self._read_encoders(rec, start)  # after the action: it never delays D (a failed read is not a lost cycle)
        self._cycle_n = None  # an N's delay counts only for a D of its own cycle
        end_work = clock.monotonic()
        rec.work_s = end_work - start
        # ground truth, keys and target replacement: host-side bookkeeping, done inside this cycle's wait
        # (after it, it would delay the next cycle's sensor reading)
        self._after_cycle(rec)
        deadline = scheduled + period if start - scheduled < period else start + period
        if end_work > start + period:
            rec.overrun = True
            self.overruns += 1
            if self.overruns == 1:
                self.observer.warn(
                    f"cycle {self.step + 1} of epoch {self.epoch + 1} overran its {period * 1000:.0f} ms: "
                    f"{rec.work_s * 1000:.0f} ms ({rec.serial_s * 1000:.0f} ms on the serial line); "
                    "further overruns are counted"
                )
            next_scheduled = end_work
        else:
            clock.sleep(max(0.0, deadline - clock.monotonic()))
            next_scheduled = deadline
        rec.cycle_s = clock.monotonic() - start
        if rec.holding:
            self.holding_steps[-1] += 1
        if rec.phase != "control":
            self.busy_steps[-1] += 1
        if ok:
            self._consecutive_lost = 0
        else:
            self.lost_cycles += 1
            self._consecutive_lost += 1
        self.cycle_s.append(rec.cycle_s)
        self.work_s.append(rec.work_s)
        self.serial_s.append(rec.serial_s)
        self.jitter_s.append(rec.jitter_s)
        self.log.write(rec)
        self.last_record = rec
        self.steps_done += 1
        self.observer.cycle(rec, self)
        if self._consecutive_lost >= self.config.max_lost_cycles:
            raise _RobotSilent(rec.failed)
        return next_scheduled

    def _flush_pending(self, rec: CycleRecord) -> bool:
        while self._pending:
            sent, _ = self._try(rec, self._pending[0])
            if not sent:
                return False
            self._pending.pop(0)
        rec.phase = "recover"
        return True

    def _after_cycle(self, rec: CycleRecord) -> None:
        """Ground truth (events and the true pose, read once), the operator's keys, a target put back."""
        if self.truth is not None:
            new = self.truth.poll()
            pose = self.truth.pose()
            rec.true_pose = (float(pose["x"]), float(pose["y"]), float(pose["heading"]))
            obj = self.supervisor.object_state()
            if obj.get("state") == "floor":
                rec.true_target = (float(obj["x"]), float(obj["y"]))
            for ev in new:
                kind = ev["kind"]
                rec.truth_events.append(kind)
                self.truth_counts[-1][kind] += 1
                target = None
                if kind in _PICKUP_EVENTS + _RELEASE_EVENTS:
                    if self.proc is not None:
                        target = self.proc.record
                    elif (
                        self._last_proc is not None
                        and self._last_proc.end_step is not None
                        and self.step <= self._last_proc.end_step + 1
                        and self._last_proc.epoch == self.epoch
                    ):
                        target = self._last_proc
                if target is not None:
                    target.truth.append(kind)
                self.truth_log.append(EventRecord(kind, self.epoch, self.step, target.id if target else None))
            if any(e["kind"] == RELEASE_OUTSIDE for e in new) and not isinstance(self.placer, NoPlacement):
                x, y = spawn_target_xy(self.world, self._rng, rec.true_pose)
                rec.note = (rec.note + "; " if rec.note else "") + self.placer.replace_target(x, y)
        presses = self.keys.poll()
        if presses:
            rec.keys = presses
            self._judged(rec, self.judge.on_keys(self.step, presses))

    def _replace_target_by_person(self, rec_note: list[str]) -> None:
        """A real robot: stop, ask for a new target, and go on (the schedule restarts after)."""
        self._replace_pending = False
        if isinstance(self.placer, NoPlacement):
            return
        if self.speeds != (0, 0):
            self.robot.set_speed(0, 0)
            self.speeds = (0, 0)
        x, y = spawn_target_xy(self.world, self._rng, None)
        suspend = getattr(self.keys, "suspend", None)
        if callable(suspend):
            suspend()
        try:
            rec_note.append(self.placer.replace_target(x, y))
        finally:
            resume = getattr(self.keys, "resume", None)
            if callable(resume):
                resume()

    # -- epochs --------------------------------------------------------------------------------------
    def _best_effort(self, spec: Any, payload: bytes) -> bool:
        link = self.robot.link
        cfg = link.config
        return link.try_transact(spec, payload, retries=cfg.stop_retries, timeout=cfg.stop_timeout)

    def _safe_gripper(self) -> dict[str, bool]:
        """Motors stopped, fingers open, arm up, each as a best effort; what was acknowledged."""
        t = self._term
        with quiet_link_warnings():
            return self._safe_commands(t)

    def _safe_commands(self, t: bytes) -> dict[str, bool]:
        if self.robot.gripper is None:
            return {"motors_stopped": self._best_effort(BASE["D"], b"D,0,0" + t)}
        return {
            "motors_stopped": self._best_effort(BASE["D"], b"D,0,0" + t),
            "gripper_open": self._best_effort(GRIPPER["D"], b"T,1,D,0" + t),
            "arm_up": self._best_effort(GRIPPER["E"], b"T,1,E,%d" % self.arm_up + t),
        }

    def _prepare_epoch(self, epoch: int) -> None:
        self.epoch = epoch
        rec = CycleRecord(epoch, -1, t_s=self.clock.monotonic() - self._t_run0, phase="prepare")
        has_gripper = self.robot.gripper is not None
        clean = self.speeds == (0, 0) and (not has_gripper or (self.fingers_closed is False and self.arm_is_up is True))
        for cmd in (("D", 0, 0), ("F", False), ("E", self.arm_up)) if has_gripper else (("D", 0, 0),):
            for _ in range(self.config.max_lost_cycles):
                ok, _ = self._try(rec, cmd)
                if ok:
                    break
            else:
                raise _RobotSilent(rec.failed)
        if not clean and self.config.settle_s > 0:
            self.clock.sleep(self.config.settle_s)
        pose = self.starts[epoch]
        suspend = getattr(self.keys, "suspend", None)
        if callable(suspend):
            suspend()
        try:
            placement = self.placer.place_epoch(pose, self.config.epochs)
        finally:
            resume = getattr(self.keys, "resume", None)
            if callable(resume):
                resume()
        if self.config.encoder_every:
            self._enc_last = None  # a baseline from the zeroed counters (else the first read gives one)
            self._enc_wait = self.config.encoder_every - 1  # read in the first cycle
            self._try(rec, ("Z",))
        self.judge.start_epoch(epoch)
        self.controller.reset()  # the Elman context starts at zero, as in the simulator's reset
        self.avoidance.append({name: 0.0 for name in AVOIDANCE_TERMS})
        self.judge_counts.append(Counter())
        self.truth_counts.append(Counter())
        self.holding_steps.append(0)
        self.busy_steps.append(0)
        if self.truth is not None:
            self.truth.skip()
        self.keys.poll()  # presses during the placement do not count
        self.proc = None
        self._pending = []
        self._last_proc = None
        self.per_epoch.append({"epoch": epoch, "start": pose.as_dict(), "placement": placement, "steps": 0})
        rec.note = placement
        self.log.write(rec)
        self.observer.epoch_started(epoch, pose, placement)

    def _finish_epoch(self) -> None:
        rec = CycleRecord(self.epoch, self.config.steps, t_s=self.clock.monotonic() - self._t_run0, phase="end")
        if self.speeds != (0, 0):
            self._try(rec, ("D", 0, 0))
        if self.uses_gripper:
            ok, barrier = self._try(rec, ("G",))
            rec.barrier = barrier
        else:
            ok, barrier = True, 0
        self._judged(rec, self.judge.end_epoch(self.step, barrier if ok else None))
        # what happens after the last step (a procedure cut short finishing its motion) counts for neither
        if self.truth is not None:
            self.truth.skip()
        self.log.write(rec)
        entry = self.per_epoch[-1]
        entry["judge"] = {k: self.judge_counts[-1][k] for k in EVENT_KINDS}
        entry["truth"] = {k: self.truth_counts[-1][k] for k in EVENT_KINDS} if self.truth is not None else None
        self.observer.epoch_ended(self.epoch, self)

    def _epoch(self, epoch: int) -> None:
        self._prepare_epoch(epoch)
        scheduled = self.clock.monotonic()
        for step in range(self.config.steps):
            self.step = step
            scheduled = self._cycle(scheduled)
            self.per_epoch[-1]["steps"] = step + 1
            if self._replace_pending and self.proc is None:
                notes: list[str] = []
                self._replace_target_by_person(notes)
                if notes and self.last_record is not None:
                    self.log.write(
                        CycleRecord(
                            epoch,
                            step,
                            t_s=self.clock.monotonic() - self._t_run0,
                            phase="placement",
                            note="; ".join(notes),
                        )
                    )
                scheduled = self.clock.monotonic()
        self._finish_epoch()

    # -- the whole run -------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Run every epoch; returns the summary (also written beside the log). Never raises a driver error.

        ``KeyboardInterrupt`` ends the run as ``"interrupted"`` (the summary says so); the caller decides the
        exit code from ``summary["status"]``.
        """
        self._t_run0 = self.clock.monotonic()
        self._t0_unix = time.time()
        self._started = _dt.datetime.now().isoformat(timespec="seconds")
        self.status, self.message = "running", ""
        try:
            for epoch in range(self.config.epochs):
                self._epoch(epoch)
                self.log.write_summary(self.summary())
            self.status, self.message = "completed", f"{self.config.epochs} epochs x {self.config.steps} steps"
        except KeyboardInterrupt:
            self.status, self.message = "interrupted", "Ctrl-C: run stopped by the user"
        except _RobotSilent as exc:
            self.status = "robot stopped answering"
            self.message = (
                f"{self.config.max_lost_cycles} consecutive cycles failed at epoch {self.epoch + 1} "
                f"step {self.step + 1}: {exc}"
            )
        except (ConnectionLostError, PortError) as exc:
            self.status, self.message = "connection lost", " ".join(str(exc).split())
        except KheperaError as exc:
            self.status, self.message = "robot error", " ".join(str(exc).split())
        except HarnessError as exc:
            self.status, self.message = "error", str(exc)
        except Exception as exc:  # noqa: BLE001 - anything else still ends with the robot made safe and a summary
            self.status = "error"
            self.message = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        finally:
            try:
                self.safety = self._safe_gripper()
            except KeyboardInterrupt:  # a second Ctrl-C: the driver's close still sends D,0,0
                self.safety = {"motors_stopped": False, "gripper_open": False, "arm_up": False}
            self.keys.close()
            summary = self.summary()
            self.log.write_summary(summary)
            self.log.close()
        return summary

    def _fitness(self, counts: list[Counter[str]]) -> Optional[dict[str, Any]]:
        """The GA's fitness of the epochs run so far (the per-step terms a judge cannot know are 0)."""
        n = sum(1 for e in self.per_epoch if "judge" in e)
        if n == 0:
            return None
        result = observed_result(
            counts[:n],
            self.holding_steps[:n],
            self.busy_steps[:n],
            self.config.steps,
            self.config.seed,
            avoidance=self.avoidance[:n],
        )
        fit = score_result(result, self.genome.provenance)
        if counts is self.truth_counts and fitness_kind_of(self.genome.provenance) == "paper":
            fit["note"] += "; holding steps from the barrier, as for the judge"
        return fit

    def totals(self, which: str = "judge") -> dict[str, int]:
        """Event counts summed over the epochs (``"judge"`` or ``"truth"``)."""
        counts = self.judge_counts if which == "judge" else self.truth_counts
        total: Counter[str] = Counter()
        for c in counts:
            total.update(c)
        return {k: int(total[k]) for k in EVENT_KINDS}

    def summary(self) -> dict[str, Any]:
        """The run summary (what the JSON file beside the log holds)."""
        judge_totals = self.totals("judge")
        truth_totals = self.totals("truth") if self.truth is not None else None
        epochs_done = sum(1 for e in self.per_epoch if "judge" in e)
        fit_judge = self._fitness(self.judge_counts)
        fit_truth = self._fitness(self.truth_counts) if truth_totals is not None else None
        return {
            "format": SUMMARY_FORMAT,
            "format_version": 1,
            "status": self.status,
            "message": self.message,
            "started": self._started,
            "t0_unix": self._t0_unix,
            "ended": _dt.datetime.now().isoformat(timespec="seconds"),
            **self.context,
            "genome": {
                "path": self.genome.path,
                "weights": self.genome.weights.tolist(),
                "architecture": self.genome.architecture.to_dict(),
                "threshold": self.controller.threshold,
                "run_manifest": str(self.genome.run_manifest) if self.genome.run_manifest else None,
                "provenance": self.genome.provenance,
            },
            "tables": self.tables.source if self.tables is not None else None,
            "motor_states": (
                "genome"
                if self.tables is None
                else "tables"
                if not (self.genome.speeds_left and self.genome.speeds_right)
                else "tables, the genome's"
            ),
            "start_poses_tables": self.start_poses_tables,
            "world": self.world.name,
            "config": self.config.as_dict(),
            "judge": self.judge.name,
            "ground_truth": "mock supervisor" if self.truth is not None else None,
            "placement": getattr(self.placer, "kind", "none"),
            "procedure_steps": {
                "pickup": [s.phase for s in self._pickup_plan],
                "release": [s.phase for s in self._release_plan],
                "backoff_speed": self.backoff_speed,
                "backoff": self.config.backoff,
                "backoff_completed_mm": {  # what position mode added to the speed step's back-off
                    "count": len(self.backoff_completions),
                    "median": _pct(self.backoff_completions, 50),
                    "p95": _pct(self.backoff_completions, 95),
                },
            },
            "uses_gripper": self.uses_gripper,
            "uses_target": self.uses_target,
            "epochs_done": epochs_done,
            "avoidance_terms": [dict(a) for a in self.avoidance[:epochs_done]],
            "steps_done": self.steps_done,
            "per_epoch": self.per_epoch,
            "judge_events": judge_totals,
            "truth_events": truth_totals,
            "accuracy": judge_accuracy(self.procedures, judge_totals, truth_totals)
            if truth_totals is not None
            else None,
            "agreement": judge_agreement(self.judge_log, self.truth_log, self.procedures)
            if truth_totals is not None
            else None,
            "encoders": {
                "every": self.config.encoder_every,
                "deadline": self.config.encoder_deadline,
                "reads": self.encoder_reads,
                "deferred": self.encoder_deferred,
                "contact_source": self.rules.contact_source,
            },
            "link_delay": delay_stats(self.link_delay_s, self.sensing_delay_s),
            "fitness": {"judge": fit_judge, "truth": fit_truth},
            "timing": timing_stats(
                self.cycle_s, self.work_s, self.serial_s, self.jitter_s, self.config.period_s, self.overruns
            ),
            "lost_cycles": self.lost_cycles,
            "failed_commands": self.failed_commands,
            "unattributed_keys": getattr(self.judge, "unattributed_keys", 0),
            "link": self.robot.stats.as_dict(),
            "safety": self.safety,
            "procedures": [p.as_dict() for p in self.procedures],
            "log": str(self.log.path),
        }


def _int32(v: int) -> int:
    """A difference of two 32-bit position counters (they wrap)."""
    return (int(v) + 2**31) % 2**32 - 2**31


def run_download(
    robot: Any,
    genome: HarnessGenome,
    tables: Optional[SimTables],
    world: World,
    config: DownloadConfig,
    log: CycleLog,
    **kwargs: Any,
) -> dict[str, Any]:
    """Run ``genome`` on ``robot`` (see :class:`DownloadRun` for the arguments); returns the summary."""
    return DownloadRun(robot, genome, tables, world, config, log, **kwargs).run()
