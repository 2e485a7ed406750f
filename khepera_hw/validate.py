"""Small argument checkers shared by the driver modules (they raise KheperaValueError)."""

from __future__ import annotations

import math
import numbers

from .errors import KheperaValueError

__all__ = ["check_int", "clamp_int", "check_number"]


def _as_int(name: str, value: object) -> int:
    if type(value) is int:  # fast path
        return value  # type: ignore[return-value]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise KheperaValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


def check_int(name: str, value: object, lo: int, hi: int) -> int:
    """Return ``value`` as int if it is an integer in ``lo..hi``, else raise naming ``name``."""
    v = _as_int(name, value)
    if v < lo or v > hi:
        raise KheperaValueError(f"{name} must be in {lo}..{hi}, got {v}")
    return v


def clamp_int(name: str, value: object, lo: int, hi: int) -> int:
    """Return ``value`` as int clamped to ``lo..hi``; a non-integer raises naming ``name``."""
    v = _as_int(name, value)
    return lo if v < lo else hi if v > hi else v


def check_number(name: str, value: object, *, positive: bool = False, minimum: float | None = None) -> float:
    """Return ``value`` as a finite float (optionally > 0 or >= ``minimum``), else raise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise KheperaValueError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise KheperaValueError(f"{name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise KheperaValueError(f"{name} must be > 0, got {value!r}")
    if minimum is not None and v < minimum:
        raise KheperaValueError(f"{name} must be >= {minimum}, got {value!r}")
    return v
