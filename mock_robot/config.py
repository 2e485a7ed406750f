"""Physical constants of the mock Khepera (robot, arena, IR sensors, gripper).

Every default cites its source; ``docs/mock-physics.md`` gives the full discussion. Section
numbers such as "ref §4.1" point into ``shared/reference/khepera-protocol.md``; "evo §1.3" into
``shared/reference/nolfi-evorobot.md``. Lengths are mm, angles degrees, times seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from . import MockRobotError

K_CONVENTIONS = ("kmatlab", "kiks")


class MockPhysicsError(MockRobotError, ValueError):
    """Bad argument or impossible request to the mock robot's physical model.

    The message is one line and names the thing at fault. It is a :class:`MockRobotError` (the
    package's base error) and a ``ValueError``, so the protocol layer turns it into a ``z,...``
    reply.
    """


#: IR sensor mounting: (x forward, y left, pointing direction CCW from the heading), robot frame.
#: Positions: Player ``ir_poses`` (ref §4.4); directions 90/45/10/-10/-45/-90/180/180 (the front
#: pair's splay is KiKS's +-10 deg, the end of the reference's "0...10 deg" range).
DEFAULT_IR_POSES: tuple[tuple[float, float, float], ...] = (
    (10.0, 24.0, 90.0),
    (19.0, 17.0, 45.0),
    (25.0, 6.0, 10.0),
    (25.0, -6.0, -10.0),
    (19.0, -17.0, -45.0),
    (10.0, -24.0, -90.0),
    (-24.0, -10.0, 180.0),
    (-24.0, 10.0, 180.0),
)


@dataclass
class MockConfig:
    """Every physical constant of the mock robot and its world (mm, degrees, seconds)."""

    # --- world (paper: 60 x 35 cm arena, 2.3 cm target; evo §3.2) -------------------------
    arena_width: float = 600.0  #: inner size along x (world frame, docs/architecture.md)
    arena_height: float = 350.0  #: inner size along y
    wall_height: float = 30.0  #: walls are 30 mm high (task brief)
    object_diameter: float = 23.0  #: the target cylinder (paper: 2.3 cm)
    object_height: float = 30.0  #: cylinder height (only used against the arm height)
    object_resistivity: int = 150  #: F reading when gripping it (white cardboard; UNVERIFIED)

    # --- body and drive (ref §4.1-4.3) ---------------------------------------------------
    robot_diameter: float = 55.0  #: KSim ROBOT_DIAMETER, owiki (ref §4.1)
    wheel_base: float = 53.0  #: KiKS, pykhepera, CKNet (ref §4.1)
    mm_per_pulse: float = 0.08  #: RN, Pyro, CKNet (ref §4.2)
    tick: float = 0.01  #: motor-control period; speed unit is pulses/10 ms (ref §4.5)
    max_speed: int = 127  #: D clamps to +-127 pulses/10 ms (RN, ref §4.3)
    speed_slew: float = 6.0  #: speed mode: max change per tick (pulses/10 ms) at default PID
    default_profile: tuple[int, int, int, int] = (20, 64, 20, 64)  #: J default (ref §2)
    position_clamp: int = 2**23 - 2  #: C targets clamped to +-(2^23-2) pulses (RN, ref §2)
    pwm_gain: float = 0.5  #: P: steady speed per PWM unit (pulses/10 ms); 255 -> ~1 m/s
    pwm_time_constant: float = 0.05  #: P: first-order motor lag (s)
    motor_asymmetry: float = 0.01  #: std of each wheel's effective-diameter / PWM-gain error
    slip: float = 0.02  #: mean fraction of wheel travel lost to slip
    slip_noise: float = 0.02  #: per-tick std of the slip fraction (per wheel)
    #: A body stopped by a wall (or a jammed cylinder): the share of the wheel travel it could not make that
    #: the encoders still count (the tyres slipping on the floor). 0: the wheels stall outright, 1: they spin
    #: freely and the counters count the commanded motion. The speed PID of a blocked Khepera mostly stalls the
    #: wheels (Pyro's stall test: the K speed error near the set point); the share is UNVERIFIED (docs).
    blocked_slip: float = 0.1
    speed_pid: tuple[int, int, int] = (3800, 800, 100)  #: A default (kMatlab, ref §2)
    position_pid: tuple[int, int, int] = (3000, 20, 4000)  #: F default (kMatlab, ref §2)
    k_convention: str = "kmatlab"  #: K mode polarity: "kmatlab" (1 = speed) or "kiks" (0 = speed)

    # --- IR proximity (ref §4.4; response tuned against wall.sam / small.sam, see docs) ---
    ir_poses: tuple[tuple[float, float, float], ...] = DEFAULT_IR_POSES
    ir_rays: int = 31  #: rays integrated over each sensor's lobe
    ir_lobe_half_width: float = 90.0  #: lobe weight cos^2(pi/2 * phi/half): 90 = Lambertian LED x detector
    ir_incidence_exponent: float = 1.0  #: reflected power ~ cos(incidence)^p (Lambertian surface: 1)
    ir_range: float = 120.0  #: rays are not followed beyond this (mm)
    ir_response_max: float = 1600.0  #: detector: reading = max * (1 - (P_th / P)^n), clipped
    ir_threshold_distance: float = 34.0  #: P_th = power from a wall this far straight ahead (mm)
    ir_response_exponent: float = 0.8  #: n above (compressive, saturating detector)
    ir_object_reflectivity: float = 1.45  #: cylinder's reflectance relative to the walls'
    ir_gain_spread: float = 0.03  #: per-sensor gain std (seeded per robot)
    ir_noise: float = 3.0  #: additive Gaussian noise std (counts)
    ir_offset_max: float = 6.0  #: per-sensor ambient offset, uniform 0..max counts (seeded)
    ir_full_scale: int = 1023

    # --- ambient light (O; ref §4.4) -------------------------------------------------------
    ambient_dark: float = 500.0  #: dark baseline (KSim 500; WSU "500 no light")
    ambient_noise: float = 4.0  #: std (counts)
    ambient_min: float = 50.0  #: brightest reading (KSim minimum 50)
    lights: tuple[tuple[float, float, float], ...] = ()  #: (x, y, strength); none by default
    light_half_distance: float = 100.0  #: a light of strength S lowers O by S/2 at this range

    # --- A/D channels (I; ref §2 "channels 0-5"; values UNVERIFIED) -------------------------
    adc_levels: tuple[float, ...] = (830.0, 512.0, 300.0, 5.0, 5.0, 5.0)
    adc_noise: float = 2.0

    # --- gripper turret (ref §3) -----------------------------------------------------------
    gripper: bool = True
    gripper_version: tuple[int, int] = (1, 0)  #: T,1,B reply (UNVERIFIED)
    jumpers: int = 0  #: T,1,J reply
    arm_top: float = 165.0  #: highest arm position (Pyro "highest")
    arm_up: float = 180.0  #: conventional "up" (WSU variant)
    arm_floor: float = 249.0  #: fingers touch the floor here (WSU variant "down")
    arm_max: float = 255.0  #: commands above arm_floor stall on the floor
    arm_initial: float = 180.0  #: arm position at power-on (UNVERIFIED)
    arm_travel_time: float = 1.0  #: arm_up -> arm_floor takes this long (CKNet sleeps 1 s)
    arm_tip_height_up: float = 50.0  #: finger-tip height above the floor at arm_up (mm)
    arm_down_height: float = 15.0  #: tip at or below this counts as "down" (half the cylinder)
    finger_time: float = 0.5  #: fingers fully open <-> fully closed (CKNet 0.6 s)
    #: Gripper geometry after Evorobot*'s Khepera gripper model (nolfi-evorobot.md §3.3: fingers 35 mm
    #: long from 42.5 mm ahead of the centre, 25 mm either side of the axis); docs/mock-physics.md.
    head_distance: float = 60.0  #: grasp point ahead of the robot centre (mm)
    finger_opening: float = 48.0  #: inner opening between open fingers (> cylinder)
    finger_length: float = 35.0  #: fingers span head_distance +- length/2 (42.5 .. 77.5 mm)
    finger_thickness: float = 2.0
    grasp_tolerance: float = 12.0  #: cylinder centre within this of the head along x: grip
    barrier_high: float = 230.0  #: G reading with the object between the fingers
    barrier_noise: float = 8.0
    barrier_low_max: float = 10.0  #: G reading otherwise: 0..this
    knock_distance: tuple[float, float] = (20.0, 40.0)  #: a knocked cylinder flies this far
    #: With the arm lowered: fraction of each sensor's reflected signal blocked and counts added by
    #: the arm/fingers in front (WSU: all but the two rear sensors are obstructed; moderate model).
    arm_ir_block: tuple[float, ...] = (0.3, 0.7, 0.9, 0.9, 0.7, 0.3, 0.0, 0.0)
    arm_ir_reflect: tuple[float, ...] = (20.0, 120.0, 350.0, 350.0, 120.0, 20.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------------------------
    @property
    def robot_radius(self) -> float:
        """Body radius (mm)."""
        return self.robot_diameter / 2.0

    @property
    def object_radius(self) -> float:
        """Cylinder radius (mm)."""
        return self.object_diameter / 2.0

    def validate(self) -> None:
        """Raise :class:`MockPhysicsError` naming the first inconsistent field."""
        positive = (
            "arena_width",
            "arena_height",
            "object_diameter",
            "robot_diameter",
            "wheel_base",
            "mm_per_pulse",
            "tick",
            "speed_slew",
            "ir_range",
            "ir_lobe_half_width",
            "arm_travel_time",
            "finger_time",
            "finger_opening",
            "finger_length",
            "light_half_distance",
            "pwm_time_constant",
            "arm_tip_height_up",
            "ir_response_max",
            "ir_threshold_distance",
            "ir_response_exponent",
            "ir_object_reflectivity",
        )
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise MockPhysicsError(f"MockConfig.{name} must be a positive number, got {value!r}")
        non_negative = (
            "wall_height",
            "object_height",
            "motor_asymmetry",
            "slip",
            "slip_noise",
            "ir_gain_spread",
            "ir_noise",
            "ir_offset_max",
            "ambient_noise",
            "adc_noise",
            "barrier_noise",
            "ir_incidence_exponent",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise MockPhysicsError(f"MockConfig.{name} must be >= 0, got {value!r}")
        if self.slip >= 1:
            raise MockPhysicsError(f"MockConfig.slip must be < 1, got {self.slip!r}")
        b = self.blocked_slip
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b) or not 0 <= b <= 1:
            raise MockPhysicsError(f"MockConfig.blocked_slip must be a share 0..1, got {b!r}")
        if self.k_convention not in K_CONVENTIONS:
            raise MockPhysicsError(f"MockConfig.k_convention must be one of {K_CONVENTIONS}, got {self.k_convention!r}")
        if len(self.ir_poses) != 8 or any(len(p) != 3 for p in self.ir_poses):
            raise MockPhysicsError("MockConfig.ir_poses must be 8 (x, y, direction) triples")
        for name in ("arm_ir_block", "arm_ir_reflect"):
            if len(getattr(self, name)) != 8:
                raise MockPhysicsError(f"MockConfig.{name} must have 8 values")
        if len(self.adc_levels) != 6:
            raise MockPhysicsError("MockConfig.adc_levels must have 6 values (channels 0..5)")
        if self.ir_rays < 1:
            raise MockPhysicsError(f"MockConfig.ir_rays must be >= 1, got {self.ir_rays!r}")
        if not (0 <= self.arm_top < self.arm_up < self.arm_floor <= self.arm_max <= 255):
            raise MockPhysicsError(
                "MockConfig arm positions must satisfy 0 <= arm_top < arm_up < arm_floor <= arm_max <= 255"
            )
        if not (self.arm_top <= self.arm_initial <= self.arm_max):
            raise MockPhysicsError("MockConfig.arm_initial must lie between arm_top and arm_max")
        if self.finger_opening <= self.object_diameter:
            raise MockPhysicsError("MockConfig.finger_opening must be wider than object_diameter (else nothing fits)")
        if self.head_distance - self.finger_length / 2 - self.finger_thickness < self.robot_radius:
            raise MockPhysicsError(
                "MockConfig: the palm bar (head_distance - finger_length/2 - finger_thickness) reaches into "
                "the body: shorten finger_length"
            )
        if 2 * self.robot_diameter >= min(self.arena_width, self.arena_height):
            raise MockPhysicsError("MockConfig arena is too small for the robot")
        if len(self.default_profile) != 4:
            raise MockPhysicsError("MockConfig.default_profile must be (max_l, acc_l, max_r, acc_r)")

    def as_dict(self) -> dict:
        """All fields as plain Python values (tuples become lists)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = _plain(value)
        return out


#: The gripper's geometry and motor times that a ``mock://`` URL (``mock://?finger_opening=40&grasp_tolerance=8``)
#: or ``khepera mock serve --gripper-geometry finger_opening=40,grasp_tolerance=8`` may set: MockConfig fields,
#: mm and seconds. The mock's own checks apply (``MockConfig.validate``: the fingers wider than the cylinder, the
#: palm bar in front of the body, ...).
GRIPPER_KEYS = (
    "head_distance",
    "finger_length",
    "finger_opening",
    "finger_thickness",
    "grasp_tolerance",
    "arm_travel_time",
    "finger_time",
)


def gripper_overrides(values) -> dict:
    """``{key: text or number}`` for :data:`GRIPPER_KEYS` as MockConfig keyword arguments (floats), checked by
    building a MockConfig with them; raises :class:`MockPhysicsError` naming the key (one line)."""
    if isinstance(values, str):
        values = parse_gripper_spec(values)
    out = {}
    for key, value in dict(values).items():
        if key not in GRIPPER_KEYS:
            raise MockPhysicsError(f"unknown gripper key {key!r}; known: {', '.join(GRIPPER_KEYS)}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise MockPhysicsError(f"gripper key {key!r} must be a number (mm or s), got {value!r}") from None
        if isinstance(value, bool) or not math.isfinite(number):
            raise MockPhysicsError(f"gripper key {key!r} must be a finite number, got {value!r}")
        out[key] = number
    MockConfig(**out)  # the mock's own consistency checks, naming the field
    return out


def parse_gripper_spec(text: str) -> dict:
    """``"finger_opening=40,grasp_tolerance=8"`` as a dict of texts (checked by :func:`gripper_overrides`)."""
    out = {}
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise MockPhysicsError(f"gripper geometry {text!r}: expected key=value pairs separated by commas")
        if key.strip() in out:
            raise MockPhysicsError(f"gripper geometry {text!r}: {key.strip()!r} given twice")
        out[key.strip()] = value.strip()
    return out


def _plain(value):
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


__all__ = [
    "MockConfig",
    "MockPhysicsError",
    "K_CONVENTIONS",
    "DEFAULT_IR_POSES",
    "GRIPPER_KEYS",
    "gripper_overrides",
    "parse_gripper_spec",
]
