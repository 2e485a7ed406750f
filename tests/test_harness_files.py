"""The harness's files: the cycle log and its summary, the genome loader, tables and world resolution."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from evolve.errors import GenomeError
from harness.cyclelog import (
    CYCLE_COLUMNS,
    CYCLE_COLUMNS_V1,
    CYCLE_COLUMNS_V2,
    CYCLE_COLUMNS_V3,
    DELAY_COLUMNS,
    ENCODER_COLUMNS,
    POSE_COLUMNS,
    TARGET_COLUMNS,
    CycleLog,
    CycleRecord,
    load_cycle_log,
    read_cycle_log,
    summary_path_for,
)
from harness.errors import HarnessError
from harness.genome import HarnessGenome, find_run_manifest, load_harness_genome
from harness.setup import check_motor_states, default_log_path, tables_for_genome, world_for_genome
from simulator.controller import random_weights
from simulator.network import PAPER

from support import write_genome


def change_one_value(path):
    """Rewrite a table file with one value changed (still a valid table, other SHA-256)."""
    from calibration.tables import MotorTable, load_table, save_table

    table = load_table(path)
    if isinstance(table, MotorTable):
        table.forward_mm[0, 0] += 0.5
    else:
        table.mean[0, 0, 0] = 1.0 if table.mean[0, 0, 0] != 1.0 else 2.0
    save_table(table, path)


# ------------------------------------------------------------------------------------------ cycle log


def test_each_row_is_on_disk_as_soon_as_it_is_written(tmp_path):
    log = CycleLog(tmp_path / "run.csv")
    rec = CycleRecord(
        0,
        0,
        t_s=0.1,
        ir=[1, 2, 3, 4, 5, 6, 7, 8],
        barrier=3,
        holding=False,
        outputs=[0.5, 0.25, 0.1, 0.0],
        states=(12, 6),
        speeds=(0, -6),
        commands=["N", "T,1,G", "D,0,-6"],
        judge_events=["wall_contact"],
        cycle_s=0.1,
        work_s=0.012,
        serial_s=0.011,
    )
    log.write(rec)
    rows = read_cycle_log(tmp_path / "run.csv")  # read while the log is still open
    assert len(rows) == 1
    row = rows[0]
    assert row["s7"] == "8" and row["barrier"] == "3" and row["holding"] == "0"
    assert row["commands"] == "N;T,1,G;D,0,-6" and row["judge_events"] == "wall_contact"
    assert float(row["y_right"]) == 0.25 and row["right_speed"] == "-6"
    # a procedure cycle has no IR reading: empty cells, not zeros
    log.write(CycleRecord(0, 1, t_s=0.2, phase="pickup:lower", barrier=4, commands=["T,1,G"]))
    rows = read_cycle_log(tmp_path / "run.csv")
    assert rows[1]["s0"] == "" and rows[1]["phase"] == "pickup:lower" and rows[1]["y_left"] == ""
    log.close()
    log.close()  # idempotent


def test_the_true_pose_goes_after_the_first_columns_and_is_empty_without_a_supervisor(tmp_path):
    assert CYCLE_COLUMNS_V2[-3:] == POSE_COLUMNS == ("true_x", "true_y", "true_heading")
    assert CYCLE_COLUMNS_V2[:-3] == CYCLE_COLUMNS_V1
    log = CycleLog(tmp_path / "run.csv")
    log.write(CycleRecord(0, 0, t_s=0.0, true_pose=(123.4567891, 45.0, 359.25)))
    log.write(CycleRecord(0, 1, t_s=0.1))  # a real robot: no supervisor, no pose
    log.close()
    header = (tmp_path / "run.csv").read_text().splitlines()[0]
    assert ",note,true_x,true_y,true_heading," in header
    rows = read_cycle_log(tmp_path / "run.csv")
    assert (rows[0]["true_x"], rows[0]["true_y"], rows[0]["true_heading"]) == ("123.457", "45", "359.25")
    assert (rows[1]["true_x"], rows[1]["true_y"], rows[1]["true_heading"]) == ("", "", "")


def test_a_log_with_the_old_header_is_still_read_with_empty_pose_cells(tmp_path):
    old = tmp_path / "old.csv"
    cells = ["0", "3", "0.3"] + [""] * (len(CYCLE_COLUMNS_V1) - 4) + ["a note"]
    old.write_text(",".join(CYCLE_COLUMNS_V1) + "\n" + ",".join(cells) + "\n")
    rows = read_cycle_log(old)
    assert len(rows) == 1 and rows[0]["step"] == "3" and rows[0]["note"] == "a note"
    assert set(rows[0]) == set(CYCLE_COLUMNS) and rows[0]["true_x"] == rows[0]["true_heading"] == ""
    assert rows[0]["enc_left"] == rows[0]["link_delay_s"] == ""
    # an old-header log whose rows carry the new cells is malformed, and so is a new header with old rows
    old.write_text(",".join(CYCLE_COLUMNS_V1) + "\n" + ",".join(cells + ["1", "2", "3"]) + "\n")
    with pytest.raises(HarnessError, match="line 2: 36 cells, expected 33"):
        read_cycle_log(old)
    old.write_text(",".join(CYCLE_COLUMNS) + "\n" + ",".join(cells) + "\n")
    with pytest.raises(HarnessError, match=f"line 2: 33 cells, expected {len(CYCLE_COLUMNS)}"):
        read_cycle_log(old)


def test_a_log_with_the_pose_but_no_encoders_or_delays_is_still_read(tmp_path):
    assert CYCLE_COLUMNS_V3 == CYCLE_COLUMNS_V2 + ENCODER_COLUMNS + DELAY_COLUMNS
    v2 = tmp_path / "v2.csv"
    values = {"epoch": "0", "step": "3", "t_s": "0.3", "overrun": "0", "note": "a note", "true_x": "12.5"}
    values |= {"true_y": "40", "true_heading": "90"}
    cells = [values.get(c, "") for c in CYCLE_COLUMNS_V2]
    v2.write_text(",".join(CYCLE_COLUMNS_V2) + "\n" + ",".join(cells) + "\n")
    rows = read_cycle_log(v2)
    assert rows[0]["true_x"] == "12.5" and rows[0]["true_heading"] == "90"
    assert all(rows[0][c] == "" for c in ENCODER_COLUMNS + DELAY_COLUMNS)
    frame = load_cycle_log(v2)
    assert list(frame.columns) == list(CYCLE_COLUMNS) and frame[list(ENCODER_COLUMNS)].isna().all().all()
    # the encoders and delays written by a run come back typed
    log = CycleLog(tmp_path / "new.csv")
    log.write(CycleRecord(0, 0, t_s=0.0, encoders=(-5, 2**31 - 1), link_delay_s=0.0123, sensing_to_action_s=0.02))
    log.write(CycleRecord(0, 1, t_s=0.1))
    log.close()
    frame = load_cycle_log(tmp_path / "new.csv")
    assert frame["enc_left"].tolist()[0] == -5 and frame["enc_right"].tolist()[0] == 2**31 - 1
    assert frame["link_delay_s"][0] == 0.0123 and frame["sensing_to_action_s"][0] == 0.02
    assert frame["enc_left"].isna()[1] and frame["link_delay_s"].isna()[1]


def test_a_log_without_the_target_columns_is_still_read_and_new_logs_carry_them(tmp_path):
    assert CYCLE_COLUMNS == CYCLE_COLUMNS_V3 + TARGET_COLUMNS == CYCLE_COLUMNS_V3 + ("true_target_x", "true_target_y")
    v3 = tmp_path / "v3.csv"
    values = {"epoch": "0", "step": "3", "t_s": "0.3", "overrun": "0", "true_x": "12.5", "enc_left": "7"}
    v3.write_text(",".join(CYCLE_COLUMNS_V3) + "\n" + ",".join(values.get(c, "") for c in CYCLE_COLUMNS_V3) + "\n")
    rows = read_cycle_log(v3)
    assert rows[0]["true_x"] == "12.5" and rows[0]["enc_left"] == "7"
    assert rows[0]["true_target_x"] == rows[0]["true_target_y"] == ""
    assert load_cycle_log(v3)[list(TARGET_COLUMNS)].isna().all().all()
    log = CycleLog(tmp_path / "new.csv")
    log.write(CycleRecord(0, 0, t_s=0.0, true_target=(100.25, 50.5)))
    log.write(CycleRecord(0, 1, t_s=0.1))
    log.close()
    rows = read_cycle_log(tmp_path / "new.csv")
    assert (rows[0]["true_target_x"], rows[0]["true_target_y"]) == ("100.25", "50.5")
    assert rows[1]["true_target_x"] == rows[1]["true_target_y"] == ""
    frame = load_cycle_log(tmp_path / "new.csv")
    assert frame["true_target_x"][0] == 100.25 and frame["true_target_y"].isna()[1]


def test_summary_is_written_beside_the_log_atomically(tmp_path):
    log = CycleLog(tmp_path / "a.csv")
    assert log.summary_path == tmp_path / "a.json" == summary_path_for(tmp_path / "a.csv")
    log.write_summary({"status": "running", "x": np.float64(1.5), "nan": math.nan, "arr": np.arange(3)})
    data = json.loads((tmp_path / "a.json").read_text())
    assert data == {"status": "running", "x": 1.5, "nan": None, "arr": [0, 1, 2]}
    assert not list(tmp_path.glob(".*tmp*"))
    log.close()
    assert summary_path_for(tmp_path / "log") == tmp_path / "log.json"


def test_log_in_a_missing_folder_is_one_line_naming_it(tmp_path):
    with pytest.raises(HarnessError, match="--log .*does not exist"):
        CycleLog(tmp_path / "nope" / "run.csv")


def test_read_cycle_log_rejects_another_csv(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(HarnessError, match="not a cycle log"):
        read_cycle_log(tmp_path / "x.csv")
    (tmp_path / "y.csv").write_text(",".join(CYCLE_COLUMNS) + "\n1,2\n")
    with pytest.raises(HarnessError, match="line 2"):
        read_cycle_log(tmp_path / "y.csv")
    # a header that is neither the current nor the old one: a partial pose, or the columns out of order
    for header in (CYCLE_COLUMNS[:-1], CYCLE_COLUMNS_V1 + ("true_y", "true_x", "true_heading")):
        (tmp_path / "z.csv").write_text(",".join(header) + "\n")
        with pytest.raises(HarnessError, match="not a cycle log"):
            read_cycle_log(tmp_path / "z.csv")


# ------------------------------------------------------------------------------------------ genomes


def test_a_genome_written_by_the_evolution_package_loads_with_its_motor_states(tmp_path, default_tables_dir):
    from simulator import load_tables

    w = random_weights(1, seed=3)[0]
    path = write_genome(tmp_path / "g.json", w, default_tables_dir)
    g = load_harness_genome(path)
    assert g.weights.shape == (24,)
    assert np.allclose(g.weights, w, atol=5.0 / 255)  # 8-bit genes
    assert g.threshold == 0.5
    motor = load_tables(default_tables_dir).motor
    assert g.speeds_left == tuple(float(v) for v in motor.speeds_left)
    assert g.speeds_right == tuple(float(v) for v in motor.speeds_right)
    assert g.tables_record["directory"] == str(default_tables_dir.resolve())


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["architecture"].update(hidden_units=3), "architecture.hidden_units"),
        (lambda d: d.update(genes=d["genes"][:20]), "24 integers"),
        (lambda d: d.update(format_version=9), "format_version 9"),
        (lambda d: d.pop("weights"), "missing 'weights'"),
    ],
)
def test_a_genome_of_another_architecture_or_version_is_one_line_naming_the_file(tmp_path, edit, message):
    path = write_genome(tmp_path / "g.json", random_weights(1, seed=1)[0])
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(GenomeError) as info:
        load_harness_genome(path)
    text = str(info.value)
    assert str(path) in text and message in text and "\n" not in text


def test_a_genome_of_another_network_loads_with_its_architecture(tmp_path):
    """The harness runs any network: a genome whose inputs come in another order is that network, not refused."""
    path = write_genome(tmp_path / "g.json", random_weights(1, seed=1)[0])
    data = json.loads(path.read_text())
    data["architecture"]["inputs"].reverse()
    path.write_text(json.dumps(data))
    g = load_harness_genome(path)
    assert g.architecture.inputs == tuple(reversed(PAPER.inputs)) and g.architecture != PAPER


def test_the_run_manifest_is_found_above_a_genome(tmp_path):
    rep = tmp_path / "run" / "rep00" / "genomes"
    rep.mkdir(parents=True)
    (tmp_path / "run" / "run.json").write_text("{}")
    assert find_run_manifest(rep / "gen0001.json") == tmp_path / "run" / "run.json"
    assert find_run_manifest(rep.parent / "best.json") == tmp_path / "run" / "run.json"
    assert find_run_manifest(tmp_path / "elsewhere.json") is None


def test_harness_genome_refuses_a_wrong_shape():
    with pytest.raises(HarnessError, match="weights must have 24 values"):
        HarnessGenome(weights=np.zeros(22), path="g.json")


# ------------------------------------------------------------------------------------------ tables, world


def test_tables_come_from_the_provenance_and_are_checked(tmp_path, default_tables_dir):
    g = load_harness_genome(write_genome(tmp_path / "g.json", random_weights(1, seed=2)[0], default_tables_dir))
    tables, note = tables_for_genome(g)
    assert "evolved on" in note and tables.n_left == len(g.speeds_left)
    # a copy of the same files via --tables: accepted, same fingerprints, nothing to say
    copy = tmp_path / "copy"
    shutil.copytree(default_tables_dir, copy)
    _, note = tables_for_genome(g, copy)
    assert "NOT" not in note
    # changed files via --tables: said in the note
    change_one_value(copy / "wall.csv")
    _, note = tables_for_genome(g, copy)
    assert "NOT the tables the genome was evolved on" in note


def test_tables_that_moved_are_refused_with_advice(tmp_path, default_tables_dir):
    copy = tmp_path / "t"
    shutil.copytree(default_tables_dir, copy)
    g = load_harness_genome(write_genome(tmp_path / "g.json", random_weights(1, seed=2)[0], copy))
    shutil.rmtree(copy)
    with pytest.raises(HarnessError, match="--tables"):
        tables_for_genome(g)


def test_motor_states_that_differ_from_the_tables_are_refused(tmp_path, default_tables_dir):
    g = load_harness_genome(write_genome(tmp_path / "g.json", random_weights(1, seed=2)[0], default_tables_dir))
    tables, _ = tables_for_genome(g)
    other = HarnessGenome(
        weights=g.weights,
        path="h.json",
        speeds_left=g.speeds_left[1:],  # one state fewer
        speeds_right=g.speeds_right[1:],
    )
    with pytest.raises(HarnessError, match="left motor states"):
        check_motor_states(other, tables)


def test_the_world_defaults_to_the_papers_and_a_bad_world_file_is_named(tmp_path):
    g = HarnessGenome(weights=np.zeros(24), path=str(tmp_path / "g.json"))
    world, note = world_for_genome(g)
    assert world.name == "paper" and "paper" in note
    bad = tmp_path / "w.json"
    bad.write_text('{"format_version": 1, "pickup": {"lower_steps": -1}}')
    with pytest.raises(HarnessError, match="w.json"):
        world_for_genome(g, bad)
    assert default_log_path(g, tmp_path).name.startswith("download-g-")


def test_a_genome_in_a_run_folder_takes_the_runs_tables_and_world(tmp_path, default_tables_dir):
    from evolve.sources import load_table_source
    from simulator.world import World

    samples = default_tables_dir
    run = tmp_path / "run"
    (run / "rep00").mkdir(parents=True)
    world = World.paper().override({"pickup.lower_steps": 9})
    world_file = tmp_path / "slow-arm.json"
    world.save(world_file)
    from evolve.sources import resolve_world as evolve_world

    manifest = {"tables": load_table_source(samples).to_dict(), "world": evolve_world(world_file).to_dict()}
    (run / "run.json").write_text(json.dumps(manifest))
    # the genome's own provenance names no folder (as the GA writes it): the run's run.json does
    g = load_harness_genome(
        write_genome(
            run / "rep00" / "best.json",
            random_weights(1, seed=2)[0],
            samples,
            provenance={"tables": {"description": "x", "files": {}}},
        )
    )
    assert g.run_manifest == run / "run.json"
    tables, note = tables_for_genome(g)
    assert "run.json" in note and tables.n_left == len(g.speeds_left)
    w, note = world_for_genome(g)
    assert w.pickup.lower_steps == 9 and "run" in note
    # the run's tables changed since: refused, naming the file
    copy = tmp_path / "t"
    shutil.copytree(samples, copy)
    manifest["tables"] = load_table_source(copy).to_dict()
    (run / "run.json").write_text(json.dumps(manifest))
    change_one_value(copy / "motor.csv")
    with pytest.raises(HarnessError, match="motor.csv"):
        tables_for_genome(g)


def test_a_genome_naming_a_packaged_world_finds_it_from_any_folder(tmp_path, monkeypatch):
    from evolve.sources import resolve_world as evolve_world

    ws = evolve_world("evorobot")
    record = {"name": "evorobot", "file": "simulator/worlds/evorobot.json", "sha256": ws.sha256}
    g = HarnessGenome(weights=np.zeros(24), path=str(tmp_path / "g.json"), provenance={"world": record})
    monkeypatch.chdir(tmp_path)  # a user's folder, not the repository
    world, note = world_for_genome(g)
    assert world.name == "evorobot" and "simulator/worlds/evorobot.json" in note
    gone = HarnessGenome(
        weights=np.zeros(24), path=str(tmp_path / "g.json"), provenance={"world": {"file": "mine/w.json"}}
    )
    with pytest.raises(HarnessError, match="mine/w.json.*gone"):
        world_for_genome(gone)


def test_a_genome_that_keeps_its_worlds_data_needs_no_file(tmp_path, monkeypatch):
    from simulator.world import World

    world = World.paper().override({"controller.action_delay_ms": 13.0, "pickup.backoff_mm": 8.0})
    record = {"name": "paper", "file": "simulator/worlds/paper.json with settings", "data": world.to_dict()}
    g = HarnessGenome(weights=np.zeros(24), path=str(tmp_path / "g.json"), provenance={"world": record})
    monkeypatch.chdir(tmp_path)
    w, note = world_for_genome(g)
    assert w.pickup.backoff_mm == 8.0 and w.controller.action_delay_ms == 13.0 and "kept in the genome" in note
