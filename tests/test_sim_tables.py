"""Tables for the simulator: the checks of SimTables, and loading CSV sets, .sam folders and the defaults."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.errors import TableError
from calibration.tables import IRTable, MotorTable
from simulator import SimTables, SimulatorError, load_sam_tables, load_tables

from test_sim_support import constant_ir, encoded_ir, hand_motor


def test_incomplete_or_odd_tables_are_refused():
    wall, target, motor = constant_ir("wall", 10), constant_ir("target", 10), hand_motor()
    blank = IRTable.blank("wall")
    with pytest.raises(SimulatorError, match="incomplete: 3600 of 3600 poses not measured"):
        SimTables(wall=blank, target=target, motor=motor)
    six = IRTable(
        object="target",
        distances_mm=[5.0, 7.0],
        angles_deg=[0.0, 180.0],
        mean=np.zeros((2, 2, 6)),
        std=np.zeros((2, 2, 6)),
        count=np.ones((2, 2, 6), dtype=int),
        measured=np.ones((2, 2), bool),
        sensor_names=tuple(f"s{i}" for i in range(6)),
        sensor_positions=("x",) * 6,
    )
    with pytest.raises(SimulatorError, match="6 sensors"):
        SimTables(wall=wall, target=six, motor=motor)
    uneven = IRTable(
        object="target",
        distances_mm=[5.0, 7.0],
        angles_deg=[0.0, 100.0],
        mean=np.zeros((2, 2, 8)),
        std=np.zeros((2, 2, 8)),
        count=np.ones((2, 2, 8), dtype=int),
        measured=np.ones((2, 2), bool),
    )
    with pytest.raises(SimulatorError, match="even grid"):
        SimTables(wall=wall, target=uneven, motor=motor)
    single = encoded_ir("target", (2, 3), distances=[5.0])
    with pytest.raises(SimulatorError, match="at least 2 distances"):
        SimTables(wall=wall, target=single, motor=motor)
    holes = MotorTable.blank([-1, 1])
    holes.record_cell(0, 0, [1.0], [0.0], [0.0])
    with pytest.raises(SimulatorError, match="fill them"):
        SimTables(wall=wall, target=target, motor=holes)
    assert SimTables(wall=wall, target=target, motor=holes.filled()).n_left == 2
    with pytest.raises(SimulatorError, match="must be an IRTable"):
        SimTables(wall="wall.csv", target=target, motor=motor)


def test_kernel_arrays_are_normalised_and_clockwise():
    t = SimTables(
        wall=encoded_ir("wall", (0, 1), convention="counterclockwise"),
        target=encoded_ir("target", (2, 3)),
        motor=hand_motor(),
    )
    irw, irt, dw, dt, meta, motor = t.kernel_arrays("nearest")
    assert irw.shape == (20, 180, 8) and irw[3, 7, 1] == pytest.approx(8 / 1023)
    assert dw[-1] == 45.0 and meta[0, 1] == 2.0 and meta[0, 2] == 44.0 and meta[0, 3] == 180
    assert t.kernel_arrays("floor")[4][0, 2] == 45.0
    assert motor.shape == (8, 5, 5) and motor[2, 0, 4] == pytest.approx(np.radians(8.0))


@pytest.mark.real_sweeps
def test_csv_folder_and_sam_folder_load(tmp_path, real_sweeps):
    """The real Evorobot sweeps (wall.sam, small.sam, motor.sam) load, and give the same arrays as CSV."""
    folder = real_sweeps
    from_sam = load_sam_tables(folder)
    assert "small.sam" in from_sam.source and from_sam.n_left == 25
    from_sam.wall.save(tmp_path / "wall.csv")
    from_sam.target.save(tmp_path / "target.csv")
    from_sam.motor.save(tmp_path / "motor.csv")
    from_csv = load_tables(tmp_path)
    for a, b in zip(from_csv.kernel_arrays(), from_sam.kernel_arrays(), strict=False):
        np.testing.assert_array_equal(a, b)
    assert load_tables(folder).source == from_sam.source  # a folder of .sam files works too


def test_missing_files_are_named(tmp_path):
    with pytest.raises(SimulatorError, match="table folder not found"):
        load_tables(tmp_path / "nowhere")
    (tmp_path / "wall.sam").write_text("")
    with pytest.raises(SimulatorError, match="missing target.sam or small.sam, motor.sam"):
        load_sam_tables(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(TableError, match="missing wall.csv"):
        load_tables(empty)


def test_embedded_defaults_or_a_clear_error():
    from calibration.tables import TABLE_SET_FILES, default_tables_dir

    folder = default_tables_dir()
    if all((folder / f).is_file() for f in TABLE_SET_FILES.values()):
        t = load_tables()
        assert "embedded default tables" in t.source and t.wall.n_sensors == 8
    else:
        with pytest.raises(TableError, match="missing"):
            load_tables()
