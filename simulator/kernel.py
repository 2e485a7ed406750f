"""The simulator's rules, once, as numba functions (docs/simulator.md explains each rule).

Everything that happens to a robot in one control step is :func:`step_robot`. One function,
:func:`robot`, holds every use of the rules (reset, one step with given actions, or whole epochs driven by
the perceptron of :mod:`simulator.controller`), so each rule is compiled once and the batch stepper and
the fused evolution path cannot drift apart; :func:`run_batch` runs it over a batch in parallel.

Arrays (column names in :mod:`simulator.layout`):

* ``st`` (n, N_STATE) float64 robot and target state; ``rng`` (n,) uint64 one SplitMix64 stream per robot;
* ``obs`` (n, 9) the observation (8 IR in 0..1 and the barrier); ``ev`` (n, 8) this step's event counts;
  ``info`` (n, N_INFO) this step's quantities; ``acc`` (rows, N_ACC) accumulators;
* ``P`` (N_PARAMS,) the world; ``irw``/``irt`` (D, O, 8) the wall / target IR tables, normalised and in
  the clockwise convention, or (D, O, 16) with each pose's standard deviations in ``[..., 8:]`` for the
  ``measured`` sensor noise; ``dw``/``dt`` their distances plus one virtual bin; ``meta`` (2, 4) per table
  (first distance, uniform step or 0, range cut-off, orientations); ``motor`` (8, NL, NR): forward,
  lateral, turn (rad), their standard deviations, and the cell's left and right wheel speeds / the
  table's highest |speed| (-1..1).

Random numbers: the stream of robot ``i`` in an epoch is SplitMix64 started from
``stream_key(seed, stream_id, epoch)``; draws are taken in a fixed order within the robot's own steps,
so the results do not depend on the batch size, the batch order or the number of threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from simulator.controller import decode
from simulator.events import (
    EV_PICKUP_ATTEMPT,
    EV_PICKUP_NOTHING,
    EV_PICKUP_SUCCESS,
    EV_RELEASE_INSIDE,
    EV_RELEASE_OUTSIDE,
    EV_TARGET_DISPLACED,
    EV_WALL_CONTACT,
    EV_WALL_GRASP,
)
from simulator.layout import (
    A_AVOIDANCE,
    A_BLOCKED,
    A_BUSY,
    A_FRONT,
    A_GRASPABLE,
    A_HOLDING,
    A_IR_MAX,
    A_NEAR,
    A_PROXIMITY,
    A_SPEED,
    A_SPEED_DIFF,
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
    OUT_BADLY,
    OUT_KNOCK,
    OUT_NOTHING,
    OUT_SUCCESS,
    OUT_WALL,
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
    PROC_NONE,
    PROC_PICKUP,
    PROC_RELEASE,
    S_C,
    S_CONTACT,
    S_GAIN,
    S_H,
    S_HOLD,
    S_IR_MAX,
    S_OUTSIDE,
    S_PREV_L,
    S_PREV_R,
    S_PROC,
    S_PSTEP,
    S_S,
    S_SPAWNS,
    S_STEP,
    S_TX,
    S_TY,
    S_VAR,
    S_X,
    S_Y,
)
from simulator.network import forward_network, reset_context

TWO_PI = 2.0 * math.pi
RAD2DEG = 180.0 / math.pi
GOLDEN = np.uint64(0x9E3779B97F4A7C15)
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
MIX2 = np.uint64(0x94D049BB133111EB)
SID_MUL = np.uint64(0xD1B54A32D192ED03)
EPOCH_MUL = np.uint64(0xAEF17502108EF2D9)
SH11 = np.uint64(11)
SH16 = np.uint64(16)
SH21 = np.uint64(21)
SH27 = np.uint64(27)
SH30 = np.uint64(30)
SH31 = np.uint64(31)
SH32 = np.uint64(32)
SH42 = np.uint64(42)
MASK16 = np.uint64(0xFFFF)
MASK21 = np.uint64(0x1FFFFF)
MASK32 = np.uint64(0xFFFFFFFF)
INV16 = 1.0 / 65536.0
INV21 = 1.0 / 2097152.0
INV32 = 1.0 / 4294967296.0
INV53 = 1.0 / 9007199254740992.0
SPAWN_TRIES = 1000

# How each function is compiled. Small helpers are inlined at numba IR level (_INLINE; each has one or
# two call sites, so compilation stays short); the bigger pieces are "leaf" functions compiled once and
# called (_LEAF). Leaves are compiled without the runtime's reference counting (_nrt=False): with it,
# every call paid an atomic incref/decref per array argument, several times the cost of the rules
# themselves. They allocate nothing (the Python side passes every array in). error_model="numpy": no
# Python exception checks on divisions. The parallel kernels only dispatch robots to the leaves.
_INLINE = dict(cache=True, nogil=True, inline="always", error_model="numpy")
_LEAF = dict(cache=True, nogil=True, _nrt=False, error_model="numpy")
_PARALLEL = dict(cache=True, parallel=True, error_model="numpy")

# ----------------------------------------------------------------------------------------------- random


@njit(**_INLINE)
def mix64(z: np.uint64) -> np.uint64:
    """SplitMix64's finaliser (a bijection on 64-bit integers)."""
    z = (z ^ (z >> SH30)) * MIX1
    z = (z ^ (z >> SH27)) * MIX2
    return z ^ (z >> SH31)


@njit(**_INLINE)
def stream_key(seed: np.uint64, stream_id: np.uint64, epoch: np.uint64) -> np.uint64:
    """The starting state of the random stream of (seed, robot stream id, epoch)."""
    k = mix64(seed + GOLDEN)
    k = mix64(k ^ (stream_id * SID_MUL + GOLDEN))
    return mix64(k ^ (epoch * EPOCH_MUL + MIX1))


@njit(**_INLINE)
def _bits(rng: np.ndarray, i: int) -> np.uint64:
    """The next 64 random bits of robot i's stream (SplitMix64)."""
    s = rng[i] + GOLDEN
    rng[i] = s
    return mix64(s)


@njit(**_INLINE)
def _uniform(rng: np.ndarray, i: int) -> float:
    """A float in [0, 1) from robot i's stream (53 random bits)."""
    return float(np.int64(_bits(rng, i) >> SH11)) * INV53  # via int64: cheaper than unsigned -> float


@njit(**_INLINE)
def _normal_pair(rng: np.ndarray, i: int) -> tuple[float, float]:
    """Two independent standard normals from one 64-bit draw (Box-Muller on two 32-bit uniforms)."""
    b = _bits(rng, i)
    u1 = (float(np.int64(b & MASK32)) + 1.0) * INV32  # (0, 1]
    u2 = float(np.int64(b >> SH32)) * INV32
    r = math.sqrt(-2.0 * math.log(u1))
    a = TWO_PI * u2
    return r * math.cos(a), r * math.sin(a)


# ----------------------------------------------------------------------------------------------- geometry


@njit(**_INLINE)
def clockwise_deg(heading: float, direction: float) -> float:
    """Where a world direction (rad) lies seen from a robot heading (rad): degrees clockwise in [0, 360)."""
    a = (heading - direction) * RAD2DEG
    while a < 0.0:
        a += 360.0
    while a >= 360.0:
        a -= 360.0
    return a


@njit(**_INLINE)
def distance_bin(gap: float, dists: np.ndarray, d0: float, step: float, mode: int) -> int:
    """The distance bin of a gap (mm); ``len(dists) - 1`` (the virtual bin) means "beyond the table".

    ``dists`` holds the table's distances plus one virtual bin one step beyond the last; mode 0 = nearest
    bin (ties go to the farther one), 1 = floor (the last bin not beyond the gap). Below the first bin: 0.
    ``step`` is the grid step when the distances are evenly spaced, else 0.
    """
    nd = dists.shape[0] - 1
    if step > 0.0:
        if mode == 0:
            k = int(math.floor((gap - d0) / step + 0.5))
        else:
            k = int(math.floor((gap - d0) / step))
    else:
        k = 0
        if mode == 0:
            while k < nd and gap >= 0.5 * (dists[k] + dists[k + 1]):
                k += 1
        else:
            while k < nd and gap >= dists[k + 1]:
                k += 1
    if k < 0:
        k = 0
    if k > nd:
        k = nd
    return k


@njit(**_INLINE)
def angle_bin(cw_deg: float, n_orient: int, mode: int) -> int:
    """The orientation index of a clockwise angle in [0, 360) on an even grid (mode 0 nearest, 1 floor)."""
    x = cw_deg * n_orient / 360.0
    if mode == 0:
        x += 0.5
    o = int(x)  # x >= 0: truncation is floor
    if o >= n_orient:
        o -= n_orient
    return o


@njit(**_INLINE)
def to_local(x: float, y: float, c: float, s: float, px: float, py: float) -> tuple[float, float]:
    """A world point in the frame of a robot at (x, y) with heading cosine c and sine s (x forward, y left)."""
    dx = px - x
    dy = py - y
    return dx * c + dy * s, -dx * s + dy * c


@njit(**_INLINE)
def footprint_over_wall(x: float, y: float, c: float, s: float, P: np.ndarray, margin: float) -> bool:
    """True when a corner of the lowered gripper's footprint lies beyond (or within margin of) a wall."""
    outer = 0.5 * P[P_OPEN] + P[P_THICK]
    back = P[P_PALM] - P[P_THICK]
    for k in range(4):
        lx = P[P_TIP] if k < 2 else back
        ly = outer if k % 2 == 0 else -outer
        px = x + lx * c - ly * s
        py = y + lx * s + ly * c
        if px < margin or px > P[P_W] - margin or py < margin or py > P[P_H] - margin:
            return True
    return False


@njit(**_INLINE)
def _disc_hits_rect(ox: float, oy: float, r: float, x0: float, x1: float, y0: float, y1: float) -> bool:
    nx = min(max(ox, x0), x1)
    ny = min(max(oy, y0), y1)
    return (ox - nx) * (ox - nx) + (oy - ny) * (oy - ny) < r * r


@njit(**_LEAF)
def pickup_outcome(x: float, y: float, c: float, s: float, tx: float, ty: float, P: np.ndarray) -> int:
    """What closing the lowered gripper at this pose does to a target on the floor (layout.OUT_*).

    The mock robot's geometry and order: the footprint over a wall (the arm rests on the wall: wall
    grasp); else the lowered open fingers or palm landing on the target (knocked); else the target well
    between the fingers (gripped); else the target in the slot but badly placed (knocked by the closing
    fingers); else nothing in reach.
    """
    if footprint_over_wall(x, y, c, s, P, P[P_WGM]):
        return OUT_WALL
    if P[P_TARGET_ON] == 0.0:  # a world without a target: nothing to grip
        return OUT_NOTHING
    ox, oy = to_local(x, y, c, s, tx, ty)
    r = P[P_TR]
    w2 = 0.5 * P[P_OPEN]
    t = P[P_THICK]
    palm = P[P_PALM]
    tip = P[P_TIP]
    for k in range(3):  # the two fingers and the palm bar
        x0 = palm - t if k == 2 else palm
        x1 = palm if k == 2 else tip
        y0 = w2 if k == 0 else -w2 - t
        y1 = -w2 if k == 1 else w2 + t
        if _disc_hits_rect(ox, oy, r, x0, x1, y0, y1):
            return OUT_KNOCK
    if abs(ox - P[P_HEAD]) <= P[P_TOL] and abs(oy) <= w2 - r + 1e-6:
        return OUT_SUCCESS
    if palm - r < ox < tip + r and abs(oy) < w2 + r:
        return OUT_BADLY
    return OUT_NOTHING


@njit(**_INLINE)
def _body_fits(x: float, y: float, P: np.ndarray) -> bool:
    R = P[P_R]
    return R <= x <= P[P_W] - R and R <= y <= P[P_H] - R


# ----------------------------------------------------------------------------------------------- sensing


@njit(**_INLINE)
def _add_object(
    obs: np.ndarray,
    i: int,
    table: np.ndarray,
    dists: np.ndarray,
    meta: np.ndarray,
    k: int,
    gap: float,
    heading: float,
    direction: float,
    mode_d: int,
    mode_a: int,
    st: np.ndarray,
    measured: bool,
) -> None:
    if gap >= meta[k, 2]:
        return
    d = distance_bin(gap, dists, meta[k, 0], meta[k, 1], mode_d)
    if d >= dists.shape[0] - 1:
        return
    o = angle_bin(clockwise_deg(heading, direction), int(meta[k, 3]), mode_a)
    for s in range(8):
        obs[i, s] += table[d, o, s]
    if measured:  # the pose's measured spread, summed over the objects as a variance
        for s in range(8):
            sd = table[d, o, 8 + s]
            st[i, S_VAR + s] += sd * sd


@njit(**_INLINE)
def sense(
    i: int,
    st: np.ndarray,
    rng: np.ndarray,
    obs: np.ndarray,
    P: np.ndarray,
    irw: np.ndarray,
    irt: np.ndarray,
    dw: np.ndarray,
    dt: np.ndarray,
    meta: np.ndarray,
) -> None:
    """Robot i's observation: the walls' and the target's table rows summed, times the epoch's sensor gains
    (gain jitter), clipped at 1, noise, clipped; the highest reading is kept in ``st[i, S_IR_MAX]``."""
    x = st[i, S_X]
    y = st[i, S_Y]
    h = st[i, S_H]
    R = P[P_R]
    mode_d = int(P[P_DBIN])
    mode_a = int(P[P_ABIN])
    kind = int(P[P_SN_KIND])
    measured = kind == 3
    for s in range(8):
        obs[i, s] = 0.0
    if measured:
        for s in range(8):
            st[i, S_VAR + s] = 0.0
    for k in range(4):  # the walls: the nearest point of each is straight towards it
        if k == 0:
            gap = x - R  # left wall, x = 0
            direction = math.pi
        elif k == 1:
            gap = P[P_W] - x - R  # right wall
            direction = 0.0
        elif k == 2:
            gap = y - R  # bottom wall, y = 0
            direction = -0.5 * math.pi
        else:
            gap = P[P_H] - y - R  # top wall
            direction = 0.5 * math.pi
        _add_object(obs, i, irw, dw, meta, 0, gap, h, direction, mode_d, mode_a, st, measured)
    if st[i, S_HOLD] == 0.0 and P[P_TARGET_ON] != 0.0:  # the target, unless held (or absent)
        dx = st[i, S_TX] - x
        dy = st[i, S_TY] - y
        gap = math.sqrt(dx * dx + dy * dy) - R - P[P_TR]
        if gap < meta[1, 2]:
            _add_object(obs, i, irt, dt, meta, 1, gap, h, math.atan2(dy, dx), mode_d, mode_a, st, measured)
    amp = P[P_SN_AMP]
    if P[P_GAIN_JIT] > 0.0:  # the epoch's sensor gains (drawn at reset)
        for s in range(8):
            obs[i, s] *= st[i, S_GAIN + s]
    for s in range(8):  # min/max, not branches: noisy values near 0 would make them unpredictable
        obs[i, s] = min(obs[i, s], 1.0)
    if kind == 1:  # uniform: 16-bit values, four per 64-bit draw
        for half in range(2):
            b = _bits(rng, i)
            for q in range(4):
                u = (float(np.int64(b & MASK16)) + 0.5) * INV16
                b = b >> SH16
                obs[i, 4 * half + q] += amp * (2.0 * u - 1.0)
    elif kind == 2:  # gaussian: Box-Muller pairs
        for pair in range(4):
            z0, z1 = _normal_pair(rng, i)
            obs[i, 2 * pair] += amp * z0
            obs[i, 2 * pair + 1] += amp * z1
    elif kind == 3:  # measured: N(0, sd) with the poses' own sd (amp = sensors.noise_scale)
        for pair in range(4):
            v0 = st[i, S_VAR + 2 * pair]
            v1 = st[i, S_VAR + 2 * pair + 1]
            if v0 + v1 > 0.0:  # a pair with no spread (nothing in range) draws nothing
                z0, z1 = _normal_pair(rng, i)
                obs[i, 2 * pair] += amp * math.sqrt(v0) * z0
                obs[i, 2 * pair + 1] += amp * math.sqrt(v1) * z1
    top = 0.0
    if kind != 0:
        for s in range(8):
            v = min(max(obs[i, s], 0.0), 1.0)
            obs[i, s] = v
            top = max(top, v)
    else:
        for s in range(8):
            top = max(top, obs[i, s])
    st[i, S_IR_MAX] = top
    obs[i, 8] = st[i, S_HOLD]


# ----------------------------------------------------------------------------------------------- placing


@njit(**_LEAF)
def spawn_target(i: int, st: np.ndarray, rng: np.ndarray, P: np.ndarray) -> None:
    """Put robot i's target at a random place: clear of the walls, of the body and of the gripper's reach."""
    r = P[P_TR]
    lo_x = r + P[P_SPAWN_WALL]
    lo_y = lo_x
    span_x = P[P_W] - 2.0 * lo_x
    span_y = P[P_H] - 2.0 * lo_y
    x = st[i, S_X]
    y = st[i, S_Y]
    c = st[i, S_C]
    s = st[i, S_S]
    clr = P[P_SPAWN_ROBOT]
    min_d = P[P_R] + r + clr
    reach_x0 = P[P_PALM] - P[P_THICK] - r - clr
    reach_x1 = P[P_TIP] + r + clr
    reach_y = 0.5 * P[P_OPEN] + P[P_THICK] + r + clr
    tx = lo_x
    ty = lo_y
    for _ in range(SPAWN_TRIES):
        tx = lo_x + span_x * _uniform(rng, i)
        ty = lo_y + span_y * _uniform(rng, i)
        if (tx - x) * (tx - x) + (ty - y) * (ty - y) < min_d * min_d:
            continue
        ox, oy = to_local(x, y, c, s, tx, ty)
        if reach_x0 <= ox <= reach_x1 and abs(oy) <= reach_y:
            continue
        break
    st[i, S_TX] = tx
    st[i, S_TY] = ty
    st[i, S_HOLD] = 0.0
    st[i, S_SPAWNS] += 1.0


@njit(**_INLINE)
def reset_robot(i: int, key: np.uint64, st: np.ndarray, rng: np.ndarray, P: np.ndarray) -> None:
    """Start an epoch for robot i: its stream from ``key``, a random pose, a random target (if the world has
    one), then the epoch's sensor gains (only with gain jitter on: the other draws stay where they were)."""
    rng[i] = key
    for c in range(st.shape[1]):
        st[i, c] = 0.0
    m = P[P_R] + P[P_START_CLR]
    st[i, S_X] = m + (P[P_W] - 2.0 * m) * _uniform(rng, i)
    st[i, S_Y] = m + (P[P_H] - 2.0 * m) * _uniform(rng, i)
    h = TWO_PI * _uniform(rng, i)
    st[i, S_H] = h
    st[i, S_C] = math.cos(h)
    st[i, S_S] = math.sin(h)
    st[i, S_PREV_L] = -1.0  # no motor command yet: the robot stands until the first one arrives
    st[i, S_PREV_R] = -1.0
    if P[P_TARGET_ON] != 0.0:
        spawn_target(i, st, rng, P)
    else:
        st[i, S_TX] = math.nan
        st[i, S_TY] = math.nan
    j = P[P_GAIN_JIT]
    if j > 0.0:
        for s in range(8):
            st[i, S_GAIN + s] = 1.0 + j * (2.0 * _uniform(rng, i) - 1.0)


# ----------------------------------------------------------------------------------------------- moving


@njit(**_INLINE)
def _cell(motor: np.ndarray, k: int, li: int, ri: int, pl: int, pr: int, f: float) -> float:
    """Row k of the motor table for this step's states (li, ri); with an action delay (share f of the step),
    blended with the previous step's states (pl, pr; pl < 0: stopped, contributing nothing)."""
    if f == 0.0:
        return motor[k, li, ri]
    v = (1.0 - f) * motor[k, li, ri]
    if pl >= 0:
        v += f * motor[k, pl, pr]
    return v


@njit(**_INLINE)
def _motor_displacement(
    i: int, li: int, ri: int, st: np.ndarray, rng: np.ndarray, P: np.ndarray, motor: np.ndarray
) -> tuple[float, float, float]:
    """The motor table's (forward, lateral, turn) for a pair of states, with the motor noise.

    With ``controller.action_delay_ms`` (P_DELAY = its share f of the step) the first f of the step still
    runs the previous step's command: each component (and its std) is f x the previous cell + (1 - f) x
    this one, to first order in the step's motion (docs/simulator.md, "Motors").
    """
    f = P[P_DELAY]
    pl = -1
    pr = -1
    if f > 0.0:
        pl = int(st[i, S_PREV_L])
        pr = int(st[i, S_PREV_R])
    fwd = _cell(motor, 0, li, ri, pl, pr, f)
    lat = _cell(motor, 1, li, ri, pl, pr, f)
    turn = _cell(motor, 2, li, ri, pl, pr, f)
    kind = int(P[P_MN_KIND])
    a = P[P_MN_AMP]
    if kind == 1:  # uniform: three 21-bit values from one draw
        b = _bits(rng, i)
        fwd *= 1.0 + a * (2.0 * (float(np.int64(b & MASK21)) + 0.5) * INV21 - 1.0)
        lat *= 1.0 + a * (2.0 * (float(np.int64((b >> SH21) & MASK21)) + 0.5) * INV21 - 1.0)
        turn *= 1.0 + a * (2.0 * (float(np.int64((b >> SH42) & MASK21)) + 0.5) * INV21 - 1.0)
    elif kind == 2 or kind == 3:
        z0, z1 = _normal_pair(rng, i)
        z2, _ = _normal_pair(rng, i)
        if kind == 2:
            fwd *= 1.0 + a * z0
            lat *= 1.0 + a * z1
            turn *= 1.0 + a * z2
        else:
            fwd += a * _cell(motor, 3, li, ri, pl, pr, f) * z0
            lat += a * _cell(motor, 4, li, ri, pl, pr, f) * z1
            turn += a * _cell(motor, 5, li, ri, pl, pr, f) * z2
    return fwd, lat, turn


@njit(**_INLINE)
def try_move(
    i: int, fwd: float, lat: float, turn: float, st: np.ndarray, rng: np.ndarray, ev: np.ndarray, P: np.ndarray
) -> bool:
    """Apply a displacement given in the robot frame; refuse it if the body would enter a wall.

    Returns True when refused (the robot stays; a new contact counts ``wall_contact``). A body that ends
    overlapping the target on the floor displaces it (``target_displaced``).
    """
    c = st[i, S_C]
    s = st[i, S_S]
    nx = st[i, S_X] + fwd * c - lat * s
    ny = st[i, S_Y] + fwd * s + lat * c
    if not _body_fits(nx, ny, P):
        if st[i, S_CONTACT] == 0.0:
            ev[i, EV_WALL_CONTACT] += 1.0
        st[i, S_CONTACT] = 1.0
        return True
    st[i, S_X] = nx
    st[i, S_Y] = ny
    st[i, S_CONTACT] = 0.0
    if turn != 0.0:
        nh = st[i, S_H] + turn
        while nh >= TWO_PI:
            nh -= TWO_PI
        while nh < 0.0:
            nh += TWO_PI
        st[i, S_H] = nh
        st[i, S_C] = math.cos(nh)
        st[i, S_S] = math.sin(nh)
    if st[i, S_HOLD] == 0.0 and P[P_TARGET_ON] != 0.0:
        dx = st[i, S_TX] - nx
        dy = st[i, S_TY] - ny
        rr = P[P_R] + P[P_TR]
        if dx * dx + dy * dy < rr * rr:
            spawn_target(i, st, rng, P)
            ev[i, EV_TARGET_DISPLACED] += 1.0
    return False


@njit(**_INLINE)
def _pickup_step(i: int, st: np.ndarray, rng: np.ndarray, ev: np.ndarray, P: np.ndarray) -> bool:
    """Advance robot i's pick-up by one step; True when this step backs off (the caller moves)."""
    k = int(st[i, S_PSTEP])
    nb = int(P[P_BO_N])
    if k == nb + int(P[P_PU_LOWER]):
        out = pickup_outcome(st[i, S_X], st[i, S_Y], st[i, S_C], st[i, S_S], st[i, S_TX], st[i, S_TY], P)
        if out == OUT_SUCCESS:
            st[i, S_HOLD] = 1.0
            ev[i, EV_PICKUP_SUCCESS] += 1.0
        else:
            if out == OUT_WALL:
                ev[i, EV_WALL_GRASP] += 1.0
            elif out == OUT_KNOCK or out == OUT_BADLY:
                spawn_target(i, st, rng, P)
                ev[i, EV_TARGET_DISPLACED] += 1.0
            ev[i, EV_PICKUP_NOTHING] += 1.0
    st[i, S_PSTEP] = k + 1
    if k + 1 >= nb + int(P[P_PU_LOWER]) + int(P[P_PU_CLOSE]) + int(P[P_PU_RAISE]):
        st[i, S_PROC] = PROC_NONE
    return k < nb


@njit(**_INLINE)
def _release_step(i: int, st: np.ndarray, rng: np.ndarray, ev: np.ndarray, P: np.ndarray) -> None:
    """Advance robot i's release by one step (the fingers open at the first step after lowering)."""
    k = int(st[i, S_PSTEP])
    if k == int(P[P_RE_LOWER]):
        hx = st[i, S_X] + P[P_HEAD] * st[i, S_C]
        hy = st[i, S_Y] + P[P_HEAD] * st[i, S_S]
        st[i, S_HOLD] = 0.0
        if hx < 0.0 or hx > P[P_W] or hy < 0.0 or hy > P[P_H]:
            st[i, S_OUTSIDE] += 1.0
            ev[i, EV_RELEASE_OUTSIDE] += 1.0
            spawn_target(i, st, rng, P)
        else:
            r = P[P_TR]
            st[i, S_TX] = min(max(hx, r), P[P_W] - r)
            st[i, S_TY] = min(max(hy, r), P[P_H] - r)
            ev[i, EV_RELEASE_INSIDE] += 1.0
    st[i, S_PSTEP] = k + 1
    if k + 1 >= int(P[P_RE_LOWER]) + int(P[P_RE_OPEN]) + int(P[P_RE_RAISE]):
        st[i, S_PROC] = PROC_NONE


# ----------------------------------------------------------------------------------------------- one step


@njit(**_INLINE)
def _step_info(i: int, st: np.ndarray, info: np.ndarray, P: np.ndarray, full_info: bool) -> None:
    """The per-step quantities after the move (target distance and bearing, near, front, graspable...)."""
    x = st[i, S_X]
    y = st[i, S_Y]
    c = st[i, S_C]
    s = st[i, S_S]
    if st[i, S_HOLD] != 0.0 or P[P_TARGET_ON] == 0.0:
        if st[i, S_HOLD] != 0.0:
            st[i, S_TX] = x + P[P_HEAD] * c
            st[i, S_TY] = y + P[P_HEAD] * s
        info[i, I_GAP] = math.nan
        info[i, I_BEARING] = math.nan
        info[i, I_NEAR] = 0.0
        info[i, I_FRONT] = 0.0
        info[i, I_GRASPABLE] = 0.0
        info[i, I_PROXIMITY] = 0.0
        return
    dx = st[i, S_TX] - x
    dy = st[i, S_TY] - y
    gap = math.sqrt(dx * dx + dy * dy) - P[P_R] - P[P_TR]
    near_mm = P[P_NEAR]
    near = gap <= near_mm
    info[i, I_GAP] = gap
    bearing = math.nan
    if near or full_info:
        bearing = -clockwise_deg(st[i, S_H], math.atan2(dy, dx))
        if bearing <= -180.0:
            bearing += 360.0
    info[i, I_BEARING] = bearing
    info[i, I_NEAR] = 1.0 if near else 0.0
    info[i, I_FRONT] = 1.0 if (near and abs(bearing) <= P[P_FRONT]) else 0.0
    graspable = 0.0
    if near:  # would a pick-up started now grip it? (after the back-off, unless a wall refuses it)
        bx = x - P[P_BO_MM] * c
        by = y - P[P_BO_MM] * s
        if not _body_fits(bx, by, P):
            bx = x
            by = y
        if pickup_outcome(bx, by, c, s, st[i, S_TX], st[i, S_TY], P) == OUT_SUCCESS:
            graspable = 1.0
    info[i, I_GRASPABLE] = graspable
    prox = 1.0 - gap / near_mm
    info[i, I_PROXIMITY] = min(1.0, prox) if prox > 0.0 else 0.0


@njit(**_INLINE)
def step_robot(
    i: int,
    li: int,
    ri: int,
    pick: bool,
    rel: bool,
    st: np.ndarray,
    rng: np.ndarray,
    ev: np.ndarray,
    info: np.ndarray,
    P: np.ndarray,
    motor: np.ndarray,
    full_info: bool,
) -> None:
    """One 100 ms control step of robot i with the action (left state, right state, pick-up, release).

    A running procedure ignores the action; otherwise a trigger starts one (pick-up only with the gripper
    empty, release only while holding; this step is its first; never in a world without a gripper), else
    the wheels move. Then the per-step quantities are written to ``info`` (the caller then senses the new
    observation), among them the obstacle-avoidance terms of the wheels' commanded speeds and of the
    highest IR reading of the observation the action was computed from (``st[i, S_IR_MAX]``).
    """
    for e in range(8):
        ev[i, e] = 0.0
    proc = int(st[i, S_PROC])
    if proc == PROC_NONE:
        holding = st[i, S_HOLD] != 0.0
        gripper = P[P_GRIPPER_ON] != 0.0
        if pick and not holding and gripper:
            proc = PROC_PICKUP
            ev[i, EV_PICKUP_ATTEMPT] += 1.0
        elif rel and holding and gripper:
            proc = PROC_RELEASE
        st[i, S_PROC] = proc
        st[i, S_PSTEP] = 0.0
    move = False
    fwd = 0.0
    lat = 0.0
    turn = 0.0
    if proc != PROC_NONE and st[i, S_PSTEP] == 0.0 and P[P_DELAY] > 0.0 and st[i, S_PREV_L] >= 0.0:
        # a procedure's first step with an action delay: its command (back off, or stop) reaches the robot f
        # of the step late, and until then the wheels run the previous step's command (the creep)
        f = P[P_DELAY]
        pl = int(st[i, S_PREV_L])
        pr = int(st[i, S_PREV_R])
        try_move(i, f * motor[0, pl, pr], f * motor[1, pl, pr], f * motor[2, pl, pr], st, rng, ev, P)
    if proc == PROC_PICKUP:
        if _pickup_step(i, st, rng, ev, P):
            move = True
            fwd = -P[P_BO_MM] / P[P_BO_N]
    elif proc == PROC_RELEASE:
        _release_step(i, st, rng, ev, P)
    else:
        move = True
        fwd, lat, turn = _motor_displacement(i, li, ri, st, rng, P, motor)
    blocked = False
    if move:
        blocked = try_move(i, fwd, lat, turn, st, rng, ev, P)
    _step_info(i, st, info, P, full_info)
    info[i, I_BLOCKED] = 1.0 if blocked else 0.0
    info[i, I_BUSY] = 0.0 if proc == PROC_NONE else 1.0
    info[i, I_HOLD] = st[i, S_HOLD]
    v = 0.0
    dv = 0.0
    if proc == PROC_NONE:  # the wheels ran this step's command (the next step's delayed one)
        vl = motor[6, li, ri]
        vr = motor[7, li, ri]
        v = 0.5 * (abs(vl) + abs(vr))
        dv = 0.5 * abs(vl - vr)
        st[i, S_PREV_L] = li
        st[i, S_PREV_R] = ri
    else:  # a procedure drives (and leaves the wheels stopped)
        st[i, S_PREV_L] = -1.0
        st[i, S_PREV_R] = -1.0
    ir = st[i, S_IR_MAX]
    info[i, I_SPEED] = v
    info[i, I_SPEED_DIFF] = dv
    info[i, I_IR_MAX] = ir
    info[i, I_AVOIDANCE] = v * (1.0 - math.sqrt(dv)) * (1.0 - ir)
    st[i, S_STEP] += 1.0


@njit(**_INLINE)
def accumulate(i: int, ev: np.ndarray, info: np.ndarray, acc: np.ndarray, row: int) -> None:
    """Add robot i's step (events and per-step quantities) to ``acc[row]``."""
    for e in range(8):
        acc[row, e] += ev[i, e]
    acc[row, A_NEAR] += info[i, I_NEAR]
    acc[row, A_FRONT] += info[i, I_FRONT]
    acc[row, A_GRASPABLE] += info[i, I_GRASPABLE]
    acc[row, A_HOLDING] += info[i, I_HOLD]
    acc[row, A_PROXIMITY] += info[i, I_PROXIMITY]
    acc[row, A_BLOCKED] += info[i, I_BLOCKED]
    acc[row, A_BUSY] += info[i, I_BUSY]
    acc[row, A_SPEED] += info[i, I_SPEED]
    acc[row, A_SPEED_DIFF] += info[i, I_SPEED_DIFF]
    acc[row, A_IR_MAX] += info[i, I_IR_MAX]
    acc[row, A_AVOIDANCE] += info[i, I_AVOIDANCE]


# ----------------------------------------------------------------------------------------------- batches

MODE_RUN = 0  # epochs x (reset, steps x (perceptron, step)), accumulated in rows i * epochs + k
MODE_RESET = 1  # reset at epoch0 (accumulator row i cleared)
MODE_STEP = 2  # one step with actions[i], accumulated in row i
MODE_SENSE = 3  # recompute the observation only


@njit(**_LEAF)
def robot(
    i: int,
    mode: int,
    seed: np.uint64,
    stream_ids: np.ndarray,
    epoch0: int,
    epochs: int,
    steps: int,
    weights: np.ndarray,
    arch: np.ndarray,
    mem: np.ndarray,
    actions: np.ndarray,
    P: np.ndarray,
    irw: np.ndarray,
    irt: np.ndarray,
    dw: np.ndarray,
    dt: np.ndarray,
    meta: np.ndarray,
    motor: np.ndarray,
    st: np.ndarray,
    rng: np.ndarray,
    obs: np.ndarray,
    ev: np.ndarray,
    info: np.ndarray,
    y: np.ndarray,
    acc: np.ndarray,
) -> None:
    """Everything robot i does, in one function (so each rule is compiled once): see the MODE_* constants.

    The order of the random draws is the same in every mode: reset, sense, then per step the move and
    the sensing, so stepping (MODE_STEP after MODE_RESET) reproduces the fused run (MODE_RUN) exactly.
    ``arch`` is the controller (:meth:`simulator.network.Architecture.encode`), ``weights`` (n, its
    parameters), ``mem`` (n, :func:`simulator.network.scratch_size`) each robot's network scratch (the
    ambient constants, the Elman context: cleared at every epoch start, in every mode).
    """
    nl = motor.shape[1]
    nr = motor.shape[2]
    thr = P[P_THRESH]
    n_epochs = epochs if mode == MODE_RUN else 1
    n_steps = steps if mode == MODE_RUN else (1 if mode == MODE_STEP else 0)
    for k in range(n_epochs):
        row = i * epochs + k if mode == MODE_RUN else i
        if mode == MODE_RUN or mode == MODE_RESET:
            reset_robot(i, stream_key(seed, np.uint64(stream_ids[i]), np.uint64(epoch0 + k)), st, rng, P)
            for c in range(acc.shape[1]):
                acc[row, c] = 0.0
            reset_context(arch, mem[i])
        t = 0
        while True:
            if mode != MODE_STEP or t > 0:
                sense(i, st, rng, obs, P, irw, irt, dw, dt, meta)
            if t == n_steps:
                break
            li = 0
            ri = 0
            pick = False
            rel = False
            if mode == MODE_STEP:
                li = actions[i, 0]
                ri = actions[i, 1]
                pick = actions[i, 2] != 0
                rel = actions[i, 3] != 0
            elif st[i, S_PROC] == 0.0:
                forward_network(arch, weights[i], obs[i], obs[i, 8], mem[i], y[i])
                li, ri, pick, rel = decode(y[i], nl, nr, thr)
            step_robot(i, li, ri, pick, rel, st, rng, ev, info, P, motor, mode == MODE_STEP)
            accumulate(i, ev, info, acc, row)
            t += 1


@njit(**_PARALLEL)
def run_batch(
    mode: int,
    seed: np.uint64,
    stream_ids: np.ndarray,
    epoch0: int,
    epochs: int,
    steps: int,
    weights: np.ndarray,
    arch: np.ndarray,
    mem: np.ndarray,
    actions: np.ndarray,
    P: np.ndarray,
    irw: np.ndarray,
    irt: np.ndarray,
    dw: np.ndarray,
    dt: np.ndarray,
    meta: np.ndarray,
    motor: np.ndarray,
    st: np.ndarray,
    rng: np.ndarray,
    obs: np.ndarray,
    ev: np.ndarray,
    info: np.ndarray,
    y: np.ndarray,
    acc: np.ndarray,
) -> None:
    """:func:`robot` for every robot, in parallel (rows of ``st`` are robots)."""
    for i in prange(st.shape[0]):
        robot(
            np.int64(i),
            mode,
            seed,
            stream_ids,
            epoch0,
            epochs,
            steps,
            weights,
            arch,
            mem,
            actions,
            P,
            irw,
            irt,
            dw,
            dt,
            meta,
            motor,
            st,
            rng,
            obs,
            ev,
            info,
            y,
            acc,
        )


@njit(**_LEAF)
def run_serial(
    mode: int,
    seed: np.uint64,
    stream_ids: np.ndarray,
    epoch0: int,
    epochs: int,
    steps: int,
    weights: np.ndarray,
    arch: np.ndarray,
    mem: np.ndarray,
    actions: np.ndarray,
    P: np.ndarray,
    irw: np.ndarray,
    irt: np.ndarray,
    dw: np.ndarray,
    dt: np.ndarray,
    meta: np.ndarray,
    motor: np.ndarray,
    st: np.ndarray,
    rng: np.ndarray,
    obs: np.ndarray,
    ev: np.ndarray,
    info: np.ndarray,
    y: np.ndarray,
    acc: np.ndarray,
) -> None:
    """:func:`run_batch` on the calling thread (small batches: a parallel launch costs more than the work)."""
    for i in range(st.shape[0]):
        robot(
            i,
            mode,
            seed,
            stream_ids,
            epoch0,
            epochs,
            steps,
            weights,
            arch,
            mem,
            actions,
            P,
            irw,
            irt,
            dw,
            dt,
            meta,
            motor,
            st,
            rng,
            obs,
            ev,
            info,
            y,
            acc,
        )
