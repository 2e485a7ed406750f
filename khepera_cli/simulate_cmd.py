"""``khepera simulate GENOME``: run a perceptron controller in the table simulator, print its events.

Thin: loads the tables, the world and the genome, runs :meth:`simulator.Simulator.run` (one robot, step
by step, the same run as the fused ``evaluate``), renders the event table with rich and, with ``--plot``,
draws the trajectory (:func:`simulator.plot.plot_trace`). Every fault is one line on stderr, exit code 1.

A genome file is read by :func:`evolve.genome.load_genome`, the reader ``khepera download`` uses too: a file
one command refuses, the other refuses as well (a bare ``{"weights": [...]}`` file included, with a line
saying how to make a genome of it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table as RichTable

from khepera_cli.common import cli_errors, console, err_console, fail, say_table_warnings

__all__ = ["simulate_command", "weights_from_argument", "real_samples_dir"]

GenomeArg = Annotated[
    str,
    typer.Argument(
        help="'random' (uniform in [-5, 5] from --seed), 'fixed' (simulator.FIXED_WEIGHTS), or a genome.json "
        "(made by khepera evolve, or by evolve.Genome(...).save; checked as khepera download checks it).",
        show_default=False,
    ),
]
TablesOption = Annotated[
    Optional[Path],
    typer.Option(
        "--tables",
        help="Folder of wall.csv/target.csv/motor.csv tables, or of Evorobot .sam files "
        "(wall.sam, target.sam or small.sam, motor.sam). Default: the embedded default tables.",
        show_default=False,
    ),
]
WorldOption = Annotated[
    Optional[Path],
    typer.Option(
        "--world",
        help="World file (JSON, docs/simulator.md), or a packaged world: paper (the default) or evorobot.",
        show_default=False,
    ),
]
PlotOption = Annotated[
    Optional[Path],
    typer.Option(
        "--plot", help="Draw the trajectory with pick-ups and releases marked into this PNG.", show_default=False
    ),
]


def real_samples_dir() -> Optional[Path]:
    """The folder of the real Evorobot sweeps (:func:`calibration.sam.default_samples_dir`) if it holds the
    .sam tables the simulator needs (wall.sam and motor.sam), else None."""
    from calibration.sam import default_samples_dir

    folder = default_samples_dir()
    if (folder / "wall.sam").is_file() and (folder / "motor.sam").is_file():
        return folder
    return None


def _load_tables(tables: Optional[Path]):
    from calibration.errors import TableError
    from simulator import load_sam_tables, load_tables

    if tables is not None:
        return load_tables(tables)
    try:
        return load_tables(None)
    except TableError as exc:
        fallback = real_samples_dir()
        if fallback is None:
            raise fail(
                f"no embedded default tables yet ({exc}); pass --tables DIR (a folder of wall/target/motor "
                ".csv tables or of Evorobot .sam files)"
            ) from None
        err_console.print(
            f"[dim]embedded default tables not generated yet; using the real Evorobot .sam tables in {fallback}[/dim]",
            highlight=False,
            soft_wrap=True,
        )
        return load_sam_tables(fallback)


def weights_from_argument(genome: str, seed: int) -> tuple[np.ndarray, Any, str]:
    """The weights named by the GENOME argument ('random', 'fixed': the paper's perceptron; or a genome file of
    any network, read and checked by :func:`evolve.genome.load_genome`, as ``khepera download`` reads it), their
    :class:`simulator.network.Architecture` and a one-line description of them."""
    from evolve.genome import load_genome, require_paper_network
    from simulator import FIXED_WEIGHTS, SimulatorError, random_weights
    from simulator.network import PAPER

    if genome == "random":
        return random_weights(1, seed)[0], PAPER, f"random weights, uniform in [-5, 5], seed {seed}"
    if genome == "fixed":
        return np.array(FIXED_WEIGHTS), PAPER, "the fixed genome simulator.FIXED_WEIGHTS"
    path = Path(genome)
    if not path.is_file():
        raise SimulatorError(f"{genome}: not 'random', 'fixed' or an existing genome file")
    loaded = load_genome(path)
    require_paper_network(loaded, str(path), "khepera simulate")
    arch = loaded.architecture
    described = f"weights from {path}" + ("" if arch == PAPER else f" ({arch.describe()})")
    return np.asarray(loaded.weights, dtype=float), arch, described


def simulate_command(
    genome: GenomeArg,
    tables: TablesOption = None,
    world: WorldOption = None,
    gripper: Annotated[
        Optional[Path],
        typer.Option(
            "--gripper",
            help="A gripper table (khepera calibrate gripper): the world's grasp window and pick-up and "
            "release durations come from it.",
            show_default=False,
        ),
    ] = None,
    epochs: Annotated[int, typer.Option("--epochs", min=1, help="Epochs (the paper: 5).")] = 5,
    steps: Annotated[
        int, typer.Option("--steps", min=1, help="Control steps of 100 ms per epoch (the paper: 500).")
    ] = 500,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the run (starting positions and noise).")] = 0,
    plot: PlotOption = None,
    animate: Annotated[
        Optional[Path],
        typer.Option(
            "--animate",
            help="Write the run as an animated GIF: the robot, its gripper (green while holding), the target and the "
            "path, a frame every 10 steps.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run a controller (any network a genome file names) in the simulator: event counts per epoch, optionally the
    trajectory."""
    with cli_errors():
        from calibration.origin import tables_mock_origin
        from simulator import EVENT_KINDS, Simulator, World, load_world

        weights, architecture, described = weights_from_argument(genome, seed)
        sim_tables = _load_tables(tables)
        the_world = load_world(world) if world is not None else World.paper()
        if gripper is not None:
            the_world = the_world.with_gripper_table(gripper)
        console.print(f"tables: {sim_tables.source or 'given tables'}", highlight=False, soft_wrap=True)
        mock = tables_mock_origin(sim_tables)
        if mock is not None:
            console.print(f"[yellow]note:[/yellow] {escape(mock)}", highlight=False, soft_wrap=True)
        say_table_warnings(sim_tables)
        console.print(
            f"world: {the_world.name} ({world or 'simulator/worlds/paper.json'}"
            f"{f', gripper measured in {gripper}' if gripper is not None else ''}); genome: {described}; "
            f"{epochs} epochs x {steps} steps, seed {seed}",
            highlight=False,
            soft_wrap=True,
        )
        sim = Simulator(sim_tables, the_world, n_robots=1, architecture=architecture)
        trace = sim.run(weights, epochs=epochs, steps=steps, seed=seed)
        res = trace.result
        table = RichTable(title="events per epoch")
        table.add_column("event")
        for e in range(epochs):
            table.add_column(f"{e + 1}", justify="right")
        table.add_column("total", justify="right", style="bold")
        for j, kind in enumerate(EVENT_KINDS):
            row = [str(int(v)) for v in res.events[0, :, j]]
            table.add_row(kind, *row, str(int(res.events[0, :, j].sum())))
        table.add_section()
        for name, values in res.terms.items():
            fmt = "{:.1f}" if name == "proximity_sum" else "{:.0f}"
            table.add_row(name, *[fmt.format(v) for v in values[0]], fmt.format(values[0].sum()))
        console.print(table)
        if animate is not None:
            from simulator.plot import animate_trace

            animate_trace(trace, animate, title=described)
            console.print(f"animation written to {animate}", highlight=False, soft_wrap=True)
        if plot is not None:
            from simulator.plot import plot_trace

            plot_trace(trace, plot, title=f"{described} - seed {seed}")
            console.print(f"trajectory written to {plot}", highlight=False, soft_wrap=True)
