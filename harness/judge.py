"""Scoring a run on the robot: what the robot's sensors (or a person) can tell, and the mock's ground truth.

On a real robot nobody knows the true pose, so the judge works from what the robot reports and what a
person sees. Two judges, with the simulator's event vocabulary:

* :class:`SensorJudge` (``--judge sensors``):

  - *held*: the optical barrier at or above ``barrier_threshold`` (the network's fifth input too);
  - ``pickup_attempt``: each pick-up procedure the harness starts;
  - ``pickup_success`` / ``pickup_nothing``: the barrier read in the first cycle after the procedure;
  - ``wall_grasp``: a pick-up whose arm came down on a wall: the arm's position (``T,1,H,1``, read as the
    fingers start to close, :meth:`SensorJudge.on_arm`) at or above the floor side of ``arm_rest`` means it
    reached the floor, short of it (a smaller reading) that the fingers rest on a wall top. Without an arm
    reading, a pick-up that got nothing, started with a wall ahead: at least ``wall_ahead_count`` of the six
    front sensors s0..s5 at or above ``wall_ahead`` (a wall is wide; the small target lights one or two);
  - ``release_outside`` / ``release_inside`` (``release_rule="after"``, the default): a cylinder released
    inside stands at the gripper's head, 32.5 mm ahead of the body, where the front sensors see it; one
    released over a wall is gone. So a release is inside when the rule at the trigger (below) says inside
    and the first reading after the release procedure shows the cylinder: the front sensors' sum ``s2 + s3``
    up on the trigger's by ``release_seen`` or more; else outside. Both are needed: a robot still creeping
    into a wall when the stop arrives reads the wall brighter after, and a release at a steep wall looks
    like one in the open at the trigger. An epoch that ends before that reading takes the rule at the trigger
    alone (``release_rule="trigger"``): the head is past a wall when the arm, lowered to release,
    rests on the wall (the arm's position as the fingers open, as above) and at the release trigger the
    body touched the wall (the last encoder reading stalled, or a contact under way), or both front sensors
    (``min(s2, s3)``) were at or above ``release_front`` (a wall ahead), or one of them at or above
    ``release_oblique`` (a wall close at a slant: the other front sensor looks along it). Without an arm
    reading, the sensors alone: ``min(s2, s3) >= release_front``;
  - ``wall_contact`` (``contact_source="encoders"``, the default): what a real robot shows at a wall, its
    wheels stalled. Each encoder reading (``H``, :meth:`SensorJudge.on_encoders`) is compared with the motion
    the harness commanded since the previous one: when the wheels' common (forward or backward) motion was
    commanded at ``contact_speed`` or more (mean speed units over the interval) and the counters made less
    than ``contact_progress`` of it, the wheels stalled (:meth:`JudgeRules.wheel_motion`); an episode starts
    after ``contact_readings`` consecutive stalled readings and ends at a reading where the wheels moved as
    commanded (readings with no motion commanded change nothing). With
    ``contact_source="ir"`` the old estimate: an episode starts when a sensor of ``contact_sensors`` reaches
    ``contact_on`` and ends when all are below ``contact_off`` (bright sensors; it counts driving close to a
    wall as contacts, see docs/harness.md);
  - ``target_displaced``: not observable; never judged.

* :class:`OperatorJudge` (``--judge operator``): the same, except that a release is outside only when a
  person presses a key between the moment the fingers open and ``operator_window_steps`` cycles after the
  release procedure ends. The key source is injectable (:class:`KeySource`).

On a mock robot, :class:`TruthRecorder` reads the supervisor's event log beside the judge, and
:func:`judge_accuracy` compares the two per procedure and per event kind; :func:`judge_agreement` matches
every event of the judge with the truth's, kind by kind (:class:`EventRecord`).
"""

from __future__ import annotations

import os
import select
import sys
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Iterable, Mapping, Optional, Protocol, Sequence

from harness.errors import HarnessError

# The event vocabulary (docs/architecture.md): the simulator's, so judge, truth and simulation count the same kinds
from simulator.events import (
    EVENT_KINDS,
    PICKUP_ATTEMPT,
    PICKUP_NOTHING,
    PICKUP_SUCCESS,
    RELEASE_INSIDE,
    RELEASE_OUTSIDE,
    TARGET_DISPLACED,
    WALL_CONTACT,
    WALL_GRASP,
)

__all__ = [
    "EVENT_KINDS",
    "JUDGED_KINDS",
    "PICKUP_ATTEMPT",
    "PICKUP_SUCCESS",
    "PICKUP_NOTHING",
    "WALL_GRASP",
    "RELEASE_OUTSIDE",
    "RELEASE_INSIDE",
    "WALL_CONTACT",
    "TARGET_DISPLACED",
    "JudgeRules",
    "JudgedEvent",
    "SensorJudge",
    "OperatorJudge",
    "KeySource",
    "ScriptedKeys",
    "TerminalKeys",
    "NoKeys",
    "TruthRecorder",
    "ProcedureRecord",
    "EventRecord",
    "CONTACT_SOURCES",
    "CONTACT_WINDOW_STEPS",
    "judge_accuracy",
    "judge_agreement",
    "make_judge",
]

#: What a judge on a real robot can count (``target_displaced`` cannot be seen from the robot).
JUDGED_KINDS: tuple[str, ...] = EVENT_KINDS[:-1]
#: Where the sensor judge takes wall contacts from.
CONTACT_SOURCES: tuple[str, ...] = ("encoders", "ir")
RELEASE_RULES: tuple[str, ...] = ("after", "trigger")


@dataclass(frozen=True)
class JudgeRules:
    """The judges' thresholds (raw readings: IR 0..1023, barrier as ``T,1,G`` reports it).

    The defaults were chosen on the mock robot (docs/harness.md, "Judge rules"); a real robot's sensors
    differ, so check them against a few runs watched by a person.
    """

    barrier_threshold: int = 100
    release_front: int = 40  #: the head is 32.5 mm beyond the body: any wall in view (docs/harness.md)
    release_oblique: int = 650  #: with the arm on a wall: one front sensor this bright is a wall close at a slant
    release_rule: str = "after"  #: "after": the reading after the release against the trigger's; "trigger": at it
    release_seen: int = 200  #: s2 + s3 up by this much after the release: the cylinder stands in front
    wall_ahead: int = 200
    wall_ahead_count: int = 3
    contact_on: int = 1000
    contact_off: int = 700
    contact_sensors: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6, 7)
    operator_window_steps: int = 20
    contact_source: str = "encoders"  #: "encoders" (stalled wheels) or "ir" (bright sensors)
    contact_speed: float = 2.0  #: the wheels' common motion commanded at least this (mean speed units) ...
    contact_progress: float = 0.7  #: ... stalls when the counters made less than this share of it
    contact_readings: int = 1  #: consecutive stalled readings that start a contact
    contact_min_s: float = 0.05  #: a reading less than this after the previous one is not judged (wheel response)
    arm_rest: int = 218  #: an arm reading (T,1,H,1) below this as the fingers move: the arm rests on a wall
    read_arm: bool = True  #: read the arm's position in the procedures (False: wall grasps and releases by the IR)

    def __post_init__(self) -> None:
        for name in (
            "barrier_threshold",
            "release_front",
            "release_oblique",
            "wall_ahead",
            "contact_on",
            "contact_off",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 1023:
                raise HarnessError(f"JudgeRules.{name} must be an integer reading 0..1023, got {v!r}")
        if self.contact_off > self.contact_on:
            raise HarnessError(
                f"JudgeRules.contact_off ({self.contact_off}) must not exceed contact_on ({self.contact_on})"
            )
        if not self.contact_sensors or any(isinstance(s, bool) or s not in range(8) for s in self.contact_sensors):
            raise HarnessError(f"JudgeRules.contact_sensors must be sensor indices 0..7, got {self.contact_sensors!r}")
        c = self.wall_ahead_count
        if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 6:
            raise HarnessError(f"JudgeRules.wall_ahead_count must be an integer 1..6, got {c!r}")
        w = self.operator_window_steps
        if isinstance(w, bool) or not isinstance(w, int) or w < 0:
            raise HarnessError(f"JudgeRules.operator_window_steps must be an integer >= 0, got {w!r}")
        if self.contact_source not in CONTACT_SOURCES:
            raise HarnessError(
                f"JudgeRules.contact_source must be one of {', '.join(CONTACT_SOURCES)}, got {self.contact_source!r}"
            )
        v = self.contact_speed
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 127:
            raise HarnessError(f"JudgeRules.contact_speed must be a speed 0 < v <= 127 (units), got {v!r}")
        f = self.contact_progress
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0 < f < 1:
            raise HarnessError(f"JudgeRules.contact_progress must be a share 0 < f < 1, got {f!r}")
        n = self.contact_readings
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise HarnessError(f"JudgeRules.contact_readings must be an integer >= 1, got {n!r}")
        m = self.contact_min_s
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0 <= m < 10:
            raise HarnessError(f"JudgeRules.contact_min_s must be robot seconds 0..10, got {m!r}")
        if self.release_rule not in RELEASE_RULES:
            raise HarnessError(
                f"JudgeRules.release_rule must be one of {', '.join(RELEASE_RULES)}, got {self.release_rule!r}"
            )
        v = self.release_seen
        if isinstance(v, bool) or not isinstance(v, int) or not 0 < v <= 2046:
            raise HarnessError(f"JudgeRules.release_seen must be a rise of s2 + s3 in 1..2046, got {v!r}")
        a = self.arm_rest
        if isinstance(a, bool) or not isinstance(a, int) or not 0 <= a <= 255:
            raise HarnessError(f"JudgeRules.arm_rest must be an arm position 0..255, got {a!r}")
        if not isinstance(self.read_arm, bool):
            raise HarnessError(f"JudgeRules.read_arm must be true or false, got {self.read_arm!r}")

    def as_dict(self) -> dict[str, Any]:
        """For the run summary."""
        d = asdict(self)
        d["contact_sensors"] = list(self.contact_sensors)
        return d

    def held(self, barrier: int) -> bool:
        """The barrier says the gripper holds an object."""
        return barrier >= self.barrier_threshold

    def wall_ahead_of(self, ir: Sequence[int]) -> bool:
        """A wide object (a wall) ahead: ``wall_ahead_count`` of s0..s5 at or above ``wall_ahead``."""
        return sum(1 for v in ir[:6] if v >= self.wall_ahead) >= self.wall_ahead_count

    def at_wall_for_release(self, ir: Sequence[int]) -> bool:
        """The body nearly touches the wall ahead, so the gripper head is past it."""
        return min(ir[2], ir[3]) >= self.release_front

    def arm_rested(self, arm: int) -> bool:
        """The arm, sent down, stopped short of the floor (the fingers rest on a wall); larger = lower."""
        return arm < self.arm_rest

    def wheel_motion(self, commanded: Sequence[float], counted: Sequence[float], span_s: float) -> Optional[bool]:
        """One encoder reading: True if the wheels stalled, False if they moved as commanded, None if the
        robot was not commanded to go anywhere.

        The measure is the wheels' common motion, the mean of the two, which moves the body forward or back: a
        wall stops the body's translation but not its turn (a robot pinned at a wall still turns, one wheel
        even counting the other way), so it is what a contact shows in. ``commanded``: each wheel's commanded
        motion since the previous reading (pulses, signed); ``counted``: what its counter made; ``span_s``: the
        interval (robot seconds; a speed unit is a pulse per 10 ms). Commanded at a mean ``contact_speed`` or
        more, the wheels stall when their common progress is below ``contact_progress`` of it. A reading less
        than ``contact_min_s`` after the previous one is not judged: over a few 10 ms ticks the wheels are still
        taking up a new speed (the first cycle of an epoch reads the counters right after its first ``D``).
        """
        if span_s <= 0 or span_s < self.contact_min_s:
            return None
        want = 0.5 * (float(commanded[0]) + float(commanded[1]))
        made = 0.5 * (float(counted[0]) + float(counted[1]))
        if abs(want) / (span_s / 0.01) < self.contact_speed:
            return None
        return made * (1.0 if want > 0 else -1.0) < self.contact_progress * abs(want)


@dataclass(frozen=True)
class JudgedEvent:
    """An event the judge counted, and the procedure it belongs to (None: outside any procedure)."""

    kind: str
    procedure: Optional[int] = None


class SensorJudge:
    """``--judge sensors``: events from the barrier and the IR sensors only (see the module docstring)."""

    name = "sensors"

    def __init__(self, rules: Optional[JudgeRules] = None) -> None:
        self.rules = rules if rules is not None else JudgeRules()
        self._in_contact = False
        self._stalled = 0  # consecutive encoder readings with a stalled wheel
        self._pending_pickup: Optional[int] = None
        self._pickup_wall: dict[int, bool] = {}
        self._release_outcome: dict[int, str] = {}
        self._release_touch: dict[int, bool] = {}
        self._release_front: dict[int, tuple[int, int]] = {}
        self._arm: dict[int, int] = {}
        self._pending_release: Optional[tuple[int, str, int]] = None  # (procedure, trigger rule's outcome, s2 + s3)

    # -- epochs ---------------------------------------------------------------------------------------
    def start_epoch(self, epoch: int) -> None:
        """A new epoch: contact state and pending outcomes cleared."""
        self._in_contact = False
        self._stalled = 0
        self._pending_pickup = None
        self._pickup_wall.clear()
        self._release_outcome.clear()
        self._release_touch.clear()
        self._release_front.clear()
        self._arm.clear()
        self._pending_release = None

    def end_epoch(self, step: int, barrier: Optional[int]) -> list[JudgedEvent]:
        """Settle what is still pending at the end of an epoch (``barrier``: one last reading, or None); a release
        not yet read after takes the rule at its trigger."""
        out: list[JudgedEvent] = []
        if self._pending_pickup is not None and barrier is not None:
            out += self._pickup_outcome(barrier)
        self._pending_pickup = None
        if self._pending_release is not None:
            proc, fallback, _ = self._pending_release
            out.append(JudgedEvent(fallback, proc))
        self._pending_release = None
        return out

    # -- every cycle ----------------------------------------------------------------------------------
    def on_reading(self, step: int, ir: Optional[Sequence[int]], barrier: Optional[int]) -> list[JudgedEvent]:
        """A cycle's readings (``ir`` None in procedure cycles, ``barrier`` None if it failed)."""
        out: list[JudgedEvent] = []
        if self._pending_pickup is not None and barrier is not None:
            out += self._pickup_outcome(barrier)
        if self._pending_release is not None and ir is not None:
            proc, at_trigger, before = self._pending_release
            self._pending_release = None
            seen = int(ir[2]) + int(ir[3]) - before >= self.rules.release_seen
            inside = at_trigger == RELEASE_INSIDE and seen
            out.append(JudgedEvent(RELEASE_INSIDE if inside else RELEASE_OUTSIDE, proc))
        if ir is not None and self.rules.contact_source == "ir":
            r = self.rules
            lit = max(ir[s] for s in r.contact_sensors)
            if not self._in_contact and lit >= r.contact_on:
                self._in_contact = True
                out.append(JudgedEvent(WALL_CONTACT))
            elif self._in_contact and lit < r.contact_off:
                self._in_contact = False
        return out

    def on_encoders(
        self, step: int, commanded: Sequence[float], counted: Sequence[float], span_s: float
    ) -> list[JudgedEvent]:
        """An encoder reading: the wheels' commanded motion and counted progress since the previous one (pulses),
        over ``span_s`` robot seconds (see :meth:`JudgeRules.wheel_motion`). Judges wall contacts when
        ``contact_source`` is ``"encoders"``."""
        r = self.rules
        if r.contact_source != "encoders":
            return []
        motion = r.wheel_motion(commanded, counted, span_s)
        if motion is None:
            return []
        if not motion:
            self._stalled = 0
            self._in_contact = False
            return []
        self._stalled += 1
        if not self._in_contact and self._stalled >= r.contact_readings:
            self._in_contact = True
            return [JudgedEvent(WALL_CONTACT)]
        return []

    def on_keys(self, step: int, presses: int) -> list[JudgedEvent]:
        """Key presses since the last cycle (ignored by the sensor judge)."""
        return []

    def on_arm(self, proc: int, step: int, arm: int) -> list[JudgedEvent]:
        """The arm's position (``T,1,H,1``) as the fingers start to close (pick-up) or open (release): a
        pick-up's arm resting on a wall is a wall grasp, counted at once."""
        self._arm[proc] = int(arm)
        if proc in self._pickup_wall and self.rules.arm_rested(arm):
            return [JudgedEvent(WALL_GRASP, proc)]
        return []

    # -- procedures -----------------------------------------------------------------------------------
    def on_pickup_start(self, proc: int, step: int, ir: Sequence[int]) -> list[JudgedEvent]:
        """A pick-up procedure starts (the trigger cycle's IR)."""
        self._pickup_wall[proc] = self.rules.wall_ahead_of(ir)
        return [JudgedEvent(PICKUP_ATTEMPT, proc)]

    def on_pickup_end(self, proc: int, step: int) -> list[JudgedEvent]:
        """The procedure's last step ran; the outcome is read from the next barrier reading."""
        self._pending_pickup = proc
        return []

    def _pickup_outcome(self, barrier: int) -> list[JudgedEvent]:
        proc = self._pending_pickup
        self._pending_pickup = None
        if self.rules.held(barrier):
            return [JudgedEvent(PICKUP_SUCCESS, proc)]
        out = [JudgedEvent(PICKUP_NOTHING, proc)]
        if proc is not None and proc not in self._arm and self._pickup_wall.get(proc):
            out.insert(0, JudgedEvent(WALL_GRASP, proc))  # no arm reading: the sensors' estimate
        return out

    def on_release_start(self, proc: int, step: int, ir: Sequence[int]) -> list[JudgedEvent]:
        """A release procedure starts: the trigger cycle's IR, and whether the body touches a wall (the wheels)."""
        self._release_outcome[proc] = RELEASE_OUTSIDE if self.rules.at_wall_for_release(ir) else RELEASE_INSIDE
        self._release_touch[proc] = self._in_contact or self._stalled > 0
        self._release_front[proc] = (int(ir[2]), int(ir[3]))
        return []

    def on_release_drop(self, proc: int, step: int) -> list[JudgedEvent]:
        """The fingers open: the object drops (outside or inside, see the module docstring)."""
        by_ir = self._release_outcome.pop(proc, RELEASE_INSIDE)
        touch = self._release_touch.pop(proc, False)
        arm = self._arm.get(proc)
        if arm is None:
            outcome = by_ir
        else:
            oblique = max(self._release_front.get(proc, (0, 0))) >= self.rules.release_oblique
            outside = self.rules.arm_rested(arm) and (touch or oblique or by_ir == RELEASE_OUTSIDE)
            outcome = RELEASE_OUTSIDE if outside else RELEASE_INSIDE
        front = self._release_front.pop(proc, (0, 0))
        if self.rules.release_rule == "after":  # settled by the next reading of the sensors (after the procedure)
            self._pending_release = (proc, outcome, front[0] + front[1])
            return []
        return [JudgedEvent(outcome, proc)]

    def on_release_end(self, proc: int, step: int) -> list[JudgedEvent]:
        """The release procedure's last step ran."""
        return []


class OperatorJudge(SensorJudge):
    """``--judge operator``: a key press marks a release outside; the rest as :class:`SensorJudge`."""

    name = "operator"

    def __init__(self, rules: Optional[JudgeRules] = None) -> None:
        super().__init__(rules)
        self._open: Optional[tuple[int, Optional[int]]] = None  # (procedure, last step of its window)
        self.unattributed_keys = 0

    def start_epoch(self, epoch: int) -> None:
        super().start_epoch(epoch)
        self._open = None

    def end_epoch(self, step: int, barrier: Optional[int]) -> list[JudgedEvent]:
        out = super().end_epoch(step, barrier)
        return out + self._close_window()

    def on_release_start(self, proc: int, step: int, ir: Sequence[int]) -> list[JudgedEvent]:
        return []

    def on_release_drop(self, proc: int, step: int) -> list[JudgedEvent]:
        out = self._close_window()
        self._open = (proc, None)
        return out

    def on_release_end(self, proc: int, step: int) -> list[JudgedEvent]:
        if self._open is not None and self._open[0] == proc:
            self._open = (proc, step + self.rules.operator_window_steps)
        return []

    def on_reading(self, step: int, ir: Optional[Sequence[int]], barrier: Optional[int]) -> list[JudgedEvent]:
        out = super().on_reading(step, ir, barrier)
        if self._open is not None and self._open[1] is not None and step > self._open[1]:
            out += self._close_window()
        return out

    def on_keys(self, step: int, presses: int) -> list[JudgedEvent]:
        if presses <= 0:
            return []
        if self._open is None:
            self.unattributed_keys += presses
            return []
        proc = self._open[0]
        self._open = None
        self.unattributed_keys += presses - 1
        return [JudgedEvent(RELEASE_OUTSIDE, proc)]

    def _close_window(self) -> list[JudgedEvent]:
        if self._open is None:
            return []
        proc = self._open[0]
        self._open = None
        return [JudgedEvent(RELEASE_INSIDE, proc)]


def make_judge(name: str, rules: Optional[JudgeRules] = None) -> SensorJudge:
    """``"sensors"`` or ``"operator"``."""
    if name == "sensors":
        return SensorJudge(rules)
    if name == "operator":
        return OperatorJudge(rules)
    raise HarnessError(f"--judge must be 'sensors' or 'operator', got {name!r}")


# ------------------------------------------------------------------------------------------ key sources


class KeySource(Protocol):
    """Where the operator's key presses come from."""

    def poll(self) -> int:
        """Key presses since the last call (never blocks)."""
        ...

    def close(self) -> None:
        """Stop listening (restore the terminal)."""
        ...


class NoKeys:
    """No operator (the sensor judge)."""

    def poll(self) -> int:
        return 0

    def close(self) -> None:
        pass


class ScriptedKeys:
    """Key presses from a function of the poll count (tests, replays): ``fn(i) -> presses``."""

    def __init__(self, fn: Callable[[int], int]) -> None:
        self.fn = fn
        self.calls = 0

    def poll(self) -> int:
        n = int(self.fn(self.calls))
        self.calls += 1
        return max(0, n)

    def close(self) -> None:
        pass


class TerminalKeys:
    """Key presses on the controlling terminal (stdin in cbreak mode, read without blocking).

    Raises :class:`HarnessError` when stdin is not a terminal (``--judge operator`` needs one).
    """

    def __init__(self, stream: Any = None) -> None:
        self.stream = stream if stream is not None else sys.stdin
        try:
            self.fd = self.stream.fileno()
        except (AttributeError, OSError, ValueError):
            raise HarnessError("--judge operator needs a terminal on stdin to read key presses") from None
        if not os.isatty(self.fd):
            raise HarnessError("--judge operator needs a terminal on stdin to read key presses")
        import termios
        import tty

        self._termios = termios
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)

    def poll(self) -> int:
        n = 0
        while select.select([self.fd], [], [], 0)[0]:
            data = os.read(self.fd, 64)
            if not data:
                break
            n += len(data)
        return n

    def suspend(self) -> None:
        """Give the terminal back (for a prompt that waits for Enter)."""
        self._termios.tcsetattr(self.fd, self._termios.TCSADRAIN, self._saved)

    def resume(self) -> None:
        """Take it again after a prompt."""
        import tty

        self.poll()
        tty.setcbreak(self.fd)

    def close(self) -> None:
        try:
            self._termios.tcsetattr(self.fd, self._termios.TCSADRAIN, self._saved)
        except Exception:  # noqa: BLE001 - restoring a terminal must never raise over the run's result
            pass


# ------------------------------------------------------------------------------------------ ground truth


class TruthRecorder:
    """The mock supervisor's event log, read incrementally (``poll``) beside the judge."""

    def __init__(self, supervisor: Any) -> None:
        self.supervisor = supervisor
        self.index = len(supervisor.events(0))

    def skip(self) -> None:
        """Forget events so far (the harness's own housekeeping between epochs)."""
        self.index += len(self.supervisor.events(self.index))

    def poll(self) -> list[dict]:
        """Events since the last poll (each a dict with ``t``, ``kind``, pose...)."""
        new = self.supervisor.events(self.index)
        self.index += len(new)
        return [e for e in new if e.get("kind") in EVENT_KINDS]

    def object_state(self) -> dict:
        return self.supervisor.object_state()

    def pose(self) -> dict:
        return self.supervisor.pose()


# ------------------------------------------------------------------------------------------ accuracy


@dataclass
class ProcedureRecord:
    """One pick-up or release on the robot, with the judge's and (mock) the truth's outcome."""

    id: int
    kind: str  # "pickup" or "release"
    epoch: int
    start_step: int
    end_step: Optional[int] = None
    judged: Optional[str] = None
    judged_wall_grasp: bool = False
    truth: list[str] = field(default_factory=list)
    arm: Optional[int] = None  #: the arm's position (T,1,H,1) as the fingers started to move

    def truth_outcome(self) -> Optional[str]:
        """The truth's outcome event of this procedure (None: the mock saw none)."""
        wanted = (PICKUP_SUCCESS, PICKUP_NOTHING) if self.kind == "pickup" else (RELEASE_OUTSIDE, RELEASE_INSIDE)
        for kind in self.truth:
            if kind in wanted:
                return kind
        return None

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["truth_outcome"] = self.truth_outcome()
        return d


def _share(correct: int, total: int) -> Optional[float]:
    return round(correct / total, 4) if total else None


def judge_accuracy(
    procedures: Iterable[ProcedureRecord], judge_counts: Mapping[str, int], truth_counts: Mapping[str, int]
) -> dict[str, Any]:
    """How well the judge matched the mock's ground truth.

    Per procedure (matched by the harness; procedures cut by the end of an epoch left out): the pick-up
    outcome (success / nothing), the wall grasp flag and the release outcome (outside / inside); per event
    kind: the judge's and the truth's counts.
    """
    done = [p for p in procedures if p.end_step is not None]  # a procedure cut by the epoch's end is not judged
    pick = [p for p in done if p.kind == "pickup"]
    rel = [p for p in done if p.kind == "release"]
    pick_ok = sum(1 for p in pick if p.judged is not None and p.judged == p.truth_outcome())
    wall_ok = sum(1 for p in pick if p.judged_wall_grasp == (WALL_GRASP in p.truth))
    rel_ok = sum(1 for p in rel if p.judged is not None and p.judged == p.truth_outcome())
    confusion: Counter[str] = Counter(f"{p.judged}->{p.truth_outcome()}" for p in rel)
    counts = {k: {"judge": int(judge_counts.get(k, 0)), "truth": int(truth_counts.get(k, 0))} for k in EVENT_KINDS}
    return {
        "pickup_outcome": {"correct": pick_ok, "total": len(pick), "share": _share(pick_ok, len(pick))},
        "wall_grasp": {"correct": wall_ok, "total": len(pick), "share": _share(wall_ok, len(pick))},
        "release_outcome": {
            "correct": rel_ok,
            "total": len(rel),
            "share": _share(rel_ok, len(rel)),
            "judged->truth": dict(sorted(confusion.items())),
        },
        "counts": counts,
        "note": "target_displaced is not observable from the robot; the judge never counts it",
    }


# ------------------------------------------------------------------------------------------ agreement

#: A judged wall contact agrees with the truth's when it starts within this many cycles of it (either side): the
#: judge needs ``contact_readings`` readings to call a stall, the truth sees the first tick of a contact.
CONTACT_WINDOW_STEPS = 10

_PROCEDURE_KINDS = (PICKUP_ATTEMPT, PICKUP_SUCCESS, PICKUP_NOTHING, WALL_GRASP, RELEASE_OUTSIDE, RELEASE_INSIDE)


@dataclass(frozen=True)
class EventRecord:
    """One event as the judge or the truth counted it: its kind, epoch, cycle and procedure (None: outside any)."""

    kind: str
    epoch: int
    step: int
    procedure: Optional[int] = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def judge_agreement(
    judge_events: Iterable[EventRecord],
    truth_events: Iterable[EventRecord],
    procedures: Iterable[ProcedureRecord],
    *,
    window_steps: int = CONTACT_WINDOW_STEPS,
    kinds: Sequence[str] = JUDGED_KINDS,
) -> dict[str, dict[str, Any]]:
    """The judge's events against the truth's, kind by kind: which events both counted.

    Pick-up and release events (attempts, successes, failures, wall grasps, releases outside and inside) agree
    when both sides count that kind for the same procedure; a procedure cut by the end of an epoch is left
    out on both sides (its outcome would come after the last step). Wall contacts agree when the judge's
    episode starts within ``window_steps`` cycles of the truth's, in the same epoch (each matched once, in
    order). Per kind: ``judge``, ``truth``, ``matched`` and ``agreement`` = matched / (judge + truth - matched),
    the share of the events either side counted that the other counted too (1.0: the same events; None: neither
    counted any).
    """
    procs = {p.id: p for p in procedures}
    cut = {pid for pid, p in procs.items() if p.end_step is None}
    window = int(window_steps)
    judged = [e for e in judge_events if e.procedure not in cut or e.procedure is None]
    truth = [e for e in truth_events if e.procedure not in cut or e.procedure is None]
    out: dict[str, dict[str, Any]] = {}
    for kind in kinds:
        js = [e for e in judged if e.kind == kind]
        ts = [e for e in truth if e.kind == kind]
        if kind in _PROCEDURE_KINDS:
            jc = Counter(e.procedure for e in js if e.procedure is not None)
            tc = Counter(e.procedure for e in ts if e.procedure is not None)
            matched = sum(min(n, tc[p]) for p, n in jc.items())
        else:
            matched = 0
            free = sorted(js, key=lambda e: (e.epoch, e.step))
            for t in sorted(ts, key=lambda e: (e.epoch, e.step)):
                hit = next(
                    (j for j in free if j.epoch == t.epoch and abs(j.step - t.step) <= window),
                    None,
                )
                if hit is not None:
                    free.remove(hit)
                    matched += 1
        union = len(js) + len(ts) - matched
        out[kind] = {
            "judge": len(js),
            "truth": len(ts),
            "matched": matched,
            "agreement": round(matched / union, 4) if union else None,
        }
    return out
