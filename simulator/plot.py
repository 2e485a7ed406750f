"""Trajectory figure of a :class:`~simulator.sim.Trace` (matplotlib, imported only when drawing)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence, Union

import numpy as np

from simulator.errors import SimulatorError
from simulator.events import EVENT_KINDS
from simulator.sim import Trace
from simulator.world import World

EVENT_KINDS_INDEX = {k: i for i, k in enumerate(EVENT_KINDS)}

__all__ = ["plot_trace", "plot_paths", "animate_trace", "animate_run", "MARKERS"]

#: How each event is marked: (matplotlib marker, colour, label).
MARKERS: dict[str, tuple[str, str, str]] = {
    "pickup_success": ("^", "tab:green", "pick-up"),
    "pickup_nothing": ("x", "tab:gray", "pick-up, nothing"),
    "wall_grasp": ("s", "tab:brown", "wall grasp"),
    "release_outside": ("*", "tab:red", "release outside"),
    "release_inside": ("o", "tab:orange", "release inside"),
    "target_displaced": ("D", "tab:purple", "target displaced"),
}


def plot_trace(trace: Trace, path: Union[str, Path], title: Optional[str] = None) -> Path:
    """Draw the arena, each epoch's path (start marked by a dot) and the events; save as PNG (or any format
    matplotlib infers from the suffix)."""
    epochs = int(trace.start.shape[0])
    paths = []
    for e in range(epochs):
        sel = trace.epoch == e
        paths.append(
            (
                e,
                np.concatenate([[trace.start[e, 0]], trace.x[sel]]),
                np.concatenate([[trace.start[e, 1]], trace.y[sel]]),
            )
        )
    events = {kind: trace.where(kind) for kind in MARKERS}
    return plot_paths(
        paths, events, (trace.world.arena.width_mm, trace.world.arena.height_mm), path, title or "simulated trajectory"
    )


def plot_paths(
    paths: Sequence[tuple[int, np.ndarray, np.ndarray]],
    events: Mapping[str, np.ndarray],
    arena: tuple[float, float],
    path: Union[str, Path],
    title: str,
) -> Path:
    """The drawing itself, for any source of paths (a simulator Trace, a robot's logged true pose).

    Args:
        paths: per epoch ``(epoch, xs, ys)``, the first point being the start (marked by a dot).
        events: event kind -> (k, >= 2) array whose first two columns are x, y (kinds of :data:`MARKERS`).
        arena: (width, height) in mm.
        path: the image to write.
        title: the figure's title.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SimulatorError("plotting needs matplotlib: pip install 'khepera-hil[plot]'") from None
    path = Path(path)
    w, h = arena
    fig, ax = plt.subplots(figsize=(9, 9 * h / w + 1.2))
    ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=2, color="black"))
    cmap = plt.get_cmap("viridis", max(max((e for e, _, _ in paths), default=0) + 1, 2))
    for e, xs, ys in paths:
        ax.plot(xs, ys, lw=0.8, color=cmap(e), label=f"epoch {e + 1}")
        ax.plot(xs[:1], ys[:1], "o", ms=5, color=cmap(e))
    for kind, (marker, colour, label) in MARKERS.items():
        pts = events.get(kind)
        if pts is not None and len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], marker=marker, s=70, color=colour, label=f"{label} ({len(pts)})", zorder=3)
    ax.set_xlim(-40, w + 40)
    ax.set_ylim(-40, h + 40)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animate_trace(
    trace: Trace,
    path: Union[str, Path],
    *,
    every: int = 10,
    fps: int = 10,
    title: Optional[str] = None,
) -> Path:
    """An animated GIF of a simulated run (:func:`animate_run` on the trace's arrays).

    Raises:
        SimulatorError: a bad ``every``/``fps`` or a file name that is not ``.gif``.
    """
    return animate_run(
        path,
        x=trace.x,
        y=trace.y,
        heading_deg=trace.heading_deg,
        holding=trace.holding,
        target_x=trace.target_x,
        target_y=trace.target_y,
        epoch=trace.epoch,
        released=np.cumsum(trace.events[:, EVENT_KINDS_INDEX["release_outside"]]),
        start_xy=trace.start[:, :2],
        world=trace.world,
        every=every,
        fps=fps,
        title=title or "simulated run",
    )


def animate_run(
    path: Union[str, Path],
    *,
    x: np.ndarray,
    y: np.ndarray,
    heading_deg: np.ndarray,
    holding: np.ndarray,
    target_x: np.ndarray,
    target_y: np.ndarray,
    epoch: np.ndarray,
    released: np.ndarray,
    start_xy: Union[Mapping[int, Sequence[float]], np.ndarray, None],
    world: World,
    every: int = 10,
    fps: int = 10,
    title: str = "run",
) -> Path:
    """An animated GIF of a run, from any source (a simulator trace, a robot's cycle log with true poses).

    The arena, the robot (its body, its heading, its gripper green while it holds the target), the target
    (not drawn in a frame where its position is NaN: unknown, or carried out of the arena), the epoch's path
    so far and the objects released outside so far; one frame every ``every`` control steps (``every=10``,
    ``fps=10``: one second of the robot per second). Arrays have one entry per control step; ``start_xy``
    gives each epoch's start position (indexed by epoch number), or None.

    Raises:
        SimulatorError: a bad ``every``/``fps``, a file name that is not ``.gif``, arrays of unequal length.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle, Rectangle

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise SimulatorError(f"--animate {path}: the animation is a GIF (name it .gif)")
    for name, v in (("every", every), ("fps", fps)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise SimulatorError(f"{name} must be a positive integer, got {v!r}")
    cols = [np.asarray(a, dtype=float) for a in (x, y, heading_deg, holding, target_x, target_y, epoch, released)]
    n = int(cols[0].size)
    if n == 0 or any(c.shape != (n,) for c in cols):
        raise SimulatorError(f"animation: {n} steps, and every array must have one value per step")
    x, y, heading_deg, holding, target_x, target_y, epoch, released = cols
    if start_xy is None:
        starts: dict[int, tuple[float, float]] = {}
    elif isinstance(start_xy, np.ndarray):
        starts = {e: (float(r[0]), float(r[1])) for e, r in enumerate(start_xy)}
    else:
        starts = {int(e): (float(v[0]), float(v[1])) for e, v in start_xy.items()}
    w, h = world.arena.width_mm, world.arena.height_mm
    rr, tr = world.robot_radius_mm, world.target_radius_mm
    head = world.gripper.head_distance_mm
    frames = list(range(0, n, every)) + ([n - 1] if (n - 1) % every else [])
    fig, ax = plt.subplots(figsize=(6.0, 3.9), dpi=80)
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, lw=1.5, color="black"))
    ax.set_xlim(-15, w + 15)
    ax.set_ylim(-15, h + 15)
    ax.set_aspect("equal")
    ax.axis("off")
    (trail,) = ax.plot([], [], lw=0.8, color="tab:blue", alpha=0.6)
    body = Circle((0, 0), rr, fill=False, lw=1.2, color="tab:blue")
    target = Circle((0, 0), tr, color="tab:orange")
    ax.add_patch(body)
    ax.add_patch(target)
    (nose,) = ax.plot([], [], lw=2.0, color="tab:blue")
    label = ax.text(0, h + 4, "", fontsize=7, va="bottom")

    def draw(k: int):
        e = int(epoch[k])
        sel = np.flatnonzero(epoch[: k + 1] == e)
        px, py = x[sel], y[sel]
        if e in starts:
            px, py = np.r_[starts[e][0], px], np.r_[starts[e][1], py]
        trail.set_data(px, py)
        xk, yk = float(x[k]), float(y[k])
        a = np.radians(float(heading_deg[k]))
        body.center = (xk, yk)
        held = bool(holding[k])
        colour = "tab:green" if held else "tab:blue"
        body.set_color(colour)
        nose.set_data([xk, xk + head * np.cos(a)], [yk, yk + head * np.sin(a)])
        nose.set_color(colour)
        known = bool(np.isfinite(target_x[k]) and np.isfinite(target_y[k]))
        target.set_visible(known)
        if known:
            target.center = (float(target_x[k]), float(target_y[k]))
        label.set_text(
            f"{title}\nepoch {e + 1}, step {k + 1}/{n}; "
            f"{'holding' if held else 'not holding'}; released outside: {int(released[k])}"
        )
        return trail, body, nose, target, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    try:
        anim.save(str(path), writer=PillowWriter(fps=fps))
    finally:
        plt.close(fig)
    return path
