"""``khepera evolve`` and ``khepera report``: thin wrappers over :mod:`evolve`.

``khepera_cli.main`` mounts them with ``app.command("evolve")(evolve_cmd.evolve_command)`` and
``app.command("report")(evolve_cmd.report_command)``. Faults are one line on stderr and exit code 1
(:func:`khepera_cli.common.cli_errors`); Ctrl-C leaves the run resumable and says how (exit code 130).
"""

from __future__ import annotations

import datetime as _dt
import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.live import Live
from rich.markup import escape
from rich.table import Table

from khepera_cli.common import cli_errors, console, err_console, fail, say_table_warnings

__all__ = ["evolve_command", "report_command"]


def _default_out(seed: int) -> Path:
    stamp = _dt.datetime.now().strftime("%Y-%m-%dT%H%M")
    base = Path("runs") / f"{stamp}-seed{seed}"
    out, k = base, 2
    while out.exists():
        out = base.with_name(f"{base.name}-{k}")
        k += 1
    return out


class _Display:
    """Per-generation progress: a live table on a terminal, one line per generation otherwise."""

    def __init__(self, replicates: int, generations: int, live: bool) -> None:
        self.rows: dict[int, Any] = {}
        self.replicates = replicates
        self.generations = generations
        self.live: Optional[Live] = Live(console=console, refresh_per_second=4, transient=False) if live else None
        self.last: Any = None

    def __enter__(self) -> "_Display":
        if self.live is not None:
            self.live.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.live is not None:
            self.live.update(self._table())
            self.live.__exit__(*exc)

    def _table(self) -> Table:
        from evolve.fitness import COMPONENTS

        rate = f"{self.last.generations_per_s:.2f} generations/s" if self.last else ""
        t = Table(title=f"evolution: {self.replicates} replicates x {self.generations} generations  {rate}")
        for col in ("rep", "gen", "best", "mean") + COMPONENTS + ("out",):
            t.add_column(col, justify="right")
        for r in sorted(self.rows):
            rep = self.rows[r]
            t.add_row(
                f"{r:02d}",
                f"{rep.generation + 1}/{rep.generations}",
                f"{rep.best:.2f}",
                f"{rep.mean:.2f}",
                *(f"{rep.contributions[c]:.2f}" for c in COMPONENTS),
                str(rep.events["release_outside"]),
            )
        return t

    def __call__(self, rep: Any) -> None:
        self.rows[rep.replicate] = rep
        self.last = rep
        if self.live is not None:
            self.live.update(self._table())
            return
        parts = " ".join(
            f"{k} {v:.2f}" for k, v in rep.contributions.items() if not k.startswith(("failed", "release_i", "wall"))
        )
        console.print(
            f"rep{rep.replicate:02d} gen {rep.generation + 1}/{rep.generations}: best {rep.best:.3f} "
            f"mean {rep.mean:.3f} ({parts}; released outside {rep.events['release_outside']}) "
            f"{rep.generations_per_s:.2f} gen/s",
            highlight=False,
            soft_wrap=True,
        )


def evolve_command(
    experiment: Annotated[
        Optional[Path],
        typer.Option(
            "--experiment",
            "-e",
            help="An experiment file (TOML, docs/evolution.md) or a packaged experiment by name; default: the "
            "paper's (evolve/experiments/paper.toml). The options below override its fields.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Optional[Path], typer.Option("--out", "-o", help="Run folder (default: a new runs/DATE-seedS).")
    ] = None,
    tables: Annotated[
        Optional[Path],
        typer.Option(
            "--tables",
            help="Table folder: wall.csv, target.csv, motor.csv or Evorobot .sam files. Default: "
            "./tables/ when complete, else the embedded default tables.",
        ),
    ] = None,
    world: Annotated[
        Optional[Path],
        typer.Option("--world", help="World: a file, or a packaged world (paper, evorobot); default paper."),
    ] = None,
    gripper: Annotated[
        Optional[Path],
        typer.Option(
            "--gripper",
            help="A gripper table (khepera calibrate gripper): the world's grasp window and pick-up and "
            "release durations come from it.",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[
        Optional[int],
        typer.Option("--seed", "-s", help="Run seed (default: 0); replicate r uses SeedSequence(seed).spawn."),
    ] = None,
    replicates: Annotated[
        Optional[int], typer.Option("--replicates", "-r", help="Independent replicates (default: 10).")
    ] = None,
    generations: Annotated[
        Optional[int], typer.Option("--generations", "-g", help="Generations (default: 300).")
    ] = None,
    parents: Annotated[
        Optional[int], typer.Option("--parents", help="Best individuals that reproduce (default: 20).")
    ] = None,
    offspring: Annotated[Optional[int], typer.Option("--offspring", help="Copies per parent (default: 5).")] = None,
    epochs: Annotated[Optional[int], typer.Option("--epochs", help="Epochs per life (default: 5).")] = None,
    steps: Annotated[Optional[int], typer.Option("--steps", help="Steps per epoch (default: 500).")] = None,
    mutation_rate: Annotated[
        Optional[float], typer.Option("--mutation-rate", help="Per-bit flip probability (default: 0.02).")
    ] = None,
    elitism: Annotated[
        Optional[bool],
        typer.Option("--elitism/--no-elitism", help="Keep one unmutated copy of each parent (default: off)."),
    ] = None,
    weight_range: Annotated[
        Optional[float], typer.Option("--weight-range", help="Genes map onto [-r, r] (default: 5).")
    ] = None,
    seed_mode: Annotated[
        Optional[str],
        typer.Option(
            "--seed-mode",
            help="shared: one evaluation seed per generation for all; individual: one each (default: shared).",
        ),
    ] = None,
    fit_near: Annotated[
        Optional[float], typer.Option("--fit-near", help="Weight: closeness to the target (default: 1).")
    ] = None,
    fit_front: Annotated[
        Optional[float],
        typer.Option("--fit-front", help="Weight: target in front, within the gripper's reach (default: 5)."),
    ] = None,
    fit_pickup: Annotated[
        Optional[float], typer.Option("--fit-pickup", help="Weight: per successful pick-up (default: 5).")
    ] = None,
    fit_holding: Annotated[
        Optional[float], typer.Option("--fit-holding", help="Weight: share of steps holding (default: 2).")
    ] = None,
    fit_release: Annotated[
        Optional[float], typer.Option("--fit-release", help="Weight: per object released outside (default: 20).")
    ] = None,
    fit_failed_pickup: Annotated[
        Optional[float], typer.Option("--fit-failed-pickup", help="Penalty per failed pick-up (default: 0).")
    ] = None,
    fit_release_inside: Annotated[
        Optional[float], typer.Option("--fit-release-inside", help="Penalty per release inside (default: 0).")
    ] = None,
    fit_wall_grasp: Annotated[
        Optional[float], typer.Option("--fit-wall-grasp", help="Penalty per wall grasp (default: 0).")
    ] = None,
    reevaluate: Annotated[
        Optional[int],
        typer.Option(
            "--reevaluate",
            help="Beyond the paper: re-evaluate the best K of each generation on fresh lives and keep the best of "
            "them as best.json (default: 0, off).",
        ),
    ] = None,
    reevaluate_lives: Annotated[
        Optional[int], typer.Option("--reevaluate-lives", help="Lives of the re-evaluation (default: 4).")
    ] = None,
    workers: Annotated[
        Optional[int], typer.Option("--workers", "-w", help="Local worker processes (default: min(cores, replicates)).")
    ] = None,
    executor: Annotated[Optional[str], typer.Option("--executor", help="local or dask (default: local).")] = None,
    scheduler: Annotated[
        Optional[str], typer.Option("--scheduler", help="Dask scheduler address, tcp://HOST:PORT.")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out from its checkpoints.")] = False,
) -> None:
    """Evolve a controller in the simulator (the paper's experiment, or --experiment FILE): replicates x
    generations, checkpointed every generation."""
    from evolve import Run, make_evaluator
    from evolve.evaluator import check_executor, cores
    from evolve.experiment import load_experiment, paper_experiment_path

    options = {
        "tables": tables,
        "world": world,
        "gripper": gripper,
        "seed": seed,
        "replicates": replicates,
        "generations": generations,
        "parents": parents,
        "offspring": offspring,
        "epochs": epochs,
        "steps": steps,
        "mutation_rate": mutation_rate,
        "elitism": elitism,
        "weight_range": weight_range,
        "seed_mode": seed_mode,
        "reevaluate": reevaluate,
        "reevaluate_lives": reevaluate_lives,
        "fit_near": fit_near,
        "fit_front": fit_front,
        "fit_pickup": fit_pickup,
        "fit_holding": fit_holding,
        "fit_release": fit_release,
        "fit_failed_pickup": fit_failed_pickup,
        "fit_release_inside": fit_release_inside,
        "fit_wall_grasp": fit_wall_grasp,
    }
    with cli_errors():
        if resume:
            if out is None:
                raise fail("--resume needs --out RUN_DIR (the run to continue)")
            check_executor(executor or "local", 1 if workers is None else workers, scheduler)
            run = Run.open(out, tables=tables)
            if experiment is not None:
                _check_resume_experiment(run, load_experiment(experiment).with_options(options), experiment)
            else:
                given = {k: v for k, v in options.items() if v is not None and k != "tables"}
                _check_resume(run, given)
            err_console.print(
                f"[dim]resuming {out}: generations done per replicate {run.replicates_state()}[/dim]", highlight=False
            )
            _say_mock_tables(run.spec.tables)
        else:
            exp = load_experiment(experiment if experiment is not None else paper_experiment_path())
            exp = exp.with_options(
                {**options, "out": out, "workers": workers, "executor": executor, "scheduler": scheduler}
            )
            executor = exp.execution.get("executor", "local")
            workers = exp.execution.get("workers")
            scheduler = exp.execution.get("scheduler")
            check_executor(executor, 1 if workers is None else workers, scheduler)
            source = exp.resolve_tables()
            err_console.print(f"[dim]tables: {escape(source.description)}[/dim]", highlight=False, soft_wrap=True)
            _say_mock_tables(source)
            if experiment is not None:
                err_console.print(
                    f"[dim]experiment {escape(str(exp.source))}: {escape(exp.label)}[/dim]",
                    highlight=False,
                    soft_wrap=True,
                )
            spec = exp.run_spec(
                tables=source,
                world=exp.resolve_world(),
                date=_dt.datetime.now().astimezone().isoformat(timespec="seconds"),
                command=" ".join(["khepera"] + [shlex.quote(a) for a in sys.argv[1:]]),
            )
            out = Path(exp.execution["out"]) if "out" in exp.execution else _default_out(spec.seed)
            run = Run.create(out, spec)
        spec = run.spec
        n_workers = workers if workers is not None else min(cores(), spec.replicates)
        if executor in (None, "local"):
            n_workers = max(1, min(n_workers, spec.replicates))
        t0 = time.monotonic()
        evaluator = make_evaluator(
            spec.tables.tables,
            spec.world.json,
            spec.ga.epochs,
            spec.ga.steps,
            executor=executor or "local",
            workers=n_workers,
            scheduler=scheduler,
            architecture=spec.architecture,
        )
        err_console.print(f"[dim]run {out}: evaluating {evaluator.describe()}[/dim]", highlight=False, soft_wrap=True)
        try:
            with evaluator, _Display(spec.replicates, spec.ga.generations, console.is_terminal) as display:
                best = run.execute(evaluator, progress=display)
        except KeyboardInterrupt:
            raise fail(
                f"interrupted; the checkpoints are kept: continue with khepera evolve --resume --out {out}", 130
            ) from None
        dt = time.monotonic() - t0
        table = Table(title=f"best of the last generation ({dt:.1f} s)")
        for col in ("replicate", "fitness", "released outside", "genome"):
            table.add_column(col)
        for g in best:
            p = g.provenance
            table.add_row(
                f"rep{p['replicate']:02d}",
                f"{p['fitness']:.3f}",
                str(p["events"]["release_outside"]),
                str(run.replicate_dir(p["replicate"]) / "best.json"),
            )
        console.print(table)
        console.print(f"report: khepera report {out} --out {out}/report", highlight=False, soft_wrap=True)


def _say_mock_tables(source: Any) -> None:
    """One line, beside the tables line, when the tables were measured on a mock robot (their provenance)."""
    from calibration.origin import tables_mock_origin

    say_table_warnings(source.tables)
    mock = tables_mock_origin(source.tables)
    if mock is not None:
        err_console.print(
            f"[yellow]note:[/yellow] {escape(mock)}; the controller is evolved for the mock's sensors "
            "and motors (calibrate your robot: khepera calibrate ir|motors --port PORT)",
            highlight=False,
            soft_wrap=True,
        )


def _check_resume_experiment(run: Any, given: Any, path: Path) -> None:
    """Refuse ``--resume --experiment FILE`` when FILE (with the options) is not the run's experiment: one line
    naming the first field that differs."""
    from evolve.experiment import Experiment

    current = Experiment.of_spec(run.spec)
    want, have = _flat(given.results_dict()), _flat(current.results_dict())
    for key in sorted(set(want) | set(have)):
        if want.get(key) != have.get(key):
            raise fail(
                f"{path}: {key} is {_show(want.get(key))}, the run's is {_show(have.get(key))} "
                f"({run.directory / 'run.json'}); a resumed run keeps its experiment"
            )
    tables = given.resolve_tables()
    if tables.sha256 != run.spec.tables.sha256:
        raise fail(f"{path}: tables {given.tables!r} are not the tables the run was evolved on (sha256 differs)")
    if given.resolve_world().json != run.spec.world.json:
        raise fail(f"{path}: world {given.world!r} (gripper {given.gripper!r}) is not the run's world")


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _show(value: Any) -> str:
    return "missing" if value is None else str(value)


def _check_resume(run: Any, given: dict[str, Any]) -> None:
    spec = run.spec
    current = {
        **spec.ga.to_dict(),
        **{f"fit_{k}": v for k, v in spec.fitness.to_dict().items()},
        "seed": spec.seed,
        "replicates": spec.replicates,
    }
    for key, value in given.items():
        if key in ("world", "gripper"):
            raise fail(f"--{key} cannot change on --resume (the run keeps its world)")
        if current.get(key) != value:
            flag = "--" + key.replace("_", "-")
            raise fail(
                f"{flag} {value} differs from the run's {current.get(key)} (run.json); a resumed run keeps its settings"
            )


def report_command(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(
            help="One run folder (made by khepera evolve), or several to compare on one plot and one table.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Optional[Path],
        typer.Option("--out", "-o", help="Report folder (default: RUN_DIR/report; several runs need --out)."),
    ] = None,
    tables: Annotated[
        Optional[Path], typer.Option("--tables", help="The run's tables, if their folder moved (checked by sha256).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Simulator seed of the test.")] = 0,
    trials: Annotated[int, typer.Option("--trials", help="Lives per individual (figures are per life).")] = 1,
    epochs: Annotated[int, typer.Option("--epochs", help="Epochs per life.")] = 5,
    steps: Annotated[int, typer.Option("--steps", help="Steps per epoch.")] = 500,
) -> None:
    """Curves (PNG) and the paper's test of each replicate's best individual (Markdown + table); with several
    runs, one plot and one table of them all, labelled by their optimizer and network."""
    from evolve.report import METRICS, PAPER, compare_runs, write_report

    def cell(v: float, pct: bool) -> str:
        return "n/a" if v != v else (f"{v:.1f} %" if pct else f"{v:.1f}")

    with cli_errors():
        if len(run_dirs) > 1:
            if out is None:
                raise fail("several runs need --out DIR (where the comparison is written)")
            cmp = compare_runs(run_dirs, out, tables=tables, seed=seed, epochs=epochs, steps=steps, trials=trials)
            t = Table(title=f"best individual of the last generation, {trials} x {epochs} x {steps} steps")
            t.add_column("run")
            t.add_column("fresh-test fitness", justify="right")
            for _, label in METRICS[:3]:
                t.add_column(label, justify="right")
            for rs in cmp.runs:
                mean, lo, hi = rs.test_fitness
                t.add_row(
                    escape(rs.label),
                    f"{mean:.3f} ({lo:.3f}-{hi:.3f})",
                    *(cell(rs.summary[k][0], k.endswith("pct")) for k, _ in METRICS[:3]),
                )
            console.print(t)
            console.print(f"wrote {cmp.markdown} and {', '.join(p.name for p in cmp.figures)}", highlight=False)
            return
        run_dir = run_dirs[0]
        out = out if out is not None else run_dir / "report"
        rep = write_report(run_dir, out, tables=tables, seed=seed, epochs=epochs, steps=steps, trials=trials)
        t = Table(title=f"best individual of the last generation, {trials} x {epochs} x {steps} steps")
        t.add_column("replicate")
        for label in ("released outside", "failed grasps", "released inside", "wall grasps", "wall contacts"):
            t.add_column(label, justify="right")

        for test in rep.tests:
            t.add_row(f"rep{test.replicate:02d}", *(cell(test.metric(k), k.endswith("pct")) for k, _ in METRICS))
        t.add_row("mean", *(cell(rep.summary[k][0], k.endswith("pct")) for k, _ in METRICS), style="bold")
        t.add_row(
            "range", *(f"{cell(rep.summary[k][1], False)} - {cell(rep.summary[k][2], False)}" for k, _ in METRICS)
        )
        t.add_row(
            "paper", *("-" if PAPER[k] is None else cell(PAPER[k], k.endswith("pct")) for k, _ in METRICS), style="dim"
        )
        console.print(t)
        if rep.unfinished:
            err_console.print(
                "[yellow]unfinished replicates: "
                + ", ".join(f"rep{r:02d}" for r in rep.unfinished)
                + " (their latest generation's best was tested)[/yellow]",
                highlight=False,
            )
        console.print(f"wrote {rep.markdown} and {', '.join(p.name for p in rep.figures)}", highlight=False)
