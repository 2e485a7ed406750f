"""``khepera download`` and ``khepera compare``: run an evolved controller on the robot (docs/harness.md).

Thin: options are parsed here, the work is :mod:`harness.cycle` (loop, procedures), :mod:`harness.judge`
(scoring), :mod:`harness.placement`, :mod:`harness.cyclelog` and :mod:`harness.compare`.
The live display is here: drawn by a thread of its own, off the control loop (:class:`LiveDisplay`).
"""

from __future__ import annotations

import collections
import shlex
import statistics
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Annotated, Any, Callable, Optional

import typer
from rich.console import Group
from rich.live import Live
from rich.markup import escape
from rich.table import Table

from calibration import origin
from khepera_cli.common import (
    MOCK_TITLE,
    Connection,
    cli_errors,
    confirm_start,
    console,
    duration_text,
    err_console,
    fail,
    say_table_warnings,
    with_connection,
)
from khepera_common.checks import check_number, positive_int

__all__ = ["download_command", "compare_command", "LiveDisplay", "PlainDisplay"]

EpochsOption = Annotated[int, typer.Option("--epochs", help="Epochs (the paper: 5).")]
StepsOption = Annotated[int, typer.Option("--steps", help="100 ms control steps per epoch (the paper: 500).")]
JudgeOption = Annotated[
    str,
    typer.Option(
        "--judge",
        help="Who scores on the robot: 'sensors' (barrier and IR) or 'operator' (a key press marks a release outside).",
    ),
]
BackoffOption = Annotated[
    str,
    typer.Option(
        "--backoff",
        help="The pick-up's back-off: 'encoders' (one step at speed, then the wheels' counters say how far it got "
        "and position mode goes the rest) or 'speed' (the step alone, open loop).",
    ),
]
NoPlacementOption = Annotated[
    bool, typer.Option("--no-placement", help="Do not place the robot and target before each epoch; just go on.")
]
LogOption = Annotated[
    Optional[Path],
    typer.Option(
        "--log", help="Cycle log CSV (a JSON summary is written beside it). Default: download-<genome>-<time>.csv here."
    ),
]
SeedOption = Annotated[int, typer.Option("--seed", help="Seed of the start positions (the simulator's rule).")]
TablesOption = Annotated[
    Optional[Path],
    typer.Option(
        "--tables", help="Tables folder (CSV or .sam); default: the genome's provenance, else the default tables."
    ),
]
WorldOption = Annotated[
    Optional[Path],
    typer.Option("--world", help="World file or packaged world (paper, evorobot); default: the genome's, else paper."),
]
CompareOption = Annotated[
    bool, typer.Option("--compare-sim", help="Also run the genome in the simulator and print both event tables.")
]
ForceOption = Annotated[bool, typer.Option("--force", help="Overwrite an existing --log and its JSON summary.")]
YesOption = Annotated[
    bool,
    typer.Option(
        "--yes", "-y", help="Start a real-time run on a real robot without asking first (no question on a mock)."
    ),
]


# ------------------------------------------------------------------------------------------ displays


def _fmt_s(v: Optional[float]) -> str:
    if v is None:
        return "-"
    return f"{v * 1000:.1f} ms" if abs(v) < 0.01 else f"{v * 1000:.0f} ms"


#: The live display's longest pause between two frames (it draws less often when the loop overruns).
MAX_FRAME_INTERVAL_S = 2.0


def _totals(counts: Any) -> dict[str, int]:
    """Event counts summed over the epochs, from copies (the loop may add to them meanwhile)."""
    from harness.judge import EVENT_KINDS

    total: Counter[str] = Counter()
    for c in list(counts):
        total.update(dict(c))
    return {k: int(total[k]) for k in EVENT_KINDS}


class PlainDisplay:
    """No live table (not a terminal): a line per epoch and the warnings."""

    #: which robot the display is about (its title says so: the built-in mock robot, a mock, or the port)
    robot_label: str = ""

    def __init__(self, out: Optional[Any] = None) -> None:
        self.out = out if out is not None else console

    def epoch_started(self, epoch: int, pose: Any, placement: str) -> None:
        self.out.print(f"epoch {epoch + 1}: {placement}", highlight=False, markup=False)

    def cycle(self, record: Any, run: Any) -> None:
        pass

    def warn(self, message: str) -> None:
        (err_console if self.out is console else self.out).print(
            f"[yellow]warning:[/yellow] {escape(message)}", highlight=False
        )

    def epoch_ended(self, epoch: int, run: Any) -> None:
        e = run.per_epoch[-1]
        judged = ", ".join(f"{k} {v}" for k, v in e["judge"].items() if v)
        line = f"epoch {epoch + 1} done: {e['steps']} steps; judge: {judged or 'no events'}"
        if e.get("truth") is not None:
            truth = ", ".join(f"{k} {v}" for k, v in e["truth"].items() if v)
            line += f"; mock truth: {truth or 'no events'}"
        self.out.print(line, highlight=False, markup=False)

    def prompt(self, text: str) -> str:
        return self.out.input(text)

    def close(self) -> None:
        pass


class LiveDisplay(PlainDisplay):
    """A live rich table: epoch, step, sensors, outputs, events so far, cycle-time jitter and overruns.

    Drawn off the control loop, by a thread of its own: the loop's callback (:meth:`cycle`) only keeps the
    latest record (one assignment), and a warning from inside a cycle is queued, never printed there. The
    thread draws the latest state at most every ``interval`` real seconds, and no more often than
    ``1 / budget`` times its own drawing time (a slow terminal is drawn less often, never the loop slowed),
    and half as often each time the loop overran since the last frame (down to one every
    :data:`MAX_FRAME_INTERVAL_S`).
    While it runs, the interpreter's thread switch interval is shortened (``switch_interval``), so that the
    loop, waking up for a reply, gets the interpreter back within a fraction of a millisecond even while a
    frame is being drawn.

    Args:
        interval: real seconds between two frames (at most 4 a second by default).
        out: the console (default: stdout's).
        renderer: ``renderer(record, run)`` builds a frame (default: :meth:`_render`); injectable for tests.
        budget: the share of real time the drawing may take.
        switch_interval: seconds, the thread switch interval while the display runs (``sys.setswitchinterval``).
    """

    def __init__(
        self,
        interval: float = 0.25,
        out: Optional[Any] = None,
        renderer: Optional[Callable[[Any, Any], Any]] = None,
        budget: float = 0.05,
        switch_interval: float = 0.0002,
    ) -> None:
        super().__init__(out)
        self.interval = float(interval)
        self.renderer = renderer if renderer is not None else self._render
        self.budget = float(budget)
        self.switch_interval = float(switch_interval)
        self.frames = 0  # frames drawn (by the thread and at each epoch's end)
        self.draw_s = 0.0  # real seconds the last frame took
        self._live: Optional[Live] = None
        self._thread: Optional[threading.Thread] = None
        self._stop_drawing = threading.Event()
        self._latest: Optional[tuple[Any, Any]] = None  # (record, run): set by the loop, read by the thread
        self._drawn: Any = None
        self._warnings: collections.deque[str] = collections.deque()
        self._saved_switch: Optional[float] = None

    # -- the loop's side: cheap assignments only ---------------------------------------------------
    def cycle(self, record: Any, run: Any) -> None:
        self._latest = (record, run)

    def warn(self, message: str) -> None:
        if self._thread is not None:
            self._warnings.append(message)  # printed by the drawing thread
        else:
            super().warn(message)

    # -- the drawing thread ------------------------------------------------------------------------
    def _draw_loop(self) -> None:
        wait, interval, overruns = 0.0, self.interval, None
        while not self._stop_drawing.wait(wait):
            self._draw()
            latest = self._latest
            now = getattr(latest[1], "overruns", None) if latest is not None else None
            if overruns is not None and now is not None and now > overruns:
                interval = min(max(2 * interval, 0.25), MAX_FRAME_INTERVAL_S)  # the loop overran: draw less often
            overruns = now if now is not None else overruns
            wait = max(interval, self.draw_s / self.budget if self.budget > 0 else 0.0, 0.01)

    def _print_warnings(self) -> None:
        while self._warnings:
            message = self._warnings.popleft()
            if self._live is not None:
                self._live.console.print(f"[yellow]warning:[/yellow] {escape(message)}", highlight=False)
            else:
                super().warn(message)

    def _draw(self, force: bool = False) -> None:
        self._print_warnings()
        latest, live = self._latest, self._live
        if latest is None or live is None or (latest[0] is self._drawn and not force):
            return
        t0 = time.perf_counter()
        try:
            frame = self.renderer(*latest)
        except Exception:  # noqa: BLE001 - e.g. the run's counters changed while read: the next frame shows them
            return
        live.update(frame, refresh=True)
        self.draw_s = time.perf_counter() - t0
        self.frames += 1
        self._drawn = latest[0]

    def _start(self) -> None:
        if self._live is not None:
            return
        self._live = Live(console=self.out, auto_refresh=False, transient=False)
        self._live.start()
        self._saved_switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._saved_switch, self.switch_interval))
        self._stop_drawing.clear()
        self._thread = threading.Thread(target=self._draw_loop, name="khepera-download-display", daemon=True)
        self._thread.start()

    def _stop(self, final: bool = False) -> None:
        if self._thread is not None:
            self._stop_drawing.set()
            self._thread.join()
            self._thread = None
        if self._saved_switch is not None:
            sys.setswitchinterval(self._saved_switch)
            self._saved_switch = None
        if self._live is not None:
            if final:
                self._draw(force=True)
            self._print_warnings()
            self._live.stop()
            self._live = None

    # -- between the epochs --------------------------------------------------------------------------
    def epoch_started(self, epoch: int, pose: Any, placement: str) -> None:
        super().epoch_started(epoch, pose, placement)
        self._latest = None
        self._start()

    def epoch_ended(self, epoch: int, run: Any) -> None:
        if run.last_record is not None:
            self._latest = (run.last_record, run)
        self._stop(final=True)
        super().epoch_ended(epoch, run)

    def prompt(self, text: str) -> str:
        live = self._live
        self._stop()
        try:
            return self.out.input(text)
        finally:
            if live is not None:
                self._start()

    def close(self) -> None:
        self._stop()

    def _render(self, rec: Any, run: Any) -> Group:
        cfg = run.config
        head = Table.grid(padding=(0, 2))
        head.add_row(
            f"[bold]epoch {rec.epoch + 1}/{cfg.epochs}[/bold]",
            f"step {rec.step + 1}/{cfg.steps}",
            f"phase {rec.phase}",
            f"judge: {run.judge.name}",
            f"robot: {self.robot_label}" if self.robot_label else "",
        )
        sensors = Table(title="sensors", show_edge=False)
        for name in ("s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "barrier"):
            sensors.add_column(name, justify="right")
        ir = [str(v) for v in rec.ir] if rec.ir is not None else ["-"] * 8
        sensors.add_row(*ir, "-" if rec.barrier is None else f"{rec.barrier}{' held' if rec.holding else ''}")
        outs = Table(title="network", show_edge=False)
        for name in ("left", "right", "pick-up", "release", "speeds"):
            outs.add_column(name, justify="right")
        y = [f"{v:.2f}" for v in rec.outputs] if rec.outputs is not None else ["-"] * 4
        sp = f"{rec.speeds[0]}, {rec.speeds[1]}" if rec.speeds is not None else "-"
        outs.add_row(*y, sp)
        events = Table(title="events so far", show_edge=False)
        events.add_column("event")
        events.add_column("judge", justify="right")
        judge = _totals(run.judge_counts)
        truth = _totals(run.truth_counts) if run.truth is not None else None
        if truth is not None:
            events.add_column("mock truth", justify="right")
        for kind, n in judge.items():
            row = [kind, str(n)]
            if truth is not None:
                row.append(str(truth[kind]))
            events.add_row(*row)
        recent = run.cycle_s[-200:]
        jit = run.jitter_s[-200:]
        timing = Table.grid(padding=(0, 2))
        timing.add_row(
            f"cycle {_fmt_s(rec.cycle_s)}",
            f"median {_fmt_s(statistics.median(recent) if recent else None)}",
            f"jitter median {_fmt_s(statistics.median(jit) if jit else None)}, max {_fmt_s(max(jit) if jit else None)}",
            f"serial {_fmt_s(rec.serial_s)}",
            f"[{'red' if run.overruns else 'green'}]overruns {run.overruns}[/]",
        )
        return Group(head, sensors, outs, events, timing)


# ------------------------------------------------------------------------------------------ the commands


def _summary_tables(summary: dict[str, Any]) -> Table:
    t = Table(title=f"run: {summary['status']}")
    t.add_column("event")
    t.add_column("judge", justify="right")
    truth = summary.get("truth_events")
    if truth is not None:
        t.add_column("mock truth", justify="right")
    for kind, n in summary["judge_events"].items():
        row = [kind, str(n)]
        if truth is not None:
            row.append(str(truth[kind]))
        t.add_row(*row)
    fit = summary["fitness"]
    row = ["fitness", _fit(fit["judge"])]
    if truth is not None:
        row.append(_fit(fit["truth"]))
    t.add_row(*row)
    return t


def _fit(f: Optional[dict]) -> str:
    if not f or f.get("value") is None:
        return "-"
    return f"{f['value']:.4g}"


def _num(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def compare_table(rows: list[dict[str, Any]], with_truth: bool) -> Table:
    """The side-by-side table of ``harness.compare.compare_rows``."""
    t = Table(title="robot against simulation")
    t.add_column("")
    t.add_column("robot (judge)", justify="right")
    if with_truth:
        t.add_column("robot (mock truth)", justify="right")
    t.add_column("simulation", justify="right")
    t.add_column("robot / sim", justify="right")
    for r in rows:
        cells = [r["label"], _num(r["robot"])]
        if with_truth:
            cells.append(_num(r["truth"]))
        cells += [_num(r["sim"]), _num(r["ratio"])]
        t.add_row(*cells)
    return t


def _check_log(log_path: Path, force: bool) -> None:
    """Before the robot is opened: the log's folder exists, and no earlier run's log or summary is overwritten
    (unless ``--force``)."""
    from harness.cyclelog import summary_path_for

    if not log_path.parent.is_dir():
        raise fail(f"--log {log_path}: folder {log_path.parent} does not exist")
    if force:
        return
    for path, what in ((log_path, "log"), (summary_path_for(log_path), "summary")):
        if path.exists():
            raise fail(
                f"--log {log_path}: {path} already exists (an earlier run's {what}); use --force to "
                "overwrite it or give another --log"
            )


def _tables(g: Any, override: Optional[Path], compare_sim: bool) -> tuple[Any, str]:
    """The tables the run uses (None when the genome alone does) and a line saying which.

    The robot needs only the genome's motor states; tables are resolved for the comparison with the
    simulator, when given with --tables, and for a genome that records no motor states.
    """
    from harness.errors import HarnessError
    from harness.setup import has_motor_states, tables_for_genome

    if override is not None or compare_sim:
        return tables_for_genome(g, override)
    if has_motor_states(g):
        return None, (
            "tables: none needed (the genome carries its motor states; the start poses follow the world's rules)"
        )
    try:
        found, note = tables_for_genome(g, None)
    except HarnessError as exc:
        raise HarnessError(
            f"{g.path} records no motor states (speeds_left/speeds_right), so the robot needs the "
            f"motor table it was evolved on, which cannot be had: {exc}"
        ) from None
    return found, f"the genome records no motor states: they come from the motor table; {note}"


def _mock_tables(g: Any, sim_tables: Any) -> list[str]:
    """Lines naming the tables measured on a mock robot: those the run uses, and those the genome was evolved on
    (its provenance names them)."""
    from calibration.origin import tables_mock_origin
    from harness.setup import genome_tables_origin

    used = tables_mock_origin(sim_tables) if sim_tables is not None else None
    evolved = genome_tables_origin(g)
    lines = []
    if used:
        lines.append(f"the run uses {used}")
    if evolved:
        lines.append(f"the genome was evolved on {evolved}")
    return lines


def _placement_prompt(display: PlainDisplay) -> Callable[[str], str]:
    """The placer's 'press Enter': a closed stdin is one clear error (the run stops safely), not an EOFError."""
    from harness.errors import HarnessError

    def ask(text: str) -> str:
        try:
            return display.prompt(text)
        except EOFError:
            console.print()  # end the question's line
            raise HarnessError(
                "no answer on the terminal (stdin closed) when asked to place the robot and the "
                "target; run from a terminal, or pass --no-placement if they are in place"
            ) from None

    return ask


def _confirm_long_run(
    port: str, genome: Path, config: Any, judge: str, placement: str, world: Optional[Path], runs: int = 1
) -> None:
    """Before a run on a real robot in real time: how long it takes, what the person must do, and a yes."""
    per_epoch = config.steps * config.period_s
    total = runs * config.epochs * (per_epoch + config.settle_s)
    sheet = shlex.join(
        [
            "khepera",
            "placement-sheet",
            str(genome),
            "--seed",
            str(config.seed),
            "--epochs",
            str(config.epochs),
            *(["--world", str(world)] if world is not None else []),
            "--out",
            "sheet.svg",
        ]
    )
    epochs = f"{config.epochs} epoch{'s' if config.epochs != 1 else ''}" + (
        f" in each of {runs} runs (life k: --seed {config.seed} + k)" if runs > 1 else ""
    )
    lines = [
        f"This run drives the robot on {port} for about {duration_text(total)}: {epochs} x "
        f"{config.steps} steps of {config.period_s * 1000:.0f} ms ({duration_text(per_epoch)} per epoch, plus "
        f"{config.settle_s:g} s for the gripper before each)"
        + (", plus the time you take to place the robot and the target." if placement == "operator" else ".")
    ]
    if placement == "operator":
        each = f"each of the {epochs}" if config.epochs != 1 else "each epoch"
        lines.append(
            f"Before {each}, put the robot and the target where the command "
            f"says (x, y and heading in mm and degrees) and press Enter; when a target leaves the arena, "
            f"put a new one where it says. Print the placement sheet first, at 100 %: {sheet}"
        )
    else:
        lines.append("Nothing is placed (--no-placement): the robot starts each epoch where it is.")
    if judge == "operator":
        lines.append("Watch the robot: press a key when a released object falls outside the arena.")
    lines.append("Stay by the robot: Ctrl-C stops it (motors stopped, gripper open, arm up).")
    confirm_start(lines, "Start the run?")


def _life_log(log_path: Path, genome_index: int, life: int, genomes: int, lives: int) -> Path:
    """The log of one life: ``log_path`` itself for a single run; else ``<stem>[-genomeN]-lifeK.csv`` beside it."""
    if genomes == 1 and lives == 1:
        return log_path
    tag = (f"-genome{genome_index + 1}" if genomes > 1 else "") + f"-life{life}"
    return log_path.with_name(f"{log_path.stem}{tag}{log_path.suffix or '.csv'}")


def _run(
    genome: Path,
    connection: Connection,
    epochs: int,
    steps: int,
    judge: str,
    no_placement: bool,
    log: Optional[Path],
    seed: int,
    compare_sim: bool,
    tables: Optional[Path],
    world: Optional[Path],
    force: bool = False,
    yes: bool = False,
    *,
    more_genomes: tuple[Path, ...] = (),
    lives: int = 1,
    backoff: str = "encoders",
) -> None:
    from harness.cycle import DownloadConfig, quiet_link_warnings
    from harness.genome import load_harness_genome
    from harness.judge import NoKeys, TerminalKeys
    from harness.setup import default_log_path, world_for_genome

    genomes = (genome, *more_genomes)
    with cli_errors():
        # everything is checked before the robot is touched
        positive_int("--lives", lives)
        plans = []
        for gi, path in enumerate(genomes):
            g = load_harness_genome(path)
            configs = [
                DownloadConfig(epochs=epochs, steps=steps, seed=seed + k, judge=judge, backoff=backoff)
                for k in range(lives)
            ]
            check_number("--time-scale", connection.time_scale, positive=True)
            base = log if log is not None else default_log_path(g)
            logs = [_life_log(base, gi, k, len(genomes), lives) for k in range(lives)]
            for life_log in logs:
                _check_log(life_log, force)
            sim_tables, tables_note = _tables(g, tables, compare_sim)
            if sim_tables is not None:
                say_table_warnings(sim_tables)
            the_world, world_note = world_for_genome(g, world)
            err_console.print(f"[dim]{escape(tables_note)}; {escape(world_note)}[/dim]", highlight=False)
            mock_tables = _mock_tables(g, sim_tables)
            for line in mock_tables:
                err_console.print(f"[yellow]mock tables:[/yellow] {escape(line)}", highlight=False, soft_wrap=True)
            plans.append((path, g, configs, logs, sim_tables, tables_note, the_world, world_note, mock_tables))
        keys = TerminalKeys() if judge == "operator" else NoKeys()
        results: list[tuple[Any, Any, Any, dict[str, Any]]] = []
        try:
            # the driver's warnings about a safety stop on a dead line: the summary says it in one line instead
            gripper = any(plan[6].gripper.present for plan in plans)  # the obstacle world runs without one
            with quiet_link_warnings(), connection.open(require_gripper=gripper) as robot:
                asked = False
                for path, g, configs, logs, sim_tables, tables_note, the_world, world_note, mock_tables in plans:
                    for config, life_log in zip(configs, logs, strict=True):
                        summary = _one_life(
                            robot,
                            connection,
                            path,
                            g,
                            config,
                            life_log,
                            sim_tables,
                            tables_note,
                            the_world,
                            world_note,
                            mock_tables,
                            keys,
                            no_placement,
                            world,
                            compare_sim,
                            yes or asked,
                            runs=len(genomes) * lives,
                        )
                        asked = True
                        results.append((path, g, config, summary))
                        if summary["status"] != "completed":
                            break
                    if results and results[-1][3]["status"] != "completed":
                        break
        finally:
            keys.close()
        if compare_sim and (len(genomes) > 1 or lives > 1):
            _transfer(results, plans, log if log is not None else None)
        status = results[-1][3]["status"] if results else "completed"
        summary = results[-1][3] if results else {}
        if status == "interrupted":
            raise fail("interrupted: motors stopped, gripper open, arm up; the log is kept", 130)
        if status == "error":  # the message is the error itself: no 'error: error: ...'
            raise fail(f"{summary['message']} (the log up to then is kept)")
        if status != "completed":
            raise fail(f"{status}: {summary['message']} (the log up to then is kept)")


def _one_life(
    robot: Any,
    connection: Connection,
    genome: Path,
    g: Any,
    config: Any,
    log_path: Path,
    sim_tables: Any,
    tables_note: str,
    the_world: Any,
    world_note: str,
    mock_tables: list[str],
    keys: Any,
    no_placement: bool,
    world: Optional[Path],
    compare_sim: bool,
    yes: bool,
    runs: int = 1,
) -> dict[str, Any]:
    """One run of a genome on the open robot: its display, placement, log and summary, printed; with
    ``compare_sim``, the simulator's run with the same seed beside it (in the summary's ``compare``)."""
    from harness.compare import compare_rows, simulate_genome
    from harness.cycle import DownloadRun
    from harness.cyclelog import CycleLog
    from harness.linkbudget import cycle_budget, cycle_exchanges
    from harness.placement import NoPlacement, PromptPlacer, SupervisorPlacer, find_supervisor

    judge = config.judge
    display = LiveDisplay() if console.is_terminal else PlainDisplay()
    try:
        sup = find_supervisor(robot)
        robot_mock = sup is not None or origin.robot_is_mock(robot)
        display.robot_label = (
            f"{MOCK_TITLE[1:-1]} (name a real one with --port)"
            if connection.builtin_mock
            else f"{robot.name}{' (mock robot)' if robot_mock else ''}"
        )
        if mock_tables and not robot_mock:
            err_console.print(
                f"[bold yellow]warning:[/bold yellow] {escape(robot.name)} is not a mock robot, "
                f"but {escape('; '.join(mock_tables))}. What the genome does here says little "
                "about the method: calibrate this robot (khepera calibrate ir, khepera "
                "calibrate motors) and evolve on its own tables.",
                highlight=False,
                soft_wrap=True,
            )
        if no_placement:
            placer: Any = NoPlacement()
        elif sup is not None:
            placer = SupervisorPlacer(sup)
        else:
            placer = PromptPlacer(
                the_world,
                prompt=_placement_prompt(display),
                say=lambda s: console.print(s, highlight=False, markup=False),
            )
        if not robot_mock and connection.time_scale == 1 and not yes:
            _confirm_long_run(robot.name, genome, config, judge, placer.kind, world, runs)
        cycle_log = CycleLog(log_path)
        baud = robot.settings.baudrate
        exchanges = cycle_exchanges(ambient=g.architecture.needs_ambient, barrier=the_world.gripper.present)
        budget = cycle_budget(baud, robot.settings.stopbits, exchanges=exchanges)  # the line's share of a step
        if budget.safe:
            console.print(budget.message, highlight=False, markup=False, soft_wrap=True)
        else:
            err_console.print(f"[yellow]warning:[/yellow] {escape(budget.message)}", highlight=False, soft_wrap=True)
        context = {
            "port": robot.name,
            "baud": baud,
            "time_scale": connection.time_scale,
            "clock": type(robot.link.clock).__name__,
            "tables_note": tables_note,
            "world_note": world_note,
            "robot_is_mock": robot_mock,
            "mock_tables": mock_tables,
            "link_budget": {
                "line_s": round(budget.line_s, 4),
                "total_s": round(budget.total_s, 4),
                "share": round(budget.share, 3),
                "safe": budget.safe,
            },
        }
        run = DownloadRun(
            robot,
            g,
            sim_tables,
            the_world,
            config,
            cycle_log,
            placer=placer,
            supervisor=sup,
            keys=keys,
            observer=display,
            context=context,
        )
        console.print(
            f"running {g.path} on {robot.name}: {config.epochs} x {config.steps} steps, judge {judge}, "
            f"placement by {placer.kind}, seed {config.seed}; log {cycle_log.path}",
            highlight=False,
            markup=False,
        )
        summary = run.run()
        close = getattr(sup, "close", None)
        if callable(close) and not hasattr(robot.link.port, "supervisor"):
            close()
    finally:
        display.close()
    console.print(_summary_tables(summary))
    t = summary["timing"]
    console.print(
        f"cycles: median {_fmt_s(t['cycle_median_s'])}, 99th percentile {_fmt_s(t['cycle_p99_s'])}, "
        f"{t['overruns']} overran {_fmt_s(t['period_s'])}; serial line {_fmt_s(t['serial_median_s'])} "
        f"median per cycle",
        highlight=False,
    )
    if summary["accuracy"] is not None:
        a = summary["accuracy"]
        parts = [
            f"{name.replace('_', ' ')} {v['correct']}/{v['total']}"
            for name, v in a.items()
            if isinstance(v, dict) and "correct" in v
        ]
        console.print("judge against the mock's ground truth: " + ", ".join(parts), highlight=False)
    fit = summary["fitness"]["judge"] or {}
    if fit.get("note"):
        console.print(f"[dim]fitness: {escape(fit['note'])}[/dim]", highlight=False)
    if compare_sim and summary["status"] in ("completed", "interrupted"):
        sim = simulate_genome(
            g, sim_tables, the_world, epochs=max(1, summary["epochs_done"]), steps=config.steps, seed=config.seed
        )
        rows = compare_rows(
            summary["judge_events"],
            sim,
            fit.get("value"),
            summary.get("truth_events"),
            (summary["fitness"]["truth"] or {}).get("value"),
        )
        summary["compare"] = {"simulation": sim, "rows": rows}
        cycle_log.write_summary(summary)
        console.print(compare_table(rows, summary.get("truth_events") is not None))
    console.print(f"log: {summary['log']} (summary {cycle_log.summary_path})", highlight=False, markup=False)
    return summary


def _transfer(results: list[tuple[Any, Any, Any, dict[str, Any]]], plans: list[Any], log: Optional[Path]) -> None:
    """Robot / simulation per genome and over all, on matched starts (the completed lives, each against the
    simulator's life with its seed): printed, and written to ``<log stem>-transfer.json``."""
    from harness.compare import life_of_simulation, life_of_summary, transfer, transfer_overall
    from khepera_common.files import atomic_write_json

    per: dict[str, Any] = {}
    which = "judge"
    for _, _, _, summary in results:
        if summary["status"] == "completed" and summary.get("truth_events") is not None:
            which = "truth"
    for path, *_ in plans:
        done = [s for p, _, _, s in results if p == path and s["status"] == "completed" and "compare" in s]
        if not done:
            continue
        per[str(path)] = transfer(
            [life_of_summary(s, which) for s in done], [life_of_simulation(s["compare"]["simulation"]) for s in done]
        )
    if not per:
        return
    overall = transfer_overall(per)
    t = Table(
        title=f"transfer on matched starts: robot ({'mock truth' if which == 'truth' else 'judge'}) / simulation, "
        "per life"
    )
    for col in ("genome", "lives", "robot: objects", "sim: objects", "objects ratio", "robot: fitness", "sim: fitness"):
        t.add_column(col, justify="right")
    t.add_column("fitness ratio", justify="right")
    labels = _short_labels(list(per))
    for name, tr in per.items():
        t.add_row(
            labels[name],
            str(tr["lives"]),
            _num(tr["robot"]["objects"]),
            _num(tr["sim"]["objects"]),
            _num(tr["objects_ratio"]),
            _num(tr["robot"]["fitness"]),
            _num(tr["sim"]["fitness"]),
            _num(tr["fitness_ratio"]),
        )
    t.add_row(
        "over all",
        "",
        _num(overall["robot"]["objects"]),
        _num(overall["sim"]["objects"]),
        _num(overall["objects_ratio"]),
        _num(overall["robot"]["fitness"]),
        _num(overall["sim"]["fitness"]),
        _num(overall["fitness_ratio"]),
    )
    console.print(t)
    fl = overall["floor"]
    console.print(
        f"floor (the weakest individual on the robot): {fl['individual']}, {_num(fl['objects'])} objects per life "
        f"(simulation {_num(fl['sim_objects'])}); lowest single life {_num(fl['lowest_life'])}",
        highlight=False,
        markup=False,
        soft_wrap=True,
    )
    first_log = Path(results[0][3]["log"])
    stem = log.stem if log is not None else first_log.stem.rsplit("-life", 1)[0]
    out = first_log.with_name(f"{stem}-transfer.json")
    atomic_write_json(
        out,
        {
            "format": "khepera-hil transfer",
            "format_version": 1,
            "robot_figures": "mock ground truth" if which == "truth" else "judge",
            "individuals": per,
            "overall": overall,
            "logs": [s["log"] for *_, s in results],
        },
    )
    console.print(f"transfer: {out}", highlight=False, markup=False)


@with_connection()
def download_command(
    genome: Annotated[Path, typer.Argument(help="genome.json (the evolved controller)")],
    connection: Connection,
    epochs: EpochsOption = 5,
    steps: StepsOption = 500,
    judge: JudgeOption = "sensors",
    no_placement: NoPlacementOption = False,
    log: LogOption = None,
    seed: SeedOption = 0,
    compare_sim: CompareOption = False,
    tables: TablesOption = None,
    world: WorldOption = None,
    force: ForceOption = False,
    yes: YesOption = False,
    backoff: BackoffOption = "encoders",
) -> None:
    """Run an evolved controller on the robot in its 100 ms loop, log every cycle, score the events."""
    _run(
        genome,
        connection,
        epochs,
        steps,
        judge,
        no_placement,
        log,
        seed,
        compare_sim,
        tables,
        world,
        force,
        yes,
        backoff=backoff,
    )


@with_connection()
def compare_command(
    genomes: Annotated[
        list[Path],
        typer.Argument(help="genome.json files (evolved controllers): one, or several for the transfer over all"),
    ],
    connection: Connection,
    epochs: EpochsOption = 5,
    steps: StepsOption = 500,
    judge: JudgeOption = "sensors",
    no_placement: NoPlacementOption = False,
    log: LogOption = None,
    seed: SeedOption = 0,
    tables: TablesOption = None,
    world: WorldOption = None,
    force: ForceOption = False,
    yes: YesOption = False,
    lives: Annotated[
        int,
        typer.Option(
            "--lives",
            help="Lives per genome on each side: life k on the robot and in the simulator with seed --seed + k "
            "(matched starts).",
        ),
    ] = 1,
    backoff: BackoffOption = "encoders",
) -> None:
    """Run genomes on the robot and in the simulator on matched starts: the event tables side by side, the transfer
    (robot / simulation, objects out and fitness) per genome and over all, and the weakest on the robot."""
    _run(
        genomes[0],
        connection,
        epochs,
        steps,
        judge,
        no_placement,
        log,
        seed,
        True,
        tables,
        world,
        force,
        yes,
        more_genomes=tuple(genomes[1:]),
        lives=lives,
        backoff=backoff,
    )


def _short_labels(paths: list[str]) -> dict[str, str]:
    """Each genome path by the fewest trailing parts that tell it from the others (``rep00``, ``a/rep00``)."""
    for n in range(1, 1 + max((len(Path(p).with_suffix("").parts) for p in paths), default=1)):
        labels = {p: "/".join(Path(p).with_suffix("").parts[-n:]) for p in paths}
        if len(set(labels.values())) == len(paths):
            return labels
    return {p: p for p in paths}
