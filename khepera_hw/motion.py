"""Position-mode moves built on ``C`` and ``H``: move to absolute encoder targets and wait.

Targets are always absolute encoder counts computed from one origin, so rounding never accumulates
over a sequence of moves (a square, a 180-step sweep). Completion is judged from the encoders (``H``),
not from ``K``, whose mode polarity is UNVERIFIED (protocol reference, section 2.1).
"""

from __future__ import annotations

import math
from typing import Callable, Optional

from .errors import KheperaTimeoutError

PollCallback = Callable[[int, tuple[int, int]], None]


def move_to(
    robot,
    left: int,
    right: int,
    *,
    tolerance: int = 2,
    timeout: float = 20.0,
    poll_interval: float = 0.05,
    settle_polls: int = 2,
    on_poll: Optional[Callable[[tuple[int, int]], None]] = None,
) -> tuple[int, int]:
    """Send ``C,left,right`` and wait until both encoders are within ``tolerance`` pulses.

    The wheels count as arrived once the encoders are within tolerance and unchanged for
    ``settle_polls`` consecutive reads. On timeout the motors are stopped and
    :class:`KheperaTimeoutError` is raised. Returns the final encoder reading.
    """
    clock = robot.link.clock
    robot.set_position(left, right)
    deadline = clock.monotonic() + timeout
    last: Optional[tuple[int, int]] = None
    still = 0
    while True:
        enc = robot.read_encoders()
        if on_poll is not None:
            on_poll(enc)
        near = abs(enc[0] - left) <= tolerance and abs(enc[1] - right) <= tolerance
        still = still + 1 if (near and enc == last) else 0
        if near and still >= settle_polls - 1:
            return enc
        last = enc
        if clock.monotonic() > deadline:
            robot.stop()
            raise KheperaTimeoutError(
                f"{robot.name}: wheels did not reach C,{left},{right} within {timeout:g} s (at {enc[0]},{enc[1]})",
                port=robot.name,
                command="C",
            )
        clock.sleep(poll_interval)


def turn_pulses(robot, degrees: float, wheel_base_mm: float = 53.0) -> int:
    """Encoder pulses each wheel travels (in opposite directions) to turn in place by ``degrees``."""
    arc_mm = math.radians(degrees) * wheel_base_mm / 2.0
    return round(arc_mm / robot.units.mm_per_pulse)


def drive_square(
    robot,
    side_mm: float = 100.0,
    *,
    left_turn: bool = True,
    wheel_base_mm: float = 53.0,
    on_poll: Optional[PollCallback] = None,
    timeout_per_leg: float = 20.0,
) -> tuple[int, int]:
    """Drive a square (4 sides, 4 quarter turns in place) in position mode, then stop.

    ``on_poll(leg, encoders)`` is called at every encoder read (leg 0..7). Returns the final encoders.
    """
    start = robot.read_encoders()
    side = robot.units.mm_to_pulses(side_mm)
    quarter = turn_pulses(robot, 90.0, wheel_base_mm)
    sign = 1 if left_turn else -1
    left_total, right_total = 0, 0
    enc = start
    try:
        for leg in range(8):
            if leg % 2 == 0:
                left_total += side
                right_total += side
            else:
                left_total -= sign * quarter
                right_total += sign * quarter
            callback = (lambda e, leg=leg: on_poll(leg, e)) if on_poll else None
            enc = move_to(
                robot,
                start[0] + left_total,
                start[1] + right_total,
                timeout=timeout_per_leg,
                on_poll=callback,
            )
    finally:
        robot.stop()
    return enc
