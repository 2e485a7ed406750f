"""`khepera download` and `khepera compare` as a user runs them: results, files, one-line errors, nothing driven."""

from __future__ import annotations

import json
import logging
import os

import pytest
import typer
from typer.testing import CliRunner

from harness.cyclelog import read_cycle_log
from khepera_cli.download_cmd import compare_command, download_command
from simulator.controller import random_weights

from support import one_error_line, write_genome

app = typer.Typer()
app.command("download")(download_command)
app.command("compare")(compare_command)
runner = CliRunner()

PICKER = 2  # random_weights(1, 2): many pick-up attempts


@pytest.fixture
def genome(tmp_path, default_tables_dir):
    return write_genome(tmp_path / "genome.json", random_weights(1, PICKER)[0], default_tables_dir)


def invoke(*args):
    env = {k: v for k, v in os.environ.items() if k != "KHEPERA_PORT"}
    return runner.invoke(app, [str(a) for a in args], env=env)


def test_help_of_both_commands():
    for cmd in ("download", "compare"):
        result = invoke(cmd, "--help")
        assert result.exit_code == 0 and "--judge" in result.output and "--time-scale" in result.output


def test_download_on_the_builtin_mock_writes_the_log_and_the_summary(genome, tmp_path):
    log = tmp_path / "run.csv"
    result = invoke(
        "download", genome, "--port", "mock://?seed=3", "--epochs", "2", "--steps", "100", "--log", log, "--seed", "4"
    )
    assert result.exit_code == 0, result.output
    assert "run: completed" in result.output and "judge against the mock's ground truth" in result.output
    summary = json.loads(log.with_suffix(".json").read_text())
    assert summary["status"] == "completed" and summary["epochs_done"] == 2 and summary["steps_done"] == 200
    assert summary["placement"] == "supervisor" and summary["ground_truth"] == "mock supervisor"
    assert summary["judge_events"]["pickup_attempt"] == summary["truth_events"]["pickup_attempt"] > 0
    assert summary["fitness"]["judge"]["value"] is not None
    rows = read_cycle_log(log)
    assert sum(1 for r in rows if r["phase"] not in ("prepare", "end")) == 200


def test_compare_sim_prints_both_tables_and_the_ratio(genome, tmp_path, default_tables_dir):
    log = tmp_path / "c.csv"
    result = invoke(
        "download", genome, "--port", "mock://?seed=3", "--epochs", "1", "--steps", "100", "--log", log, "--compare-sim"
    )
    assert result.exit_code == 0, result.output
    out = result.output
    for label in (
        "robot against simulation",
        "failed grasps",
        "released",
        "releases inside",
        "wall grasps",
        "wall contacts",
        "fitness",
        "robot / sim",
    ):
        assert label in out
    summary = json.loads(log.with_suffix(".json").read_text())
    sim = summary["compare"]["simulation"]
    assert sim["epochs"] == 1 and sim["steps"] == 100 and str(default_tables_dir) in sim["tables"]
    rows = {r["label"]: r for r in summary["compare"]["rows"]}
    fg = rows["failed grasps"]
    assert fg["robot"] == summary["judge_events"]["pickup_nothing"]
    assert fg["sim"] == sim["events"]["pickup_nothing"]
    assert fg["ratio"] == (round(fg["robot"] / fg["sim"], 4) if fg["sim"] else None)


def test_compare_command_runs_robot_and_simulation(genome, tmp_path):
    result = invoke(
        "compare", genome, "--port", "mock://?seed=3", "--epochs", "1", "--steps", "40", "--log", tmp_path / "k.csv"
    )
    assert result.exit_code == 0, result.output
    assert "robot against simulation" in result.output


def test_a_genome_of_another_architecture_is_refused_before_the_port_is_opened(tmp_path, genome):
    data = json.loads(genome.read_text())
    data["architecture"]["n_inputs"] = 7
    genome.write_text(json.dumps(data))
    # the port does not exist: the error is the genome's, so the port was never opened
    result = invoke("download", genome, "--port", "/dev/nonexistent-khepera", "--log", tmp_path / "x.csv")
    assert result.exit_code == 1
    line = one_error_line(result)
    assert "architecture.n_inputs" in line and str(genome) in line
    assert not (tmp_path / "x.csv").exists()


def test_a_robot_without_a_gripper_is_refused_and_nothing_is_driven(genome, tmp_path, caplog):
    caplog.set_level(logging.DEBUG, logger="khepera_hw.wire")
    result = invoke("download", genome, "--port", "mock://?seed=5&gripper=0", "--log", tmp_path / "x.csv")
    assert result.exit_code == 1
    assert "gripper" in one_error_line(result)
    sent = {r.getMessage().split(" -> ", 1)[1] for r in caplog.records if " -> " in r.getMessage()}
    assert sent == {r"b'\n'", r"b'B\n'", r"b'T,1,B\n'"}  # start-up probes only: no D, no arm, no fingers
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.pty
def test_a_port_that_is_not_a_khepera_is_one_line(genome, tmp_path):
    master, slave = os.openpty()  # nothing answers on the other side
    try:
        result = invoke(
            "download",
            genome,
            "--port",
            os.ttyname(slave),
            "--timeout",
            "0.1",
            "--retries",
            "0",
            "--log",
            tmp_path / "x.csv",
        )
    finally:
        os.close(slave)
        os.close(master)
    assert result.exit_code == 1
    assert "no Khepera answers" in one_error_line(result)
    assert not (tmp_path / "x.csv").exists()


def test_bad_options_are_one_line(genome, tmp_path):
    result = invoke("download", genome, "--port", "mock://", "--judge", "camera", "--log", tmp_path / "x.csv")
    assert result.exit_code == 1 and "judge" in one_error_line(result)
    result = invoke("download", genome, "--port", "mock://", "--steps", "0")
    assert result.exit_code == 1 and "steps" in one_error_line(result)
    result = invoke("download", genome, "--port", "mock://", "--log", tmp_path / "no" / "x.csv")
    assert result.exit_code == 1 and "--log" in one_error_line(result)
    result = invoke("download", tmp_path / "missing.json", "--port", "mock://")
    assert result.exit_code == 1 and "not found" in one_error_line(result)
    result = invoke("compare", genome, "--port", "mock://", "--backoff", "wheels", "--log", tmp_path / "b.csv")
    assert result.exit_code == 1 and "backoff" in one_error_line(result) and "encoders" in one_error_line(result)


def test_the_open_loop_back_off_is_an_option(genome, tmp_path):
    for mode in ("speed", "encoders"):
        log = tmp_path / f"{mode}.csv"
        url = "mock://?seed=3&line_rate=1&baud=38400"  # a line as slow as the robot's: the step falls short
        args = ("--port", url, "--epochs", "1", "--steps", "80", "--log", log, "--backoff", mode)
        result = invoke("download", genome, *args)
        assert result.exit_code == 0, result.output
        summary = json.loads(log.with_suffix(".json").read_text())
        assert summary["config"]["backoff"] == summary["procedure_steps"]["backoff"] == mode
        position = [r for r in read_cycle_log(log) if "C," in r["commands"]]
        assert bool(position) == (mode == "encoders") and all(r["phase"] == "pickup:lower" for r in position)


def test_a_disconnect_ends_the_command_non_zero_with_the_log_kept(genome, tmp_path):
    log = tmp_path / "d.csv"
    result = invoke(
        "download",
        genome,
        "--port",
        "mock://?seed=3&disconnect_after=6",
        "--epochs",
        "2",
        "--steps",
        "100",
        "--log",
        log,
    )
    assert result.exit_code == 1
    assert "connection lost" in one_error_line(result)
    summary = json.loads(log.with_suffix(".json").read_text())
    assert summary["status"] == "connection lost"
    assert len([r for r in read_cycle_log(log) if r["phase"] not in ("prepare", "end")]) == summary["steps_done"]


def test_operator_judge_needs_a_terminal(genome, tmp_path):
    result = invoke("download", genome, "--port", "mock://", "--judge", "operator", "--log", tmp_path / "x.csv")
    assert result.exit_code == 1 and "terminal" in one_error_line(result)


def test_the_live_display_shows_the_run(tmp_path, default_tables_dir):
    import io

    from rich.console import Console

    from harness.cycle import DownloadConfig, DownloadRun
    from harness.cyclelog import CycleLog
    from harness.genome import HarnessGenome
    from harness.placement import SupervisorPlacer, find_supervisor
    from khepera_cli.download_cmd import LiveDisplay
    from khepera_hw import Khepera
    from simulator.tables import load_tables
    from simulator.world import World

    buf = io.StringIO()
    out = Console(file=buf, force_terminal=True, width=120)
    display = LiveDisplay(interval=0.0, out=out)
    robot = Khepera.open("mock://?seed=3")
    sup = find_supervisor(robot)
    run = DownloadRun(
        robot,
        HarnessGenome(weights=random_weights(1, PICKER)[0], path="g"),
        load_tables(default_tables_dir),
        World.paper(),
        DownloadConfig(epochs=1, steps=30),
        CycleLog(tmp_path / "l.csv"),
        placer=SupervisorPlacer(sup),
        supervisor=sup,
        observer=display,
    )
    summary = run.run()
    display.close()
    robot.close()
    text = buf.getvalue()
    assert summary["status"] == "completed"
    for part in (
        "epoch 1/1",
        "step 30/30",
        "sensors",
        "network",
        "events so far",
        "mock truth",
        "jitter",
        "overruns 0",
        "pickup_attempt",
        "epoch 1 done",
    ):
        assert part in text, part
