"""Value types returned by the driver, and the documented protocol conventions."""

from __future__ import annotations

import enum
from typing import NamedTuple

from .errors import KheperaValueError

__all__ = [
    "Version",
    "GripperVersion",
    "ControlMode",
    "WheelStatus",
    "MotionStatus",
    "KConvention",
    "LedAction",
    "BusWriteOrder",
]


class Version(NamedTuple):
    """Reply to ``B``: ROM (BIOS) and protocol versions as printed, e.g. ``("5.02", "5.01")``."""

    bios: str
    protocol: str


class GripperVersion(NamedTuple):
    """Reply to ``T,1,B``: gripper turret software version and revision."""

    version: int
    revision: int


class ControlMode(enum.Enum):
    """Motion-controller mode of one wheel."""

    SPEED = "speed"
    POSITION = "position"


class WheelStatus(NamedTuple):
    """One wheel's triplet of the ``K`` reply, interpreted with a :class:`KConvention`.

    Attributes:
        on_target: the target flag is 1 (position reached).
        mode: speed or position control.
        error: the controller's error value as reported (target - actual, per KSim).
        raw_target, raw_mode: the values as received.
    """

    on_target: bool
    mode: ControlMode
    error: int
    raw_target: int
    raw_mode: int


class MotionStatus(NamedTuple):
    """Reply to ``K``: the left and right wheel status."""

    left: WheelStatus
    right: WheelStatus


class KConvention(str, enum.Enum):
    """How to read the UNVERIFIED mode value of the ``K`` reply (protocol reference, section 2.1).

    Both conventions read the first value of a triplet as 1 = at target. They differ on the
    second value:

    - ``KMATLAB`` (default; K-Team's kMatlab ``kStatus``): 1 = speed mode, anything else = position.
    - ``KIKS`` (the KiKS simulator): 0 = speed mode, anything else (1) = position.
    """

    KMATLAB = "kmatlab"
    KIKS = "kiks"

    @classmethod
    def coerce(cls, value: KConvention | str) -> KConvention:
        """Accept a member or its name/value (case-insensitive)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            try:
                return cls(value.lower())
            except ValueError:
                pass
        raise KheperaValueError(f"k_convention must be 'kmatlab' or 'kiks', got {value!r}")

    @property
    def speed_mode_value(self) -> int:
        """The mode value that means speed control."""
        return 1 if self is KConvention.KMATLAB else 0

    def wheel(self, target: int, mode: int, error: int) -> WheelStatus:
        """Interpret one triplet."""
        m = ControlMode.SPEED if mode == self.speed_mode_value else ControlMode.POSITION
        return WheelStatus(target == 1, m, error, target, mode)


class LedAction(enum.IntEnum):
    """Second argument of ``L``."""

    OFF = 0
    ON = 1
    TOGGLE = 2


class BusWriteOrder(str, enum.Enum):
    """Argument order of ``W`` (protocol reference, section 2.1).

    ``DATA_FIRST`` (default: kMatlab, RoadNarrows, uKOS) sends ``W,data,addr``;
    ``ADDRESS_FIRST`` (KheperaInterface) sends ``W,addr,data``.
    """

    DATA_FIRST = "data_first"
    ADDRESS_FIRST = "address_first"

    @classmethod
    def coerce(cls, value: BusWriteOrder | str) -> BusWriteOrder:
        """Accept a member or its value (case-insensitive)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            try:
                return cls(value.lower())
            except ValueError:
                pass
        raise KheperaValueError(f"bus_write_order must be 'data_first' or 'address_first', got {value!r}")
