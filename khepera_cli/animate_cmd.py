"""``khepera animate LOG --out run.gif``: a downloaded run's cycle log as an animated GIF.

Thin: the drawing is :func:`harness.plots.animate_download_log` (the same picture as ``khepera simulate
--animate``, from the log's true poses); the world (for the arena) is ``--world``, else the one the run's
summary names, else the paper's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from khepera_cli.common import cli_errors, console, fail

__all__ = ["animate_command"]


def animate_command(
    log: Annotated[
        Path, typer.Argument(help="A download's cycle log (run.csv; its run.json beside it).", show_default=False)
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The GIF to write (.gif).", show_default=False)],
    world: Annotated[
        Optional[Path],
        typer.Option("--world", help="World file or packaged world (default: the one the run's summary names)."),
    ] = None,
    every: Annotated[int, typer.Option("--every", min=1, help="One frame every N control cycles.")] = 10,
    force: Annotated[bool, typer.Option("--force", help="Overwrite --out if it exists.")] = False,
) -> None:
    """Animate a downloaded run from its cycle log: the arena, the robot's true path, its gripper and the target."""
    from harness.plots import animate_download_log, run_world

    with cli_errors():
        if out.suffix.lower() != ".gif":
            raise fail(f"--out {out}: the animation is a GIF (name it .gif)")
        if not out.parent.is_dir():
            raise fail(f"--out {out}: folder {out.parent} does not exist")
        if out.exists() and not force:
            raise fail(f"--out {out}: already exists (use --force to overwrite it)")
        if not log.is_file():
            raise fail(f"{log}: no such cycle log")
        the_world, note = run_world(log, world)
        animate_download_log(log, out, the_world, every=every)
        console.print(f"animation written to {out} ({note})", highlight=False, soft_wrap=True)
