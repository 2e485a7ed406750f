"""Trajectory figure of a :class:`~simulator.sim.Trace` (matplotlib, imported only when drawing)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Union

import numpy as np

from simulator.errors import SimulatorError
from simulator.sim import Trace

__all__ = ["plot_trace", "MARKERS"]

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
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SimulatorError("plotting needs matplotlib: pip install 'khepera-hil[plot]'") from None
    path = Path(path)
    w, h = trace.world.arena.width_mm, trace.world.arena.height_mm
    fig, ax = plt.subplots(figsize=(9, 9 * h / w + 1.2))
    ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=2, color="black"))
    epochs = int(trace.start.shape[0])
    cmap = plt.get_cmap("viridis", max(epochs, 2))
    for e in range(epochs):
        sel = trace.epoch == e
        xs = np.concatenate([[trace.start[e, 0]], trace.x[sel]])
        ys = np.concatenate([[trace.start[e, 1]], trace.y[sel]])
        ax.plot(xs, ys, lw=0.8, color=cmap(e), label=f"epoch {e + 1}")
        ax.plot(xs[:1], ys[:1], "o", ms=5, color=cmap(e))
    for kind, (marker, colour, label) in MARKERS.items():
        pts = trace.where(kind)
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], marker=marker, s=70, color=colour, label=f"{label} ({len(pts)})",
                       zorder=3)
    ax.set_xlim(-40, w + 40)
    ax.set_ylim(-40, h + 40)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title or "simulated trajectory")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
