"""``khepera tables``: inspect, plot, import and export calibration tables; check them against the robot's own
logs and refine them from those logs.

Thin: each command parses its options, calls :mod:`calibration.tables` / :mod:`calibration.sam` /
:mod:`calibration.plots` (``check``: :mod:`harness.tablecheck`; ``refine``: :mod:`harness.refine`), and renders
the result with rich. Any table fault or file error is one line on
stderr and exit code 1.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Annotated, Any, Iterator, Optional, Union

import typer
from rich.table import Table as RichTable

from calibration.errors import CalibrationError
from calibration.tables import IRTable, MotorTable, ir_sensor_summary, load_table, motor_summary
from khepera_cli.common import console, fail, say_table_warnings

app = typer.Typer(
    help="Inspect, plot, import and export calibration tables, and check and refine them from the robot's logs "
    "(format: docs/tables.md).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

FileArg = Annotated[
    Path, typer.Argument(help="A table file (.csv), or an Evorobot .sam/.sample file.", show_default=False)
]
ForceOption = Annotated[bool, typer.Option("--force", help="Overwrite OUT if it exists.")]
LenientOption = Annotated[
    bool,
    typer.Option(
        "--lenient", help="Accept .sam blocks whose TURN number is not their position (Evorobot's light.sam)."
    ),
]


@contextlib.contextmanager
def _errors() -> Iterator[None]:
    """Table faults and file errors become one line on stderr and exit code 1."""
    try:
        yield
    except CalibrationError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        raise fail(f"{where}{exc.strerror or exc}") from None


def _refuse_overwrite(out: Path, force: bool) -> None:
    if out.exists() and not force:
        raise fail(f"{out}: already exists (use --force to overwrite)")


def _load(path: Path, lenient: bool = False) -> Union[IRTable, MotorTable]:
    """A table from a .csv table file, an IR .sam/.sample file or Evorobot's motor.sam."""
    if path.suffix.lower() not in (".sam", ".sample"):
        return load_table(path)
    from calibration.sam import import_motor_sam, import_sam

    with open(path, "rb") as fh:
        first = fh.readline()
    if b"\t" in first:
        return import_motor_sam(path)
    return import_sam(path, object=path.stem, strict=not lenient)


def _num(x: Optional[float], unit: str = "") -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return f"{x:g}{unit}"


def _flatten(d: dict[str, Any], prefix: str = "", limit: int = 300) -> list[tuple[str, str]]:
    """Nested provenance as (dotted key, text) rows; lists of objects (a refined table's ``refinements`` and their
    ``logs``) by index, and a value longer than ``limit`` characters (a refinement's cell list) abbreviated."""
    rows: list[tuple[str, str]] = []
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            rows += _flatten(value, name + ".", limit)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for k, item in enumerate(value):
                rows += _flatten(item, f"{name}.{k}.", limit)
        else:
            text = str(value)
            if len(text) > limit:
                text = f"[{len(value)} items]" if isinstance(value, list) else text[: limit - 3] + "..."
            rows.append((name, text))
    return rows


@app.command("show")
def show_command(
    file: FileArg,
    threshold: Annotated[float, typer.Option(help="Reach threshold, fraction of full scale.")] = 0.1,
    lenient: LenientOption = False,
) -> None:
    """Summarise a table: kind, object, provenance, shape, measured fraction, per-sensor max and reach."""
    with _errors():
        if _is_gripper(file):
            return _show_gripper(file)
        table = _load(file, lenient)
        if isinstance(table, IRTable):
            say_table_warnings({Path(file).name: table})
        info = RichTable(title=str(file), show_header=False, title_justify="left")
        info.add_column("field", style="bold")
        info.add_column("value", overflow="fold")
        if isinstance(table, IRTable):
            info.add_row("kind", "ir")
            info.add_row("object", table.object)
            info.add_row(
                "shape",
                f"{table.n_distances} distances x {table.n_orientations} orientations x {table.n_sensors} sensors",
            )
            info.add_row(
                "distances", f"{_num(table.distances_mm[0])}..{_num(table.distances_mm[-1])} mm (body-to-surface gap)"
            )
            info.add_row(
                "angles",
                f"{_num(table.angles_deg[0])}..{_num(table.angles_deg[-1])} deg, "
                f"{table.angle_convention} from the heading",
            )
            info.add_row(
                "measured",
                f"{table.measured_fraction:.1%} of poses ({int(table.measured.sum())}/{table.measured.size})",
            )
        else:
            s = motor_summary(table)
            info.add_row("kind", "motor")
            info.add_row("shape", f"{s['speeds_left'][2]} left x {s['speeds_right'][2]} right speeds")
            info.add_row(
                "speeds",
                f"left {_num(s['speeds_left'][0])}..{_num(s['speeds_left'][1])}, "
                f"right {_num(s['speeds_right'][0])}..{_num(s['speeds_right'][1])}",
            )
            info.add_row("step", f"{_num(s['step_s'])} s")
            info.add_row(
                "measured", f"{s['measured_fraction']:.1%} of cells; {s['cells_without_values']} cells without values"
            )
            for key, unit in (("forward_mm", " mm"), ("lateral_mm", " mm"), ("turn_deg", " deg (CCW +)")):
                low, high = s[key]
                info.add_row(key.split("_")[0], f"{_num(low)}..{_num(high)}{unit} per step")
        for key, value in _flatten(table.provenance, "provenance."):
            info.add_row(key, value)
        console.print(info)
        if isinstance(table, IRTable):
            sensors = RichTable(
                title=f"sensors (field centre: activation-weighted angle, {table.angle_convention}; "
                f"below: max over orientations < {threshold:.0%} of full scale)",
                title_justify="left",
            )
            for col in ("sensor", "position", "max", "field centre", f"below {threshold:.0%} from"):
                sensors.add_column(col, justify="left" if col in ("sensor", "position") else "right")
            for s in ir_sensor_summary(table, threshold):
                centre = "n/a" if math.isnan(s.centre_angle_deg) else f"{s.centre_angle_deg:.0f} deg"
                sensors.add_row(
                    s.name,
                    s.position,
                    _num(s.max_mean),
                    centre,
                    "never" if s.below_mm is None else _num(s.below_mm, " mm"),
                )
            console.print(sensors)


@app.command("plot")
def plot_command(
    file: FileArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Image to write (.png, .svg, .pdf).", show_default=False)],
    lenient: LenientOption = False,
) -> None:
    """Heat maps: IR - one panel per sensor (distance x orientation); motor - forward and turn maps."""
    with _errors():
        from calibration.plots import plot_table

        if _is_gripper(file):
            from calibration.gripper_table import load_gripper_table, plot_gripper_table

            return console.print(f"wrote {plot_gripper_table(load_gripper_table(file), out)}")
        written = plot_table(_load(file, lenient), out)
        console.print(f"wrote {written}")


@app.command("import-sam")
def import_sam_command(
    file: Annotated[Path, typer.Argument(help="An Evorobot .sam or evorobotpy2 .sample file.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Table file to write (.csv).", show_default=False)],
    object: Annotated[
        Optional[str], typer.Option("--object", help="Object name: wall, target, ...", show_default=False)
    ] = None,
    motor: Annotated[bool, typer.Option("--motor", help="FILE is Evorobot's motor.sam (two 25x25 tables).")] = False,
    lenient: LenientOption = False,
    force: ForceOption = False,
) -> None:
    """Convert a .sam/.sample IR file (or, with --motor, motor.sam) into a table file."""
    from calibration.sam import import_motor_sam, import_sam

    with _errors():
        if not motor and not object:
            raise fail("import-sam: --object is required for an IR file (e.g. --object wall)")
        _refuse_overwrite(out, force)
        table = import_motor_sam(file) if motor else import_sam(file, object=object or "", strict=not lenient)
        table.save(out)
        what = "motor table" if motor else f"IR table {object!r}"
        console.print(f"wrote {what} to {out}")


@app.command("export-sam")
def export_sam_command(
    file: Annotated[Path, typer.Argument(help="A complete IR table file (.csv).", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Evorobot .sam file to write.", show_default=False)],
    force: ForceOption = False,
) -> None:
    """Write a complete IR table as an Evorobot .sam file (means rounded to integers)."""
    from calibration.sam import export_sam
    from calibration.tables import load_ir_table

    with _errors():
        _refuse_overwrite(out, force)
        export_sam(load_ir_table(file), out)
        console.print(f"wrote {out}")


# ------------------------------------------------------------------------------------------------ gripper tables


def _is_gripper(path: Path) -> bool:
    from calibration.gripper_table import is_gripper_table

    return path.suffix.lower() not in (".sam", ".sample") and is_gripper_table(path)


def _show_gripper(path: Path) -> None:
    """``tables show`` of a gripper table: grid, outcomes, window, barrier, durations, provenance, a map."""
    from calibration.gripper_table import OUTCOMES, load_gripper_table

    table = load_gripper_table(path)
    info = RichTable(title=str(path), show_header=False, title_justify="left")
    info.add_column("field", style="bold")
    info.add_column("value", overflow="fold")
    g, o = table.gaps_mm, table.offsets_mm
    info.add_row("kind", "gripper")
    info.add_row(
        "grid",
        f"{len(g)} gaps {_num(g[0])}..{_num(g[-1])} mm (body front to target surface) x {len(o)} "
        f"offsets {_num(o[0])}..{_num(o[-1])} mm (left positive)",
    )
    c = table.counts()
    info.add_row(
        "measured",
        f"{int(table.measured.sum())}/{table.measured.size} poses: "
        + ", ".join(f"{c[name]} {name}" for name in OUTCOMES),
    )
    w = table.window()
    if w is None:
        info.add_row("grasp window", "none: no pose gripped")
    else:
        info.add_row(
            "grasp window",
            f"gap {_num(w.gap_lo_mm)}..{_num(w.gap_hi_mm)} mm (target centre "
            f"{_num(w.x_lo_mm)}..{_num(w.x_hi_mm)} mm ahead), offset {_num(w.y_lo_mm)}.."
            f"{_num(w.y_hi_mm)} mm (half width {_num(w.half_width_mm)} mm), at closing",
        )
        info.add_row(
            "agreement",
            f"{w.agreement:.1%} of the measured poses; edges to +-{_num(w.resolution_mm[0])} "
            f"mm along, +-{_num(w.resolution_mm[1])} mm across"
            + (f"; reaches the grid's {'/'.join(w.open_edges)} edge" if w.open_edges else ""),
        )
        info.add_row("optical barrier", "not seen" if w.barrier_x_mm is None else f"{_num(w.barrier_x_mm)} mm ahead")
    times = table.times()
    steps = times.steps()
    for name in ("lower", "close", "raise", "open"):
        value = getattr(times, f"{name}_s")
        info.add_row(
            f"{name} time",
            "not measured"
            if value is None
            else f"{value:.3f} s = {steps[name]} steps of 0.1 s (median of {times.counts[name + '_s']})",
        )
    for key, value in _flatten(table.provenance, "provenance."):
        info.add_row(key, value)
    console.print(info)
    marks = {-1: ".", 0: "o", 1: "G", 2: "x"}
    lines = [
        f"outcomes (G gripped, x knocked, o missed, . not measured); rows: gap, mm; columns: offset "
        f"{_num(o[-1])} (left) .. {_num(o[0])} (right) mm"
    ]
    for i in range(len(g) - 1, -1, -1):
        lines.append(f"{_num(g[i]):>6} " + "".join(marks[int(v)] for v in table.outcome[i, ::-1]))
    console.print("\n".join(lines), highlight=False, markup=False)


# ------------------------------------------------------------------------------------------------ check and refine

LogsArg = Annotated[
    list[Path],
    typer.Argument(
        help="Cycle logs of khepera download (run.csv, its run.json beside) with the robot's true poses.",
        show_default=False,
    ),
]
CheckTablesOption = Annotated[
    Path,
    typer.Option(
        "--tables",
        help="Folder of wall.csv/target.csv/motor.csv tables (or Evorobot .sam files) to compare against.",
        show_default=False,
    ),
]
CheckWorldOption = Annotated[
    Optional[str],
    typer.Option(
        "--world",
        help="World file or packaged world (paper, evorobot); default: the one the logs' summaries name.",
        show_default=False,
    ),
]
PosesOption = Annotated[
    Optional[list[Path]],
    typer.Option(
        "--poses",
        help="A tracker's pose file (time,x,y,heading: mm, degrees CCW) per LOG, in the same order, for a "
        "real robot's log without the supervisor's pose columns.",
        show_default=False,
    ),
]
PosesOffsetOption = Annotated[
    float,
    typer.Option("--poses-time-offset", help="The pose file's time at the log's t_s = 0 (seconds)."),
]
TargetOption = Annotated[
    str,
    typer.Option(
        "--target",
        help="log: where the log and its summary say the target was (cycles with it unknown left out); "
        "none: no target was in the arena.",
    ),
]


def _read_logs(logs: list[Path], poses: Optional[list[Path]], offset: float, target: str) -> list[Any]:
    from harness.tablecheck import read_log_cycles

    if poses and len(poses) != len(logs):
        raise fail(f"--poses: {len(poses)} pose files for {len(logs)} logs (give one per LOG, in order)")
    return [
        read_log_cycles(log, poses=poses[k] if poses else None, poses_time_offset=offset, target=target)
        for k, log in enumerate(logs)
    ]


def _say_logs(cycles: list[Any], notes: list[str]) -> None:
    for log in cycles:
        left = ", ".join(f"{v} {k}" for k, v in log.left_out.items()) or "none"
        console.print(
            f"{log.path}: {log.n} of {log.control} cycles used (left out: {left}); poses: {log.pose_source}; "
            f"target: {log.target_source}",
            highlight=False,
        )
    for note in notes:
        console.print(f"note: {note}", highlight=False)


def _f(x: float, digits: int = 1) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _say_check(result: Any, top: int) -> None:
    per = RichTable(
        title=f"robot - tables, {result.cycles} cycles (raw units 0..1023; in range: an object within the tables' "
        "range)",
        title_justify="left",
    )
    for col in ("sensor", "position", "n in range", "mean error", "RMS", "RMS, all cycles"):
        per.add_column(col, justify="left" if col in ("sensor", "position") else "right")
    for row in result.per_sensor.to_dict(orient="records"):
        per.add_row(
            row["sensor"],
            row["position"],
            str(row["in_range_n"]),
            _f(row["in_range_mean_error"]),
            _f(row["in_range_rms"]),
            _f(row["rms"]),
        )
    console.print(per)
    after = result.after_procedure
    if after.loc[after["since"] != "later", "n"].sum() > 0:
        table = RichTable(
            title="after a pick-up or release (the arm may still be rising): mean error by cycles since it ended",
            title_justify="left",
        )
        for col in ("cycles since", "n", "RMS", *result.sensor_names):
            table.add_column(col, justify="right")
        for row in after.to_dict(orient="records"):
            table.add_row(
                row["since"],
                str(row["n"]),
                _f(row["rms"]),
                *(_f(row[f"{name}_mean_error"], 0) for name in result.sensor_names),
            )
        console.print(table)
    worst = result.worst(top)
    bins = RichTable(
        title=f"the {len(worst)} bins where they disagree most (at least {result.min_count} readings; angle: "
        f"the sector's centre +-{result.angle_bin_deg / 2:g} deg, clockwise from the heading)",
        title_justify="left",
    )
    for col in ("nearest", "gap mm", "angle", "sensor", "n", "robot", "tables", "error", "RMS"):
        bins.add_column(col, justify="left" if col in ("nearest", "sensor") else "right")
    for row in worst.to_dict(orient="records"):
        where = row["object"] != "none"
        bins.add_row(
            row["object"],
            f"{row['gap_lo_mm']:g}..{row['gap_hi_mm']:g}" if where else "-",
            f"{row['angle_deg']:g}" if where else "-",
            row["sensor"],
            str(row["n"]),
            _f(row["robot_mean"]),
            _f(row["tables_mean"]),
            _f(row["mean_error"]),
            _f(row["rms"]),
        )
    console.print(bins)


@app.command("check")
def check_command(
    logs: LogsArg,
    tables: CheckTablesOption,
    world: CheckWorldOption = None,
    out: Annotated[
        Optional[Path],
        typer.Option(
            "--out",
            "-o",
            help="Folder for check.csv (every bin), check.json (summary, provenance) and the heat maps "
            "check_wall.png, check_target.png.",
            show_default=False,
        ),
    ] = None,
    poses: PosesOption = None,
    poses_time_offset: PosesOffsetOption = 0.0,
    target: TargetOption = "log",
    distance_bin: Annotated[float, typer.Option("--distance-bin", help="Width of the gap bins (mm).")] = 4.0,
    angle_bin: Annotated[float, typer.Option("--angle-bin", help="Width of the angle sectors (degrees).")] = 30.0,
    min_count: Annotated[int, typer.Option("--min-count", help="Readings a bin needs to be ranked and drawn.")] = 5,
    top: Annotated[int, typer.Option("--top", help="How many of the worst bins to print.")] = 10,
) -> None:
    """The robot's IR readings against what the tables predict at its true poses: per sensor and per
    distance/angle bin of the nearest object (docs/tables.md, "Checking and refining tables")."""
    from khepera_cli.common import cli_errors

    with cli_errors():
        from harness.tablecheck import check_tables, resolve_world
        from simulator.tables import load_tables

        cycles = _read_logs(logs, poses, poses_time_offset, target)
        w, notes = resolve_world(cycles, world)
        sim_tables = load_tables(tables.resolve())
        result = check_tables(
            cycles,
            sim_tables,
            w,
            distance_bin_mm=distance_bin,
            angle_bin_deg=angle_bin,
            min_count=min_count,
            notes=notes,
        )
        _say_logs(cycles, result.notes)
        _say_check(result, top)
        if out is not None:
            for path in result.save(out, top=top):
                console.print(f"wrote {path}", highlight=False)


@app.command("refine")
def refine_command(
    logs: LogsArg,
    tables: CheckTablesOption,
    out: Annotated[
        Path,
        typer.Option(
            "--out", "-o", help="Folder for the refined wall.csv, target.csv and motor.csv.", show_default=False
        ),
    ],
    world: CheckWorldOption = None,
    poses: PosesOption = None,
    poses_time_offset: PosesOffsetOption = 0.0,
    target: TargetOption = "log",
    sweep_weight: Annotated[
        Optional[int],
        typer.Option(
            "--sweep-weight",
            help="Weight of the sweep's mean in every cell, in readings (default: the table's own count n).",
            show_default=False,
        ),
    ] = None,
    min_readings: Annotated[
        int, typer.Option("--min-readings", help="A cell moves only with at least this many readings from the logs.")
    ] = 1,
    skip_after_procedure: Annotated[
        int,
        typer.Option(
            "--skip-after-procedure",
            help="Leave out the first N cycles after a pick-up or release (the arm may still be rising).",
        ),
    ] = 3,
    force: ForceOption = False,
) -> None:
    """Tables moved towards the robot's readings in the cells its logs observed, weighted with the sweep's
    counts, provenance kept (docs/tables.md, "Checking and refining tables")."""
    from khepera_cli.common import cli_errors

    with cli_errors():
        from calibration.tables import TABLE_SET_FILES
        from harness.refine import refine_tables
        from harness.tablecheck import check_tables, resolve_world
        from simulator.tables import load_tables

        if out.exists() and tables.exists() and out.resolve() == tables.resolve():
            raise fail(f"--out {out}: is the --tables folder; write the refined tables to another folder")
        existing = [name for name in TABLE_SET_FILES.values() if (out / name).exists()]
        if existing and not force:
            raise fail(f"{out / existing[0]}: already exists (use --force to overwrite)")
        cycles = _read_logs(logs, poses, poses_time_offset, target)
        w, notes = resolve_world(cycles, world)
        sim_tables = load_tables(tables.resolve())
        refinement = refine_tables(
            cycles,
            sim_tables,
            w,
            sweep_weight=sweep_weight,
            min_readings=min_readings,
            skip_after_procedure=skip_after_procedure,
        )
        _say_logs(cycles, notes)
        left = ", ".join(f"{v} {k}" for k, v in refinement.cycles_left_out.items()) or "none"
        console.print(
            f"{refinement.cycles_used} cycles saw exactly one object in the tables' range (left out: {left})",
            highlight=False,
        )
        for name in ("wall", "target"):
            n = refinement.log_counts[name]
            console.print(
                f"{name}: {refinement.cells_moved(name)} of {n.size} cells moved with {int(n.sum())} readings; "
                f"weight: {refinement.weights[name]}",
                highlight=False,
            )
        written = refinement.save(out)
        before = check_tables(cycles, sim_tables, w).rms_in_range
        after = check_tables(cycles, load_tables(out.resolve()), w).rms_in_range
        console.print(
            f"check RMS in range on these logs: {before:.1f} with {tables}, {after:.1f} with {out}", highlight=False
        )
        for path in written:
            console.print(f"wrote {path}", highlight=False)
