"""The simulator's Python API: a batch of robots stepped together, and the fused evaluation of genomes.

>>> sim = Simulator(load_tables("tables/"), n_robots=100)
>>> obs = sim.reset(seed=1)                        # (100, 9): 8 IR in 0..1 and the barrier
>>> result = sim.step(actions)                     # actions (100, 4): left state, right state, pick-up, release
>>> res = sim.evaluate(weights, epochs=5, steps=500, seed=7)   # weights (n, 24); perceptron in the kernel

Each robot lives alone in its own copy of the arena. Robot i's random stream in an epoch is derived from
(seed, stream id, epoch), stream id i by default, so results do not depend on the batch size or the
number of threads. ``evaluate`` is exactly a reset per epoch followed by ``steps`` steps of the
controller through :meth:`Simulator.step` (a test checks it); it only runs faster.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Optional, Sequence

import numpy as np

from khepera_common.checks import bind
from simulator import kernel
from simulator.errors import SimulatorError
from simulator.events import EVENT_KINDS, N_EVENTS
from simulator.layout import (
    ACC_TERMS,
    I_AVOIDANCE,
    I_BEARING,
    I_BLOCKED,
    I_BUSY,
    I_FRONT,
    I_GAP,
    I_GRASPABLE,
    I_HOLD,
    I_IR_MAX,
    I_NEAR,
    I_PROXIMITY,
    I_SPEED,
    I_SPEED_DIFF,
    N_ACC,
    N_INFO,
    N_OBS,
    N_PARAMS,
    N_STATE,
    P_ABIN,
    P_BO_MM,
    P_BO_N,
    P_DBIN,
    P_DELAY,
    P_FRONT,
    P_GAIN_JIT,
    P_GRIPPER_ON,
    P_H,
    P_HEAD,
    P_MN_AMP,
    P_MN_KIND,
    P_NEAR,
    P_OPEN,
    P_PALM,
    P_PU_CLOSE,
    P_PU_LOWER,
    P_PU_RAISE,
    P_R,
    P_RE_LOWER,
    P_RE_OPEN,
    P_RE_RAISE,
    P_SN_AMP,
    P_SN_KIND,
    P_SPAWN_ROBOT,
    P_SPAWN_WALL,
    P_START_CLR,
    P_TARGET_ON,
    P_THICK,
    P_THRESH,
    P_TIP,
    P_TOL,
    P_TR,
    P_W,
    P_WGM,
    S_C,
    S_CONTACT,
    S_H,
    S_HOLD,
    S_OUTSIDE,
    S_PROC,
    S_PSTEP,
    S_S,
    S_SPAWNS,
    S_STEP,
    S_TX,
    S_TY,
    S_X,
    S_Y,
)
from simulator.network import (
    AMBIENT_DARK,
    PAPER,
    Architecture,
    NetworkController,
    check_ambient,
    check_parameters,
    new_scratch,
)
from simulator.tables import SimTables
from simulator.world import CONTROL_STEP_S, MOTOR_NOISE_KINDS, SENSOR_NOISE_KINDS, World

__all__ = [
    "Simulator",
    "StepResult",
    "EvaluationResult",
    "Trace",
    "world_params",
    "world_arrays",
    "sensor_noise_model",
    "INFO_FIELDS",
    "AVOIDANCE_TERMS",
]

INFO_FIELDS: tuple[str, ...] = (
    "target_gap_mm",
    "target_bearing_deg",
    "near",
    "front",
    "graspable",
    "proximity",
    "blocked",
    "busy",
    "holding",
    "wheel_speed",
    "wheel_difference",
    "ir_max",
    "avoidance",
)
"""Keys of :attr:`StepResult.info`, one (n,) array each (docs/simulator.md, "Events and the quantities a
fitness needs")."""
_INFO_COLUMNS = (
    I_GAP,
    I_BEARING,
    I_NEAR,
    I_FRONT,
    I_GRASPABLE,
    I_PROXIMITY,
    I_BLOCKED,
    I_BUSY,
    I_HOLD,
    I_SPEED,
    I_SPEED_DIFF,
    I_IR_MAX,
    I_AVOIDANCE,
)
AVOIDANCE_TERMS: tuple[str, ...] = ("wheel_speed_sum", "wheel_difference_sum", "ir_max_sum", "avoidance_sum")
"""The terms of Floreano & Mondada's (1994) obstacle-avoidance fitness in :attr:`EvaluationResult.terms`,
each summed over an epoch's steps (divide by ``steps`` for the per-step mean): V, dv, i and
V (1 - sqrt(dv)) (1 - i) (docs/simulator.md, "Events and the quantities a fitness needs")."""
_FLAG_FIELDS = {"near", "front", "graspable", "blocked", "busy", "holding"}
_U64 = 2**64
_check = bind(SimulatorError)
PARALLEL_STEP_MIN = 2048
"""Batches of at least this many robots are reset and stepped on all threads; smaller ones on one (a parallel
launch costs tens of microseconds, more on a busy machine - more than stepping a thousand robots)."""
_NO_WEIGHTS = np.zeros((1, 24))
_NO_ACTIONS = np.zeros((1, 4), dtype=np.int64)


def world_params(world: World) -> np.ndarray:
    """The kernel's parameter vector of a world (layout ``simulator.layout.P_*``).

    ``sensors.noise_scale`` is folded into ``P_SN_AMP`` (the amplitude times the scale; for the ``measured``
    noise, the scale itself: it multiplies the tables' sd), so a scale of 1 leaves the paper's value exact.
    """
    p = np.zeros(N_PARAMS)
    g = world.gripper
    p[P_W], p[P_H] = world.arena.width_mm, world.arena.height_mm
    p[P_R], p[P_TR] = world.robot_radius_mm, world.target_radius_mm
    p[P_HEAD], p[P_PALM], p[P_TIP] = g.head_distance_mm, g.palm_x_mm, g.tip_x_mm
    p[P_THICK], p[P_OPEN], p[P_TOL], p[P_WGM] = (
        g.finger_thickness_mm,
        g.finger_opening_mm,
        g.grasp_tolerance_mm,
        g.wall_grasp_margin_mm,
    )
    pu, re = world.pickup, world.release
    p[P_BO_MM], p[P_BO_N] = pu.backoff_mm, pu.backoff_steps
    p[P_PU_LOWER], p[P_PU_CLOSE], p[P_PU_RAISE] = pu.lower_steps, pu.close_steps, pu.raise_steps
    p[P_RE_LOWER], p[P_RE_OPEN], p[P_RE_RAISE] = re.lower_steps, re.open_steps, re.raise_steps
    s, m = world.sensors, world.motors
    p[P_SN_KIND] = SENSOR_NOISE_KINDS.index(s.noise.kind)
    p[P_SN_AMP] = s.noise_scale if s.noise.kind == "measured" else s.noise.amplitude * s.noise_scale
    p[P_GAIN_JIT] = s.gain_jitter
    p[P_DELAY] = world.controller.action_delay_ms / (1000.0 * CONTROL_STEP_S)
    p[P_TARGET_ON] = 1.0 if world.target.present else 0.0
    p[P_GRIPPER_ON] = 1.0 if world.gripper.present else 0.0
    p[P_DBIN] = 0 if s.distance_binning == "nearest" else 1
    p[P_ABIN] = 0 if s.angle_binning == "nearest" else 1
    p[P_MN_KIND] = MOTOR_NOISE_KINDS.index(m.noise.kind)
    p[P_MN_AMP] = m.noise.amplitude
    p[P_THRESH] = world.controller.threshold
    p[P_NEAR], p[P_FRONT] = world.fitness_terms.near_mm, world.fitness_terms.front_deg
    p[P_START_CLR] = world.robot.start_wall_clearance_mm
    p[P_SPAWN_WALL] = world.target.spawn_wall_clearance_mm
    p[P_SPAWN_ROBOT] = world.target.spawn_robot_clearance_mm
    return p


def sensor_noise_model(tables: SimTables, world: World) -> str:
    """One line saying which sensor noise these tables and this world give (for the measured noise, whether
    the tables hold a spread or the world's amplitude stands in for it)."""
    s = world.sensors
    scale = "" if s.noise_scale == 1.0 else f" x noise_scale {s.noise_scale:g}"
    jitter = f"; sensor gains jittered per epoch in 1 +- {s.gain_jitter:g}" if s.gain_jitter > 0 else ""
    kind, a = s.noise.kind, s.noise.amplitude
    if kind == "none":
        text = "no sensor noise"
    elif kind == "uniform":
        text = f"uniform sensor noise U(-{a:g}, {a:g}){scale}"
    elif kind == "gaussian":
        text = f"gaussian sensor noise N(0, {a:g}){scale}"
    elif tables.has_spread:
        text = (
            f"measured sensor noise: N(0, the IR tables' per-pose sd){scale}; a pose read fewer than twice "
            f"takes sd {a:g}"
        )
    else:
        text = (
            f"measured sensor noise asked, but the IR tables hold no spread (one reading per pose, as "
            f"Evorobot .sam files): every pose in range takes sd sensors.noise.amplitude = {a:g}{scale} instead"
        )
    return text + jitter


def world_arrays(tables: SimTables, world: World) -> tuple[np.ndarray, ...]:
    """The tables' kernel arrays for a world (:meth:`SimTables.kernel_arrays`): with the ``measured`` sensor
    noise the IR arrays carry each pose's sd (``sensors.noise.amplitude`` where a pose has none); a world
    asking for measured noise from tables without any spread gets a warning that says so."""
    s = world.sensors
    if s.noise.kind != "measured":
        return tables.kernel_arrays(s.distance_binning)
    if not tables.has_spread:
        warnings.warn(sensor_noise_model(tables, world), UserWarning, stacklevel=3)
    return tables.kernel_arrays(s.distance_binning, spread_fallback=s.noise.amplitude)


def _seed(seed: Any, what: str = "seed") -> np.uint64:
    return np.uint64(_check.check_int(what, seed, 0, _U64 - 1))


def _stream_ids(stream_ids: Optional[Sequence[int]], n: int) -> np.ndarray:
    if stream_ids is None:
        return np.arange(n, dtype=np.uint64)
    try:
        ids = np.asarray(stream_ids)
    except (TypeError, ValueError):
        raise SimulatorError("stream_ids must be a sequence of integers") from None
    if ids.shape != (n,) or ids.dtype.kind not in "iu":
        raise SimulatorError(
            f"stream_ids must be {n} integers (one per robot), got shape {ids.shape} dtype {ids.dtype}"
        )
    if ids.dtype.kind == "i" and (ids < 0).any():
        raise SimulatorError("stream_ids must be >= 0")
    return ids.astype(np.uint64)


class StepResult(NamedTuple):
    """What :meth:`Simulator.step` returns (copies; the simulator keeps its own arrays)."""

    observation: np.ndarray
    """(n, 9): IR sensors s0..s7 normalised to 0..1 (raw / 1023) with noise, then the barrier (0 or 1)."""
    events: np.ndarray
    """(n, 8) int: this step's event counts, columns in the order of :data:`simulator.events.EVENT_KINDS`."""
    info: dict[str, np.ndarray]
    """Per-step quantities, keys :data:`INFO_FIELDS`, each (n,)."""


@dataclass
class EvaluationResult:
    """Per robot and epoch: the event counts and the quantities a fitness function weighs.

    Attributes:
        events: (n, epochs, 8) int64, columns as :data:`simulator.events.EVENT_KINDS`.
        terms: name -> (n, epochs) float64, names :data:`simulator.layout.ACC_TERMS`:
            ``near_steps`` (target on the floor within near_mm), ``front_steps`` (near and within front_deg
            of the heading), ``graspable_steps`` (a pick-up now would grip it), ``holding_steps``,
            ``proximity_sum`` (sum of max(0, 1 - gap/near_mm)), ``blocked_steps`` (moves refused by a
            wall), ``busy_steps`` (steps run by a procedure); and the obstacle-avoidance terms of Floreano &
            Mondada (1994), :data:`AVOIDANCE_TERMS`, sums over the epoch's steps of: ``wheel_speed_sum`` V =
            (|left| + |right|) / 2 of the commanded wheel speeds, each divided by the motor table's highest
            |speed| (0..1; 0 in a procedure step), ``wheel_difference_sum`` dv = |left - right| / 2 on the
            same scale (0..1), ``ir_max_sum`` i = the highest of s0..s7 (0..1, with noise) in the observation
            the step's command was computed from, ``avoidance_sum`` V (1 - sqrt(dv)) (1 - i). Their
            fitness is ``avoidance_sum / steps``, averaged over the epochs.
    """

    events: np.ndarray
    terms: dict[str, np.ndarray]
    epochs: int
    steps: int
    seed: int

    @property
    def n_robots(self) -> int:
        return int(self.events.shape[0])

    def event(self, kind: str) -> np.ndarray:
        """(n, epochs) counts of one event kind."""
        if kind not in EVENT_KINDS:
            raise SimulatorError(f"unknown event kind {kind!r} (known: {', '.join(EVENT_KINDS)})")
        return self.events[:, :, EVENT_KINDS.index(kind)]

    def totals(self) -> dict[str, np.ndarray]:
        """Every event kind and term summed over the epochs: name -> (n,)."""
        out = {k: self.events[:, :, j].sum(axis=1) for j, k in enumerate(EVENT_KINDS)}
        out.update({k: v.sum(axis=1) for k, v in self.terms.items()})
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EvaluationResult):
            return NotImplemented
        return (
            np.array_equal(self.events, other.events)
            and self.terms.keys() == other.terms.keys()
            and all(np.array_equal(self.terms[k], other.terms[k]) for k in self.terms)
        )

    @classmethod
    def _from_acc(cls, acc: np.ndarray, n: int, epochs: int, steps: int, seed: int) -> "EvaluationResult":
        acc = acc.reshape(n, epochs, N_ACC)
        events = np.rint(acc[:, :, :N_EVENTS]).astype(np.int64)
        terms = {name: acc[:, :, N_EVENTS + k].copy() for k, name in enumerate(ACC_TERMS)}
        return cls(events=events, terms=terms, epochs=epochs, steps=steps, seed=seed)


@dataclass
class Trace:
    """One robot's run, step by step (from :meth:`Simulator.run`): for plots and checks.

    Arrays have one row per step: ``x``, ``y``, ``heading_deg`` (after the step), ``target_x``,
    ``target_y``, ``holding``, ``epoch`` and ``events`` (steps, 8). ``start`` (epochs, 3) is each epoch's
    starting pose. ``result`` is the same run as an :class:`EvaluationResult` (one robot).
    """

    x: np.ndarray
    y: np.ndarray
    heading_deg: np.ndarray
    target_x: np.ndarray
    target_y: np.ndarray
    holding: np.ndarray
    epoch: np.ndarray
    events: np.ndarray
    start: np.ndarray
    result: EvaluationResult
    world: World = field(repr=False)

    def where(self, kind: str) -> np.ndarray:
        """(k, 3) rows (x, y, epoch) of the robot at the steps where ``kind`` happened (once per event)."""
        if kind not in EVENT_KINDS:
            raise SimulatorError(f"unknown event kind {kind!r} (known: {', '.join(EVENT_KINDS)})")
        counts = self.events[:, EVENT_KINDS.index(kind)].astype(int)
        idx = np.repeat(np.arange(counts.size), counts)
        return np.column_stack([self.x[idx], self.y[idx], self.epoch[idx]])


class Simulator:
    """A batch of ``n_robots`` robots, each alone in its own arena, stepped together.

    Args:
        tables: the calibration tables (:class:`~simulator.tables.SimTables`).
        world: the world (default: :meth:`World.paper`).
        n_robots: batch size of :meth:`reset` / :meth:`step` (:meth:`evaluate` takes any number).
        stream_ids: the random-stream id of each robot (default 0..n-1).
        architecture: the controller network :meth:`evaluate` and :meth:`run` use
            (:class:`simulator.network.Architecture`; default the paper's perceptron, ``PAPER``).
        ambient: what ``ambient*`` inputs read, one number or 8, normalised 0..1 (the tables have no light
            source, so a constant; default ``AMBIENT_DARK``, the Khepera's dark reading 500 / 1023).
    """

    def __init__(
        self,
        tables: SimTables,
        world: Optional[World] = None,
        n_robots: int = 1,
        stream_ids: Optional[Sequence[int]] = None,
        *,
        architecture: Architecture = PAPER,
        ambient: Any = AMBIENT_DARK,
    ) -> None:
        if not isinstance(tables, SimTables):
            raise SimulatorError(f"tables must be SimTables (simulator.load_tables), got {type(tables).__name__}")
        if world is None:
            world = World.paper()
        if not isinstance(world, World):
            raise SimulatorError(f"world must be a World (simulator.World / load_world), got {type(world).__name__}")
        n_robots = _check.positive_int("n_robots", n_robots)
        self.tables = tables
        self.world = world
        self.n_robots = int(n_robots)
        self.stream_ids = _stream_ids(stream_ids, self.n_robots)
        if not isinstance(architecture, Architecture):
            raise SimulatorError(
                f"architecture must be a simulator.network.Architecture, got {type(architecture).__name__}"
            )
        self.architecture = architecture
        self.ambient = check_ambient(ambient)
        self._arch = architecture.encode()
        self._mem = new_scratch(architecture, self.n_robots, self.ambient)
        self._P = world_params(world)
        self._arrays = world_arrays(tables, world)
        n = self.n_robots
        self._st = np.zeros((n, N_STATE))
        self._rng = np.zeros(n, dtype=np.uint64)
        self._obs = np.zeros((n, N_OBS))
        self._ev = np.zeros((n, N_EVENTS))
        self._info = np.zeros((n, N_INFO))
        self._acc = np.zeros((n, N_ACC))
        self._y = np.zeros((n, 4))
        self._action_top = np.array([tables.n_left, tables.n_right, 2, 2], dtype=np.int64)
        self._seed: Optional[np.uint64] = None
        self._epoch = -1

    # -- batch stepping -------------------------------------------------------------------------------

    @property
    def seed(self) -> Optional[int]:
        """The seed of the current run (None before the first reset)."""
        return None if self._seed is None else int(self._seed)

    @property
    def epoch(self) -> int:
        """The current epoch (0 after ``reset(seed=...)``, +1 at each further ``reset()``)."""
        return self._epoch

    def reset(self, *, seed: Optional[int] = None, epoch: Optional[int] = None) -> np.ndarray:
        """Start an epoch: random poses and targets; returns the observation (n, 9).

        ``reset(seed=S)`` starts run S at epoch 0 (or at ``epoch``); ``reset()`` goes on to the next epoch
        of the same run. The first reset needs a seed.
        """
        if seed is not None:
            self._seed = _seed(seed)
            self._epoch = -1
        elif self._seed is None:
            raise SimulatorError("the first reset() needs a seed: reset(seed=N)")
        if epoch is not None:
            self._epoch = _check.non_negative_int("epoch", epoch)
        else:
            self._epoch += 1
        self._run(kernel.MODE_RESET, self._epoch)
        self._ev[:] = 0
        self._info[:] = 0
        return self._obs.copy()

    def step(self, actions: Any) -> StepResult:
        """One 100 ms step of every robot.

        ``actions``: (n, 4) integers per robot: left motor state (0..n_left-1), right motor state
        (0..n_right-1), pick-up trigger (0/1), release trigger (0/1). Robots running a procedure ignore
        theirs. A single robot may pass a flat sequence of 4.
        """
        if self._epoch < 0:
            raise SimulatorError("step() before reset(seed=...)")
        self._run(kernel.MODE_STEP, self._epoch, actions=self._check_actions(actions))
        return StepResult(self._obs.copy(), np.rint(self._ev).astype(np.int64), self.info())

    def _run(self, mode: int, epoch: int, actions: Optional[np.ndarray] = None) -> None:
        run = kernel.run_batch if self.n_robots >= PARALLEL_STEP_MIN else kernel.run_serial
        run(
            mode,
            self._seed,
            self.stream_ids,
            epoch,
            1,
            1,
            _NO_WEIGHTS,
            self._arch,
            self._mem,
            _NO_ACTIONS if actions is None else actions,
            self._P,
            *self._arrays,
            self._st,
            self._rng,
            self._obs,
            self._ev,
            self._info,
            self._y,
            self._acc,
        )

    def _check_actions(self, actions: Any) -> np.ndarray:
        n = self.n_robots
        if isinstance(actions, np.ndarray) and actions.dtype == np.int64 and actions.shape == (n, 4):
            act = np.ascontiguousarray(actions)
        else:
            try:
                arr = np.asarray(actions)
            except (TypeError, ValueError):
                raise SimulatorError("actions must be an (n, 4) array of integers") from None
            if arr.ndim == 1 and n == 1:
                arr = arr[None, :]
            if arr.shape != (n, 4):
                raise SimulatorError(
                    f"actions must have shape ({n}, 4) (left state, right state, pick-up, release), got {arr.shape}"
                )
            if arr.dtype.kind == "b":
                arr = arr.astype(np.int64)
            if arr.dtype.kind == "f":
                if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
                    raise SimulatorError("actions must be whole numbers (motor state indices and 0/1 triggers)")
            elif arr.dtype.kind not in "iu":
                raise SimulatorError(f"actions must be integers, got dtype {arr.dtype}")
            act = np.ascontiguousarray(arr, dtype=np.int64)
        if ((act < 0) | (act >= self._action_top)).any():
            for col, name in enumerate(("left motor state", "right motor state", "pick-up trigger", "release trigger")):
                top = int(self._action_top[col])
                bad = (act[:, col] < 0) | (act[:, col] >= top)
                if bad.any():
                    k = int(np.argmax(bad))
                    raise SimulatorError(f"actions[{k}]: {name} {act[k, col]} out of range 0..{top - 1}")
        return act

    @property
    def observation(self) -> np.ndarray:
        """The current observation (n, 9) (a copy)."""
        return self._obs.copy()

    def info(self) -> dict[str, np.ndarray]:
        """The last step's per-step quantities (keys :data:`INFO_FIELDS`)."""
        out = {}
        for name, col in zip(INFO_FIELDS, _INFO_COLUMNS, strict=False):
            v = self._info[:, col].copy()
            out[name] = v.astype(bool) if name in _FLAG_FIELDS else v
        return out

    def epoch_totals(self) -> EvaluationResult:
        """The current epoch's accumulators so far, as a one-epoch :class:`EvaluationResult`."""
        steps = int(self._st[0, S_STEP]) if self.n_robots else 0
        return EvaluationResult._from_acc(self._acc.copy(), self.n_robots, 1, steps, self.seed or 0)

    def state(self, i: int = 0) -> dict[str, Any]:
        """Robot i's true state: pose, target, gripper, procedure, counters."""
        i = self._index(i)
        s = self._st[i]
        proc = ("none", "pickup", "release")[int(s[S_PROC])]
        return {
            "x": float(s[S_X]),
            "y": float(s[S_Y]),
            "heading_deg": math.degrees(float(s[S_H])),
            "target_x": float(s[S_TX]),
            "target_y": float(s[S_TY]),
            "target_state": "gripped" if s[S_HOLD] else ("floor" if self.world.target.present else "absent"),
            "holding": bool(s[S_HOLD]),
            "procedure": proc,
            "procedure_step": int(s[S_PSTEP]),
            "in_wall_contact": bool(s[S_CONTACT]),
            "targets_outside": int(s[S_OUTSIDE]),
            "targets_placed": int(s[S_SPAWNS]),
            "step": int(s[S_STEP]),
        }

    # -- placing (for tests and tools) ----------------------------------------------------------------

    def _index(self, i: int) -> int:
        return _check.check_int("robot index", i, 0, self.n_robots - 1)

    def _resense(self, i: int) -> None:
        kernel.robot(
            i,
            kernel.MODE_SENSE,
            np.uint64(0),
            self.stream_ids,
            0,
            1,
            0,
            _NO_WEIGHTS,
            self._arch,
            self._mem,
            _NO_ACTIONS,
            self._P,
            *self._arrays,
            self._st,
            self._rng,
            self._obs,
            self._ev,
            self._info,
            self._y,
            self._acc,
        )

    def place_robot(self, i: int, x: float, y: float, heading_deg: float) -> np.ndarray:
        """Put robot i at (x, y) mm with a heading (deg CCW from +x); returns its new observation (9,)."""
        i = self._index(i)
        if self._epoch < 0:
            raise SimulatorError("place_robot() before reset(seed=...)")
        x, y, h = (
            _check.check_number("x", x),
            _check.check_number("y", y),
            _check.check_number("heading_deg", heading_deg),
        )
        w, r = self.world, self.world.robot_radius_mm
        if not (r <= x <= w.arena.width_mm - r and r <= y <= w.arena.height_mm - r):
            raise SimulatorError(
                f"place_robot: the body (radius {r:g} mm) at ({x:g}, {y:g}) would overlap a wall "
                f"of the {w.arena.width_mm:g} x {w.arena.height_mm:g} mm arena"
            )
        self._st[i, S_X], self._st[i, S_Y] = x, y
        self._st[i, S_H] = math.radians(h) % (2 * math.pi)
        self._st[i, S_C], self._st[i, S_S] = math.cos(self._st[i, S_H]), math.sin(self._st[i, S_H])
        self._st[i, S_CONTACT] = 0.0
        self._follow_head(i)
        self._resense(i)
        return self._obs[i].copy()

    def place_target(self, i: int, x: float, y: float) -> np.ndarray:
        """Put robot i's target on the floor at (x, y) mm (releasing it if held); returns the observation."""
        i = self._index(i)
        if self._epoch < 0:
            raise SimulatorError("place_target() before reset(seed=...)")
        if not self.world.target.present:
            raise SimulatorError(f"place_target: the world {self.world.name!r} has no target (target.present is false)")
        x, y = _check.check_number("x", x), _check.check_number("y", y)
        w, r = self.world, self.world.target_radius_mm
        if not (r <= x <= w.arena.width_mm - r and r <= y <= w.arena.height_mm - r):
            raise SimulatorError(f"place_target: the target (radius {r:g} mm) at ({x:g}, {y:g}) would overlap a wall")
        d = math.hypot(x - self._st[i, S_X], y - self._st[i, S_Y])
        if d < self.world.robot_radius_mm + r:
            raise SimulatorError(f"place_target: the target at ({x:g}, {y:g}) would overlap the robot body")
        self._st[i, S_TX], self._st[i, S_TY], self._st[i, S_HOLD] = x, y, 0.0
        self._resense(i)
        return self._obs[i].copy()

    def set_holding(self, i: int, holding: bool = True) -> np.ndarray:
        """Make robot i hold its target (it moves to the gripper head) or not; returns the observation."""
        i = self._index(i)
        if self._epoch < 0:
            raise SimulatorError("set_holding() before reset(seed=...)")
        if holding and not self.world.target.present:
            raise SimulatorError(f"set_holding: the world {self.world.name!r} has no target (target.present is false)")
        self._st[i, S_HOLD] = 1.0 if holding else 0.0
        self._follow_head(i)
        self._resense(i)
        return self._obs[i].copy()

    def _follow_head(self, i: int) -> None:
        if self._st[i, S_HOLD]:
            h = self._st[i, S_H]
            head = self.world.gripper.head_distance_mm
            self._st[i, S_TX] = self._st[i, S_X] + head * math.cos(h)
            self._st[i, S_TY] = self._st[i, S_Y] + head * math.sin(h)

    # -- the fused path -------------------------------------------------------------------------------

    def evaluate(
        self,
        weights: Any,
        epochs: int = 5,
        steps: int = 500,
        seed: int = 0,
        *,
        stream_ids: Optional[Sequence[int]] = None,
    ) -> EvaluationResult:
        """Run the controller network with each row of ``weights`` (n, architecture.n_parameters) for
        ``epochs`` x ``steps`` steps.

        Equivalent to, for each epoch e: ``reset(seed=seed, epoch=e)`` then ``steps`` steps driven by
        :class:`simulator.network.NetworkController` (its context reset at each epoch start; the paper's
        perceptron: :func:`simulator.controller.forward` / :func:`~simulator.controller.decode`). The robots' stream ids
        are ``stream_ids`` (default 0..n-1): give two genomes the same id and they meet the same starting
        positions. Does not touch the batch state of :meth:`reset` / :meth:`step`.
        """
        w = check_parameters(weights, self.architecture, batch=True)
        epochs = _check.positive_int("epochs", epochs)
        steps = _check.positive_int("steps", steps)
        s = _seed(seed)
        ids = _stream_ids(stream_ids, w.shape[0])
        n = w.shape[0]
        out = np.zeros((n * epochs, N_ACC))
        scratch = (
            np.zeros((n, N_STATE)),
            np.zeros(n, dtype=np.uint64),
            np.zeros((n, N_OBS)),
            np.zeros((n, N_EVENTS)),
            np.zeros((n, N_INFO)),
            np.zeros((n, 4)),
        )
        run = kernel.run_batch if n > 1 else kernel.run_serial
        net = (w, self._arch, new_scratch(self.architecture, n, self.ambient))
        run(kernel.MODE_RUN, s, ids, 0, epochs, steps, *net, _NO_ACTIONS, self._P, *self._arrays, *scratch, out)
        return EvaluationResult._from_acc(out, w.shape[0], epochs, steps, int(s))

    def run(self, weights: Any, epochs: int = 5, steps: int = 500, seed: int = 0, *, stream_id: int = 0) -> Trace:
        """Run one genome step by step through :meth:`step` (robot 0), recording the trajectory.

        The same run as ``evaluate(weights[None], epochs, steps, seed, stream_ids=[stream_id])``. Needs a
        simulator with ``n_robots=1``; it uses (and leaves behind) that robot's batch state.
        """
        if self.n_robots != 1:
            raise SimulatorError(f"run() drives one robot; this simulator has n_robots={self.n_robots}")
        ctl = NetworkController(
            self.architecture,
            weights,
            self.tables.n_left,
            self.tables.n_right,
            self.world.controller.threshold,
            ambient=self.ambient,
        )
        epochs = _check.positive_int("epochs", epochs)
        steps = _check.positive_int("steps", steps)
        saved = self.stream_ids
        self.stream_ids = _stream_ids([stream_id], 1)
        total = epochs * steps
        rec = {k: np.zeros(total) for k in ("x", "y", "heading_deg", "target_x", "target_y", "holding", "epoch")}
        events = np.zeros((total, N_EVENTS), dtype=np.int64)
        accs = np.zeros((epochs, N_ACC))
        start = np.zeros((epochs, 3))
        try:
            for e in range(epochs):
                obs = self.reset(seed=int(_seed(seed)), epoch=e)[0]
                ctl.reset()
                start[e] = self._st[0, S_X], self._st[0, S_Y], math.degrees(self._st[0, S_H])
                for t in range(steps):
                    act = np.zeros((1, 4), dtype=np.int64)
                    if self._st[0, S_PROC] == 0:
                        a = ctl.act(obs)
                        act[0] = a.left_index, a.right_index, int(a.pickup), int(a.release)
                    res = self.step(act)
                    obs = res.observation[0]
                    k = e * steps + t
                    s = self._st[0]
                    rec["x"][k], rec["y"][k], rec["heading_deg"][k] = s[S_X], s[S_Y], math.degrees(s[S_H])
                    rec["target_x"][k], rec["target_y"][k], rec["holding"][k] = s[S_TX], s[S_TY], s[S_HOLD]
                    rec["epoch"][k] = e
                    events[k] = res.events[0]
                accs[e] = self._acc[0]
        finally:
            self.stream_ids = saved
        result = EvaluationResult._from_acc(accs, 1, epochs, steps, int(_seed(seed)))
        return Trace(**rec, events=events, start=start, result=result, world=self.world)
