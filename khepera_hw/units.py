"""Conversions between robot units (encoder pulses, speed units) and millimetres."""

from __future__ import annotations

from dataclasses import dataclass

from .validate import check_number

__all__ = ["Units"]


@dataclass(frozen=True)
class Units:
    """Robot-unit conversions.

    Attributes:
        mm_per_pulse: distance per encoder pulse; 0.08 mm (RoadNarrows, Pyro, CKNet; kMatlab
            says 1/12 mm and KiKS 0.082 mm, so it is a parameter).
        mm_s_per_speed_unit: speed of one ``D``/``E`` unit (1 pulse per 10 ms); 8 mm/s.
    """

    mm_per_pulse: float = 0.08
    mm_s_per_speed_unit: float = 8.0

    def __post_init__(self) -> None:
        check_number("mm_per_pulse", self.mm_per_pulse, positive=True)
        check_number("mm_s_per_speed_unit", self.mm_s_per_speed_unit, positive=True)

    def pulses_to_mm(self, pulses: float) -> float:
        """Encoder pulses to millimetres."""
        return pulses * self.mm_per_pulse

    def mm_to_pulses(self, mm: float) -> int:
        """Millimetres to the nearest whole number of pulses."""
        return int(round(check_number("mm", mm) / self.mm_per_pulse))

    def speed_to_mm_s(self, units: float) -> float:
        """Speed units (pulses per 10 ms) to mm/s."""
        return units * self.mm_s_per_speed_unit

    def mm_s_to_speed(self, mm_s: float) -> int:
        """mm/s to the nearest whole speed unit (not clamped; ``set_speed`` clamps)."""
        return int(round(check_number("mm_s", mm_s) / self.mm_s_per_speed_unit))
