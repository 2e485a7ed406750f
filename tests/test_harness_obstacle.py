"""A world without a target or gripper on the robot (issue 14 §4, the obstacle world): nothing placed but the
robot, no pick-up or release, the judge's wall contacts, and Floreano & Mondada's fitness measured on the robot
with the simulator's definitions, beside the simulation's (``khepera compare``)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from evolve.genome import Genome, encode_weights
from harness.compare import simulate_genome
from harness.cycle import DownloadConfig, DownloadRun
from harness.cyclelog import CycleLog, read_cycle_log
from harness.errors import HarnessError
from harness.genome import HarnessGenome
from harness.placement import PromptPlacer, StartPose, SupervisorPlacer, find_supervisor, start_poses
from khepera_hw import Khepera, LinkConfig
from simulator.network import Architecture
from simulator.world import World, load_world

OBSTACLE = load_world("obstacle")
OA = Architecture(inputs=tuple(f"s{k}" for k in range(8)), outputs=("left_wheel", "right_wheel"))
PROVENANCE = {"fitness_kind": "obstacle_avoidance"}
#: full ahead whatever the sensors read: both wheel biases +5 (y = 0.993, the table's top state)
AHEAD = np.r_[np.zeros(16), 5.0, 5.0]
#: a Braitenberg-style avoider: the front-left sensors speed up the left wheel, the front-right ones the right
AVOIDER = np.r_[[2, 4, 6, 0, 0, 0, 0, 0], [0, 0, 0, -6, -4, -2, 0, 0], 1.5, 1.5]


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    from simulator.tables import load_tables

    return load_tables(default_tables_dir)


def genome(weights, name="oa"):
    return HarnessGenome(weights=weights, path=name, threshold=0.5, architecture=OA, provenance=dict(PROVENANCE))


def download(tables, tmp_path, weights, *, query="", epochs=2, steps=150, seed=0, world=OBSTACLE, name="oa"):
    robot = Khepera.open("mock://?seed=3" + query, link_config=LinkConfig(retries=3, reply_timeout=0.3))
    sup = find_supervisor(robot)
    cfg = DownloadConfig(epochs=epochs, steps=steps, seed=seed)
    run = DownloadRun(
        robot, genome(weights), tables, world, cfg, CycleLog(tmp_path / f"{name}.csv"), placer=SupervisorPlacer(sup),
        supervisor=sup,
    )  # fmt: skip
    summary = run.run()
    state = sup.object_state()
    robot.close()
    return summary, read_cycle_log(tmp_path / f"{name}.csv"), state


def fitness_from_log(rows, tables, epochs, steps):
    """Floreano & Mondada's fitness recomputed from the log with the simulator's definitions."""
    m = tables.motor
    v_max = max(np.abs(m.speeds_left).max(), np.abs(m.speeds_right).max())
    per_epoch = np.zeros(epochs)
    for r in rows:
        if int(r["step"]) < 0 or r["s0"] == "" or r["left_speed"] == "":
            continue
        vl, vr = float(r["left_speed"]) / v_max, float(r["right_speed"]) / v_max
        v, dv = 0.5 * (abs(vl) + abs(vr)), 0.5 * abs(vl - vr)
        i = max(min(int(r[f"s{k}"]) / 1023.0, 1.0) for k in range(8))
        per_epoch[int(r["epoch"])] += v * (1 - math.sqrt(dv)) * (1 - i)
    return float((per_epoch / steps).mean())


def test_the_obstacle_world_places_no_target_runs_no_procedure_and_scores_floreano_mondada(tables, tmp_path):
    summary, rows, state = download(tables, tmp_path, AVOIDER)
    assert summary["status"] == "completed" and summary["steps_done"] == 300
    assert summary["uses_gripper"] is False and summary["procedures"] == []
    assert all(e["start"]["target_x"] is None for e in summary["per_epoch"])
    assert "took the cylinder off the arena" in summary["per_epoch"][0]["placement"]
    assert state["state"] == "outside"  # the mock's cylinder is out of the way, sensed by nobody
    cyc = [r for r in rows if int(r["step"]) >= 0 and r["phase"] == "control"]
    assert len(cyc) == 300
    assert all("T,1,G" not in r["commands"] and r["barrier"] == "" for r in cyc)  # no barrier read
    assert all(r["true_target_x"] == r["true_target_y"] == "" for r in rows)
    assert all(r["y_pickup"] == r["y_release"] == "" for r in cyc)
    fit = summary["fitness"]["truth"]
    assert fit["kind"] == "obstacle_avoidance" and summary["fitness"]["judge"]["value"] == fit["value"]
    assert fit["value"] == pytest.approx(fitness_from_log(rows, tables, 2, 150), abs=1e-9)
    assert 0.2 < fit["value"] < 1.0  # it moves, mostly away from the walls
    sums = summary["avoidance_terms"]
    assert len(sums) == 2 and fit["measures"]["speed"] == pytest.approx(
        np.mean([s["wheel_speed_sum"] for s in sums]) / 150
    )
    assert isinstance(summary["t0_unix"], float) and summary["t0_unix"] > 1.6e9


def test_the_simulation_side_scores_the_same_fitness_on_the_same_starts(tables, tmp_path):
    """Full ahead on both sides, from the same starts: V = 1 and dv = 0 exactly, i (the walls met) close."""
    summary, _, _ = download(tables, tmp_path, AHEAD, epochs=2, steps=150)
    sim = simulate_genome(genome(AHEAD), tables, OBSTACLE, epochs=2, steps=150, seed=0)
    robot = summary["fitness"]["truth"]
    assert sim["fitness"]["kind"] == robot["kind"] == "obstacle_avoidance" and sim["events"]["pickup_attempt"] == 0
    assert robot["measures"]["speed"] == sim["fitness"]["measures"]["speed"] == pytest.approx(1.0)
    assert robot["measures"]["difference"] == sim["fitness"]["measures"]["difference"] == 0.0
    assert robot["measures"]["ir_max"] == pytest.approx(sim["fitness"]["measures"]["ir_max"], abs=0.05)
    assert robot["value"] == pytest.approx(sim["fitness"]["value"], rel=0.1)
    assert summary["truth_events"]["wall_contact"] == sim["events"]["wall_contact"] >= 1
    # the simulation's start poses are the robot's
    s = start_poses(tables, OBSTACLE, 0, 2)[1]
    assert summary["per_epoch"][1]["start"]["x"] == round(s.x, 2) and not s.has_target


def test_wall_contacts_are_judged_in_the_obstacle_world(tables, tmp_path):
    summary, rows, _ = download(tables, tmp_path, AHEAD, epochs=1, steps=200, name="ahead")
    assert summary["judge_events"]["wall_contact"] >= 1 and summary["truth_events"]["wall_contact"] >= 1
    assert summary["truth_events"]["target_displaced"] == 0  # nothing to push: the cylinder is off the arena
    fit = summary["fitness"]["truth"]
    assert fit["value"] < 0.5 and fit["measures"]["speed"] == pytest.approx(1.0)  # full speed into the wall


def test_a_robot_without_the_gripper_runs_the_obstacle_world_and_not_the_papers(tables, tmp_path):
    summary, _, _ = download(tables, tmp_path, AVOIDER, query="&gripper=0", epochs=1, steps=50, name="nog")
    assert summary["status"] == "completed" and summary["safety"] == {"motors_stopped": True}
    with pytest.raises(HarnessError, match="no gripper turret; the world 'paper' uses it"):
        download(tables, tmp_path, AVOIDER, query="&gripper=0", epochs=1, steps=5, world=World.paper(), name="p")


def test_a_person_is_asked_to_keep_the_arena_clear():
    said = []
    placer = PromptPlacer(OBSTACLE, prompt=lambda s: None, say=said.append)
    note = placer.place_epoch(StartPose(0, 100.0, 50.0, 90.0, math.nan, math.nan), 3)
    assert "keep the arena clear" in said[0] and "target at" not in said[0] and "no target" in note


def test_khepera_compare_puts_robot_and_simulation_side_by_side_for_the_obstacle_fitness(tmp_path):
    from khepera_cli.main import app

    path = Genome(genes=encode_weights(AVOIDER), architecture=OA, provenance=PROVENANCE).save(tmp_path / "g.json")
    log = tmp_path / "c.csv"
    result = CliRunner().invoke(
        app,
        ["compare", str(path), "--world", "obstacle", "--epochs", "1", "--steps", "60", "--port", "mock://?seed=2"]
        + ["--log", str(log)],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(log.with_suffix(".json").read_text())
    sim, robot = summary["compare"]["simulation"]["fitness"], summary["fitness"]["truth"]
    assert sim["kind"] == robot["kind"] == "obstacle_avoidance"
    row = next(r for r in summary["compare"]["rows"] if r["label"] == "fitness")
    assert row["sim"] == sim["value"] and row["truth"] == robot["value"]
