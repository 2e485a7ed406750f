"""`khepera replicate`: a tiny replication through the real command, its files and report checked against the
logs and a re-run of the simulator; bad inputs; the real set left out; Ctrl-C on the robot.

The tiny replication is run twice: on the embedded default tables alone (``--no-real``; a user's clone), in both
worlds (``evorobot``, ``paper``), and with the real table set from the real Evorobot sweeps beside it, in the
default world (marked ``real_sweeps``). Each individual gets three robot lives: one over a pty, two on the
in-process mock's virtual clock.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.cyclelog import POSE_COLUMNS, CycleLog, CycleRecord, read_cycle_log
from harness.errors import HarnessError

from conftest import REPO
from support import one_error_line, sam_sweeps_of

#: the tiny replication (two worlds, three robot lives per individual) takes about 30 s on an idle 2-core machine,
#: several times that on one busy with other work; it runs in the first test that takes it
pytestmark = pytest.mark.timeout(600)

KINDS = (
    "pickup_attempt",
    "pickup_success",
    "pickup_nothing",
    "wall_grasp",
    "release_outside",
    "release_inside",
    "wall_contact",
    "target_displaced",
)
TINY = [
    "--replicates",
    "2",
    "--generations",
    "3",
    "--epochs",
    "1",
    "--steps",
    "60",
    "--time-scale",
    "20",
    "--lives",
    "3",
]
LIVES = 3
PNGS = ("fitness.png", "components.png", "released.png", "trajectory-sim.png", "trajectory-robot.png")


def _env():
    return {k: v for k, v in os.environ.items() if k != "KHEPERA_PORT"}


def khepera(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "khepera_cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=_env(),
        cwd=REPO,
    )


# ------------------------------------------------------------------------------------------ the tiny run


@pytest.fixture(scope="module", params=["mock", pytest.param("real", marks=pytest.mark.real_sweeps)])
def tiny(request, tmp_path_factory):
    """(out, the process, the runs as (label, world), the real sweeps or None): the mock set alone in both worlds,
    or both sets in the default world."""
    if os.name != "posix":
        pytest.skip("the mock robot is served on a pty (POSIX)")
    samples = request.getfixturevalue("real_sweeps") if request.param == "real" else None
    out = tmp_path_factory.mktemp("rep") / "out"
    real = ["--real-samples", samples, "--world", "evorobot"] if samples is not None else ["--no-real"]
    proc = khepera("replicate", "--out", out, *real, *TINY)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    runs = (
        (("mock", "evorobot"), ("real", "evorobot"))
        if samples is not None
        else (("mock", "evorobot"), ("mock", "paper"))
    )
    return out, proc, runs, samples


def _number(cell: str) -> float:
    cell = cell.strip()
    if cell == "n/a":
        return math.nan
    return float(cell.split()[0])


def report_rows(report: str, label: str, world: str, heading: str) -> dict[str, list[str]]:
    """The rows of one table of a set's section: first cell -> the other cells."""
    section = report.split(f"## Table set `{label}`, world `{world}`", 1)[1].split("\n## ", 1)[0]
    table = section.split(heading, 1)[1]
    rows = {}
    for line in table.splitlines():
        if line.startswith("| ") and not line.startswith("| replicate"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[cells[0].replace(" (best)", "")] = cells[1:]
        elif rows and not line.startswith("|"):
            break
    return rows


def metrics(events) -> list[float]:
    """The paper's five figures from event counts, computed here (not by the package)."""
    att, nothing = events["pickup_attempt"], events["pickup_nothing"]
    out_, in_ = events["release_outside"], events["release_inside"]
    return [
        out_,
        100.0 * nothing / att if att else math.nan,
        100.0 * in_ / (in_ + out_) if in_ + out_ else math.nan,
        events["wall_grasp"],
        events["wall_contact"],
    ]


def same(a: float, b: float, tol: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol


def _truth_counts(log: Path) -> Counter:
    """Ground-truth events counted here from a cycle log's truth_events column."""
    return Counter(k for row in read_cycle_log(log) for k in row["truth_events"].split(";") if k)


def _world(name: str):
    from simulator.world import load_world

    return load_world(name)


@pytest.mark.pty
def test_the_tiny_replication_writes_every_file(tiny):
    out, proc, runs, _ = tiny
    assert (out / "report.md").is_file()
    labels = sorted({label for label, _ in runs})
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == labels
    for label, world in runs:
        for f in ("wall.csv", "target.csv", "motor.csv"):
            assert (out / label / "tables" / f).is_file()
        d = out / label / world
        manifest = json.loads((d / "run" / "run.json").read_text())
        assert manifest["replicates"] == 2 and manifest["world"]["name"] == world
        for r in (0, 1):
            assert (d / "run" / f"rep{r:02d}" / "best.json").is_file()
            assert len((d / "run" / f"rep{r:02d}" / "stats.csv").read_text().splitlines()) == 1 + 3
            for k in range(LIVES):
                summary = json.loads((d / "download" / f"rep{r:02d}" / f"life{k}.json").read_text())
                assert summary["status"] == "completed" and summary["steps_done"] == 60
                assert summary["placement"] == "supervisor" and summary["ground_truth"] == "mock supervisor"
                assert summary["config"]["seed"] == k and summary["world"] == world
                assert summary["replication"]["clock"] == ("pty" if k == 0 else "virtual")
                assert summary["time_scale"] == (20.0 if k == 0 else None)
                assert summary["clock"] == ("SystemClock" if k == 0 else "VirtualClock")
        for png in PNGS:
            assert (d / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        results = json.loads((d / "results.json").read_text())
        assert results["label"] == label and results["world"]["name"] == world
        assert len(results["robot"]["individuals"]) == 2
        assert [len(i["lives"]) for i in results["robot"]["individuals"]] == [LIVES, LIVES]
    assert "report:" in proc.stdout and "time per stage" in proc.stdout


@pytest.mark.pty
def test_the_report_holds_what_the_logs_and_the_simulator_say(tiny):
    from simulator import Simulator, load_tables

    out, _, runs, _ = tiny
    report = (out / "report.md").read_text()
    for label, world in runs:
        d = out / label / world
        rows = report_rows(report, label, world, "### Simulation and robot, per replicate")
        tables = load_tables(out / label / "tables")
        sim = Simulator(tables, _world(world), n_robots=1)
        robot_all, sim_all = [], []
        for r in (0, 1):
            cells = rows[f"rep{r:02d}"]
            best = json.loads((d / "run" / f"rep{r:02d}" / "best.json").read_text())
            # in evolution: the best's own life, as its provenance records it
            assert int(cells[0]) == best["provenance"]["events"]["release_outside"]
            # the robot: counted here from the cycle logs' ground-truth column, the mean over the lives
            total = Counter()
            for k in range(LIVES):
                total.update(_truth_counts(d / "download" / f"rep{r:02d}" / f"life{k}.csv"))
            robot = metrics({k: total[k] / LIVES for k in KINDS})
            # the simulation: the genome re-run here, 4 lives with seeds 0..3, all on stream 0
            simulated_total = Counter()
            for seed in range(4):
                res = sim.evaluate(np.array([best["weights"]]), epochs=1, steps=60, seed=seed, stream_ids=[0])
                simulated_total.update({k: int(v[0]) for k, v in res.totals().items()})
            simulated = metrics({k: simulated_total[k] / 4 for k in KINDS})
            for j in range(5):
                assert same(_number(cells[1 + 2 * j]), simulated[j], 0.051), (label, world, r, j, cells, simulated)
                assert same(_number(cells[2 + 2 * j]), robot[j], 0.051), (label, world, r, j, cells, robot)
            robot_all.append(robot)
            sim_all.append(simulated)
        mean = rows["**mean**"]
        for j in (0, 3, 4):  # counts: the mean over the two replicates
            assert _number(mean[1 + 2 * j]) == pytest.approx(np.mean([s[j] for s in sim_all]), abs=0.006)
            assert _number(mean[2 + 2 * j]) == pytest.approx(np.mean([s[j] for s in robot_all]), abs=0.006)
        assert "paper" in rows and rows["paper"][1] == "6.60" and rows["paper"][2].startswith("best 6")
        # the judge's figures and the pty loop's overruns, beside
        judge = report_rows(report, label, world, "### On the robot: the harness judge")
        for r in (0, 1):
            lives = [json.loads((d / "download" / f"rep{r:02d}" / f"life{k}.json").read_text()) for k in range(LIVES)]
            cells = judge[f"rep{r:02d}"]
            assert cells[0] == f"{LIVES}/{LIVES}"
            assert _number(cells[1]) == pytest.approx(
                np.mean([x["judge_events"]["release_outside"] for x in lives]), abs=0.006
            )
            assert cells[-2] == f"{lives[0]['timing']['overruns']} / 60"
        # the agreement over all lives: the replicates' own summed
        for col in (-4, -3):
            parts = [judge[f"rep{r:02d}"][col].split("/") for r in (0, 1) if judge[f"rep{r:02d}"][col] != "-"]
            c, n = sum(int(p[0]) for p in parts), sum(int(p[1]) for p in parts)
            want = f"{c}/{n} ({100.0 * c / n:.1f} %)" if n else "-"
            assert judge["**mean** (agreement: all)"][col] == want
    # the link's delay the lives logged, beside the simulator's
    assert "The link's delay from the robot reading its sensors to the motor command reaching it" in report
    assert "the simulator applied 13 ms (world setting controller.action_delay_ms)" in report
    # the worlds and sets side by side, with the paper's figures
    final = report.split("## The placements side by side", 1)[1].split("\n## ", 1)[0]
    for label, world in runs:
        assert f"| {label} / {world}" in final
    assert f"| {runs[0][0]} / evorobot (default) |" in final and "| paper | 6.6" in final


@pytest.mark.pty
def test_the_transfer_is_each_robot_life_against_the_simulated_life_with_its_seed(tiny):
    from harness.compare import ratio
    from harness.genome import load_harness_genome
    from harness.scoring import observable, score_result
    from simulator import Simulator, load_tables

    out, _, runs, _ = tiny
    for label, world in runs:
        d = out / label / world
        results = json.loads((d / "results.json").read_text())
        tr = results["transfer"]
        sim = Simulator(load_tables(out / label / "tables"), _world(world), n_robots=1)
        robot_means, sim_means = [], []
        for r in (0, 1):
            g = load_harness_genome(d / "run" / f"rep{r:02d}" / "best.json")
            per = tr["individuals"][f"rep{r:02d}"]
            assert per["seeds"] == list(range(LIVES))
            robot_obj, sim_obj, sim_fit = [], [], []
            for k in range(LIVES):
                summary = json.loads((d / "download" / f"rep{r:02d}" / f"life{k}.json").read_text())
                robot_obj.append(_truth_counts(d / "download" / f"rep{r:02d}" / f"life{k}.csv")["release_outside"])
                # the simulated life with the same seed: every epoch starts where the robot's did
                res = sim.evaluate(g.weights[None, :], epochs=1, steps=60, seed=k, stream_ids=[0])
                sim_obj.append(int(res.totals()["release_outside"][0]))
                sim_fit.append(score_result(observable(res), g.provenance)["value"])
                start = summary["per_epoch"][0]["start"]
                sim.reset(seed=k, epoch=0)
                state = sim.state(0)
                assert (start["x"], start["y"]) == (round(state["x"], 2), round(state["y"], 2))
                assert per["per_life"][k]["robot_fitness"] == summary["fitness"]["truth"]["value"]
            assert [p["robot_objects"] for p in per["per_life"]] == robot_obj
            assert [p["sim_objects"] for p in per["per_life"]] == sim_obj
            assert per["sim"]["fitness"] == pytest.approx(np.mean(sim_fit))
            assert per["objects_ratio"] == ratio(np.mean(robot_obj), np.mean(sim_obj))
            robot_means.append(np.mean(robot_obj))
            sim_means.append(np.mean(sim_obj))
        overall = tr["overall"]
        assert overall["objects_ratio"] == ratio(np.mean(robot_means), np.mean(sim_means))
        assert overall["floor"]["objects"] == min(robot_means)
        assert overall["floor"]["individual"] == f"rep{int(np.argmin(robot_means)):02d}"
        # the simulation test's lives are fresh: no evaluation seed of the run is a test seed
        used = {
            int(row["evaluation_seed"])
            for r in (0, 1)
            for row in read_csv_rows(d / "run" / f"rep{r:02d}" / "stats.csv")
        }
        assert results["simulation"]["fresh"]["fresh"] is True and not used & {0, 1, 2, 3}


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.mark.pty
def test_the_report_says_how_it_was_made_and_the_real_set_takes_the_mock_motor_table(tiny):
    from calibration.sam import import_sam
    from calibration.tables import load_ir_table

    out, _, runs, samples = tiny
    report = (out / "report.md").read_text()
    assert "khepera replicate --out" in report and "--generations 3" in report
    assert re.search(r"machine: \d+ cores", report)
    assert "seed S = 0" in report and "time scale 20" in report
    assert "3 lives of 1 x 60 steps of 100 ms per individual" in report and "1 over a pty" in report
    for label, world in runs:
        sha = json.loads((out / label / world / "run" / "run.json").read_text())["tables"]["sha256"]
        assert f"`{label}` sha256 `{sha}`" in report
        stages = r" \| ".join([r"\d+\.\d \(\d+\)"] * 6)  # seconds (CPU seconds) per stage, and the total
        assert re.search(rf"\| {label}/{world} \| {stages} \|", report)
    assert re.search(r"over the pty at time scale 20: \d+ of 240 cycles overran", report.replace(",", ""))
    if samples is None:
        assert "embedded default tables" in report and "motor.sam" not in report
        return
    assert "motor.sam is not used" in report and "computed from ideal kinematics" in report
    # the real IR tables are calibration's own import of the .sam files; the motor table is the mock's
    assert (out / "real" / "tables" / "motor.csv").read_bytes() == (out / "mock" / "tables" / "motor.csv").read_bytes()
    wall = load_ir_table(out / "real" / "tables" / "wall.csv")
    assert np.array_equal(wall.mean, import_sam(samples / "wall.sam", object="wall").mean)
    target = load_ir_table(out / "real" / "tables" / "target.csv")
    assert target.object == "target"
    assert np.array_equal(target.mean, import_sam(samples / "small.sam", object="target").mean)


@pytest.mark.pty
def test_the_robot_logs_carry_the_true_pose_inside_the_arena(tiny):
    out, _, runs, _ = tiny
    for label, world in runs:
        for r in (0, 1):
            for k in range(LIVES):
                log = out / label / world / "download" / f"rep{r:02d}" / f"life{k}.csv"
                assert set(POSE_COLUMNS) <= set(log.read_text().splitlines()[0].split(","))
                rows = [row for row in read_cycle_log(log) if row["phase"] not in ("prepare", "end", "placement")]
                assert len(rows) == 60
                xy = np.array([[float(row["true_x"]), float(row["true_y"])] for row in rows])
                heading = np.array([float(row["true_heading"]) for row in rows])
                assert np.all((xy[:, 0] > 0) & (xy[:, 0] < 600) & (xy[:, 1] > 0) & (xy[:, 1] < 350))
                assert np.all((heading >= 0) & (heading < 360))


# ------------------------------------------------------------------------------------------ bad inputs

runner = CliRunner()


def invoke(*args):
    from khepera_cli.main import app

    return runner.invoke(app, ["replicate", *map(str, args)], env=_env())


def bad_sam(folder: Path, tables_dir: Path) -> Path:
    """Sweeps whose small.sam is good (the default target table exported) and whose wall.sam is malformed."""
    sam_sweeps_of(tables_dir, folder)
    (folder / "wall.sam").write_text("8 180 20 5 2\nTURN 0\n1 2 3\nEND\n")
    return folder


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing tables", "table folder not found"),
        ("incomplete tables", "missing motor.csv"),
        ("malformed sam", "wall.sam"),
        ("missing samples", "--real-samples"),
        ("out is a file", "exists and is not a folder"),
        ("out under a file", "cannot write there"),
        ("zero replicates", "--replicates must be a positive integer"),
        ("zero time scale", "--time-scale must be > 0"),
        ("both real options", "exclude each other"),
    ],
)
def test_bad_input_is_one_line_exit_1_and_writes_nothing(tmp_path, default_tables_dir, case, message):
    out = tmp_path / "out"
    args: list = ["--out", out, "--no-real"]
    if case == "missing tables":
        args += ["--tables", tmp_path / "nope"]
    elif case == "incomplete tables":
        (tmp_path / "t").mkdir()
        for f in ("wall.csv", "target.csv"):
            (tmp_path / "t" / f).write_text("x")
        args += ["--tables", tmp_path / "t"]
    elif case == "malformed sam":
        args = ["--out", out, "--real-samples", bad_sam(tmp_path / "s", default_tables_dir)]
    elif case == "missing samples":
        args = ["--out", out, "--real-samples", tmp_path / "nowhere"]
    elif case == "out is a file":
        out.write_text("x")
    elif case == "out under a file":
        (tmp_path / "f").write_text("x")
        out = tmp_path / "f" / "out"
        args = ["--out", out, "--no-real"]
    elif case == "zero replicates":
        args += ["--replicates", "0"]
    elif case == "zero time scale":
        args += ["--time-scale", "0"]
    elif case == "both real options":
        args += ["--real-samples", tmp_path]
    assert message in one_error_line(invoke(*args))
    if case != "out is a file":
        assert not out.exists()


def test_an_existing_replication_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "out"
    (out / "mock").mkdir(parents=True)
    (out / "report.md").write_text("an earlier replication")
    assert "--force" in one_error_line(invoke("--out", out, "--no-real"))
    assert (out / "report.md").read_text() == "an earlier replication"


def test_absent_samples_leave_the_real_set_out_with_a_notice(tmp_path, monkeypatch, default_tables_dir):
    from replication import prepare_replication

    monkeypatch.setenv("KHEPERA_SAMPLES_DIR", str(tmp_path / "absent"))
    prep = prepare_replication(tmp_path / "out")
    assert [ts.label for ts in prep.table_sets] == ["mock"]
    assert len(prep.notices) == 1 and "real table set left out" in prep.notices[0]
    assert str(tmp_path / "absent") in prep.notices[0] and "\n" not in prep.notices[0]
    assert not (tmp_path / "out" / "real").exists()
    # with sweeps there (any wall.sam and small.sam: here the default tables exported), both sets
    monkeypatch.setenv("KHEPERA_SAMPLES_DIR", str(sam_sweeps_of(default_tables_dir, tmp_path / "sweeps")))
    prep = prepare_replication(tmp_path / "out2")
    assert [ts.label for ts in prep.table_sets] == ["mock", "real"] and prep.notices == ()


# ------------------------------------------------------------------------------------------ the robot plot


def test_the_robot_plot_marks_truth_events_where_the_robot_was_and_refuses_a_log_without_pose(tmp_path):
    from harness.plots import plot_download_log, read_robot_path

    log = CycleLog(tmp_path / "run.csv")
    log.write(CycleRecord(0, -1, t_s=0.0, phase="prepare"))
    for k in range(5):
        log.write(
            CycleRecord(
                0,
                k,
                t_s=0.1 * k,
                true_pose=(100.0 + k, 50.0, 0.0),
                truth_events=["pickup_attempt", "pickup_success"] if k == 2 else [],
            )
        )
    log.write(CycleRecord(1, 0, t_s=1.0, true_pose=(300.0, 200.0, 90.0), truth_events=["release_outside"]))
    log.close()
    path = read_robot_path(tmp_path / "run.csv")
    assert path.epochs == [0, 1] and path.xy[0].shape == (5, 2)
    assert path.where("pickup_success").tolist() == [[102.0, 50.0, 0.0]]
    assert path.where("release_outside").tolist() == [[300.0, 200.0, 1.0]]
    assert path.where("wall_grasp").shape == (0, 3)
    png = plot_download_log(tmp_path / "run.csv", tmp_path / "t.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
    blind = CycleLog(tmp_path / "real.csv")
    blind.write(CycleRecord(0, 0, t_s=0.0))
    blind.close()
    with pytest.raises(HarnessError, match="no ground-truth pose"):
        plot_download_log(tmp_path / "real.csv", tmp_path / "r.png")


# ------------------------------------------------------------------------------------------ Ctrl-C


@pytest.mark.pty
def test_ctrl_c_on_the_robot_exits_130_with_the_motors_stopped(tmp_path):
    if os.name != "posix":
        pytest.skip("the mock robot is served on a pty (POSIX)")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "khepera_cli.main",
            "replicate",
            "--out",
            str(out),
            "--no-real",
            "--replicates",
            "1",
            "--generations",
            "2",
            "--workers",
            "1",
            "--epochs",
            "1",
            "--steps",
            "3000",
            "--time-scale",
            "10",
            "--world",
            "evorobot",
            "--lives",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        cwd=REPO,
    )
    log = out / "mock" / "evorobot" / "download" / "rep00" / "life0.csv"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if log.is_file() and len(log.read_text().splitlines()) > 30:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        else:
            pytest.fail("the robot run did not start in time")
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stdout + stderr
    assert "interrupted: motors stopped" in one_error_line(stderr)
    summary = json.loads(log.with_suffix(".json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["safety"] == {"motors_stopped": True, "gripper_open": True, "arm_up": True}
    cycles = [r for r in read_cycle_log(log) if r["phase"] not in ("prepare", "end", "placement")]
    assert 20 < summary["steps_done"] == len(cycles) < 3000
    assert not (out / "report.md").exists()


@pytest.mark.pty
def test_the_replication_files_name_no_folder_of_this_machine(tiny):
    out, _, runs, samples = tiny
    machine = [str(out), str(out.resolve()), str(REPO)] + ([str(Path(samples).resolve().parent)] if samples else [])
    files = ["report.md", *(f"{lb}/{w}/{n}" for lb, w in runs for n in ("results.json", "sim_test.json"))]
    for f in files:
        text = (out / f).read_text(encoding="utf-8")
        assert not [m for m in machine if m in text], f
    results = json.loads((out / "mock" / "evorobot" / "results.json").read_text())
    genome = results["evolution"][0]["genome"]
    assert genome == "mock/evorobot/run/rep00/best.json" and (out / genome).is_file()
    assert (out / results["robot"]["individuals"][0]["lives"][0]["log"]).is_file()


def test_relative_paths_rewrites_only_paths_inside_the_folder(tmp_path):
    from replication.run import relative_paths

    data = {"a": str(tmp_path / "x" / "y.json"), "b": [tmp_path / "z"], "c": "/elsewhere/q", "d": 3}
    assert relative_paths(data, tmp_path) == {"a": "x/y.json", "b": ["z"], "c": "/elsewhere/q", "d": 3}


def test_portable_command_names_no_folder_of_this_machine(tmp_path):
    from replication.markdown import portable_command

    out = tmp_path / "out"
    cmd = f"khepera replicate --out {out} --real-samples /data/x/salsa-farsa2 --tables {out}/mock/tables --seed 3"
    assert portable_command(cmd, out) == (
        "khepera replicate --out OUT --real-samples .../salsa-farsa2 --tables OUT/mock/tables --seed 3"
    )
    assert (
        portable_command("khepera replicate --out out/replication", "out/replication")
        == "khepera replicate --out out/replication"
    )
