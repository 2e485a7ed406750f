"""``khepera replicate``: the paper's replication as one command (docs/replication.md).

Thin: options are parsed here and the work is :mod:`replication` (``prepare_replication``,
``replicate`` per table set, ``replicate_report``). What lives here is what belongs to the command line:
the progress display, and the robot - a ``khepera mock serve`` child process on a pty for each replicate's
run (:class:`khepera_cli.mockproc.MockProcess`, in its own session so that a Ctrl-C reaches this command,
which stops the motors, and not the robot first), connected by the commands' one robot factory
(:class:`khepera_cli.common.Connection`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any, Iterator, Optional

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Column, Table

from khepera_cli.common import Connection, cli_errors, console, err_console, fail, say_table_warnings

__all__ = ["replicate_command", "DEFAULT_WORLDS"]

DEFAULT_WORLDS = "evorobot,paper"
"""``--world``'s default: :data:`replication.settings.DEFAULT_WORLDS` (written out: the command line does not import
the replication before it runs)."""


@contextlib.contextmanager
def serve_mock(seed: int, time_scale: float) -> Iterator[Any]:
    """A mock robot served on a pty by a ``khepera mock serve`` child process, connected as ``khepera download
    --port PTY --time-scale X`` connects (:class:`khepera_cli.common.Connection`, default link settings); yields
    the robot, then closes it (``D,0,0``) and stops the server."""
    from khepera_cli.mockproc import MockProcess

    with MockProcess(["--seed", str(seed), "--time-scale", repr(float(time_scale))], new_session=True) as server:
        with Connection(port=server.port, time_scale=time_scale).open(require_gripper=True) as robot:
            yield robot


class _Display:
    """Progress per stage: rich progress bars on a terminal, a line per stage otherwise."""

    def __init__(self, live: bool) -> None:
        self.progress: Optional[Progress] = (
            Progress(
                TextColumn("{task.description}", table_column=Column(min_width=21, no_wrap=True)),
                BarColumn(bar_width=20),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("{task.fields[detail]}", table_column=Column(no_wrap=True, overflow="ellipsis", ratio=1)),
                console=console,
                transient=False,
                expand=True,
            )
            if live
            else None
        )
        self.tasks: dict[tuple[str, str], Any] = {}
        self.totals: dict[tuple[str, str], int] = {}

    def __enter__(self) -> "_Display":
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.progress is not None:
            self.progress.stop()

    def stage_started(self, label: str, stage: str, total: int) -> None:
        self.totals[(label, stage)] = total
        if self.progress is not None:
            self.tasks[(label, stage)] = self.progress.add_task(f"{label}: {stage}", total=total, detail="")
        else:
            console.print(f"{label}: {stage} ...", highlight=False, markup=False)

    def stage_advanced(self, label: str, stage: str, done: int, detail: str = "") -> None:
        task = self.tasks.get((label, stage))
        if self.progress is not None and task is not None:
            self.progress.update(task, completed=done, detail=escape(detail))

    def stage_done(self, label: str, stage: str, seconds: float, detail: str = "") -> None:
        task = self.tasks.get((label, stage))
        text = f"done in {seconds:.1f} s" + (f"; {detail}" if detail else "")
        if self.progress is not None and task is not None:
            self.progress.update(task, completed=self.totals[(label, stage)], detail=escape(text))
        else:
            console.print(f"{label}: {stage} {text}", highlight=False, markup=False, soft_wrap=True)

    def warn(self, message: str) -> None:
        out = self.progress.console if self.progress is not None else err_console
        out.print(f"[yellow]warning:[/yellow] {escape(message)}", highlight=False, soft_wrap=True)


def _default_out() -> Path:
    base = Path(f"replication-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}")
    out, k = base, 2
    while out.exists():
        out = base.with_name(f"{base.name}-{k}")
        k += 1
    return out


def replicate_command(
    out: Annotated[
        Optional[Path], typer.Option("--out", "-o", help="Output folder (default: replication-<date>).")
    ] = None,
    tables: Annotated[
        Optional[Path],
        typer.Option(
            "--tables",
            help="The mock table set: a folder of wall.csv, target.csv, motor.csv calibrated from the mock "
            "robot. Default: the embedded default tables (measured from the mock by `make tables`).",
        ),
    ] = None,
    real_samples: Annotated[
        Optional[Path],
        typer.Option(
            "--real-samples",
            help="Folder of the real Evorobot sweeps wall.sam and small.sam for the real table set. "
            "Default: $KHEPERA_SAMPLES_DIR, else ../shared/data/evorobot-samples/salsa-farsa2/ "
            "beside the checkout (left out, saying why, when absent).",
        ),
    ] = None,
    no_real: Annotated[bool, typer.Option("--no-real", help="Leave the real table set out.")] = False,
    replicates: Annotated[int, typer.Option("--replicates", "-r", help="Evolution replicates (the paper: 10).")] = 10,
    generations: Annotated[int, typer.Option("--generations", "-g", help="Generations (the paper: 300).")] = 300,
    seed: Annotated[
        int, typer.Option("--seed", "-s", help="Seed of everything: evolution, tests, placement, mock.")
    ] = 0,
    workers: Annotated[
        Optional[int],
        typer.Option("--workers", "-w", help="Evolution worker processes (default: min(cores, replicates))."),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Lives per individual in the simulation test.")] = 4,
    time_scale: Annotated[
        float,
        typer.Option(
            "--time-scale", help="Robot seconds per real second of the mock robot and the host's 100 ms loop."
        ),
    ] = 5.0,
    epochs: Annotated[int, typer.Option("--epochs", help="Epochs of a test life, in simulation and on the robot.")] = 5,
    steps: Annotated[int, typer.Option("--steps", help="Steps of 100 ms per test epoch.")] = 500,
    world: Annotated[
        str,
        typer.Option(
            "--world",
            help="The worlds to evolve and test in, comma-separated, the replication's default first: evorobot "
            "(Evorobot*'s placement: the target's centre 120 mm from the walls), paper (20 mm), or world files. "
            "Each is a replication of its own; the report puts them side by side.",
        ),
    ] = DEFAULT_WORLDS,
    robot_lives: Annotated[
        int,
        typer.Option(
            "--lives", help="Lives per individual on the robot (life k starts where the simulator's seed S + k does)."
        ),
    ] = 4,
    pty_lives: Annotated[
        int,
        typer.Option(
            "--pty-lives",
            help="How many of them (the first) run over a pty in scaled real time; the others on the in-process "
            "mock's virtual clock.",
        ),
    ] = 1,
    robots_at_once: Annotated[
        int,
        typer.Option("--robots-at-once", help="Mock robots served on ptys at once (a thread of this command each)."),
    ] = 5,
    experiment: Annotated[
        str,
        typer.Option(
            "--experiment",
            help="The experiment whose GA and fitness are evolved (packaged name or TOML file; its world and "
            "generations are replaced by --world and --generations): transfer (the paper's with two penalties and "
            "the best re-evaluated on fresh lives, beyond the paper) or paper (the paper's own).",
        ),
    ] = "transfer",
    force: Annotated[bool, typer.Option("--force", help="Replace a replication already in --out.")] = False,
) -> None:
    """The paper's replication: evolve, test the best in simulation and on the mock robot, write report.md."""
    from replication import STAGES, ReplicationSettings, machine_info, prepare_replication, replicate_report
    from replication import replicate as replicate_set
    from replication.markdown import stage_total

    with cli_errors():
        settings = ReplicationSettings(
            replicates=replicates,
            generations=generations,
            seed=seed,
            workers=workers,
            trials=trials,
            time_scale=time_scale,
            epochs=epochs,
            steps=steps,
            worlds=tuple(w.strip() for w in world.split(",") if w.strip()),
            robot_lives=robot_lives,
            pty_lives=pty_lives,
            robots_at_once=robots_at_once,
            experiment=experiment,
        )
        out = out if out is not None else _default_out()
        command = " ".join(["khepera"] + [shlex.quote(a) for a in sys.argv[1:]])
        started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
        t0 = time.monotonic()
        load_start = machine_info()["load_average"]
        prep = prepare_replication(out, tables=tables, real_samples=real_samples, no_real=no_real, force=force)
        for ts in prep.table_sets:
            say_table_warnings(ts.source.tables)
        for notice in prep.notices:
            err_console.print(f"[yellow]notice:[/yellow] {escape(notice)}", highlight=False, soft_wrap=True)
        console.print(
            f"replication into {out}/: table sets {', '.join(ts.label for ts in prep.table_sets)}; "
            f"worlds {', '.join(settings.worlds)}; experiment {experiment}; "
            f"{replicates} replicates x {generations} generations, seed {seed}; "
            f"tests {trials} x {epochs} x {steps} steps in simulation, {robot_lives} x {epochs} x {steps} on the "
            f"mock robot ({pty_lives} over a pty at {time_scale:g}x, the others on its virtual clock)",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
        results = []
        try:
            with _Display(console.is_terminal) as display:
                for w in settings.worlds:
                    for ts in prep.table_sets:
                        results.append(
                            replicate_set(
                                out, ts, settings, serve_mock, world=w, observer=display, command=command, date=started
                            )
                        )
        except KeyboardInterrupt:
            raise fail(
                f"interrupted: motors stopped, gripper open, arm up; what was written so far is kept in {out}/", 130
            ) from None
        report = replicate_report(
            out,
            results,
            command=command,
            started=started,
            notices=prep.notices,
            total_s=time.monotonic() - t0,
            machine={**machine_info(), "load_average_start": load_start},
        )
        stages = Table(title="time per stage (s)")
        for col in ("table set / world", *STAGES, "total"):
            stages.add_column(col, justify="right")
        for r in results:
            stages.add_row(
                r.name,
                *(f"{r.timings[st]:.1f}" if st in r.timings else "-" for st in STAGES),
                f"{stage_total(r):.1f}",
            )
        console.print(stages)
        t = Table(title="replication: means over the replicates, objects per life (robot: mock ground truth)")
        for col in (
            "table set / world",
            "in evolution",
            "sim (fresh)",
            "robot",
            "transfer: objects",
            "transfer: fitness",
            "floor",
            "pty overruns",
        ):
            t.add_column(col, justify="right")

        def f(v: Any, digits: int = 2) -> str:
            return "n/a" if v is None or v != v else f"{v:.{digits}f}"

        for r in results:
            ss, rs = r.sim_summary, r.robot_summary()
            o = r.transfer.get("overall") or {}
            fl = o.get("floor") or {}
            pt = r.pty_timing()
            t.add_row(
                r.name,
                f(r.evolution_mean()),
                f(ss["released_outside"][0]),
                f(rs["released_outside"][0]),
                f(o.get("objects_ratio")),
                f(o.get("fitness_ratio")),
                f"{f(fl.get('objects'))} ({fl.get('individual', '-')})",
                f"{pt['overruns']}/{pt['cycles']}",
            )
        console.print(t)
        console.print(f"report: {report} ({time.monotonic() - t0:.0f} s)", highlight=False, markup=False)
