"""Trajectory figure of a download run on the mock robot, from its cycle log (``run.csv``).

The true path of each epoch comes from the log's ground-truth columns (``true_x``, ``true_y``: the mock
supervisor's pose, once per cycle), and the events from its ``truth_events`` column, each marked where the
robot was at the end of the cycle that logged it. The figure is drawn in the style of the simulator's
:func:`simulator.plot.plot_trace` (same arena outline, colours per epoch, start dots and event markers: its
:data:`~simulator.plot.MARKERS`), so a run in simulation and the same genome on the robot can be set side by
side: both draw with :func:`simulator.plot.plot_paths`.

A real robot's log has no pose (no supervisor): such a log is refused with one line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional, Union

import numpy as np

from harness.cyclelog import read_cycle_log, summary_path_for
from harness.errors import HarnessError
from simulator.errors import SimulatorError
from simulator.plot import MARKERS, plot_paths
from simulator.world import World

__all__ = ["RobotPath", "read_robot_path", "plot_download_log", "animate_download_log", "run_world"]

PathLike = Union[str, Path]


class RobotPath:
    """The true path of a logged run: per epoch, the start (from the summary, when present) and the poses.

    Attributes:
        epochs: epoch numbers present in the log, in order.
        xy: epoch -> (n, 2) array of true positions, one row per cycle with a pose.
        start: epoch -> (x, y) where the epoch was placed (the summary's ``per_epoch`` start), when known.
        events: kind -> (k, 3) rows (x, y, epoch), one per event of that kind in ``truth_events``.
    """

    def __init__(
        self,
        epochs: list[int],
        xy: dict[int, np.ndarray],
        start: dict[int, tuple[float, float]],
        events: dict[str, np.ndarray],
    ) -> None:
        self.epochs = epochs
        self.xy = xy
        self.start = start
        self.events = events

    def where(self, kind: str) -> np.ndarray:
        """(k, 3) rows (x, y, epoch) of the robot at each ``kind`` event (empty when none)."""
        return self.events.get(kind, np.zeros((0, 3)))


def read_robot_path(log: PathLike) -> RobotPath:
    """The true path and the truth events of a cycle log (see the module doc)."""
    rows = read_cycle_log(log)
    pts: dict[int, list[tuple[float, float]]] = {}
    ev: dict[str, list[tuple[float, float, float]]] = {}
    for row in rows:
        if row["true_x"] == "" or row["true_y"] == "":
            continue
        e = int(row["epoch"])
        x, y = float(row["true_x"]), float(row["true_y"])
        pts.setdefault(e, []).append((x, y))
        for kind in filter(None, row["truth_events"].split(";")):
            ev.setdefault(kind, []).append((x, y, float(e)))
    if not pts:
        raise HarnessError(
            f"{log}: no ground-truth pose in the log (a real robot's log, or one written before the "
            "true_x/true_y columns); nothing to draw"
        )
    start: dict[int, tuple[float, float]] = {}
    summary = summary_path_for(log)
    if summary.is_file():
        try:
            data = json.loads(summary.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            data = None
        for entry in (data or {}).get("per_epoch", []) if isinstance(data, dict) else []:
            try:
                start[int(entry["epoch"])] = (float(entry["start"]["x"]), float(entry["start"]["y"]))
            except (KeyError, TypeError, ValueError):
                continue
    epochs = sorted(pts)
    return RobotPath(
        epochs,
        {e: np.array(pts[e], dtype=float) for e in epochs},
        start,
        {k: np.array(v, dtype=float) for k, v in ev.items()},
    )


def plot_download_log(
    log: PathLike, path: PathLike, world: Optional[World] = None, title: Optional[str] = None
) -> Path:
    """Draw the arena, each epoch's true path (start marked by a dot) and the truth events; save as PNG.

    Args:
        log: the run's cycle log (``run.csv``; its summary ``run.json`` beside gives the start poses).
        path: the image to write (PNG, or any format matplotlib infers from the suffix).
        world: for the arena's size (default: the paper's world, which is the mock's arena).
        title: the figure's title.
    """
    robot_path = read_robot_path(log)
    world = world if world is not None else World.paper()
    paths = []
    for e in robot_path.epochs:
        xy = robot_path.xy[e]
        if e in robot_path.start:
            xy = np.vstack([np.array(robot_path.start[e])[None, :], xy])
        paths.append((e, xy[:, 0], xy[:, 1]))
    events = {kind: robot_path.where(kind) for kind in MARKERS}
    try:
        return plot_paths(
            paths,
            events,
            (world.arena.width_mm, world.arena.height_mm),
            path,
            title or "trajectory on the robot (mock ground truth)",
        )
    except SimulatorError as exc:
        raise HarnessError(str(exc)) from None


def animate_download_log(
    log: PathLike,
    path: PathLike,
    world: Optional[World] = None,
    title: Optional[str] = None,
    *,
    every: int = 10,
    fps: int = 10,
) -> Path:
    """An animated GIF of a downloaded run, drawn like ``khepera simulate --animate``
    (:func:`simulator.plot.animate_run`), from the cycle log's true poses (the mock's supervisor; a real
    robot's log has none unless a tracker wrote them) and, where the log has them, the target's true
    position (``true_target_x``/``true_target_y``; a log without them shows no target).

    Raises:
        HarnessError: the log has no ground-truth pose, or the file name is not ``.gif``.
    """
    from simulator.plot import animate_run

    rows = [r for r in read_cycle_log(log) if r["true_x"] != "" and r["true_y"] != "" and r["true_heading"] != ""]
    if not rows:
        raise HarnessError(
            f"{log}: no ground-truth pose in the log (a real robot's log, or one written before the "
            "true_x/true_y columns); nothing to animate"
        )

    def num(row: dict, key: str) -> float:
        v = row.get(key, "")
        return float(v) if v not in ("", None) else float("nan")

    released = np.cumsum([r["truth_events"].split(";").count("release_outside") for r in rows])
    robot_path = read_robot_path(log)
    world = world if world is not None else World.paper()
    try:
        return animate_run(
            path,
            x=np.array([float(r["true_x"]) for r in rows]),
            y=np.array([float(r["true_y"]) for r in rows]),
            heading_deg=np.array([float(r["true_heading"]) for r in rows]),
            holding=np.array([1.0 if r["holding"] in ("1", "True", "true") else 0.0 for r in rows]),
            target_x=np.array([num(r, "true_target_x") for r in rows]),
            target_y=np.array([num(r, "true_target_y") for r in rows]),
            epoch=np.array([int(r["epoch"]) for r in rows]),
            released=released,
            start_xy=robot_path.start,
            world=world,
            every=every,
            fps=fps,
            title=title or "robot run (mock ground truth)",
        )
    except SimulatorError as exc:
        raise HarnessError(str(exc)) from None


def run_world(log: PathLike, override: Optional[PathLike] = None) -> tuple[World, str]:
    """The world of a logged run, for its drawings: ``override`` (a file or a packaged name), else the one
    its summary (``run.json``) names when that loads, else the paper's; with a note saying which."""
    from simulator.world import load_world

    if override is not None:
        return load_world(override), f"world {override} (--world)"
    summary = summary_path_for(log)
    name = None
    if summary.is_file():
        try:
            data = json.loads(summary.read_text(encoding="utf-8"))
            name = data.get("world") if isinstance(data, dict) else None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            name = None
    if isinstance(name, str) and name:
        try:
            return load_world(name), f"world {name!r} from the run's summary"
        except SimulatorError:
            pass
    return World.paper(), "the paper's world (the run's summary names no packaged world)"
