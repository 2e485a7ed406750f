"""The robot's IR readings against what the tables predict at the poses it really had: ``khepera tables check``.

A download's cycle log (:mod:`harness.cyclelog`) holds the eight IR readings of every control cycle. With the
robot's true pose of each cycle - the mock supervisor's ``true_x``, ``true_y``, ``true_heading`` columns, or an
external tracker's pose file on a real robot (:class:`calibration.tracker.CsvTracker`, ``--poses``) - and the
target's position, the tables' prediction at that pose is what the simulator senses there
(:meth:`simulator.sim.Simulator.place_robot` / ``place_target`` in the world with its noise off). This module
puts the two side by side:

* :func:`read_log_cycles` - the usable cycles of one log (readings, the pose at the reading, the target), and
  why the others were left out;
* :func:`predict` - the tables' noise-free readings at those poses (raw 0..1023), and :func:`objects_in_range`
  - which objects (four walls, the target) are within the tables' range, with their table cells;
* :func:`check_tables` - the error per sensor and per distance/angle bin of the nearest object
  (:class:`CheckResult`: figures, the worst bins, files, a heat map per object).

Where the pose comes from. The supervisor's pose in the log is read at the end of each cycle's work, the IR
reading at its start: the pose at the reading is interpolated in time between the poses logged (per epoch,
the heading unwrapped). A tracker file is interpolated at the reading time directly: its ``time`` column is
the log's ``t_s`` (robot seconds since the run began) plus ``poses_time_offset``.

Where the target is. The log has no target column (yet): the target is where the run's summary says it was
placed (``run.json``, ``per_epoch[].start``, and the notes "put a new target at (x, y)"), held after a
``pickup_success``, gone after a ``release_outside``, and unknown after anything that may have moved it (a
``target_displaced`` - a push or a knock - or a ``release_inside``) until it is placed again. The events are
the mock's ground truth (``truth_events``) when the log has it, else the judge's (a real robot: a push is not
seen there, so prefer ``target="none"`` with the target out of the arena, or a log with target columns). Cycles
with the target unknown are left out and counted. A log with the columns :data:`TARGET_COLUMNS` (empty = not on
the floor) gives the target directly.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Sequence, Union

import numpy as np

from calibration.tables import RAW_MAX, file_sha256, make_provenance
from harness.cyclelog import load_cycle_log, summary_path_for
from harness.errors import HarnessError
from khepera_common.checks import bind
from khepera_common.files import atomic_write_json, ensure_dir, read_json
from simulator import kernel
from simulator.errors import SimulatorError
from simulator.sim import Simulator
from simulator.tables import SimTables
from simulator.world import World, load_world, world_names

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CHECK_FORMAT",
    "TARGET_COLUMNS",
    "TARGET_MODES",
    "LogCycles",
    "ObjectCells",
    "CheckResult",
    "read_log_cycles",
    "resolve_world",
    "predict",
    "objects_in_range",
    "check_tables",
    "plot_check",
]

PathLike = Union[str, Path]
CHECK_FORMAT = "khepera-hil tables check"
CHECK_VERSION = 1
TARGET_COLUMNS = ("true_target_x", "true_target_y")
"""Columns of a cycle log that give the target's true position (mm; empty when it is not on the floor)."""
TARGET_MODES = ("log", "none")
"""``log``: the target from the log (its target columns, else the summary's placements and the events);
``none``: no target was in the arena (every cycle is walls only)."""
OBJECTS = ("wall", "target")
_check = bind(HarnessError)
_NEW_TARGET = re.compile(r"(?<!not )put a new target at \((-?[0-9.]+), (-?[0-9.]+)\)")  # not "could not put"
_CLAMP_MM = 2.0  # a pose overlapping a wall by up to this is put against it (tracker noise, float rounding)


# ------------------------------------------------------------------------------------------- the log's cycles


@dataclass
class LogCycles:
    """The usable control cycles of one cycle log.

    Attributes:
        path: the log (CSV); ``sha256`` its bytes' hash.
        epoch, step: (n,) of each cycle kept.
        readings: (n, 8) the robot's IR readings (raw 0..1023).
        pose: (n, 3) the true pose at the reading: x mm, y mm, heading degrees CCW from +x.
        target: (n, 2) the target on the floor (mm), NaN where it is not there (held, gone, none in the arena).
        since_procedure: (n,) cycles since the last cycle of a pick-up or release in the epoch (a large number
            when there was none): the arm may still be rising in the first cycles after one.
        rows: the log's rows; ``control`` its control cycles with readings; ``left_out`` reason -> cycles.
        pose_source, target_source: where the poses and the target came from (one phrase each).
        world: the world the log's summary names (None without a summary).
        tables: the tables the summary names (None without one).
    """

    path: Path
    sha256: str
    epoch: np.ndarray
    step: np.ndarray
    readings: np.ndarray
    pose: np.ndarray
    target: np.ndarray
    since_procedure: np.ndarray
    rows: int
    control: int
    left_out: dict[str, int]
    pose_source: str
    target_source: str
    world: Optional[str] = None
    tables: Optional[str] = None

    @property
    def n(self) -> int:
        return int(self.readings.shape[0])

    def as_dict(self) -> dict[str, Any]:
        """For a report's provenance: the file, its hash, what was used and why the rest was not."""
        return {
            "file": str(self.path),
            "sha256": self.sha256,
            "rows": self.rows,
            "control_cycles": self.control,
            "cycles_used": self.n,
            "left_out": dict(self.left_out),
            "poses": self.pose_source,
            "target": self.target_source,
            "world": self.world,
            "tables": self.tables,
        }


def _summary(path: Path) -> Optional[dict[str, Any]]:
    spath = summary_path_for(path)
    if not spath.is_file():
        return None
    data = read_json(spath, "download summary", error=HarnessError)
    if not isinstance(data, dict):
        raise HarnessError(f"{spath}: not a download summary (expected a JSON object)")
    return data


def _interp_poses(frame: "pd.DataFrame", keep: np.ndarray) -> np.ndarray:
    """The supervisor's pose at each kept row's reading time (its ``t_s``), interpolated in time per epoch
    between the poses logged (each read at ``t_s + work_s``); NaN where an epoch has none."""
    out = np.full((len(frame), 3), np.nan)
    t_pose = frame["t_s"].to_numpy(float) + np.nan_to_num(frame["work_s"].to_numpy(float))
    t_read = frame["t_s"].to_numpy(float)
    xyh = frame[["true_x", "true_y", "true_heading"]].to_numpy(float)
    epochs = frame["epoch"].to_numpy()
    has = np.all(np.isfinite(xyh), axis=1)
    for e in np.unique(epochs[keep]):
        rows = np.flatnonzero((epochs == e) & has)
        if rows.size == 0:
            continue
        t, order = t_pose[rows], np.argsort(t_pose[rows], kind="stable")
        t, p = t[order], xyh[rows][order]
        heading = np.degrees(np.unwrap(np.radians(p[:, 2])))
        want = np.flatnonzero((epochs == e) & keep)
        out[want, 0] = np.interp(t_read[want], t, p[:, 0])
        out[want, 1] = np.interp(t_read[want], t, p[:, 1])
        out[want, 2] = np.interp(t_read[want], t, heading) % 360.0
    return out


def _tracker_poses(
    frame: "pd.DataFrame", keep: np.ndarray, poses: PathLike, offset: float
) -> tuple[np.ndarray, np.ndarray]:
    """Poses from a tracker file (``time,x,y,heading``) at each kept row's ``t_s`` (+ offset); and the rows
    outside the file's time span."""
    from calibration.runtime import TrackerError
    from calibration.tracker import CsvTracker

    try:
        tracker = CsvTracker(poses, time_offset=offset, wait_s=0.0)
    except TrackerError as exc:
        raise HarnessError(str(exc)) from None
    lo, hi = tracker.span
    t = frame["t_s"].to_numpy(float) + offset
    out = np.full((len(frame), 3), np.nan)
    outside = keep & ~((t >= lo) & (t <= hi))
    for k in np.flatnonzero(keep & ~outside):
        out[k] = tracker.pose_at(float(frame["t_s"].iat[k]))
    return out, outside


def _since_procedure(frame: "pd.DataFrame") -> np.ndarray:
    """Per row: cycles since the last earlier cycle of the epoch that ran a procedure (phase neither ``control``
    nor ``prepare``); ``2**31`` when none did."""
    none = np.int64(2**31)
    out = np.full(len(frame), none, dtype=np.int64)
    steps = frame["step"].to_numpy()
    epochs = frame["epoch"].to_numpy()
    busy = ~frame["phase"].isin(["control", "prepare", "end", "placement"]).to_numpy()
    last, epoch = None, None
    for k in range(len(frame)):
        if epochs[k] != epoch:
            last, epoch = None, epochs[k]
        if last is not None:
            out[k] = steps[k] - last
        if busy[k]:
            last = steps[k]
    return out


def _targets_from_log(
    frame: "pd.DataFrame", summary: Optional[dict[str, Any]], path: Path
) -> tuple[np.ndarray, np.ndarray, str]:
    """(target xy per row, NaN where not on the floor), (mask: the target's whereabouts unknown), source."""
    n = len(frame)
    xy = np.full((n, 2), np.nan)
    unknown = np.zeros(n, dtype=bool)
    # the columns are in every log read (empty in older logs and without a supervisor): used when they hold one
    if all(c in frame.columns for c in TARGET_COLUMNS) and frame[list(TARGET_COLUMNS)].notna().to_numpy().any():
        xy[:] = frame[list(TARGET_COLUMNS)].to_numpy(float)
        return xy, unknown, "the log's target columns"
    placement = (summary or {}).get("placement")
    starts: dict[int, tuple[float, float]] = {}
    for entry in (summary or {}).get("per_epoch", []) or []:
        try:
            starts[int(entry["epoch"])] = (float(entry["start"]["target_x"]), float(entry["start"]["target_y"]))
        except (KeyError, TypeError, ValueError):
            continue
    if summary is None or placement not in ("supervisor", "operator") or not starts:
        unknown[:] = True
        why = "no summary (run.json) beside the log" if summary is None else f"placement {placement!r}"
        return xy, unknown, f"unknown ({why}: where the target was is not known)"
    truth = summary.get("ground_truth") is not None
    column = "truth_events" if truth else "judge_events"
    epochs = frame["epoch"].to_numpy()
    events = frame[column].to_numpy(object)
    notes = frame["note"].to_numpy(object)
    state: Optional[tuple[str, float, float]] = None
    current = None
    for k in range(n):
        e = int(epochs[k])
        if e != current:
            current = e
            state = ("floor", *starts[e]) if e in starts else ("unknown", math.nan, math.nan)
        assert state is not None
        kinds = [s for s in str(events[k]).split(";") if s]
        for kind in kinds:  # an event logged in this row may have happened before this row's reading
            if kind == "pickup_success":
                state = ("held", math.nan, math.nan)
            elif kind == "release_outside":
                state = ("gone", math.nan, math.nan)
            elif kind in ("target_displaced", "release_inside"):
                state = ("unknown", math.nan, math.nan)
        if state[0] == "floor":
            xy[k] = state[1], state[2]
        unknown[k] = state[0] == "unknown"
        m = _NEW_TARGET.search(str(notes[k]))
        if m:  # put there after this row's reading: from the next row on
            state = ("floor", float(m.group(1)), float(m.group(2)))
    where = "the mock's ground-truth events" if truth else "the judge's events (a push is not seen)"
    return xy, unknown, f"placements in {summary_path_for(path).name} and {where}"


def read_log_cycles(
    path: PathLike,
    *,
    poses: Optional[PathLike] = None,
    poses_time_offset: float = 0.0,
    target: str = "log",
) -> LogCycles:
    """The usable control cycles of a cycle log, with the true pose at each reading and the target.

    Args:
        path: the cycle log (``run.csv``; its summary ``run.json`` beside, when there).
        poses: a tracker's pose file (``time,x,y,heading``: :class:`calibration.tracker.CsvTracker`) instead
            of the log's supervisor pose columns (a real robot).
        poses_time_offset: the pose file's time at the log's ``t_s`` = 0 (seconds).
        target: ``"log"`` or ``"none"`` (:data:`TARGET_MODES`).

    Raises:
        HarnessError: one line naming the file: missing or malformed log, no true poses, no usable cycle.
    """
    path = Path(path)
    target = _check.one_of("target", target, TARGET_MODES)
    offset = _check.check_number("poses_time_offset", poses_time_offset)
    frame = load_cycle_log(path)
    summary = _summary(path)
    readings = frame[[f"s{i}" for i in range(8)]]
    # the cycles that read the sensors: every control cycle, and the one that triggers a procedure (its reading
    # comes first, with the arm up); the procedure's other cycles read only the barrier
    control = (frame["step"] >= 0).to_numpy() & readings.notna().all(axis=1).to_numpy()
    n_control = int(control.sum())
    if n_control == 0:
        raise HarnessError(f"{path}: no cycle with IR readings in the log")
    left_out: dict[str, int] = {}
    if poses is None:
        if not frame[["true_x", "true_y", "true_heading"]].notna().all(axis=1).any():
            raise HarnessError(
                f"{path}: the log has no true poses (true_x, true_y, true_heading are empty: a real robot's log, "
                "or one written before those columns); give the tracker's pose file with --poses FILE"
            )
        xyh = _interp_poses(frame, control)
        pose_source = "the mock supervisor's pose columns, interpolated to each reading"
    else:
        xyh, outside = _tracker_poses(frame, control, poses, offset)
        if outside.any():
            left_out["outside the pose file's time span"] = int(outside.sum())
        pose_source = f"tracker file {poses} (time = t_s + {offset:g} s)"
    no_pose = control & ~np.all(np.isfinite(xyh), axis=1)
    if poses is None and no_pose.any():
        left_out["no pose in the epoch"] = int(no_pose.sum())
    keep = control & ~no_pose
    if target == "none":
        txy = np.full((len(frame), 2), np.nan)
        target_source = "none in the arena (--target none)"
    else:
        txy, unknown, target_source = _targets_from_log(frame, summary, path)
        if (keep & unknown).any():
            left_out["target's position unknown"] = int((keep & unknown).sum())
        keep &= ~unknown
    if not keep.any():
        reasons = "; ".join(f"{k}: {v}" for k, v in left_out.items())
        hint = " (--target none if no target was in the arena)" if "target's position unknown" in left_out else ""
        raise HarnessError(f"{path}: no usable cycle of {n_control} control cycles ({reasons}){hint}")
    summary = summary or {}
    return LogCycles(
        path=path,
        sha256=file_sha256(path),
        epoch=frame["epoch"].to_numpy()[keep].astype(np.int64),
        step=frame["step"].to_numpy()[keep].astype(np.int64),
        readings=readings.to_numpy(dtype=float, na_value=np.nan)[keep],
        since_procedure=_since_procedure(frame)[keep],
        pose=xyh[keep],
        target=txy[keep],
        rows=len(frame),
        control=n_control,
        left_out=left_out,
        pose_source=pose_source,
        target_source=target_source,
        world=summary.get("world") if isinstance(summary.get("world"), str) else None,
        tables=summary.get("tables") if isinstance(summary.get("tables"), str) else None,
    )


# ------------------------------------------------------------------------------------------- world and poses


def _geometry(world: World) -> tuple[float, ...]:
    a = world.arena
    return (a.width_mm, a.height_mm, world.robot.diameter_mm, world.target.diameter_mm)


def resolve_world(logs: Sequence[LogCycles], world: Optional[PathLike] = None) -> tuple[World, list[str]]:
    """The world to predict in, and notes: ``world`` (a file or a packaged name) or the one the logs' summaries
    name. Logs run in different worlds, or a world whose arena or bodies differ from the logs', are refused."""
    named = sorted({log.world for log in logs if log.world is not None})
    notes: list[str] = []
    if len(named) > 1:
        raise HarnessError(
            f"the logs were run in different worlds ({', '.join(named)}); check them one world at a time"
        )
    if world is None:
        if not named:
            w = World.paper()
            notes.append("no summary names the world: the paper's world is used (--world to choose)")
        elif named[0] in world_names():
            w = load_world(named[0])
        else:
            raise HarnessError(
                f"{logs[0].path}: run in world {named[0]!r}, which is not a packaged world; give its file with --world"
            )
    else:
        w = load_world(world)
        if named and named[0] != w.name:
            log = next(g for g in logs if g.world is not None)
            ran = load_world(named[0]) if named[0] in world_names() else None
            if ran is None or _geometry(ran) != _geometry(w):
                raise HarnessError(
                    f"{log.path}: run in world {named[0]!r} (its summary), but --world {world} is world {w.name!r} "
                    "with another arena or other bodies; give the log's own world"
                )
            notes.append(f"the logs ran in world {named[0]!r}; predicted in {w.name!r} (same arena and bodies)")
    for log in logs:
        _check_poses(log, w)
    return w, notes


def _check_poses(log: LogCycles, world: World) -> None:
    """Every pose inside the arena (else a wrong world); a pose overlapping a wall by up to 2 mm is put
    against it, a deeper one left out; a target overlapping the robot or a wall is unknown (left out)."""
    W, H = world.arena.width_mm, world.arena.height_mm
    r, tr = world.robot_radius_mm, world.target_radius_mm
    x, y = log.pose[:, 0], log.pose[:, 1]
    out = (x < 0) | (x > W) | (y < 0) | (y > H)
    if out.any():
        k = int(np.argmax(out))
        raise HarnessError(
            f"{log.path}: epoch {log.epoch[k] + 1} step {log.step[k] + 1}: the true pose ({x[k]:.1f}, {y[k]:.1f}) "
            f"lies outside world {world.name!r}'s {W:g} x {H:g} mm arena; wrong --world (or pose file)?"
        )
    deep = (x < r - _CLAMP_MM) | (x > W - r + _CLAMP_MM) | (y < r - _CLAMP_MM) | (y > H - r + _CLAMP_MM)
    log.pose[:, 0] = np.clip(x, r, W - r)
    log.pose[:, 1] = np.clip(y, r, H - r)
    tx, ty = log.target[:, 0], log.target[:, 1]
    on_floor = np.isfinite(tx)
    with np.errstate(invalid="ignore"):
        bad_t = on_floor & (
            (tx < tr)
            | (tx > W - tr)
            | (ty < tr)
            | (ty > H - tr)
            | (np.hypot(tx - log.pose[:, 0], ty - log.pose[:, 1]) < r + tr)
        )
    drop = deep | bad_t
    if deep.any():
        log.left_out[f"pose overlaps a wall by more than {_CLAMP_MM:g} mm"] = int(deep.sum())
    if bad_t.any():
        log.left_out["target touching the robot or a wall (being pushed)"] = int(bad_t.sum())
    if drop.all():
        raise HarnessError(f"{log.path}: no usable cycle (every pose overlaps a wall or the target)")
    if drop.any():
        keep = ~drop
        for name in ("epoch", "step", "readings", "pose", "target", "since_procedure"):
            setattr(log, name, getattr(log, name)[keep])


# ------------------------------------------------------------------------------------------- predictions


def _has_target(world: World) -> bool:
    """False for a world without a target (``target.present`` false: nothing sensed but the walls)."""
    return bool(getattr(world.target, "present", True))


def predict(log: LogCycles, tables: SimTables, world: World) -> np.ndarray:
    """(n, 8) what the tables give at each cycle's pose and target (raw 0..1023): the simulator's observation
    in the world with its noise off (:meth:`Simulator.place_robot`, ``place_target``; a target not on the floor
    is held out of sight, as the simulator's own held target)."""
    quiet = world.noise_free()
    if getattr(quiet.sensors, "gain_jitter", 0.0):  # the envelope's per-epoch gains are noise too
        quiet = quiet.override({"sensors.gain_jitter": 0.0})
    sim = Simulator(tables, quiet, n_robots=1)
    sim.reset(seed=0)
    out = np.zeros((log.n, 8))
    target_on = _has_target(world)
    try:
        for k in range(log.n):
            x, y, h = (float(v) for v in log.pose[k])
            sim.set_holding(0, True)  # the target out of the way while the robot moves
            obs = sim.place_robot(0, x, y, h)
            if target_on and np.isfinite(log.target[k, 0]):
                obs = sim.place_target(0, float(log.target[k, 0]), float(log.target[k, 1]))
            out[k] = obs[:8]
    except SimulatorError as exc:
        raise HarnessError(f"{log.path}: epoch {log.epoch[k] + 1} step {log.step[k] + 1}: {exc}") from None
    return out * RAW_MAX


@dataclass
class ObjectCells:
    """Which objects are within the tables' range at each cycle, and their table cells.

    Attributes:
        n_objects: (n,) how many objects (walls, the target) contribute to the prediction.
        nearest: (n,) index into :data:`OBJECTS` of the nearest contributing object, -1 for none.
        gap_mm, angle_cw_deg: (n,) that object's body-to-surface gap and where it is (clockwise from the heading).
        cells: per cycle, the contributions ``(object index, distance index, clockwise orientation index)``.
    """

    n_objects: np.ndarray
    nearest: np.ndarray
    gap_mm: np.ndarray
    angle_cw_deg: np.ndarray
    cells: list[list[tuple[int, int, int]]]


def objects_in_range(log: LogCycles, tables: SimTables, world: World) -> ObjectCells:
    """The objects the simulator's sensing adds up at each cycle (the kernel's own binning functions:
    ``simulator.kernel.distance_bin``, ``angle_bin``, ``clockwise_deg``), so the sum of their clockwise table
    cells, clipped at 1023, is :func:`predict`'s value (a test checks it)."""
    mode_d = 0 if world.sensors.distance_binning == "nearest" else 1
    mode_a = 0 if world.sensors.angle_binning == "nearest" else 1
    _, _, dw, dt, meta, _ = tables.kernel_arrays(world.sensors.distance_binning)
    dists = (dw, dt)
    W, H = world.arena.width_mm, world.arena.height_mm
    R, TR = world.robot_radius_mm, world.target_radius_mm
    n = log.n
    n_obj = np.zeros(n, dtype=np.int64)
    nearest = np.full(n, -1, dtype=np.int64)
    gap_out = np.full(n, np.nan)
    ang_out = np.full(n, np.nan)
    cells: list[list[tuple[int, int, int]]] = []
    target_on = _has_target(world)
    for k in range(n):
        x, y = float(log.pose[k, 0]), float(log.pose[k, 1])
        h = math.radians(float(log.pose[k, 2])) % (2 * math.pi)
        objs = [(0, x - R, math.pi), (0, W - x - R, 0.0), (0, y - R, -0.5 * math.pi), (0, H - y - R, 0.5 * math.pi)]
        tx, ty = log.target[k]
        if target_on and np.isfinite(tx):
            dx, dy = float(tx) - x, float(ty) - y
            objs.append((1, math.sqrt(dx * dx + dy * dy) - R - TR, math.atan2(dy, dx)))
        here: list[tuple[int, int, int]] = []
        best = math.inf
        for obj, gap, direction in objs:
            m = meta[obj]
            if gap >= m[2]:
                continue
            d = int(kernel.distance_bin(gap, dists[obj], m[0], m[1], mode_d))
            if d >= dists[obj].shape[0] - 1:
                continue
            cw = float(kernel.clockwise_deg(h, direction))
            here.append((obj, d, int(kernel.angle_bin(cw, int(m[3]), mode_a))))
            if gap < best:
                best, nearest[k], gap_out[k], ang_out[k] = gap, obj, gap, cw
        n_obj[k] = len(here)
        cells.append(here)
    return ObjectCells(n_obj, nearest, gap_out, ang_out, cells)


# ------------------------------------------------------------------------------------------- the check


@dataclass
class CheckResult:
    """The robot against the tables (:func:`check_tables`).

    Attributes:
        bins: one row per (nearest object, distance bin, angle bin, sensor): ``object`` (wall, target, or none:
            nothing within the tables' range), ``gap_lo_mm``, ``gap_hi_mm``, ``angle_deg`` (the sector's centre,
            clockwise from the heading, -180..180), ``angle_lo_deg``, ``angle_hi_deg``, ``sensor``, ``n``,
            ``mean_error`` (robot - tables), ``rms``, ``robot_mean``, ``tables_mean``.
        per_sensor: one row per sensor and ``all`` (the sensors pooled): ``n``, ``mean_error``, ``rms`` over the
            cycles with an object in range (``in_range_*``) and over every cycle.
        after_procedure: the error by cycles since a pick-up or release ended (``since``: 1 .. 5, then ``later``
            for the rest and the cycles of epochs without one): ``n`` cycles, ``rms`` (all sensors), and the mean
            error of each sensor (``<sensor>_mean_error``); the arm still rising shows in the first rows.
        cycles: the cycles used; ``left_out`` why the others were not (summed over the logs).
        logs: each log's :meth:`LogCycles.as_dict`.
    """

    bins: "pd.DataFrame"
    per_sensor: "pd.DataFrame"
    after_procedure: "pd.DataFrame"
    cycles: int
    left_out: dict[str, int]
    logs: list[dict[str, Any]]
    tables: str
    world: str
    distance_bin_mm: float
    angle_bin_deg: float
    min_count: int
    sensor_names: tuple[str, ...]
    sensor_positions: tuple[str, ...]
    notes: list[str] = field(default_factory=list)

    @property
    def rms_in_range(self) -> float:
        """RMS error over every sensor of the cycles with an object in the tables' range."""
        return float(self.per_sensor.loc[self.per_sensor["sensor"] == "all", "in_range_rms"].iloc[0])

    def worst(self, top: int = 10) -> "pd.DataFrame":
        """The ``top`` (bin, sensor) rows with at least ``min_count`` readings, largest |mean error| first."""
        b = self.bins[self.bins["n"] >= self.min_count]
        order = b["mean_error"].abs().sort_values(ascending=False, kind="stable").index
        return b.loc[order].head(_check.positive_int("top", top)).reset_index(drop=True)

    def summary(self, top: int = 10) -> dict[str, Any]:
        """The check.json object."""
        return {
            "format": CHECK_FORMAT,
            "format_version": CHECK_VERSION,
            "provenance": make_provenance(logs=self.logs, tables=self.tables, world=self.world),
            "cycles": self.cycles,
            "left_out": self.left_out,
            "notes": self.notes,
            "bins": {
                "distance_bin_mm": self.distance_bin_mm,
                "angle_bin_deg": self.angle_bin_deg,
                "min_count": self.min_count,
                "error": "robot reading - tables' prediction, raw units 0..1023",
            },
            "per_sensor": self.per_sensor.to_dict(orient="records"),
            "after_procedure": self.after_procedure.to_dict(orient="records"),
            "worst": self.worst(top).to_dict(orient="records"),
        }

    def save(self, out: PathLike, *, top: int = 10, plot: bool = True) -> list[Path]:
        """Write ``check.csv`` (the bins), ``check.json`` (summary, provenance, the worst bins) and, with
        ``plot``, a heat map per object (``check_wall.png``, ``check_target.png``) into the folder ``out``."""
        folder = ensure_dir(out, error=HarnessError)
        from khepera_common.files import atomic_write_text

        written = [
            atomic_write_text(
                folder / "check.csv",
                f"# {CHECK_FORMAT} v{CHECK_VERSION}: one row per nearest object x distance bin x angle bin x sensor; "
                "error = robot - tables (raw 0..1023); see docs/tables.md\n"
                + self.bins.to_csv(index=False, lineterminator="\n", float_format="%.6g"),
                error=HarnessError,
            ),
            atomic_write_json(folder / "check.json", self.summary(top), safe=True, error=HarnessError),
        ]
        if plot:
            written += plot_check(self, folder)
        return written


def _angle_sector(cw: np.ndarray, width: float) -> np.ndarray:
    """Sector index of clockwise angles, sector k centred on k x width (k = 0 straight ahead)."""
    n = int(round(360.0 / width))
    return np.floor(((cw + 0.5 * width) % 360.0) / width).astype(np.int64) % n


def check_tables(
    logs: Sequence[LogCycles],
    tables: SimTables,
    world: World,
    *,
    distance_bin_mm: float = 4.0,
    angle_bin_deg: float = 30.0,
    min_count: int = 5,
    notes: Sequence[str] = (),
) -> CheckResult:
    """The robot's readings against the tables' prediction at its true poses, per sensor and per distance/angle
    bin of the nearest object in range.

    Args:
        logs: from :func:`read_log_cycles` (checked against ``world`` by :func:`resolve_world`).
        distance_bin_mm: width of the gap bins, from 0 mm.
        angle_bin_deg: width of the angle sectors (360 must be a whole number of them), centred on the heading.
        min_count: readings a bin needs to be ranked among the worst and drawn.
    """
    import pandas as pd

    if not logs:
        raise HarnessError("no log to check")
    dbin = _check.check_number("distance_bin_mm", distance_bin_mm, positive=True)
    abin = _check.check_number("angle_bin_deg", angle_bin_deg, positive=True)
    if abs(360.0 / abin - round(360.0 / abin)) > 1e-9 or abin > 360:
        raise HarnessError(f"angle_bin_deg must divide 360 into whole sectors, got {angle_bin_deg!r}")
    min_count = _check.positive_int("min_count", min_count)
    for log in logs:
        _check_poses(log, world)  # done by resolve_world already; idempotent
    names, positions = tables.wall.sensor_names, tables.wall.sensor_positions
    parts = []
    for log in logs:
        pred = predict(log, tables, world)
        objs = objects_in_range(log, tables, world)
        parts.append((log.readings - pred, log.readings, pred, objs))
    err = np.vstack([p[0] for p in parts])
    robot = np.vstack([p[1] for p in parts])
    pred = np.vstack([p[2] for p in parts])
    nearest = np.concatenate([p[3].nearest for p in parts])
    gap = np.concatenate([p[3].gap_mm for p in parts])
    ang = np.concatenate([p[3].angle_cw_deg for p in parts])
    in_range = nearest >= 0
    dk = np.where(in_range, np.floor(np.maximum(np.nan_to_num(gap), 0.0) / dbin), -1).astype(np.int64)
    ak = np.where(in_range, _angle_sector(np.nan_to_num(ang), abin), -1)
    frame = pd.DataFrame({"obj": nearest, "dk": dk, "ak": ak})
    rows = []
    for (obj, d, a), idx in frame.groupby(["obj", "dk", "ak"], sort=True).indices.items():
        e, rb, pr = err[idx], robot[idx], pred[idx]
        centre = ((a * abin + 180.0) % 360.0) - 180.0 if obj >= 0 else math.nan
        for s, name in enumerate(names):
            rows.append(
                {
                    "object": OBJECTS[obj] if obj >= 0 else "none",
                    "gap_lo_mm": d * dbin if obj >= 0 else math.nan,
                    "gap_hi_mm": (d + 1) * dbin if obj >= 0 else math.nan,
                    "angle_deg": centre,
                    "angle_lo_deg": centre - 0.5 * abin if obj >= 0 else math.nan,
                    "angle_hi_deg": centre + 0.5 * abin if obj >= 0 else math.nan,
                    "sensor": name,
                    "n": int(len(idx)),
                    "mean_error": float(e[:, s].mean()),
                    "rms": float(np.sqrt(np.mean(e[:, s] ** 2))),
                    "robot_mean": float(rb[:, s].mean()),
                    "tables_mean": float(pr[:, s].mean()),
                }
            )
    bins = pd.DataFrame(rows)

    def stats(e: np.ndarray) -> tuple[int, float, float]:
        if e.size == 0:
            return 0, math.nan, math.nan
        return int(e.shape[0]), float(e.mean()), float(np.sqrt(np.mean(e**2)))

    per = []
    for s, name in enumerate([*names, "all"]):
        col = err if name == "all" else err[:, s]
        n_in, me_in, rms_in = stats(col[in_range].reshape(-1))
        n_all, me_all, rms_all = stats(col.reshape(-1))
        per.append(
            {
                "sensor": name,
                "position": positions[s] if name != "all" else "all sensors",
                "in_range_n": n_in,
                "in_range_mean_error": me_in,
                "in_range_rms": rms_in,
                "n": n_all,
                "mean_error": me_all,
                "rms": rms_all,
            }
        )
    since = np.concatenate([log.since_procedure for log in logs])
    after = []
    for label, mask in [(str(k), since == k) for k in range(1, 6)] + [("later", since > 5)]:
        e = err[mask]
        row: dict[str, Any] = {"since": label, "n": int(mask.sum())}
        row["rms"] = float(np.sqrt(np.mean(e**2))) if e.size else math.nan
        for s, name in enumerate(names):
            row[f"{name}_mean_error"] = float(e[:, s].mean()) if e.size else math.nan
        after.append(row)
    left: dict[str, int] = {}
    for log in logs:
        for k, v in log.left_out.items():
            left[k] = left.get(k, 0) + v
    all_notes = list(notes)
    for log in logs:
        if log.tables and log.tables != tables.source:
            all_notes.append(f"{log.path.name} ran on {log.tables}; checked against {tables.source}")
    return CheckResult(
        bins=bins,
        per_sensor=pd.DataFrame(per),
        after_procedure=pd.DataFrame(after),
        cycles=int(err.shape[0]),
        left_out=left,
        logs=[log.as_dict() for log in logs],
        tables=tables.source,
        world=world.name,
        distance_bin_mm=dbin,
        angle_bin_deg=abin,
        min_count=min_count,
        sensor_names=tuple(names),
        sensor_positions=tuple(positions),
        notes=all_notes,
    )


# ------------------------------------------------------------------------------------------- the figure


def plot_check(result: CheckResult, out: PathLike, *, dpi: int = 100) -> list[Path]:
    """One PNG per object seen (``check_wall.png``, ``check_target.png``): a heat map per sensor of the mean
    error (robot - tables) over gap bin (rows) x angle sector (columns, clockwise from the heading, 0 ahead);
    bins with fewer than ``min_count`` readings are grey."""
    from calibration.plots import _cmap, _figure, _save

    folder = Path(out)
    written = []
    b = result.bins
    for obj in OBJECTS:
        part = b[(b["object"] == obj) & (b["n"] >= result.min_count)]
        if part.empty:
            continue
        width, dbin = result.angle_bin_deg, result.distance_bin_mm
        sectors = np.arange(int(round(360.0 / width))) * width
        centres = np.sort(((sectors + 180.0) % 360.0) - 180.0)
        gaps = np.arange(0.0, float(part["gap_lo_mm"].max()) + 0.5 * dbin, dbin)
        grid = np.full((len(result.sensor_names), len(gaps), len(centres)), np.nan)
        gi = np.rint(part["gap_lo_mm"].to_numpy() / dbin).astype(np.int64)
        ai = np.searchsorted(centres, part["angle_deg"].to_numpy() - 1e-9)
        si = np.array([result.sensor_names.index(s) for s in part["sensor"]])
        grid[si, gi, ai] = part["mean_error"].to_numpy()
        x_edges = np.append(centres - 0.5 * width, centres[-1] + 0.5 * width)
        y_edges = np.append(gaps, gaps[-1] + dbin)
        vmax = max(1.0, float(np.nanmax(np.abs(grid))))
        n = len(result.sensor_names)
        ncols = min(4, n)
        nrows = math.ceil(n / ncols)
        fig = _figure(3.2 * ncols + 1.0, 2.6 * nrows + 0.8)
        axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)).ravel()
        cmap = _cmap("RdBu_r")
        mesh = None
        for k, ax in enumerate(axes):
            if k >= n:
                ax.set_visible(False)
                continue
            mesh = ax.pcolormesh(
                x_edges,
                y_edges,
                np.ma.masked_invalid(grid[k]),
                shading="flat",
                cmap=cmap,
                vmin=-vmax,
                vmax=vmax,
            )
            ax.set_title(f"{result.sensor_names[k]} ({result.sensor_positions[k]})", fontsize=9)
            if k % ncols == 0:
                ax.set_ylabel("gap (mm)")
            if k >= n - ncols:
                ax.set_xlabel("angle (deg, clockwise; 0 ahead)")
        if mesh is not None:
            fig.colorbar(mesh, ax=axes[:n].tolist(), label="mean error: robot - tables (raw)", shrink=0.9)
        fig.suptitle(
            f"{obj} nearest: robot - tables, {result.cycles} cycles; RMS in range {result.rms_in_range:.1f} "
            f"(grey: fewer than {result.min_count} readings)"
        )
        written.append(_save(fig, folder / f"check_{obj}.png", dpi))
    return written
