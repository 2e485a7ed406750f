"""The CSV files read and written through pandas: the tables, stats.csv and the cycle log.

The format on disk did not change when the hand-written readers and writers gave way to pandas: the
literal texts below were written by the earlier code, the embedded default tables too; they must read to
the same numbers and be written back byte for byte. Then the ``load_*`` DataFrames and their errors.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from calibration.errors import TableError
from calibration.tables import (
    TABLE_SET_FILES,
    IRTable,
    MotorTable,
    default_tables_dir,
    load_ir_frame,
    load_ir_table,
    load_motor_frame,
    load_motor_table,
    load_table,
    load_table_frame,
    save_table,
    table_frame,
)
from evolve.errors import CheckpointError
from evolve.run import STATS_COLUMNS, load_stats, read_stats
from harness.cyclelog import (
    CYCLE_COLUMNS,
    CYCLE_COLUMNS_V1,
    CYCLE_DTYPES,
    POSE_COLUMNS,
    CycleLog,
    CycleRecord,
    load_cycle_log,
    read_cycle_log,
)
from harness.errors import HarnessError


def one_line(exc: pytest.ExceptionInfo, *fragments: str) -> str:
    text = str(exc.value)
    assert "\n" not in text
    for fragment in fragments:
        assert fragment in text, f"{fragment!r} not in {text!r}"
    return text


# --------------------------------------------------------------------------------------------- tables

PROV = {"date": "2026-01-05T14:03:00Z", "host": "h", "command": "c"}

# written by the hand-written writer this module replaced (a partial table: NaN cells, halves, 1023)
IR_TEXT = (
    "# khepera-hil table v1\n"
    '# meta: {"kind": "ir", "format_version": 1, "object": "target", "shape": {"n_distances": 2, '
    '"n_orientations": 2, "n_sensors": 2}, "conventions": {"angle": "clockwise", "angle_zero": "robot heading", '
    '"angle_meaning": "angle_deg = where the object is, seen from the robot, from the heading towards the '
    'robot\'s right (Evorobot .sam)", "distance": "gap between the robot body surface and the object surface, '
    'mm", "units": "raw IR reading 0..1023, higher = closer; std over the n readings (ddof=0)", "sensors": '
    '[{"name": "a", "position": "left"}, {"name": "b", "position": "right"}]}, "provenance": {"date": '
    '"2026-01-05T14:03:00Z", "host": "h", "command": "c"}}\n'
    "# one row per pose; angle_deg is clockwise from the heading; distance_mm is the body-to-surface gap; "
    "see docs/tables.md\n"
    "distance_mm,orientation_index,angle_deg,measured,a_mean,b_mean,a_std,b_std,n\n"
    "5,0,0,True,0.5,1011.5,0.5,11.5,2\n"
    "5,1,180,False,,,,,0\n"
    "7.5,0,0,False,,,,,0\n"
    "7.5,1,180,True,512,3,0,0,1\n"
)

MOTOR_TEXT = (
    "# khepera-hil table v1\n"
    '# meta: {"kind": "motor", "format_version": 1, "object": null, "step_s": 0.05, "shape": {"n_left": 2, '
    '"n_right": 1}, "conventions": {"speed_unit": "Khepera speed units (D command)", "frame": "robot frame at '
    'the start of the step: forward along the heading, lateral to the robot\'s left", "turn": "heading change, '
    'degrees, counterclockwise (left) positive", "std": "standard deviation over the n_steps steps (ddof=0)", '
    '"cells": "measured=False cells hold NaN or values interpolated from the measured cells (n_steps 0)"}, '
    '"provenance": {"n": 1}}\n'
    "# one row per speed pair; displacement per 0.05 s step in the robot frame, turn_deg counterclockwise "
    "positive; see docs/tables.md\n"
    "speed_left,speed_right,measured,forward_mm,lateral_mm,turn_deg,forward_std_mm,lateral_std_mm,turn_std_deg,"
    "n_steps\n"
    "-1,2,True,1.5833333333333333,0,-3.25,0.5137011669140814,0.08164965809277261,0.2041241452319315,3\n"
    "1,2,False,,,,,,,0\n"
)


def ir_table() -> IRTable:
    """The table of IR_TEXT, built in code."""
    t = IRTable.blank(
        "target",
        distances_mm=[5, 7.5],
        n_orientations=2,
        sensor_names=("a", "b"),
        sensor_positions=("left", "right"),
        provenance=dict(PROV),
    )
    t.record_pose(0, 0, [[0, 1023], [1, 1000]])
    t.record_pose(1, 1, [[512, 3]])
    return t


def motor_table() -> MotorTable:
    """The table of MOTOR_TEXT, built in code."""
    m = MotorTable.blank([-1, 1], [2], step_s=0.05, provenance={"n": 1})
    m.record_cell(0, 0, [1.0, 1.5, 2.25], [0.0, -0.1, 0.1], [-3.0, -3.5, -3.25])
    return m


@pytest.mark.parametrize("name", sorted(TABLE_SET_FILES.values()))
def test_the_default_tables_are_written_back_byte_for_byte(tmp_path, name):
    original = default_tables_dir() / name
    table = load_table(original)
    written = save_table(table, tmp_path / "deep" / "er" / name)  # the parent folders are created
    assert written.read_bytes() == original.read_bytes()
    assert load_table(written) == table
    assert [p.name for p in written.parent.iterdir()] == [name]  # no temporary file left behind


@pytest.mark.parametrize("text, build", [(IR_TEXT, ir_table), (MOTOR_TEXT, motor_table)])
def test_files_of_the_earlier_writer_read_to_the_same_numbers_and_write_back_identically(tmp_path, text, build):
    path = tmp_path / "t.csv"
    path.write_text(text, encoding="ascii")
    table = load_table(path)
    assert table == build()
    assert save_table(build(), tmp_path / "again.csv").read_bytes() == text.encode("ascii")
    assert save_table(table, tmp_path / "back.csv").read_bytes() == text.encode("ascii")


def test_numbers_round_trip_exactly(tmp_path):
    t = ir_table()
    t.mean[0, 0] = [5e-324, 1022.9999999999999]  # subnormal; the float just below 1023
    t.std[0, 0] = [0.1 + 0.2, 1e15 + 0.5]
    back = load_ir_table(save_table(t, tmp_path / "x.csv"))
    assert back == t and back.mean[0, 0, 0] == 5e-324 and back.std[0, 0, 0] == 0.30000000000000004
    assert "5e-324,1022.9999999999999,0.30000000000000004,1000000000000000.5,2" in (tmp_path / "x.csv").read_text()


def test_an_unwritable_folder_is_one_line_naming_it(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(TableError) as exc:
        save_table(ir_table(), tmp_path / "file" / "t.csv")
    one_line(exc, str(tmp_path / "file"))


def test_the_ir_frame_is_the_file_with_dtypes():
    path = default_tables_dir() / "wall.csv"
    table = load_ir_table(path)
    frame = load_ir_frame(path)
    n_d, n_o, n_s = table.shape
    names = list(table.sensor_names)
    assert frame.shape == (n_d * n_o, 4 + 2 * n_s + 1)
    assert list(frame.columns) == (
        ["distance_mm", "orientation_index", "angle_deg", "measured"]
        + [f"{s}_mean" for s in names]
        + [f"{s}_std" for s in names]
        + ["n"]
    )
    dtypes = frame.dtypes.astype(str).to_dict()
    assert {dtypes["orientation_index"], dtypes["n"], dtypes["measured"]} == {"int64", "bool"}
    assert dtypes["orientation_index"] == dtypes["n"] == "int64" and dtypes["measured"] == "bool"
    assert all(dtypes[c] == "float64" for c in frame.columns if c not in ("orientation_index", "n", "measured"))
    # distance-major, like the file; the values are the table's
    np.testing.assert_array_equal(frame["distance_mm"], np.repeat(table.distances_mm, n_o))
    np.testing.assert_array_equal(frame["angle_deg"], np.tile(table.angles_deg, n_d))
    np.testing.assert_array_equal(frame[[f"{s}_mean" for s in names]].to_numpy().reshape(table.shape), table.mean)
    np.testing.assert_array_equal(frame[[f"{s}_std" for s in names]].to_numpy().reshape(table.shape), table.std)
    np.testing.assert_array_equal(frame["n"].to_numpy().reshape(n_d, n_o), table.n_samples)
    assert frame.attrs["kind"] == "ir" and frame.attrs["object"] == table.object
    assert frame.attrs["provenance"] == table.provenance and frame.attrs["angle_convention"] == "clockwise"
    assert list(frame.attrs["sensor_positions"].values()) == list(table.sensor_positions)
    # and exactly what pandas reads from the file as it is
    plain = pd.read_csv(path, comment="#")
    pd.testing.assert_frame_equal(plain, frame, check_dtype=False)
    s2 = frame.pivot(index="distance_mm", columns="orientation_index", values="s2_mean")
    np.testing.assert_array_equal(s2.to_numpy(), table.mean[..., 2])


def test_a_partial_ir_frame_keeps_nan_where_not_measured(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(IR_TEXT)
    frame = load_table_frame(path)
    assert frame["measured"].tolist() == [True, False, False, True]
    assert frame["n"].tolist() == [2, 0, 0, 1]
    assert frame.loc[~frame["measured"], ["a_mean", "b_std"]].isna().all().all()
    assert frame.loc[0, "b_mean"] == 1011.5 and frame.loc[3, "distance_mm"] == 7.5
    pd.testing.assert_frame_equal(frame, table_frame(ir_table()))


def test_the_motor_frame_is_the_file_with_dtypes():
    path = default_tables_dir() / "motor.csv"
    table = load_motor_table(path)
    frame = load_motor_frame(path)
    n_l, n_r = table.shape
    assert frame.shape == (n_l * n_r, 10)
    assert list(frame.columns) == [
        "speed_left",
        "speed_right",
        "measured",
        "forward_mm",
        "lateral_mm",
        "turn_deg",
        "forward_std_mm",
        "lateral_std_mm",
        "turn_std_deg",
        "n_steps",
    ]
    assert frame["measured"].dtype == bool and frame["n_steps"].dtype == np.int64
    assert frame["forward_mm"].dtype == np.float64 and frame["speed_left"].dtype == np.float64
    np.testing.assert_array_equal(frame["speed_left"], np.repeat(table.speeds_left, n_r))
    np.testing.assert_array_equal(frame["speed_right"], np.tile(table.speeds_right, n_l))
    for name in ("forward_mm", "lateral_mm", "turn_deg", "turn_std_deg"):
        np.testing.assert_array_equal(frame[name].to_numpy().reshape(n_l, n_r), getattr(table, name))
    np.testing.assert_array_equal(frame["n_steps"].to_numpy().reshape(n_l, n_r), table.n_steps)
    assert frame.attrs == {"kind": "motor", "step_s": table.step_s, "provenance": table.provenance}
    turn = frame.pivot(index="speed_left", columns="speed_right", values="turn_deg")
    np.testing.assert_array_equal(turn.to_numpy(), table.turn_deg)


def test_frame_loaders_raise_one_line_table_errors(tmp_path):
    with pytest.raises(TableError) as exc:
        load_ir_frame(tmp_path / "absent.csv")
    one_line(exc, str(tmp_path / "absent.csv"), "table file not found")
    bad = tmp_path / "bad.csv"
    bad.write_text(IR_TEXT.replace("5,1,180,False,,,,,0", "5,1,180,False,,,,,"))
    with pytest.raises(TableError) as exc:
        load_ir_frame(bad)
    assert one_line(exc) == f"{bad}: row 2 (line 6): n is empty"
    motor = tmp_path / "motor.csv"
    motor.write_text(MOTOR_TEXT)
    with pytest.raises(TableError) as exc:
        load_ir_frame(motor)
    one_line(exc, str(motor), "is a 'motor' table, expected a 'ir' table")
    with pytest.raises(TableError, match="is a 'ir' table, expected a 'motor' table"):
        load_motor_frame(default_tables_dir() / "wall.csv")
    with pytest.raises(TableError) as exc:
        load_table_frame(tmp_path)
    one_line(exc, str(tmp_path), "is a folder")


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda t: t.replace("7.5,0,0,False,,,,,0\n", "7.5,0,0,False,,,,,0,7\n"),
            "row 3 (line 7): 10 fields, expected 9 (truncated or malformed row)",
        ),
        (
            lambda t: t.replace("7.5,0,0,False,,,,,0\n", "7.5,0,0,False,,,,\n"),
            "row 3 (line 7): 8 fields, expected 9 (truncated or malformed row)",
        ),
        # a long row after a short one: the first in the file is reported
        (
            lambda t: t.replace("5,1,180,False,,,,,0\n", "5,1,180\n").replace(
                "7.5,1,180,True,512,3,0,0,1", "1,2,3,4,5,6,7,8,9,0"
            ),
            "row 2 (line 6): 3 fields, expected 9 (truncated or malformed row)",
        ),
        (
            lambda t: t.replace("5,1,180,False,,,,,0\n", "5,1,180,False,,,,,0,,\n").replace(
                "7.5,0,0,False,,,,,0", "7.5"
            ),
            "row 2 (line 6): 11 fields, expected 9 (truncated or malformed row)",
        ),
        (
            lambda t: t.replace("5,0,0,True,0.5,", '5,0,0,True,"0.5",'),
            "row 1 (line 5): a_mean='\"0.5\"' is not a number",
        ),
        (
            lambda t: t.replace("5,0,0,True,0.5,", "5,0,0,True,NaN,"),
            "row 1 (line 5): a_mean is missing in a measured pose",
        ),
        (
            lambda t: t.replace("7.5,1,180,True,512,3,0,0,1", "7.5,1,180,True,512,3,0,0,1e0"),
            "row 4 (line 8): n='1e0' is not an integer",
        ),
        (
            lambda t: t.replace("7.5,1,180,True,512,3,0,0,1", "7.5,1,180,True,512,3,0,0,99999999999999999999"),
            "row 4 (line 8): n=99999999999999999999 is too large",
        ),
        # several faults: the first a row-by-row reading meets (the lowest row, then the order of its columns)
        (
            lambda t: t.replace("5,1,180,False,,,,,0", "5,1,180,maybe,,,,,x").replace("7.5,0,0,False", "7.5,9,0,False"),
            "row 2 (line 6): measured='maybe' is not True/False",
        ),
        (
            lambda t: t.replace("7.5,1,180,True", "7.5,1,181,True"),
            "row 4 (line 8): angle_deg=181 but row 2 gives orientation_index 1 angle_deg=180",
        ),
    ],
)
def test_malformed_rows_are_named_by_row_and_line(tmp_path, edit, message):
    path = tmp_path / "wall.csv"
    path.write_text(edit(IR_TEXT))
    with pytest.raises(TableError) as exc:
        load_table(path)
    assert one_line(exc) == f"{path}: {message}"


# --------------------------------------------------------------------------------------------- stats.csv

# one row of stats.csv as the hand-written writer formatted it (floats: repr; a 63-bit seed)
STATS_ROW = [3, 3536275800221767126, 0.1 + 0.2, 1 / 3, 0.0, 1e-7, -2.5, 4] + [k / 7 for k in range(16)] + list(range(8))
STATS_LINE = (
    "3,3536275800221767126,0.30000000000000004,0.3333333333333333,0.0,1e-07,-2.5,4,0.0,0.14285714285714285,"
    "0.2857142857142857,0.42857142857142855,0.5714285714285714,0.7142857142857143,0.8571428571428571,1.0,"
    "1.1428571428571428,1.2857142857142858,1.4285714285714286,1.5714285714285714,1.7142857142857142,"
    "1.8571428571428572,2.0,2.142857142857143,0,1,2,3,4,5,6,7\n"
)
STATS_HEADER = ",".join(STATS_COLUMNS) + "\n"
INT_STATS = {"generation", "evaluation_seed", "best_index"} | {c for c in STATS_COLUMNS if c.startswith("best_count_")}


def test_a_stats_row_is_formatted_as_before():
    from evolve.run import _stats_text

    assert len(STATS_ROW) == len(STATS_COLUMNS)
    assert _stats_text([STATS_ROW], header=False) == STATS_LINE
    assert _stats_text([], header=True) == STATS_HEADER


def test_load_stats_gives_the_columns_with_their_dtypes(tmp_path):
    path = tmp_path / "stats.csv"
    path.write_text(STATS_HEADER + STATS_LINE + STATS_LINE.replace("3,", "4,", 1))
    frame = load_stats(path)
    assert frame.shape == (2, len(STATS_COLUMNS)) and list(frame.columns) == list(STATS_COLUMNS)
    for name in STATS_COLUMNS:
        assert frame[name].dtype == (np.int64 if name in INT_STATS else np.float64), name
    assert frame["generation"].tolist() == [3, 4]
    assert [frame[c][0] for c in STATS_COLUMNS] == STATS_ROW and frame["evaluation_seed"][1] == 3536275800221767126
    stats = read_stats(path)
    assert list(stats) == list(STATS_COLUMNS)
    assert all(np.array_equal(stats[c], frame[c].to_numpy()) and stats[c].dtype == frame[c].dtype for c in stats)
    empty = tmp_path / "empty.csv"
    empty.write_text(STATS_HEADER)
    assert load_stats(empty).shape == (0, len(STATS_COLUMNS))


def test_a_runs_stats_read_back_and_format_to_the_same_bytes(tmp_path):
    from evolve import FitnessWeights, GAConfig, Run, RunSpec, make_evaluator, resolve_world
    from evolve.run import _stats_text
    from evolve.sources import load_table_source

    source = load_table_source(default_tables_dir())
    ga = GAConfig(parents=2, offspring=2, generations=3, epochs=1, steps=20, mutation_rate=0.03)
    spec = RunSpec(
        seed=1,
        replicates=1,
        ga=ga,
        fitness=FitnessWeights(),
        tables=source,
        world=resolve_world(),
        date="2026-01-01T00:00:00+00:00",
        command="test",
    )
    with make_evaluator(source.tables, spec.world.json, ga.epochs, ga.steps) as ev:
        best = Run.create(tmp_path / "run", spec).execute(ev)
    path = tmp_path / "run" / "rep00" / "stats.csv"
    frame = load_stats(path)
    assert frame["generation"].tolist() == [0, 1, 2]
    assert frame["best"].iloc[-1] == best[0].provenance["fitness"]
    rows = [list(row) for row in frame.itertuples(index=False)]
    assert _stats_text(rows, header=True) == path.read_text()


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "statistics file not found"),
        ("", "not a stats.csv of this toolkit (unexpected header)"),
        ("a,b\n1,2\n", "not a stats.csv of this toolkit (unexpected header)"),
        (STATS_HEADER + STATS_LINE + "4,5\n", "line 3 has 2 fields, expected 32"),
        (STATS_HEADER + STATS_LINE + "\n" + STATS_LINE, "line 3 has 1 fields, expected 32"),
        (STATS_HEADER + STATS_LINE.replace("\n", ",9\n"), "line 2 has 33 fields, expected 32"),
        (STATS_HEADER + STATS_LINE.replace(",4,", ",4.5,"), "line 2 holds a non-number"),
        (STATS_HEADER + STATS_LINE.replace(",-2.5,", ",,"), "line 2 holds a non-number"),
        # the first fault of the file, whatever its kind
        (STATS_HEADER + STATS_LINE.replace(",-2.5,", ",x,") + "1,2\n", "line 2 holds a non-number"),
        (STATS_HEADER + "1,2\n" + STATS_LINE.replace(",-2.5,", ",x,"), "line 2 has 2 fields"),
        (STATS_HEADER + STATS_LINE + STATS_LINE.replace("\n", ",9\n") + "x\n", "line 3 has 33 fields"),
    ],
)
def test_load_stats_errors_are_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "stats.csv"
    if text is not None:
        path.write_text(text)
    for load in (load_stats, read_stats):
        with pytest.raises(CheckpointError) as exc:
            load(path)
        assert one_line(exc).startswith(f"{path}: ") and message in str(exc.value)


# --------------------------------------------------------------------------------------------- cycle log

# a log as the writer wrote it before the reader went to pandas (the writer itself did not change)
LOG_TEXT = (
    ",".join(CYCLE_COLUMNS) + "\n"
    '0,-1,0,,,0,0,0,prepare,,,,,,,,,,,,,,,,,,,,,,,,"placed, by hand",,,,,,,,,\n'
    "0,0,0.1,0.1,0.012346,0.011,0.0002,0,control,1,2,3,4,5,6,7,1023,3,0,0.5,0.25,0.12346,0,12,6,0,-6,"
    '"N;T,1,G;D,0,-6",,wall_contact,,2,,123.457,45,359.25,,,,,100.5,80\n'
    '0,1,0.2,,,0,0,1,pickup:lower,,,,,,,,,4,1,,,,,,,,,"T,1,G!",timeout,,pickup_attempt;pickup_success,,,,,,,,,,,\n'
)


def write_log(path: Path) -> Path:
    with CycleLog(path) as log:
        log.write(CycleRecord(0, -1, t_s=0.0, phase="prepare", note="placed, by hand"))
        log.write(
            CycleRecord(
                0,
                0,
                t_s=0.1,
                ir=[1, 2, 3, 4, 5, 6, 7, 1023],
                barrier=3,
                holding=False,
                outputs=[0.5, 0.25, 0.123456789, 0.0],
                states=(12, 6),
                speeds=(0, -6),
                commands=["N", "T,1,G", "D,0,-6"],
                judge_events=["wall_contact"],
                cycle_s=0.1,
                work_s=0.0123456789,
                serial_s=0.011,
                jitter_s=0.0002,
                keys=2,
                true_pose=(123.4567891, 45.0, 359.25),
                true_target=(100.5, 80.0),
            )
        )
        log.write(
            CycleRecord(
                0,
                1,
                t_s=0.2,
                phase="pickup:lower",
                barrier=4,
                holding=True,
                commands=["T,1,G!"],
                failed="timeout",
                overrun=True,
                truth_events=["pickup_attempt", "pickup_success"],
            )
        )
    return path


def test_the_cycle_log_is_written_as_before_and_read_back(tmp_path):
    path = write_log(tmp_path / "run.csv")
    assert path.read_text(encoding="utf-8") == LOG_TEXT
    assert list(CYCLE_DTYPES) == list(CYCLE_COLUMNS)
    rows = read_cycle_log(path)
    assert len(rows) == 3 and all(list(r) == list(CYCLE_COLUMNS) for r in rows)
    assert rows[0]["note"] == "placed, by hand" and rows[1]["commands"] == "N;T,1,G;D,0,-6"
    assert rows[2]["truth_events"] == "pickup_attempt;pickup_success" and rows[2]["s0"] == ""


def test_load_cycle_log_gives_typed_columns(tmp_path):
    frame = load_cycle_log(write_log(tmp_path / "run.csv"))
    assert frame.shape == (3, len(CYCLE_COLUMNS)) and list(frame.columns) == list(CYCLE_COLUMNS)
    for name, dtype in CYCLE_DTYPES.items():
        if dtype == "str":
            assert pd.api.types.is_string_dtype(frame[name]), name
        else:
            assert str(frame[name].dtype) == dtype, name
    assert frame["step"].tolist() == [-1, 0, 1] and frame["epoch"].dtype == np.int64
    assert frame["t_s"].tolist() == [0.0, 0.1, 0.2]
    assert math.isnan(frame["cycle_s"][0]) and frame["work_s"][1] == 0.012346
    assert frame["overrun"].tolist() == [False, False, True]
    assert frame["s7"].tolist()[1] == 1023 and frame["s0"].isna().tolist() == [True, False, True]
    assert frame["barrier"].tolist()[1:] == [3, 4] and frame["barrier"].isna()[0]
    assert frame["holding"].isna()[0] and frame["holding"].tolist()[1:] == [False, True]
    assert frame["y_pickup"][1] == 0.12346 and frame["right_speed"][1] == -6
    assert frame["keys"].tolist() == [0, 2, 0]
    assert frame["commands"].str.split(";")[1] == ["N", "T,1,G", "D,0,-6"]
    assert frame["note"].tolist() == ["placed, by hand", "", ""] and frame["failed"][2] == "timeout"
    assert frame.loc[1, ["true_x", "true_y", "true_heading"]].tolist() == [123.457, 45.0, 359.25]
    assert frame["true_x"].isna().tolist() == [True, False, True]


def test_an_old_header_log_loads_with_nan_poses(tmp_path):
    path = tmp_path / "old.csv"
    cells = ["0", "3", "0.3", "", "", "0", "0", "1"] + [""] * (len(CYCLE_COLUMNS_V1) - 9) + ["a note"]
    path.write_text(",".join(CYCLE_COLUMNS_V1) + "\n" + ",".join(cells) + "\n")
    frame = load_cycle_log(path)
    assert list(frame.columns) == list(CYCLE_COLUMNS) and len(frame) == 1
    assert frame[list(POSE_COLUMNS)].isna().all().all() and frame["note"][0] == "a note"
    assert frame["overrun"].tolist() == [True] and frame["s0"].isna()[0] and frame["keys"][0] == 0


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: None, "cycle log not found"),
        (lambda t: "", "empty cycle log"),
        (lambda t: "a,b\n1,2\n", "not a cycle log (unexpected header)"),
        (lambda t: t.replace(",100.5,80\n", ",100.5,80,7\n"), "line 3: 43 cells, expected 42"),
        (lambda t: t.replace(",359.25,,,,,100.5,80\n", ",,,,,100.5,80\n"), "line 3: 41 cells, expected 42"),
        (lambda t: t.replace('"placed, by hand"', "placed, by hand"), "line 2: 43 cells, expected 42"),
        (lambda t: t.replace(',"T,1,G!",', ',"T,1,G!"x,'), "line 4: malformed row"),
        (lambda t: t + "\n", "line 5: 0 cells, expected 42"),
    ],
)
def test_a_malformed_log_is_one_line_naming_file_and_line(tmp_path, edit, message):
    path = tmp_path / "run.csv"
    text = edit(LOG_TEXT)
    if text is not None:
        path.write_text(text)
    for load in (load_cycle_log, read_cycle_log):
        with pytest.raises(HarnessError) as exc:
            load(path)
        assert one_line(exc).startswith(f"{path}: ") and message in str(exc.value)


@pytest.mark.parametrize(
    "column, cell, message",
    [
        ("s3", "4.5", "line 3: s3='4.5' is not an integer or empty"),
        ("epoch", "", "line 3: epoch='' is not an integer"),
        ("t_s", "soon", "line 3: t_s='soon' is not a number"),
        ("overrun", "yes", "line 3: overrun='yes' is not 0 or 1"),
        ("holding", "2", "line 3: holding='2' is not 0, 1 or empty"),
        ("keys", "-", "line 3: keys='-' is not an integer or empty"),
    ],
)
def test_a_cell_of_the_wrong_type_is_named(tmp_path, column, cell, message):
    rows = list(csv.reader(io.StringIO(LOG_TEXT)))
    rows[2][CYCLE_COLUMNS.index(column)] = cell
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    path = tmp_path / "run.csv"
    path.write_text(out.getvalue())
    with pytest.raises(HarnessError) as exc:
        load_cycle_log(path)
    assert one_line(exc) == f"{path}: {message}"
    assert len(read_cycle_log(path)) == 3  # the text reader does not look at the cells


def test_the_docs_describe_every_loader():
    docs = Path(__file__).resolve().parents[1] / "docs"
    for page, names in {
        "tables.md": ("load_ir_frame", "load_motor_frame", "load_table_frame"),
        "evolution.md": ("load_stats",),
        "harness.md": ("load_cycle_log",),
    }.items():
        text = (docs / page).read_text()
        assert "Analysing the files with pandas" in text, page
        for name in names:
            assert name in text, (page, name)
