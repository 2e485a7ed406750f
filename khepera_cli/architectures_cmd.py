"""``khepera architectures``: the paper's comparison of networks and sensors (``make architectures``), a thin
wrapper over :mod:`evolve.architectures`: evolve each variant, then write one report."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.table import Table

from khepera_cli.common import cli_errors, console, err_console, fail

__all__ = ["architectures_command"]


def architectures_command(
    runs: Annotated[
        Path, typer.Option("--runs", help="Where the variants' runs go (one folder each, resumed if there).")
    ] = Path("out/architectures"),
    out: Annotated[Path, typer.Option("--out", "-o", help="Report folder.")] = Path("docs/architectures"),
    variant: Annotated[
        Optional[list[str]],
        typer.Option(
            "--variant",
            help="A variant (evolve/experiments/architectures/NAME.toml), repeatable; default: all, the "
            "perceptron first. The first is the baseline.",
            show_default=False,
        ),
    ] = None,
    replicates: Annotated[
        Optional[int],
        typer.Option("--replicates", "-r", help="Replicates per variant (default: the files', the paper's 10)."),
    ] = None,
    generations: Annotated[
        Optional[int], typer.Option("--generations", "-g", help="Generations (default: the files', 300).")
    ] = None,
    steps: Annotated[
        Optional[int], typer.Option("--steps", help="Steps per epoch, in evolution and test (default: 500).")
    ] = None,
    epochs: Annotated[
        Optional[int], typer.Option("--epochs", help="Epochs per life, in evolution and test (default: 5).")
    ] = None,
    workers: Annotated[
        Optional[int], typer.Option("--workers", "-w", help="Local worker processes (default: the cores).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Simulator seed of the fresh test's first life.")] = 0,
    trials: Annotated[int, typer.Option("--trials", help="Fresh-test lives per individual.")] = 4,
    level: Annotated[
        float, typer.Option("--level", help="The fitness level, as a fraction of the perceptron's best fitness.")
    ] = 0.5,
    report_only: Annotated[
        bool, typer.Option("--report-only", help="Do not evolve: report the runs in --runs as they are.")
    ] = False,
) -> None:
    """Evolve the paper's perceptron and the more complex controllers (hidden, Elman, more sensors) with the same
    GA, fitness and seed, then write one report beside the paper's claim (curves, fresh test, verdicts)."""
    from evolve.architectures import VARIANTS, evolve_variants, write_architecture_report
    from evolve.evaluator import cores

    command = " ".join(["khepera"] + [shlex.quote(a) for a in sys.argv[1:]])
    names = list(variant) if variant else list(VARIANTS)
    with cli_errors():
        if len(names) < 2:
            raise fail("--variant: name the baseline and at least one other variant")
        if report_only:
            missing = [n for n in names if not (runs / n / "run.json").exists()]
            if missing:
                raise fail(f"--report-only: no run of {', '.join(missing)} in {runs}")
            folders = [runs / n for n in names]
        else:

            def progress(name: str, rep: Any) -> None:
                g = rep.generation + 1
                if g % 25 == 0 or g == rep.generations:
                    err_console.print(
                        f"{name} rep{rep.replicate:02d} gen {g}/{rep.generations}: best {rep.best:.2f} "
                        f"mean {rep.mean:.2f}",
                        highlight=False,
                    )

            folders = evolve_variants(
                runs,
                names=names,
                replicates=replicates,
                generations=generations,
                epochs=epochs,
                steps=steps,
                workers=workers if workers is not None else cores(),
                command=command,
                progress=progress,
            )
        rep = write_architecture_report(
            folders,
            out,
            names=names,
            seed=seed,
            trials=trials,
            epochs=epochs if epochs is not None else 5,
            steps=steps if steps is not None else 500,
            level_fraction=level,
            command=command,
        )
        t = Table(title=f"fresh test, {trials} lives each; level {rep.level:.2f}")
        for col in ("variant", "network", "objects out", "fresh-test fitness", "reach level", "verdict"):
            t.add_column(col)
        agreement = {n: a for n, a, _ in rep.verdicts}
        for f in rep.figures:
            median = f.median_level_generation
            t.add_row(
                f.name,
                f.architecture,
                f"{f.released_outside:.2f}",
                f"{f.test_fitness:.2f}",
                f"{f.reached}/{len(f.level_generations)} " + ("never" if median is None else f"gen {median:.0f}"),
                agreement.get(f.name, "baseline"),
            )
        console.print(t)
        if rep.preliminary:
            err_console.print("[yellow]preliminary: fewer replicates or generations than the paper's[/yellow]")
        console.print(f"wrote {rep.markdown}, {rep.data.name} and the curves", highlight=False)
