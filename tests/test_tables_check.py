"""`khepera tables check` and `khepera tables refine`: the robot's readings against the tables at its true poses,
and the tables moved towards them (harness.tablecheck, harness.refine).

The logs come from the download harness on the in-process mock robot (mock://, virtual clock) driven by a hand-made
wall avoider, once as the mock is (the default tables were swept from it) and once with a mock whose IR detector
has another gain (``MockConfig.ir_response_max``: its readings are about 3/4 of the default mock's); a few logs
are written by hand where a figure must be exact.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from calibration.tables import IRTable, file_sha256, load_ir_table, save_table
from harness.cycle import DownloadConfig, DownloadRun
from harness.cyclelog import CycleLog, CycleRecord
from harness.errors import HarnessError
from harness.genome import HarnessGenome
from harness.placement import SupervisorPlacer, find_supervisor
from harness.refine import has_no_counts, refine_tables
from harness.tablecheck import (
    check_tables,
    objects_in_range,
    predict,
    read_log_cycles,
    resolve_world,
)
from khepera_cli.tables_cmd import app
from khepera_hw import Khepera, LinkConfig
from simulator.tables import load_tables
from simulator.world import World

from support import assert_fails

runner = CliRunner()
WORLD = World.paper()
#: a wall avoider (not evolved): both wheels forward; an obstacle ahead turns it right, one on a side turns it
#: away; never picks up or releases. It wanders the arena and meets single walls from every side.
AVOIDER = np.array([5, 5, 6, -6, 0, -8, -8, -6, 6, 0] + [0] * 10 + [1.2, 1.2, -20, -20], dtype=float)
GAIN_RESPONSE_MAX = 1200.0  # the default mock's detector reads up to 1600 (docs/mock-physics.md)


def _robot(response_max=None):
    config = LinkConfig(retries=3, reply_timeout=0.3)
    if response_max is None:
        return Khepera.open("mock://?seed=3", link_config=config)
    from mock_robot.config import MockConfig
    from mock_robot.physics import RobotModel
    from mock_robot.urlhandler.protocol_mock import Serial

    model = RobotModel(dataclasses.replace(MockConfig(), ir_response_max=response_max), seed=3)
    robot = Khepera(Serial("mock://?seed=3", model=model, timeout=0.01), link_config=config, name="mock, other gain")
    robot.connect()
    return robot


def make_log(
    folder: Path, name: str, tables, *, seed: int, response_max=None, epochs: int = 2, steps: int = 300
) -> Path:
    robot = _robot(response_max)
    try:
        sup = find_supervisor(robot)
        log = CycleLog(folder / f"{name}.csv")
        summary = DownloadRun(
            robot,
            HarnessGenome(weights=AVOIDER, path="avoider", threshold=0.5),
            tables,
            WORLD,
            DownloadConfig(epochs=epochs, steps=steps, seed=seed),
            log,
            placer=SupervisorPlacer(sup),
            supervisor=sup,
        ).run()
    finally:
        robot.close()
    assert summary["status"] == "completed", summary["message"]
    return folder / f"{name}.csv"


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    return load_tables(default_tables_dir)


@pytest.fixture(scope="module")
def logs(tmp_path_factory, tables):
    folder = tmp_path_factory.mktemp("logs")
    return {
        "plain": make_log(folder, "plain", tables, seed=1),
        "gain1": make_log(folder, "gain1", tables, seed=1, response_max=GAIN_RESPONSE_MAX),
        "gain2": make_log(folder, "gain2", tables, seed=2, response_max=GAIN_RESPONSE_MAX),
        "gain3": make_log(folder, "gain3", tables, seed=3, response_max=GAIN_RESPONSE_MAX),
    }


def cycles_of(*paths, **kwargs):
    out = [read_log_cycles(p, **kwargs) for p in paths]
    world, _ = resolve_world(out)
    return out, world


# ------------------------------------------------------------------------------------------- hand-written logs


def write_log(path: Path, rows, *, summary=None, poses=True) -> Path:
    """A cycle log of control cycles ``rows`` = [(x, y, heading, readings, events, note)], 0.1 s apart."""
    log = CycleLog(path)
    log.write(CycleRecord(0, -1, t_s=0.0, phase="prepare"))
    for k, (x, y, h, ir, events, note) in enumerate(rows):
        log.write(
            CycleRecord(
                0,
                k,
                t_s=0.1 * k,
                work_s=0.001,
                ir=list(ir),
                truth_events=list(events),
                note=note,
                true_pose=(x, y, h) if poses else None,
            )
        )
    log.close()
    if summary is not None:
        log.write_summary(summary)
    return path


def summary_for(target=(500.0, 175.0), world="paper"):
    return {
        "world": world,
        "placement": "supervisor",
        "ground_truth": "mock supervisor",
        "per_epoch": [{"epoch": 0, "start": {"target_x": target[0], "target_y": target[1]}}],
    }


LEFT_WALL_POSE = (27.5 + 15.0, 175.0, 90.0)  # 15 mm from the left wall, facing +y: the wall on the robot's left


# ------------------------------------------------------------------------------------------- the check


def test_the_prediction_is_the_sum_of_the_table_cells_in_range(logs, tables):
    (log,), world = cycles_of(logs["plain"])
    pred = predict(log, tables, world)
    objs = objects_in_range(log, tables, world)
    irw, irt = (a[..., :8] for a in tables.kernel_arrays()[:2])
    total = np.zeros_like(pred)
    for k, cells in enumerate(objs.cells):
        for obj, d, o in cells:
            total[k] += (irw if obj == 0 else irt)[d, o]
    assert np.allclose(np.minimum(total, 1.0) * 1023, pred, atol=1e-9)
    counts = np.bincount(objs.n_objects, minlength=3)
    assert counts[0] > 50 and counts[1] > 100 and counts[2:].sum() > 0  # nothing, one object, a corner
    assert np.all((objs.nearest >= 0) == (objs.n_objects > 0))


def test_a_wall_on_the_robots_left_is_the_cell_the_sweep_measured_there(tmp_path, tables):
    reading = [900, 20, 0, 0, 0, 0, 0, 30]
    path = write_log(tmp_path / "one.csv", [(*LEFT_WALL_POSE, reading, [], "")], summary=summary_for())
    (log,), world = cycles_of(path)
    objs = objects_in_range(log, tables, world)
    assert objs.cells == [[(0, 5, 135)]]  # wall; 15 mm = distance index 5; 270 deg clockwise = index 135
    assert objs.gap_mm[0] == pytest.approx(15.0) and objs.angle_cw_deg[0] == pytest.approx(270.0)
    cw = tables.wall.to_convention("clockwise")
    assert np.allclose(predict(log, tables, world)[0], cw.mean[5, 135])


def test_check_bins_the_errors_by_the_nearest_object(logs, tables, tmp_path):
    cyc, world = cycles_of(logs["plain"])
    result = check_tables(cyc, tables, world, distance_bin_mm=4, angle_bin_deg=30, min_count=5)
    assert result.cycles == cyc[0].n == 600
    b = result.bins
    assert set(b["object"]) <= {"wall", "target", "none"} and "wall" in set(b["object"])
    for sensor in ("s0", "s7"):
        assert b.loc[b["sensor"] == sensor, "n"].sum() == result.cycles  # every cycle in one bin per sensor
    assert np.allclose(b["mean_error"], b["robot_mean"] - b["tables_mean"])
    assert np.all(b["rms"] + 1e-9 >= b["mean_error"].abs())
    walls = b[b["object"] == "wall"]
    assert walls["gap_lo_mm"].min() >= 0 and walls["gap_hi_mm"].max() <= 48
    assert set(walls["angle_deg"]) <= set(np.arange(-180, 180, 30.0))
    worst = result.worst(5)
    assert len(worst) == 5 and (worst["n"] >= 5).all()
    assert list(worst["mean_error"].abs()) == sorted(worst["mean_error"].abs(), reverse=True)
    assert worst["mean_error"].abs().iloc[0] == b.loc[b["n"] >= 5, "mean_error"].abs().max()
    per = result.per_sensor.set_index("sensor")
    assert per.loc["all", "in_range_n"] == 8 * int((b[(b.sensor == "s0") & (b.object != "none")]["n"]).sum())
    # the default tables were swept from this mock (another robot of it): they agree within a few tens of counts
    assert 5 < result.rms_in_range < 60

    written = result.save(tmp_path / "out", top=5)
    names = sorted(p.name for p in written)
    assert names == ["check.csv", "check.json", "check_target.png", "check_wall.png"] or names == [
        "check.csv",
        "check.json",
        "check_wall.png",
    ]
    for png in (p for p in written if p.suffix == ".png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "out" / "check.json").read_text())
    assert data["format"] == "khepera-hil tables check" and data["format_version"] == 1
    assert data["provenance"]["logs"][0]["sha256"] == file_sha256(logs["plain"])
    assert len(data["worst"]) == 5 and data["cycles"] == 600
    import pandas as pd

    assert len(pd.read_csv(tmp_path / "out" / "check.csv", comment="#")) == len(b)


def test_check_sees_a_robot_whose_sensors_read_lower(logs, tables):
    plain = check_tables(cycles_of(logs["plain"])[0], tables, WORLD)
    other = check_tables(cycles_of(logs["gain1"])[0], tables, WORLD)
    front = ["s1", "s2", "s3", "s4"]
    p = plain.per_sensor.set_index("sensor").loc[front]
    o = other.per_sensor.set_index("sensor").loc[front]
    assert (o["in_range_mean_error"] < p["in_range_mean_error"]).all()
    assert o["in_range_mean_error"].sum() < p["in_range_mean_error"].sum() - 20
    assert other.rms_in_range > plain.rms_in_range + 5


def test_check_with_a_tracker_file_gives_what_the_supervisor_columns_give(logs, tables, tmp_path):
    """A real robot's log has no pose columns: the tracker's file (here written from the supervisor's poses,
    with the times of another clock) gives the same poses, hence the same figures."""
    offset = 1000.0
    with open(logs["plain"], newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    ix, iy, ih, it, iw = (head.index(c) for c in ("true_x", "true_y", "true_heading", "t_s", "work_s"))
    with open(tmp_path / "poses.csv", "w", newline="") as fh:
        fh.write("time,x,y,heading\n")
        for r in rows[1:]:
            if r[ix]:
                fh.write(f"{float(r[it]) + float(r[iw] or 0) + offset!r},{r[ix]},{r[iy]},{r[ih]}\n")
    for r in rows[1:]:
        r[ix] = r[iy] = r[ih] = ""
    real = tmp_path / "real.csv"
    with open(real, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)
    (tmp_path / "real.json").write_bytes(Path(logs["plain"]).with_suffix(".json").read_bytes())

    with pytest.raises(HarnessError, match=r"no true poses .* --poses"):
        read_log_cycles(real)
    tracked = read_log_cycles(real, poses=tmp_path / "poses.csv", poses_time_offset=offset)
    sup = read_log_cycles(logs["plain"])
    # the run's first reading comes before the tracker's first pose: left out; at every other epoch's first
    # reading the tracker interpolates from the previous epoch's last pose, the supervisor columns take the
    # epoch's own first one; every other pose is the same interpolation of the same poses
    assert tracked.n == sup.n - 1 and tracked.left_out == {"outside the pose file's time span": 1}
    later = np.r_[False, np.diff(sup.epoch[1:]) == 0]
    assert np.allclose(tracked.pose[later], sup.pose[1:][later], atol=1e-6)
    a = check_tables([tracked], tables, WORLD).rms_in_range
    b = check_tables([sup], tables, WORLD).rms_in_range
    assert a == pytest.approx(b, rel=0.02)
    assert "tracker file" in tracked.pose_source


# ------------------------------------------------------------------------------------------- the target


def test_the_target_follows_the_placements_and_the_events(tmp_path):
    def row(events=(), note=""):
        return (300.0, 175.0, 0.0, [0] * 8, list(events), note)

    rows = [row(), row(), row(), row(["pickup_success"]), row()]
    rows += [row(["release_outside"], "supervisor could not put a new target at (9.0, 9.0): overlaps"), row()]
    rows += [row([], "supervisor put a new target at (450.0, 100.0)"), row()]
    rows += [row(["target_displaced"]), row()]  # pushed or knocked: where to is not known
    path = write_log(tmp_path / "t.csv", rows, summary=summary_for(target=(100.0, 80.0)))
    log = read_log_cycles(path)
    assert list(log.step) == [0, 1, 2, 3, 4, 5, 6, 7, 8]
    assert log.left_out == {"target's position unknown": 2}
    assert np.allclose(log.target[:3], [100.0, 80.0])
    assert np.isnan(log.target[3:8]).all()  # held, then out of the arena and not put back at once
    assert np.allclose(log.target[8], [450.0, 100.0])  # put back: from the next cycle on
    none = read_log_cycles(path, target="none")
    assert none.n == 11 and np.isnan(none.target).all()


def test_a_log_without_placements_needs_target_none(tmp_path):
    path = write_log(tmp_path / "n.csv", [(300.0, 175.0, 0.0, [0] * 8, [], "")], summary=None)
    with pytest.raises(HarnessError, match=r"target's position unknown.*--target none"):
        read_log_cycles(path)
    assert read_log_cycles(path, target="none").n == 1


# ------------------------------------------------------------------------------------------- refine


def test_refine_merges_a_cell_with_the_sweep_weighted_by_their_counts(tmp_path, tables):
    readings = np.array([[900, 20, 0, 0, 0, 0, 0, 30], [880, 26, 2, 0, 0, 0, 0, 36], [910, 23, 1, 0, 0, 1, 0, 33]])
    rows = [(*LEFT_WALL_POSE, r, [], "") for r in readings]
    path = write_log(tmp_path / "cell.csv", rows, summary=summary_for())
    cyc, world = cycles_of(path)
    cw = tables.wall.to_convention("clockwise")
    m_s, sd_s, n_s = cw.mean[5, 135], cw.std[5, 135], int(cw.count[5, 135, 0])
    assert n_s == 5  # the embedded sweep: 5 readings a pose

    ref = refine_tables(cyc, tables, world, command="test")
    new = ref.wall.to_convention("clockwise")
    expect = (n_s * m_s + 3 * readings.mean(axis=0)) / (n_s + 3)
    assert np.allclose(new.mean[5, 135], expect)
    pooled = np.sqrt((n_s * (sd_s**2 + m_s**2) + (readings**2).sum(axis=0)) / (n_s + 3) - expect**2)
    assert np.allclose(new.std[5, 135], pooled)
    assert (new.count[5, 135] == n_s + 3).all()
    others = np.ones(cw.measured.shape, dtype=bool)
    others[5, 135] = False
    for name in ("mean", "std", "count"):  # nothing else moved, nor the target table
        assert np.array_equal(getattr(new, name)[others], getattr(cw, name)[others])
        assert np.array_equal(getattr(ref.target, name), getattr(tables.target, name))
    assert ref.cells_moved("wall") == 1 and ref.cells_moved("target") == 0
    assert "the table's own count n" in ref.weights["wall"]

    two = refine_tables(cyc, tables, world, sweep_weight=2).wall.to_convention("clockwise")
    assert np.allclose(two.mean[5, 135], (2 * m_s + 3 * readings.mean(axis=0)) / 5)
    assert (two.count[5, 135] == n_s + 3).all()  # the count column counts readings; the weight only weighs
    assert ref.wall.angle_convention == tables.wall.angle_convention


def test_refine_says_which_weight_a_table_without_counts_gets(tmp_path, tables, default_tables_dir):
    sam_like = IRTable(
        object="wall",
        distances_mm=tables.wall.distances_mm,
        angles_deg=tables.wall.angles_deg,
        mean=np.round(tables.wall.mean),
        std=np.zeros(tables.wall.shape),
        count=np.ones(tables.wall.shape, dtype=np.int64),
        measured=tables.wall.measured,
        angle_convention=tables.wall.angle_convention,
        provenance={"source": {"format": "sam"}},
    )
    assert has_no_counts(sam_like) and not has_no_counts(tables.wall)
    folder = tmp_path / "samlike"
    save_table(sam_like, folder / "wall.csv")
    for name in ("target.csv", "motor.csv"):
        (folder / name).write_bytes((default_tables_dir / name).read_bytes())
    path = write_log(
        tmp_path / "cell.csv", [(*LEFT_WALL_POSE, [900, 20, 0, 0, 0, 0, 0, 30], [], "")], summary=summary_for()
    )
    cyc, world = cycles_of(path)
    ref = refine_tables(cyc, load_tables(folder), world)
    assert "records no sweep counts" in ref.weights["wall"] and "1 reading" in ref.weights["wall"]
    new = ref.wall.to_convention("clockwise")
    old = sam_like.to_convention("clockwise")
    assert np.allclose(new.mean[5, 135], (old.mean[5, 135] + np.array([900, 20, 0, 0, 0, 0, 0, 30])) / 2)


def test_refine_moves_the_tables_towards_the_robot_and_the_check_error_down(logs, tables, tmp_path):
    cyc, world = cycles_of(logs["gain1"], logs["gain2"])
    ref = refine_tables(cyc, tables, world, command="test")
    written = ref.save(tmp_path / "refined")
    assert sorted(p.name for p in written) == ["motor.csv", "target.csv", "wall.csv"]
    refined = load_tables(tmp_path / "refined")  # what khepera evolve --tables loads

    moved = ref.log_counts["wall"] > 0
    assert ref.cells_moved("wall") > 100 and ref.cells_moved("target") > 10
    assert np.array_equal(refined.wall.mean[~moved], tables.wall.mean[~moved])
    assert np.array_equal(refined.wall.count[~moved], tables.wall.count[~moved])
    assert (refined.wall.count[moved][:, 0] == tables.wall.count[moved][:, 0] + ref.log_counts["wall"][moved]).all()
    # the mock's IR reads lower: the cells that saw it went down on the whole
    assert refined.wall.mean[moved].sum() < tables.wall.mean[moved].sum() - 1000
    assert refined.motor == tables.motor

    before = check_tables(cyc, tables, world)
    after = check_tables(cyc, refined, world)
    assert after.rms_in_range < 0.85 * before.rms_in_range
    held_out, _ = cycles_of(logs["gain3"])
    assert check_tables(held_out, refined, world).rms_in_range < check_tables(held_out, tables, world).rms_in_range

    prov = load_ir_table(tmp_path / "refined" / "wall.csv").provenance
    for key, value in tables.wall.provenance.items():  # the sweep's provenance kept
        assert prov[key] == value
    entry = prov["refinements"][-1]
    assert [g["sha256"] for g in entry["logs"]] == [file_sha256(logs["gain1"]), file_sha256(logs["gain2"])]
    assert entry["cells_moved"] == int(moved.sum()) and entry["readings_used"] == int(ref.log_counts["wall"].sum())
    assert sum(c[2] for c in entry["cells"]) == entry["readings_used"]
    assert sum(g["readings"] for g in entry["logs"]) == entry["readings_used"]
    assert entry["weight"].startswith("per cell") and entry["command"] == "test"

    again = refine_tables(held_out, refined, world)  # a second refinement is added, not replacing the first
    assert len(again.wall.provenance["refinements"]) == 2


def test_refine_with_min_readings_moves_only_well_seen_cells(logs, tables):
    cyc, world = cycles_of(logs["gain1"])
    all_cells = refine_tables(cyc, tables, world)
    strict = refine_tables(cyc, tables, world, min_readings=3)
    assert 0 < strict.cells_moved("wall") < all_cells.cells_moved("wall")
    assert (strict.log_counts["wall"][strict.log_counts["wall"] > 0] >= 3).all()


# ------------------------------------------------------------------------------------------- errors


def test_a_log_that_is_not_a_cycle_log_is_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("hello,world\n1,2\n")
    with pytest.raises(HarnessError, match="not a cycle log"):
        read_log_cycles(bad)
    with pytest.raises(HarnessError, match="not found"):
        read_log_cycles(tmp_path / "missing.csv")


def test_a_world_other_than_the_logs_is_refused(tmp_path):
    path = write_log(tmp_path / "w.csv", [(300.0, 175.0, 0.0, [0] * 8, [], "")], summary=summary_for())
    big = World.paper().override({"arena.width_mm": 800.0, "arena.height_mm": 600.0})
    big = dataclasses.replace(big, name="big")
    big.save(tmp_path / "big.json")
    with pytest.raises(HarnessError, match=r"run in world 'paper'.*another arena"):
        resolve_world([read_log_cycles(path)], tmp_path / "big.json")
    same, notes = resolve_world([read_log_cycles(path)], "evorobot")  # the same arena and bodies: a note
    assert same.name == "evorobot" and "same arena" in notes[0]
    outside = write_log(tmp_path / "o.csv", [(700.0, 175.0, 0.0, [0] * 8, [], "")], summary=summary_for())
    with pytest.raises(HarnessError, match="outside world 'paper'"):
        resolve_world([read_log_cycles(outside)])


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_cli_errors_are_one_line(tmp_path, default_tables_dir):
    no_pose = write_log(tmp_path / "np.csv", [(300.0, 175.0, 0.0, [0] * 8, [], "")], summary=summary_for(), poses=False)
    assert_fails(run("check", no_pose, "--tables", default_tables_dir), "np.csv", "no true poses", "--poses")
    bad = tmp_path / "bad.csv"
    bad.write_text("not,a,log\n")
    assert_fails(run("check", bad, "--tables", default_tables_dir), "bad.csv", "not a cycle log")
    ok = write_log(tmp_path / "ok.csv", [(*LEFT_WALL_POSE, [900] + [0] * 7, [], "")], summary=summary_for())
    seven = tmp_path / "seven"
    t = IRTable.blank("wall", n_orientations=4, sensor_names=[f"s{i}" for i in range(7)], sensor_positions=["x"] * 7)
    for d in range(t.n_distances):
        for o in range(4):
            t.record_pose(d, o, [0] * 7)
    save_table(t, seven / "wall.csv")
    for name in ("target.csv", "motor.csv"):
        (seven / name).write_bytes((default_tables_dir / name).read_bytes())
    assert_fails(run("check", ok, "--tables", seven), "target.csv", "differ from wall.csv")
    assert_fails(run("check", ok, "--tables", default_tables_dir, "--world", "nowhere"), "nowhere")
    assert_fails(
        run("check", ok, "--tables", default_tables_dir, "--poses", tmp_path / "a.csv", "--poses", tmp_path / "b.csv"),
        "--poses",
        "2 pose files for 1 logs",
    )
    assert_fails(run("check", ok, "--tables", default_tables_dir, "--poses", tmp_path / "none.csv"), "none.csv")
    assert_fails(
        run("refine", ok, "--tables", default_tables_dir, "--out", default_tables_dir), "is the --tables folder"
    )
    assert_fails(run("check", ok, "--tables", default_tables_dir, "--angle-bin", "7"), "angle_bin_deg")


def test_cli_check_and_refine(logs, default_tables_dir, tmp_path):
    result = run("check", logs["gain1"], "--tables", default_tables_dir, "--out", tmp_path / "c", "--top", "3")
    assert result.exit_code == 0, result.output
    assert "disagree most" in result.output and "wrote" in result.output
    assert (tmp_path / "c" / "check_wall.png").is_file() and (tmp_path / "c" / "check.json").is_file()

    out = tmp_path / "refined"
    result = run("refine", logs["gain1"], logs["gain2"], "--tables", default_tables_dir, "--out", out)
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    before, after = (
        float(v) for v in re.findall(r"check RMS in range on these logs: (\d+\.\d) with .*, (\d+\.\d) with", text)[0]
    )
    assert after < before
    assert "cells moved" in result.output and "weight: per cell" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["motor.csv", "target.csv", "wall.csv"]
    assert_fails(
        run("refine", logs["gain1"], "--tables", default_tables_dir, "--out", out), "already exists", "--force"
    )
    again = run("refine", logs["gain1"], "--tables", default_tables_dir, "--out", out, "--force")
    assert again.exit_code == 0, again.output
    shown = run("show", out / "wall.csv")
    assert shown.exit_code == 0 and "provenance.refinements.0.cells_moved" in shown.output.replace("\n", "")
    assert math.isfinite(before)


def test_target_columns_in_a_log_give_the_target_directly():
    """A log with the target's true position per cycle (empty when not on the floor) needs no reconstruction."""
    import pandas as pd

    from harness.tablecheck import TARGET_COLUMNS, _targets_from_log

    frame = pd.DataFrame({TARGET_COLUMNS[0]: [100.0, np.nan, 450.0], TARGET_COLUMNS[1]: [80.0, np.nan, 100.0]})
    xy, unknown, source = _targets_from_log(frame, None, Path("run.csv"))
    assert np.allclose(xy[[0, 2]], [[100.0, 80.0], [450.0, 100.0]]) and np.isnan(xy[1]).all()
    assert not unknown.any() and "target columns" in source


def test_the_first_cycles_after_a_procedure_are_counted_and_left_out_of_a_refine(tmp_path, tables):
    """The arm may still be rising after a pick-up or release: the check shows those cycles apart, the refine
    leaves out the first ``skip_after_procedure`` of them."""
    reading = [900, 20, 0, 0, 0, 0, 0, 30]
    log = CycleLog(tmp_path / "p.csv")
    log.write(CycleRecord(0, -1, t_s=0.0, phase="prepare"))
    for k in range(11):
        busy = 3 <= k <= 5
        log.write(
            CycleRecord(
                0,
                k,
                t_s=0.1 * k,
                work_s=0.001,
                phase="pickup:lower" if busy else "control",
                ir=None if busy else reading,
                true_pose=LEFT_WALL_POSE,
            )
        )
    log.close()
    log.write_summary(summary_for())
    cyc, world = cycles_of(tmp_path / "p.csv")
    assert list(cyc[0].step) == [0, 1, 2, 6, 7, 8, 9, 10]
    assert list(cyc[0].since_procedure[3:]) == [1, 2, 3, 4, 5] and (cyc[0].since_procedure[:3] > 1000).all()
    after = check_tables(cyc, tables, world).after_procedure.set_index("since")
    assert list(after["n"]) == [1, 1, 1, 1, 1, 3]
    ref = refine_tables(cyc, tables, world)
    assert ref.cycles_used == 5 and ref.cycles_left_out == {"within 3 cycles after a pick-up or release": 3}
    assert ref.log_counts["wall"].sum() == 5
    assert refine_tables(cyc, tables, world, skip_after_procedure=0).cycles_used == 8
