"""The mock Khepera's physical model: motors, kinematics, walls, the target, IR, the gripper.

:class:`RobotModel` is the seam used by the mock's protocol layer (``mock_robot.protocol``) and
its supervisor channel (docs/architecture.md). Units at the command methods are exactly the
protocol's: encoder pulses, pulses per 10 ms, 0..255 PWM, 0..1023 readings. The supervisor
methods use the world frame: mm, origin at the arena's lower-left inner corner, headings in
degrees counter-clockwise from +x.

Everything random comes from one ``numpy.random.Generator`` seeded with ``seed``: the same seed,
the same commands and the same ``advance`` steps give identical readings. See
``docs/mock-physics.md`` for the model and every constant's source.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .config import MockConfig, MockPhysicsError
from .events import RELEASE_INSIDE, RELEASE_OUTSIDE, TARGET_DISPLACED, WALL_CONTACT
from .geometry import disc_rect_push, norm_deg, to_world, world_to_robot, wrap_int32
from .gripper import GripperMechanism
from .ir_model import RayIRModel, SampledIRModel
from .motors import Wheel

_NOISE_BLOCK = 4096


class RobotModel:
    """A Khepera with its Gripper turret in the 600 x 350 mm arena, with its own physics."""

    def __init__(self, config: MockConfig | None = None, seed: int = 0, ir_samples: str | os.PathLike | None = None):
        if config is None:
            config = MockConfig()
        if not isinstance(config, MockConfig):
            raise MockPhysicsError(f"config must be a MockConfig, got {type(config).__name__}")
        config.validate()
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise MockPhysicsError(f"seed must be a non-negative integer, got {seed!r}")
        self.config = config
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        cfg = config
        rng = self._rng
        # per-robot hardware spread (drawn once, in a fixed order)
        self._ir_gains = 1.0 + cfg.ir_gain_spread * rng.standard_normal(8)
        self._ir_offsets = rng.uniform(0.0, cfg.ir_offset_max, 8) if cfg.ir_offset_max > 0 else np.zeros(8)
        self._wheel_scale = [float(v) for v in 1.0 + cfg.motor_asymmetry * rng.standard_normal(2)]
        self._pwm_scale = [float(v) for v in 1.0 + cfg.motor_asymmetry * rng.standard_normal(2)]
        self.ir_samples = None if ir_samples is None else str(ir_samples)
        if ir_samples is None:
            self._ir = RayIRModel(cfg)
        else:
            self._ir = SampledIRModel(cfg, ir_samples)
        self.has_gripper = bool(cfg.gripper)
        self._noise: list[float] = []
        self._noise_i = 0
        # world
        self._x = cfg.arena_width / 2
        self._y = cfg.arena_height / 2
        self._h = 0.0  # radians
        self._obj_x = min(cfg.arena_width - 60.0, self._x + 150.0)
        self._obj_y = self._y
        self._obj_state = "floor"
        self._events: list[dict] = []
        self._in_contact = False
        self._pushing = False
        self._time = 0.0
        self._ticks = 0
        self._in_step = False
        self._gripper = GripperMechanism(cfg)
        self._ir_cache: tuple | None = None
        self.reset()

    # ====================================================================== time
    @property
    def time(self) -> float:
        """Robot seconds since power-on (advanced only by :meth:`advance`)."""
        return self._time

    def advance(self, dt: float) -> None:
        """Integrate the physics by ``dt`` seconds, in internal ticks of ``config.tick``."""
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise MockPhysicsError(f"advance: dt must be a number of seconds, got {dt!r}") from None
        if not math.isfinite(dt) or dt < 0:
            raise MockPhysicsError(f"advance: dt must be finite and >= 0, got {dt!r}")
        self._time += dt
        due = int(math.floor(self._time / self.config.tick + 1e-6))
        while self._ticks < due:
            if self._idle():
                self._ticks = due
                for w in self._wheels:
                    w.measured = 0.0
                break
            self._in_step = True
            try:
                self._step()
            finally:
                self._in_step = False
            self._ticks += 1

    def reset(self) -> None:
        """Power-on state of the base: motors stopped, counters 0, profile and PIDs default.

        The robot stays where it is in the world. The gripper turret has its own controller and
        is not reset: a motion under way finishes and a held object stays held.
        """
        cfg = self.config
        ml, al, mr, ar = cfg.default_profile
        self._wheels = [Wheel(ml, al, self._pwm_scale[0]), Wheel(mr, ar, self._pwm_scale[1])]
        self._speed_pid = tuple(cfg.speed_pid)
        self._position_pid = tuple(cfg.position_pid)
        self._slew = cfg.speed_slew
        self._leds = [0, 0]
        self._bus = [0] * 64
        self._ir_cache = None

    # ================================================================ base commands
    def set_speed_pid(self, kp: int, ki: int, kd: int) -> None:
        """A: speed-controller PID. Scales how fast the wheels reach a new speed (see docs)."""
        self._speed_pid = (int(kp), int(ki), int(kd))
        d0 = self.config.speed_pid
        ref = max(1, d0[0] + d0[1])
        factor = min(4.0, max(0.05, (int(kp) + int(ki)) / ref))
        self._slew = self.config.speed_slew * factor

    def set_position_pid(self, kp: int, ki: int, kd: int) -> None:
        """F: position-controller PID (stored; the position loop follows the profile exactly)."""
        self._position_pid = (int(kp), int(ki), int(kd))

    def set_position_target(self, left: int, right: int) -> None:
        """C: absolute targets (pulses, counter frame) reached with the J profile."""
        lim = self.config.position_clamp
        for w, v in zip(self._wheels, (left, right), strict=False):
            w.command_position(min(max(int(v), -lim), lim))

    def set_speed(self, left: int, right: int) -> None:
        """D: wheel speeds in pulses/10 ms, clamped to +-max_speed; speed mode."""
        lim = self.config.max_speed
        for w, v in zip(self._wheels, (left, right), strict=False):
            w.command_speed(min(max(int(v), -lim), lim))

    def read_speed(self) -> tuple[int, int]:
        """E: instantaneous wheel speeds (pulses/10 ms): what the encoders counted in the last tick (a stalled
        wheel reads about 0 whatever its set point)."""
        return int(round(self._wheels[0].measured)), int(round(self._wheels[1].measured))

    def set_encoders(self, left: int, right: int) -> None:
        """G: set the position counters (32-bit wrapping)."""
        for w, v in zip(self._wheels, (left, right), strict=False):
            w.count = float(wrap_int32(int(v)))

    def read_encoders(self) -> tuple[int, int]:
        """H: position counters, signed 32-bit, wrapping."""
        return self._wheels[0].counter(), self._wheels[1].counter()

    def read_adc(self, channel: int) -> int:
        """I: 10-bit A/D channel 0..5 (levels are plausible, UNVERIFIED)."""
        if isinstance(channel, bool) or not isinstance(channel, (int, np.integer)) or not 0 <= channel <= 5:
            raise MockPhysicsError(f"A/D channel must be 0..5, got {channel!r}")
        v = self.config.adc_levels[int(channel)] + self.config.adc_noise * self._gauss()
        return int(min(1023, max(0, round(v))))

    def set_profile(self, max_l: int, acc_l: int, max_r: int, acc_r: int) -> None:
        """J: position-mode profile: max speed (pulses/10 ms), acceleration (1/256 pulse/10 ms per tick)."""
        lim = self.config.max_speed
        for w, (m, a) in zip(self._wheels, ((max_l, acc_l), (max_r, acc_r)), strict=False):
            w.max_speed = float(min(max(int(m), 0), lim))
            w.acc = float(min(max(int(a), 0), 255))

    def read_status(self) -> tuple[int, int, int, int, int, int]:
        """K: (target, mode, error) per wheel in the configured convention (see docs)."""
        kmatlab = self.config.k_convention == "kmatlab"
        return self._wheels[0].status(kmatlab) + self._wheels[1].status(kmatlab)

    def set_led(self, led: int, action: int) -> None:
        """L: LED 0/1, action 0 off, 1 on, 2 toggle (uKOS error texts)."""
        if led not in (0, 1):
            raise MockPhysicsError("This LED does not exist.")
        if action not in (0, 1, 2):
            raise MockPhysicsError("This LED action is not possible.")
        self._leds[led] = (1 - self._leds[led]) if action == 2 else int(action)

    @property
    def leds(self) -> tuple[int, int]:
        """Current LED states (0/1)."""
        return tuple(self._leds)  # type: ignore[return-value]

    def read_proximity(self) -> list[int]:
        """N: eight proximity readings 0..1023, higher = closer (computed once per tick)."""
        key = (
            self._ticks,
            self._x,
            self._y,
            self._h,
            self._obj_x,
            self._obj_y,
            self._obj_state,
            self._gripper.arm,
            self._gripper.holding,
        )
        if self._ir_cache is not None and self._ir_cache[0] == key:
            return list(self._ir_cache[1])
        values = self._proximity_now()
        self._ir_cache = (key, values)
        return list(values)

    def read_ambient(self) -> list[int]:
        """O: eight ambient-light readings, ~500 in the dark, lower = more light."""
        cfg = self.config
        out = []
        lights = cfg.lights
        for lx, ly, ld in cfg.ir_poses:
            v = cfg.ambient_dark
            if lights:
                px, py = to_world(self._x, self._y, self._h, lx, ly)
                a = self._h + math.radians(ld)
                for qx, qy, strength in lights:
                    dx, dy = qx - px, qy - py
                    d = math.hypot(dx, dy)
                    cosang = (dx * math.cos(a) + dy * math.sin(a)) / d if d > 1e-9 else 1.0
                    if cosang > 0:
                        v -= strength * cosang / (1.0 + (d / cfg.light_half_distance) ** 2)
            v += cfg.ambient_noise * self._gauss()
            out.append(int(min(1023, max(cfg.ambient_min, round(v)))))
        return out

    def set_pwm(self, left: int, right: int) -> None:
        """P: open-loop motor PWM -255..255 (clamped); speed ~ proportional, with motor lag."""
        for w, v in zip(self._wheels, (left, right), strict=False):
            w.command_pwm(min(max(int(v), -255), 255))

    def read_bus(self, addr: int) -> int:
        """R: read a byte of the extension bus (address 0..63)."""
        return self._bus[self._bus_addr(addr)]

    def write_bus(self, data: int, addr: int) -> None:
        """W: write a byte (low 8 bits of data) to the extension bus (address 0..63)."""
        self._bus[self._bus_addr(addr)] = int(data) & 0xFF

    @staticmethod
    def _bus_addr(addr: int) -> int:
        if isinstance(addr, bool) or not isinstance(addr, (int, np.integer)) or not 0 <= addr <= 63:
            raise MockPhysicsError(f"extension bus address must be 0..63, got {addr!r}")
        return int(addr)

    # ================================================================ gripper turret
    def _need_gripper(self) -> GripperMechanism:
        if not self.has_gripper:
            raise MockPhysicsError("Turret order not supported (no gripper turret)")
        return self._gripper

    def gripper_version(self) -> tuple[int, int]:
        """T,1,B: turret software version and revision."""
        self._need_gripper()
        return tuple(self.config.gripper_version)  # type: ignore[return-value]

    def set_fingers(self, closed: bool) -> None:
        """T,1,D: fingers closed (True, 1) or open (False, 0); they move over ~finger_time."""
        self._need_gripper().command_fingers(self, bool(closed))

    def set_arm(self, pos: int) -> None:
        """T,1,E: arm position 0..255 (larger = lower), clamped to the mechanical range."""
        self._need_gripper().command_arm(pos)

    def read_resistivity(self) -> int:
        """T,1,F: resistivity between the fingers: the object's value when gripped, else 0..5."""
        g = self._need_gripper()
        if g.holding:
            v = self.config.object_resistivity + 3.0 * self._gauss()
            return int(min(255, max(0, round(v))))
        return int(min(5, max(0, round(1.5 + 1.2 * self._gauss()))))

    def read_barrier(self) -> int:
        """T,1,G: optical barrier: ~200..255 with the object between the fingers, else 0..10."""
        self._need_gripper()
        cfg = self.config
        if self._object_between_fingers():
            v = min(255.0, cfg.barrier_high + cfg.barrier_noise * self._gauss())
            return int(max(cfg.barrier_low_max + 1, round(v)))
        v = cfg.barrier_low_max / 3 + cfg.barrier_low_max / 4 * self._gauss()
        return int(min(cfg.barrier_low_max, max(0, round(v))))

    def read_finger_position(self) -> int:
        """T,1,H,0: finger motor position, 0 open .. 255 closed on nothing."""
        return self._need_gripper().finger_reading()

    def read_arm_position(self) -> int:
        """T,1,H,1: arm motor position 0..255."""
        return self._need_gripper().arm_reading()

    def read_jumpers(self) -> int:
        """T,1,J: the turret's jumper byte."""
        self._need_gripper()
        return int(self.config.jumpers)

    # ================================================================ supervisor
    def place_robot(self, x: float, y: float, heading_deg: float) -> None:
        """Put the robot at (x, y) mm with the given heading (deg CCW); raises if it cannot fit."""
        x, y, hd = (_finite(v, name) for v, name in ((x, "x"), (y, "y"), (heading_deg, "heading")))
        cfg = self.config
        R = cfg.robot_radius
        tol = 1e-6
        if not (R - tol <= x <= cfg.arena_width - R + tol and R - tol <= y <= cfg.arena_height - R + tol):
            raise MockPhysicsError(
                f"place_robot: body at ({x:.1f}, {y:.1f}) would overlap a wall "
                f"(centre must lie in [{R}, {cfg.arena_width - R}] x [{R}, {cfg.arena_height - R}])"
            )
        if self._obj_state == "floor":
            d = math.hypot(self._obj_x - x, self._obj_y - y)
            if d < R + cfg.object_radius - tol:
                raise MockPhysicsError(
                    f"place_robot: body at ({x:.1f}, {y:.1f}) would overlap the object at "
                    f"({self._obj_x:.1f}, {self._obj_y:.1f})"
                )
        self._x = min(max(x, R), cfg.arena_width - R)
        self._y = min(max(y, R), cfg.arena_height - R)
        self._h = math.radians(hd)
        g = self._gripper
        if self.has_gripper and g.below_walls() and self._footprint_over_wall(0.0):
            # the lowered fingers come to rest on top of the wall
            g.arm = g.arm_for_height(cfg.wall_height)
            g.resting = True
        if g.holding:
            self._obj_x, self._obj_y = self._head_world()
        self._in_contact = False
        self._pushing = False
        self._ir_cache = None

    def place_object(self, x: float, y: float) -> None:
        """Put the cylinder on the floor at (x, y); raises if it overlaps a wall or the robot."""
        x, y = _finite(x, "x"), _finite(y, "y")
        cfg = self.config
        r = cfg.object_radius
        tol = 1e-6
        if not (r - tol <= x <= cfg.arena_width - r + tol and r - tol <= y <= cfg.arena_height - r + tol):
            raise MockPhysicsError(f"place_object: cylinder at ({x:.1f}, {y:.1f}) would overlap a wall")
        if math.hypot(x - self._x, y - self._y) < cfg.robot_radius + r - tol:
            raise MockPhysicsError(f"place_object: cylinder at ({x:.1f}, {y:.1f}) would overlap the robot")
        g = self._gripper
        if g.holding:
            g.holding = False  # the fingers, still closing, now close on nothing
        self._obj_x = min(max(x, r), cfg.arena_width - r)
        self._obj_y = min(max(y, r), cfg.arena_height - r)
        self._obj_state = "floor"
        self._pushing = False
        self._ir_cache = None

    def pose(self) -> dict:
        """True pose (not the odometry): {"x", "y", "heading"} in mm and degrees [0, 360)."""
        return {"x": self._x, "y": self._y, "heading": norm_deg(math.degrees(self._h))}

    def object_state(self) -> dict:
        """The cylinder: {"x", "y", "state"} with state "floor", "gripped" or "outside"."""
        return {"x": self._obj_x, "y": self._obj_y, "state": self._obj_state}

    def events(self, since: int = 0) -> list[dict]:
        """Events recorded so far, from index ``since`` on (copies)."""
        if isinstance(since, bool) or not isinstance(since, (int, np.integer)) or since < 0:
            raise MockPhysicsError(f"events: since must be a non-negative integer, got {since!r}")
        return [dict(e) for e in self._events[int(since) :]]

    def world(self) -> dict:
        """Arena, robot, object, IR and gripper geometry (the simulator copies it)."""
        cfg = self.config
        g = self._gripper.geom
        return {
            "frame": "mm; origin lower-left inner corner; x along the long side; heading deg CCW from +x",
            "arena": {"width": cfg.arena_width, "height": cfg.arena_height, "wall_height": cfg.wall_height},
            "robot": {
                "diameter": cfg.robot_diameter,
                "radius": cfg.robot_radius,
                "wheel_base": cfg.wheel_base,
                "mm_per_pulse": cfg.mm_per_pulse,
                "tick": cfg.tick,
                "speed_unit_mm_s": cfg.mm_per_pulse / cfg.tick,
                "ir_sensors": [{"x": p[0], "y": p[1], "direction": p[2]} for p in cfg.ir_poses],
            },
            "object": {
                "diameter": cfg.object_diameter,
                "radius": cfg.object_radius,
                "height": cfg.object_height,
                "resistivity": cfg.object_resistivity,
            },
            "gripper": {
                "present": self.has_gripper,
                "head_distance": g.head,
                "palm_x": g.palm,
                "tip_x": g.tip,
                "finger_opening": g.opening,
                "finger_thickness": g.thickness,
                "finger_length": cfg.finger_length,
                "grasp_tolerance": g.tolerance,
                "arm_top": cfg.arm_top,
                "arm_up": cfg.arm_up,
                "arm_floor": cfg.arm_floor,
                "arm_max": cfg.arm_max,
                "arm_travel_time": cfg.arm_travel_time,
                "arm_tip_height_up": cfg.arm_tip_height_up,
                "arm_down_height": cfg.arm_down_height,
                "finger_time": cfg.finger_time,
            },
            "ir_model": "sampled" if self.ir_samples else "ray",
            "ir_samples": self.ir_samples,
            "k_convention": cfg.k_convention,
            "seed": self.seed,
            "config": cfg.as_dict(),
        }

    # ================================================================ internals: noise
    def _gauss(self) -> float:
        if self._noise_i >= len(self._noise):
            self._noise = self._rng.standard_normal(_NOISE_BLOCK).tolist()
            self._noise_i = 0
        v = self._noise[self._noise_i]
        self._noise_i += 1
        return v

    # ================================================================ internals: time step
    def _idle(self) -> bool:
        return self._wheels[0].idle() and self._wheels[1].idle() and not (self.has_gripper and self._gripper.moving())

    def _step(self) -> None:
        cfg = self.config
        alpha = min(1.0, cfg.tick / cfg.pwm_time_constant)
        deltas = [w.step(self._slew, cfg.pwm_gain, alpha) for w in self._wheels]
        if deltas[0] != 0.0 or deltas[1] != 0.0:
            made = self._move_body(deltas[0], deltas[1])
            if made is not None:  # the body was stopped: the wheels stall, with some slip
                keep = cfg.blocked_slip
                for w, pulses, share in zip(self._wheels, deltas, made, strict=True):
                    w.stall(pulses * (1.0 - share) * (1.0 - keep))
        if self.has_gripper:
            self._gripper.step(self, cfg.tick)
            if self._gripper.holding:
                self._obj_x, self._obj_y = self._head_world()

    # ---------------------------------------------------------------- body motion
    def _move_body(self, dl_pulses: float, dr_pulses: float) -> tuple[float, float] | None:
        """Move the body by the two wheels' pulses of this tick (walls and the cylinder may stop it).

        Returns None when the body moved as driven, else the share of each wheel's ground travel it made.
        """
        cfg = self.config
        base = cfg.mm_per_pulse
        sl = max(0.0, cfg.slip + cfg.slip_noise * self._gauss())
        sr = max(0.0, cfg.slip + cfg.slip_noise * self._gauss())
        dl = dl_pulses * base * self._wheel_scale[0] * (1.0 - sl)
        dr = dr_pulses * base * self._wheel_scale[1] * (1.0 - sr)
        ds = 0.5 * (dl + dr)
        dth = (dr - dl) / cfg.wheel_base
        mid = self._h + 0.5 * dth
        half = 0.5 * dth
        chord = ds * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)  # exact arc
        dx, dy = chord * math.cos(mid), chord * math.sin(mid)
        x0, y0, h0 = self._x, self._y, self._h
        nx, ny, nh, blocked = self._limit_move(x0, y0, h0, dx, dy, dth, self._pose_ok_walls)
        if self._obj_state == "floor":
            nx, ny, nh = self._push_object(x0, y0, h0, nx, ny, nh, dx, dy, dth)
        self._x, self._y, self._h = nx, ny, nh
        if blocked:
            if not self._in_contact:
                self._in_contact = True
                self._emit(WALL_CONTACT)
        elif self._in_contact and self._wall_clearance() > 0.5:
            self._in_contact = False
        if (nx, ny, nh) == (x0 + dx, y0 + dy, h0 + dth):
            return None
        return _wheel_shares(nx - x0, ny - y0, nh - h0, h0, dl, dr, cfg.wheel_base)

    def _limit_move(self, x0, y0, h0, dx, dy, dth, ok) -> tuple[float, float, float, bool]:
        """Largest part of the move (dx, dy, dth) that keeps ``ok`` true; True if it was cut."""
        if ok(x0 + dx, y0 + dy, h0 + dth):
            return x0 + dx, y0 + dy, h0 + dth, False
        if ok(x0, y0, h0 + dth):  # turning is fine: cut the translation only
            t = _bisect(lambda f: ok(x0 + f * dx, y0 + f * dy, h0 + dth))
            return x0 + t * dx, y0 + t * dy, h0 + dth, True
        t = _bisect(lambda f: ok(x0, y0, h0 + f * dth))
        return x0, y0, h0 + t * dth, True

    def _pose_ok_walls(self, x: float, y: float, h: float) -> bool:
        cfg = self.config
        R = cfg.robot_radius - 1e-9
        if not (R <= x <= cfg.arena_width - R and R <= y <= cfg.arena_height - R):
            return False
        g = self._gripper
        if self.has_gripper and g.below_walls():
            for lx, ly in g.geom.corners():
                px, py = to_world(x, y, h, lx, ly)
                if not (-1e-9 <= px <= cfg.arena_width + 1e-9 and -1e-9 <= py <= cfg.arena_height + 1e-9):
                    return False
        return True

    def _wall_clearance(self) -> float:
        cfg = self.config
        R = cfg.robot_radius
        return min(self._x - R, cfg.arena_width - R - self._x, self._y - R, cfg.arena_height - R - self._y)

    def _push_out(self, x: float, y: float, h: float, ox: float, oy: float) -> tuple[float, float]:
        """Object position after the body (and lowered fingers) at (x, y, h) pushed it out."""
        cfg = self.config
        r = cfg.object_radius
        dmin = cfg.robot_radius + r
        dx, dy = ox - x, oy - y
        d = math.hypot(dx, dy)
        if d < dmin:
            if d < 1e-9:
                dx, dy, d = math.cos(h), math.sin(h), 1.0
            ox, oy = x + dx / d * dmin, y + dy / d * dmin
        g = self._gripper
        if self.has_gripper and g.below_object():
            lx, ly = world_to_robot(x, y, h, ox, oy)
            for x0, x1, y0, y1, side in g.geom.rectangles(g.fingers):
                res = disc_rect_push(lx, ly, r, x0, x1, y0, y1, side)
                if res is not None:
                    lx, ly = res
            ox, oy = to_world(x, y, h, lx, ly)
        return ox, oy

    def _overlaps(self, x: float, y: float, h: float, ox: float, oy: float) -> bool:
        """True when the body (or the lowered fingers) at (x, y, h) overlaps the object at (ox, oy)."""
        px, py = self._push_out(x, y, h, ox, oy)
        return (px - ox) ** 2 + (py - oy) ** 2 > 1e-12

    def _clamp_object(self, ox: float, oy: float) -> tuple[float, float]:
        cfg = self.config
        r = cfg.object_radius
        return min(max(ox, r), cfg.arena_width - r), min(max(oy, r), cfg.arena_height - r)

    def _push_object(self, x0, y0, h0, nx, ny, nh, dx, dy, dth) -> tuple[float, float, float]:
        """Push the floor cylinder out of the way of the move; walls stop it, and then the robot."""
        old = (self._obj_x, self._obj_y)
        if not self._overlaps(nx, ny, nh, *old):
            self._pushing = False
            return nx, ny, nh
        cx, cy = old
        for _ in range(4):  # push out, stop at the walls, repeat
            px, py = self._push_out(nx, ny, nh, cx, cy)
            qx, qy = self._clamp_object(px, py)
            done = (qx - cx) ** 2 + (qy - cy) ** 2 <= 1e-18
            cx, cy = qx, qy
            if done:
                break
        if self._overlaps(nx, ny, nh, cx, cy):
            # jammed (against a wall): the cylinder stops the robot; keep the cylinder where it
            # got to unless that would overlap the robot's starting pose
            if self._overlaps(x0, y0, h0, cx, cy):
                cx, cy = old

            def ok(x, y, h, cx=cx, cy=cy):
                return self._pose_ok_walls(x, y, h) and not self._overlaps(x, y, h, cx, cy)

            nx, ny, nh, _ = self._limit_move(x0, y0, h0, dx, dy, dth, ok)
        self._obj_x, self._obj_y = cx, cy
        if (cx - old[0]) ** 2 + (cy - old[1]) ** 2 > 1e-18:
            if not self._pushing:
                self._pushing = True
                self._emit(TARGET_DISPLACED, cause="pushed")
        else:
            self._pushing = False
        return nx, ny, nh

    def _settle_object(self, ox: float, oy: float) -> tuple[float, float]:
        """A dropped or knocked cylinder: inside the arena and clear of the robot's body."""
        cfg = self.config
        ox, oy = self._clamp_object(ox, oy)
        dmin = cfg.robot_radius + cfg.object_radius
        for _ in range(3):
            d = math.hypot(ox - self._x, oy - self._y)
            if d >= dmin:
                break
            if d < 1e-9:
                ox, oy, d = self._x + math.cos(self._h), self._y + math.sin(self._h), 1.0
            ox = self._x + (ox - self._x) / d * dmin
            oy = self._y + (oy - self._y) / d * dmin
            ox, oy = self._clamp_object(ox, oy)
        if math.hypot(ox - self._x, oy - self._y) < dmin - 1e-9:
            # cornered: the nearest spot around the body that fits in the arena
            best = None
            for k in range(72):
                a = 2 * math.pi * k / 72
                qx, qy = self._x + dmin * math.cos(a), self._y + dmin * math.sin(a)
                if (qx, qy) == self._clamp_object(qx, qy):
                    dist = (qx - ox) ** 2 + (qy - oy) ** 2
                    if best is None or dist < best[0]:
                        best = (dist, qx, qy)
            if best is not None:
                ox, oy = best[1], best[2]
        return ox, oy

    # ---------------------------------------------------------------- IR
    def _cylinders(self) -> list[tuple[float, float, float]]:
        g = self._gripper
        visible = self._obj_state == "floor" or (self._obj_state == "gripped" and g.is_down())
        return [(self._obj_x, self._obj_y, self.config.object_radius)] if visible else []

    def _proximity_now(self) -> list[int]:
        cfg = self.config
        deg = math.degrees(self._h)
        base = self._ir.readings(self._x, self._y, deg, self._cylinders(), self._ir_gains)
        if self.has_gripper:
            f = self._gripper.lowered_fraction()
            if f > 0:
                block = np.asarray(cfg.arm_ir_block)
                refl = np.asarray(cfg.arm_ir_reflect)
                base = base * (1.0 - f * block) + f * refl
        offsets = self._ir_offsets if self.ir_samples is None else np.zeros(8)
        out = []
        for s in range(8):
            v = base[s] + offsets[s] + cfg.ir_noise * self._gauss()
            out.append(int(min(cfg.ir_full_scale, max(0, round(v)))))
        return out

    # ---------------------------------------------------------------- gripper hooks
    def _head_world(self) -> tuple[float, float]:
        return to_world(self._x, self._y, self._h, self._gripper.geom.head, 0.0)

    def _obj_local(self) -> tuple[float, float, float]:
        lx, ly = world_to_robot(self._x, self._y, self._h, self._obj_x, self._obj_y)
        return lx, ly, self.config.object_radius

    def _object_on_floor(self) -> bool:
        return self._obj_state == "floor"

    def _object_between_fingers(self) -> bool:
        g = self._gripper
        if self._obj_state == "gripped":
            return True
        if self._obj_state != "floor" or not g.below_object():
            return False
        ox, oy, r = self._obj_local()
        return g.geom.beam_blocked(ox, oy, r, g.fingers)

    def _footprint_over_wall(self, margin: float) -> bool:
        cfg = self.config
        for lx, ly in self._gripper.geom.corners():
            px, py = to_world(self._x, self._y, self._h, lx, ly)
            if not (margin <= px <= cfg.arena_width - margin and margin <= py <= cfg.arena_height - margin):
                return True
        return False

    def _grip_object(self) -> None:
        self._obj_state = "gripped"
        self._obj_x, self._obj_y = self._head_world()

    def _release_object(self) -> None:
        cfg = self.config
        hx, hy = self._head_world()
        if not (0.0 <= hx <= cfg.arena_width and 0.0 <= hy <= cfg.arena_height):
            self._obj_state = "outside"
            self._obj_x, self._obj_y = hx, hy
            self._emit(RELEASE_OUTSIDE)
            return
        self._obj_state = "floor"
        self._obj_x, self._obj_y = self._settle_object(hx, hy)
        self._emit(RELEASE_INSIDE)

    def _knock_object(self, lx: float, ly: float, cause: str) -> None:
        """Knock the floor cylinder away from the gripper head (seeded direction and distance)."""
        cfg = self.config
        g = self._gripper.geom
        vx, vy = lx - g.head, ly
        n = math.hypot(vx, vy)
        if n < 1e-6:
            vx, vy, n = 1.0, 0.0, 1.0
        ang = math.atan2(vy, vx) + math.radians(25.0) * self._gauss()
        lo, hi = cfg.knock_distance
        dist = lo + (hi - lo) * min(1.0, max(0.0, 0.5 + 0.3 * self._gauss()))
        nlx, nly = lx + dist * math.cos(ang), ly + dist * math.sin(ang)
        ox, oy = self._settle_object(*to_world(self._x, self._y, self._h, nlx, nly))
        self._obj_x, self._obj_y = ox, oy
        self._emit(TARGET_DISPLACED, cause=cause)

    def _emit(self, kind: str, **extra) -> None:
        t = (self._ticks + 1) * self.config.tick if self._in_step else self._time
        ev = {
            "index": len(self._events),
            "t": round(t, 9),
            "kind": kind,
            "x": self._x,
            "y": self._y,
            "heading": norm_deg(math.degrees(self._h)),
            "obj_x": self._obj_x,
            "obj_y": self._obj_y,
            "obj_state": self._obj_state,
        }
        ev.update(extra)
        self._events.append(ev)


def _wheel_shares(
    dx: float, dy: float, dth: float, h0: float, dl: float, dr: float, wheel_base: float
) -> tuple[float, float]:
    """Each wheel's ground travel in the body's actual move (``dx``, ``dy``, ``dth`` from heading ``h0``: the arc's
    length and turn as wheel travels) as a share of the intended one (``dl``, ``dr`` mm). A wall stops the
    translation, not the turn, so a wheel may travel less, nothing, or even more (the turn's share) or backwards."""
    half = 0.5 * dth
    mid = h0 + half
    chord = dx * math.cos(mid) + dy * math.sin(mid)
    ds = chord / (math.sin(half) / half) if abs(half) > 1e-9 else chord
    out = []
    for want, made in ((dl, ds - 0.5 * dth * wheel_base), (dr, ds + 0.5 * dth * wheel_base)):
        out.append(1.0 if abs(want) < 1e-12 else made / want)
    return out[0], out[1]


def _bisect(ok, iterations: int = 30) -> float:
    """Largest f in [0, 1] with ok(f), assuming ok(0) and monotone validity."""
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _finite(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MockPhysicsError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise MockPhysicsError(f"{name} must be finite, got {value!r}")
    return v


__all__ = ["RobotModel", "MockConfig", "MockPhysicsError"]
