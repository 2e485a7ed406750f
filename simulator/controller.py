"""The paper's controller: a 5 x 4 perceptron (section 4.1), one implementation for simulator and robot.

Inputs (from the 9-value observation ``[s0..s7, barrier]``, IR normalised to 0..1 = raw / 1023):

====  ===================================  ==========================
x0    s2 (front-left-centre)               "the two frontal sensors"
x1    s3 (front-right-centre)
x2    (s0 + s1) / 2 (left, front-left)     "the average activation of the two
x3    (s4 + s5) / 2 (front-right, right)    left and right lateral sensors"
x4    barrier (1 while the gripper holds)  "the barrier light sensor"
====  ===================================  ==========================

Outputs: ``y = logistic(W x + b)`` for four units: left wheel, right wheel, pick-up trigger, release
trigger. Parameters (24): ``params[5*o + k]`` is the weight from input k to output o (20 weights,
output-major), ``params[20 + o]`` the bias of output o.

A wheel output y in [0, 1] selects motor state ``min(floor(y * n), n - 1)`` of the motor table's n states
for that wheel (equal-width bins over [0, 1]); a trigger fires when its output exceeds the threshold.

:func:`forward` and :func:`decode` are numba-compiled and used inside the simulator's kernel; Python
calls them too (one robot at a time), e.g. through :class:`PerceptronController` on the real robot.
Other controllers (inputs by name, a hidden layer, Elman, tanh) are :mod:`simulator.network`, whose
``PAPER`` architecture is this perceptron (its forward pass is :func:`forward`), and
:class:`PerceptronController` is ``NetworkController(PAPER, ...)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional, Sequence

import numpy as np
from numba import njit

from simulator.errors import SimulatorError

__all__ = [
    "N_INPUTS",
    "N_OUTPUTS",
    "N_WEIGHTS",
    "FIXED_WEIGHTS",
    "Action",
    "PerceptronController",
    "decode",
    "forward",
    "inputs",
    "observation_from_readings",
    "random_weights",
    "check_weights",
]

N_INPUTS = 5
N_OUTPUTS = 4
N_WEIGHTS = N_INPUTS * N_OUTPUTS + N_OUTPUTS  # 24 = 20 weights + 4 biases
RAW_FULL_SCALE = 1023.0

#: A fixed demonstration genome (``khepera simulate fixed``), not a tuned result: the best of a quick
#: 400-generation truncation GA (100 individuals, 20 x 5 offspring, Gaussian mutation sd 1 on 10 % of the
#: parameters, seed 0) on the real Evorobot tables (wall.sam, small.sam, motor.sam) in the paper's world.
#: Over 5 x 500 steps it makes about 10-20 pick-up attempts, 1 success and 0.5 releases outside on
#: average, on those tables and on the embedded defaults. The evolution issue makes real ones.
FIXED_WEIGHTS: tuple[float, ...] = (
    # inputs:       s2,    s3,  left, right, barrier
    1.14,
    -0.31,
    -8.71,
    -8.61,
    -9.95,  # left wheel
    0.19,
    -2.68,
    6.47,
    2.09,
    -3.7,  # right wheel
    -1.03,
    10.0,
    -1.93,
    -3.34,
    8.4,  # pick-up trigger
    3.05,
    3.47,
    -1.73,
    3.31,
    1.16,  # release trigger
    1.7,
    3.42,
    -7.54,
    -4.4,  # biases: left, right, pick-up, release
)


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def forward(params: np.ndarray, observation: np.ndarray, out: np.ndarray) -> None:
    """The perceptron's forward pass: ``out[0..3] = logistic(W x + b)`` with x from ``observation[0..8]``.

    ``params`` (24,), ``observation`` (9,) = 8 IR values in 0..1 and the barrier, ``out`` (4,) written.
    """
    x0 = observation[2]
    x1 = observation[3]
    x2 = 0.5 * (observation[0] + observation[1])
    x3 = 0.5 * (observation[4] + observation[5])
    x4 = observation[8]
    for o in range(4):
        k = 5 * o
        a = (
            params[20 + o]
            + params[k] * x0
            + params[k + 1] * x1
            + params[k + 2] * x2
            + params[k + 3] * x3
            + params[k + 4] * x4
        )
        out[o] = 1.0 / (1.0 + math.exp(-a))


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def decode(out: np.ndarray, n_left: int, n_right: int, threshold: float) -> tuple[int, int, bool, bool]:
    """Outputs -> (left state index, right state index, pick-up fires, release fires)."""
    li = int(out[0] * n_left)
    if li >= n_left:
        li = n_left - 1
    if li < 0:
        li = 0
    ri = int(out[1] * n_right)
    if ri >= n_right:
        ri = n_right - 1
    if ri < 0:
        ri = 0
    return li, ri, out[2] > threshold, out[3] > threshold


def inputs(observation: Sequence[float]) -> np.ndarray:
    """The 5 network inputs of an observation (documentation and checks; :func:`forward` inlines this)."""
    o = np.asarray(observation, dtype=float)
    return np.array([o[2], o[3], 0.5 * (o[0] + o[1]), 0.5 * (o[4] + o[5]), o[8]])


def check_weights(weights: object, *, batch: bool = False) -> np.ndarray:
    """``weights`` as a float64 array of shape (24,) or (n, 24) when ``batch``; raises SimulatorError."""
    try:
        arr = np.array(weights, dtype=float)
    except (TypeError, ValueError):
        raise SimulatorError(f"weights must be numbers, got {type(weights).__name__}") from None
    if batch:
        if arr.ndim == 1 and arr.size == N_WEIGHTS:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != N_WEIGHTS or arr.shape[0] < 1:
            raise SimulatorError(
                f"weights must have shape (n, {N_WEIGHTS}) (20 weights + 4 biases per robot), got {arr.shape}"
            )
    elif arr.shape != (N_WEIGHTS,):
        raise SimulatorError(f"weights must have {N_WEIGHTS} values (20 weights + 4 biases), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimulatorError("weights must be finite (found NaN or inf)")
    return np.ascontiguousarray(arr)


def random_weights(n: int, seed: int, scale: float = 5.0) -> np.ndarray:
    """``n`` random genomes, uniform in [-scale, scale] (Evorobot's default weight range is 5)."""
    if n < 1:
        raise SimulatorError(f"n must be >= 1, got {n}")
    return np.random.default_rng(seed).uniform(-scale, scale, size=(n, N_WEIGHTS))


def observation_from_readings(ir_raw: Sequence[float], holding: bool) -> np.ndarray:
    """A controller observation from a real (or mock) robot: 8 raw IR readings 0..1023 and the barrier.

    ``holding`` is the optical barrier read as a flag (the mock reads about 230 of 255 when the object is
    between the fingers; a threshold of 100 is Pyro's).
    """
    raw = np.asarray(ir_raw, dtype=float)
    if raw.shape != (8,):
        raise SimulatorError(f"ir_raw must have 8 readings, got shape {raw.shape}")
    obs = np.empty(9)
    obs[:8] = np.clip(raw / RAW_FULL_SCALE, 0.0, 1.0)
    obs[8] = 1.0 if holding else 0.0
    return obs


class Action(NamedTuple):
    """What the controller asks for in one step."""

    left_index: int
    right_index: int
    left_speed: float
    right_speed: float
    pickup: bool
    release: bool
    outputs: np.ndarray


class PerceptronController:
    """The perceptron bound to one genome and a motor table's speed grid (for the robot harness).

    A :class:`simulator.network.NetworkController` of the paper's architecture
    (:data:`simulator.network.PAPER`): the same numba forward pass as the simulator's kernel.

    Args:
        weights: 24 parameters (see the module docstring).
        speeds_left, speeds_right: the motor table's states (Khepera speed units), e.g. ``motor.speeds_left``.
        threshold: trigger threshold of the pick-up and release outputs.
    """

    def __init__(
        self,
        weights: Sequence[float],
        speeds_left: Sequence[float],
        speeds_right: Optional[Sequence[float]] = None,
        threshold: float = 0.5,
    ) -> None:
        from simulator.network import PAPER, NetworkController  # network.py builds on this module

        self.weights = check_weights(weights)
        self.speeds_left = np.asarray(speeds_left, dtype=float)
        self.speeds_right = self.speeds_left if speeds_right is None else np.asarray(speeds_right, dtype=float)
        if (
            self.speeds_left.ndim != 1
            or self.speeds_left.size < 1
            or self.speeds_right.ndim != 1
            or self.speeds_right.size < 1
        ):
            raise SimulatorError("speeds_left and speeds_right must be non-empty 1-D sequences of motor states")
        if not 0.0 < threshold < 1.0:
            raise SimulatorError(f"threshold must lie strictly between 0 and 1, got {float(threshold)!r}")
        self.threshold = float(threshold)
        self.network = NetworkController(
            PAPER,
            self.weights,
            self.speeds_left.size,
            self.speeds_right.size,
            self.threshold,
            speeds_left=self.speeds_left,
            speeds_right=self.speeds_right,
        )

    def reset(self) -> None:
        """Start an epoch (the perceptron keeps no state; here for the same calls as NetworkController)."""
        self.network.reset()

    def act(self, observation: Sequence[float]) -> Action:
        """One step: the 9-value observation (see :func:`observation_from_readings`) -> an :class:`Action`."""
        return self.network.act(observation)
