"""One Khepera wheel motor with its controller: speed mode (D), position mode (C + J), PWM (P).

Units are the protocol's: the counter in encoder pulses, speeds in pulses per 10 ms tick, the
J acceleration in 1/256 pulse/10 ms per tick (ref §2, `J`). The counter is kept as an unwrapped
float; it is reported as a signed 32-bit integer.
"""

from __future__ import annotations

import math

from .geometry import wrap_float32, wrap_int32

SPEED, POSITION, PWM = "speed", "position", "pwm"


class Wheel:
    """Control mode, set points, current speed (pulses/tick) and the counter (pulses)."""

    __slots__ = (
        "mode",
        "target_speed",
        "speed",
        "count",
        "target_pos",
        "max_speed",
        "acc",
        "pwm",
        "pwm_scale",
        "on_target",
        "measured",
    )

    def __init__(self, max_speed: float, acc: float, pwm_scale: float = 1.0) -> None:
        self.mode = SPEED
        self.target_speed = 0.0
        self.speed = 0.0
        self.count = 0.0
        self.target_pos = 0.0
        self.max_speed = float(max_speed)
        self.acc = float(acc)
        self.pwm = 0.0
        self.pwm_scale = pwm_scale
        self.on_target = True
        self.measured = 0.0  # pulses the counter took in the last tick (what E reports; a stalled wheel: ~0)

    # -- set points ---------------------------------------------------------------------------
    def command_speed(self, value: float) -> None:
        self.mode = SPEED
        self.target_speed = float(value)

    def command_position(self, value: float) -> None:
        self.mode = POSITION
        self.target_pos = float(value)
        self.on_target = False  # KiKS clears the target flag on C

    def command_pwm(self, value: float) -> None:
        self.mode = PWM
        self.pwm = float(value)

    def counter(self) -> int:
        """The position counter as the robot reports it (signed 32-bit)."""
        return wrap_int32(math.floor(self.count + 1e-6))

    # -- status -------------------------------------------------------------------------------
    def idle(self) -> bool:
        """Nothing will change at the next tick."""
        if self.speed != 0.0:
            return False
        if self.mode == SPEED:
            return self.target_speed == 0.0
        if self.mode == POSITION:
            return self.on_target or self.acc <= 0 or self.max_speed <= 0
        return self.pwm == 0.0

    def status(self, kmatlab: bool) -> tuple[int, int, int]:
        """(target flag, mode code, error) as in the K reply (see docs/mock-physics.md)."""
        if self.mode == POSITION:
            err = wrap_float32(self.target_pos - self.count)
            on = 1 if (self.on_target or (abs(err) < 0.5 and self.speed == 0.0)) else 0
            return on, (0 if kmatlab else 1), int(round(err))
        if self.mode == SPEED:
            err = self.target_speed - self.measured  # a stalled wheel shows its whole set point as the error
            return (1 if abs(err) < 1e-9 else 0), (1 if kmatlab else 0), int(round(err))
        return 1, (1 if kmatlab else 0), 0  # PWM: open loop, reported as speed mode

    # -- one control tick -----------------------------------------------------------------------
    def step(self, slew: float, pwm_gain: float, pwm_alpha: float) -> float:
        """Advance one tick; return the pulses turned during it (also kept as ``measured``).

        The body may then be stopped by a wall: :meth:`stall` takes back what the wheel did not turn.
        """
        self.measured = self._step(slew, pwm_gain, pwm_alpha)
        return self.measured

    def stall(self, pulses: float) -> None:
        """The wheel turned ``pulses`` less in the last tick than its controller drove it (a blocked body)."""
        self.count -= pulses
        self.measured -= pulses

    def _step(self, slew: float, pwm_gain: float, pwm_alpha: float) -> float:
        if self.mode == SPEED:
            diff = self.target_speed - self.speed
            self.speed += diff if abs(diff) <= slew else math.copysign(slew, diff)
        elif self.mode == POSITION:
            a = self.acc / 256.0
            rem = wrap_float32(self.target_pos - self.count)
            if abs(rem) < 1e-9 and abs(self.speed) <= a:
                self.speed = 0.0
                self.on_target = True
                return 0.0
            self.on_target = False
            # fastest speed from which steps of -a per tick stop on the target: v (v + a) / 2a = rem
            v_brake = -0.5 * a + math.sqrt(0.25 * a * a + 2.0 * a * abs(rem))
            v_des = math.copysign(min(self.max_speed, v_brake), rem)
            v = min(max(v_des, self.speed - a), self.speed + a)
            if v * rem > 0 and abs(v) >= abs(rem):
                # the last step lands exactly on the target and the wheel stops there
                self.count += rem
                self.speed = 0.0
                self.on_target = True
                return rem
            self.speed = v
        else:
            goal = pwm_gain * self.pwm_scale * self.pwm
            self.speed += (goal - self.speed) * pwm_alpha
            if self.pwm == 0.0 and abs(self.speed) < 1e-3:
                self.speed = 0.0
        self.count += self.speed
        return self.speed


__all__ = ["Wheel", "SPEED", "POSITION", "PWM"]
