"""Robust per-pose statistics: reject readings that disagree with the others (median / MAD rule).

Why: the serial line has no checksum. The driver rejects every reply that is malformed or out of range and
resends, but a digit corrupted into another digit (``n,12,...`` arriving as ``n,72,...``) is a valid reply.
Nothing on the line can tell it from a real reading. What *can* tell it is the other readings of the same
pose: the robot stands still while they are taken, so they differ only by sensor noise.

The rule, for the readings of one pose (rows = readings, columns = sensors):

* ``median`` and ``MAD`` (median absolute deviation from the median) per sensor;
* threshold per sensor ``tau = max(k * 1.4826 * MAD, floor)`` (1.4826 MAD estimates the noise's standard
  deviation for Gaussian noise; ``floor`` keeps a sensor whose readings happen to agree exactly, e.g. a
  saturated 1023, from rejecting every small difference);
* a reading is rejected as a whole (one reading gives all 8 sensors, so a pose keeps one count) when any
  sensor is more than ``tau`` from its median.

Limit (documented in docs/calibration.md): a corruption that changes a value by less than ``tau`` - every
units-digit change, and tens-digit changes on a noisy sensor - stays, and shifts that pose's mean by at most
``tau / n``. With 1 or 2 readings per pose nothing can be outvoted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from calibration.runtime import check_number

__all__ = ["OutlierRule", "MAD_TO_SIGMA"]

MAD_TO_SIGMA = 1.4826
"""MAD x this = standard deviation, for Gaussian noise."""


@dataclass(frozen=True)
class OutlierRule:
    """Median/MAD rejection of whole readings (see the module docstring).

    Attributes:
        k: threshold in estimated standard deviations (default 4.5: genuine Gaussian noise is rejected in
            well under 1 % of readings).
        floor: smallest threshold, in the readings' units (default 10 IR counts: above the mock's and a
            real Khepera's background noise of a few counts).
    """

    k: float = 4.5
    floor: float = 10.0

    def __post_init__(self) -> None:
        check_number("outlier_k", self.k, positive=True)
        check_number("outlier_floor", self.floor, minimum=0.0)

    def thresholds(self, samples: np.ndarray, floor: Optional[ArrayLike] = None) -> np.ndarray:
        """Per-column threshold ``tau`` for these readings (``floor`` overrides the rule's, per column)."""
        arr = np.asarray(samples, dtype=float)
        return self._tau(arr, np.median(arr, axis=0), floor)

    def _tau(self, arr: np.ndarray, med: np.ndarray, floor: Optional[ArrayLike]) -> np.ndarray:
        mad = np.median(np.abs(arr - med), axis=0)
        return np.maximum(self.k * MAD_TO_SIGMA * mad, self.floor if floor is None else np.asarray(floor, float))

    def keep_mask(self, samples: np.ndarray, floor: Optional[ArrayLike] = None) -> np.ndarray:
        """Boolean per reading: True = kept. With fewer than 3 readings all are kept (nothing to outvote).

        ``floor`` (scalar or one value per column) replaces the rule's floor, for columns in other units.
        """
        arr = np.asarray(samples, dtype=float)
        if arr.ndim != 2:
            raise ValueError(f"samples must be 2-D (readings x sensors), got shape {arr.shape}")
        if arr.shape[0] < 3:
            return np.ones(arr.shape[0], dtype=bool)
        med = np.median(arr, axis=0)
        tau = self._tau(arr, med, floor)
        return ~np.any(np.abs(arr - med) > tau, axis=1)

    def split(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kept readings, rejected readings)."""
        arr = np.asarray(samples, dtype=float)
        mask = self.keep_mask(arr)
        return arr[mask], arr[~mask]
