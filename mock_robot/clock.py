"""Clocks for the mock robot, following the clock contract of docs/architecture.md.

A clock has ``monotonic() -> float`` (robot seconds, never going back) and ``sleep(seconds)``.

- :class:`VirtualClock` is the in-process mock's clock: ``sleep`` advances robot time at once, and
  whoever owns the clock (the ``mock://`` port) is told through its *advance hook*, so the robot's
  physics and pending replies move forward with it. Nothing ever really sleeps.
- :class:`ScaledClock` is the pty server's clock: robot time = ``time_scale`` x real elapsed time.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable, Optional

from mock_robot import MockRobotError

AdvanceHook = Callable[[float], None]


class ClockError(MockRobotError, ValueError):
    """A clock was asked for something impossible (negative or non-finite sleep, time going back)."""


def _check_duration(seconds: float) -> float:
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        raise ClockError(f"sleep duration must be a number of seconds, got {seconds!r}") from None
    if not math.isfinite(value) or value < 0:
        raise ClockError(f"sleep duration must be finite and >= 0, got {seconds!r}")
    return value


class VirtualClock:
    """Robot time that only moves when someone sleeps or waits on it.

    ``advance_hook(t)`` is called with the new time whenever the clock moves forward; the hook is
    responsible for running everything due up to ``t`` (physics, replies) and must then call
    :meth:`set_time`. Without a hook the clock simply moves.
    """

    def __init__(
        self,
        start: float = 0.0,
        advance_hook: Optional[AdvanceHook] = None,
        lock: Optional[threading.RLock] = None,
    ) -> None:
        self._now = float(start)
        self._hook = advance_hook
        # The owner's lock (the mock port's), so the clock and the port never lock in two orders.
        self._lock = lock if lock is not None else threading.RLock()

    def set_advance_hook(self, hook: Optional[AdvanceHook]) -> None:
        """Install (or remove, with None) the function run when the clock moves forward."""
        self._hook = hook

    def monotonic(self) -> float:
        """Robot seconds since the mock was created."""
        return self._now

    def sleep(self, seconds: float) -> None:
        """Advance robot time by ``seconds`` instantly (the robot runs meanwhile)."""
        self.advance_to(self._now + _check_duration(seconds))

    def advance_to(self, t: float) -> None:
        """Move the clock forward to ``t`` (no-op if ``t`` is not in the future)."""
        with self._lock:
            if t <= self._now:
                return
            if self._hook is None:
                self._now = t
            else:
                self._hook(t)
                self._now = max(self._now, t)

    def set_time(self, t: float) -> None:
        """Used by the advance hook: set the current time (never backwards)."""
        if t < self._now:
            raise ClockError(f"virtual clock cannot go back from {self._now} to {t}")
        self._now = t

    def __repr__(self) -> str:
        return f"VirtualClock(t={self._now:.6f})"


class ScaledClock:
    """Real time, scaled: one robot second lasts ``1 / time_scale`` real seconds."""

    def __init__(self, time_scale: float = 1.0) -> None:
        scale = float(time_scale)
        if not math.isfinite(scale) or scale <= 0:
            raise ClockError(f"time_scale must be a finite number > 0, got {time_scale!r}")
        self.time_scale = scale
        self._t0 = time.monotonic()

    def monotonic(self) -> float:
        """Robot seconds since the clock was created."""
        return (time.monotonic() - self._t0) * self.time_scale

    def sleep(self, seconds: float) -> None:
        """Sleep ``seconds`` of robot time (``seconds / time_scale`` real seconds)."""
        time.sleep(_check_duration(seconds) / self.time_scale)

    def real_delay(self, robot_seconds: float) -> float:
        """How many real seconds ``robot_seconds`` of robot time take."""
        return max(0.0, robot_seconds) / self.time_scale

    def __repr__(self) -> str:
        return f"ScaledClock(time_scale={self.time_scale})"
