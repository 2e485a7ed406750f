"""Transfer, measured: robot / simulation on matched starts (harness.compare), `khepera compare` with several genomes
and lives, the replication's virtual-clock lives repeatable, and the placements of both worlds on the mock robot."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.compare import Life, life_of_summary, ratio, transfer, transfer_overall
from harness.errors import HarnessError
from simulator.controller import random_weights

from support import one_error_line, write_genome

PICKER = 2  # random_weights(1, 2): many pick-up attempts


# ------------------------------------------------------------------------------------------ the arithmetic


def test_transfer_is_the_robot_mean_over_the_simulated_mean_on_the_same_seeds():
    robot = [Life(1, {"release_outside": 2}, 10.0), Life(0, {"release_outside": 4}, 30.0)]
    sim = [Life(0, {"release_outside": 6}, 40.0), Life(1, {"release_outside": 2}, 20.0)]
    t = transfer(robot, sim)
    assert t["lives"] == 2 and t["seeds"] == [0, 1]
    assert t["robot"] == {"objects": 3.0, "fitness": 20.0} and t["sim"] == {"objects": 4.0, "fitness": 30.0}
    assert t["objects_ratio"] == 0.75 and t["fitness_ratio"] == round(20 / 30, 4)
    # per life, paired by seed
    assert [(p["seed"], p["robot_objects"], p["sim_objects"]) for p in t["per_life"]] == [(0, 4, 6), (1, 2, 2)]


def test_transfer_refuses_lives_that_do_not_start_alike_and_undefined_ratios_are_none():
    with pytest.raises(HarnessError, match="do not start alike"):
        transfer([Life(0, {"release_outside": 1}, 1.0)], [Life(1, {"release_outside": 1}, 1.0)])
    with pytest.raises(HarnessError, match="no robot lives"):
        transfer([], [])
    t = transfer([Life(0, {"release_outside": 1}, None)], [Life(0, {"release_outside": 0}, 2.0)])
    assert t["objects_ratio"] is None and t["fitness_ratio"] is None and t["robot"]["fitness"] is None
    assert ratio(None, 1.0) is None and ratio(1.0, 0) is None and ratio(1.0, 4.0) == 0.25


def test_over_all_is_the_ratio_of_the_means_and_the_floor_is_the_weakest_on_the_robot():
    a = transfer([Life(0, {"release_outside": 6}, 60.0)], [Life(0, {"release_outside": 6}, 60.0)])
    b = transfer(
        [Life(0, {"release_outside": 1}, 10.0), Life(1, {"release_outside": 0}, 0.0)],
        [Life(0, {"release_outside": 4}, 40.0), Life(1, {"release_outside": 4}, 40.0)],
    )
    o = transfer_overall({"a": a, "b": b})
    assert o["individuals"] == 2
    assert o["robot"]["objects"] == pytest.approx(3.25) and o["sim"]["objects"] == pytest.approx(5.0)
    assert o["objects_ratio"] == 0.65 and o["fitness_ratio"] == 0.65
    assert o["floor"] == {"individual": "b", "objects": 0.5, "sim_objects": 4.0, "lowest_life": 0}
    with pytest.raises(HarnessError, match="no individuals"):
        transfer_overall({})


def test_a_summary_gives_the_truth_or_the_judge_side():
    summary = {
        "config": {"seed": 3},
        "truth_events": {"release_outside": 2},
        "judge_events": {"release_outside": 1},
        "fitness": {"truth": {"value": 5.0}, "judge": {"value": 4.0}},
        "log": "x.csv",
    }
    assert life_of_summary(summary) == Life(3, {"release_outside": 2}, 5.0)
    assert life_of_summary(summary, "judge") == Life(3, {"release_outside": 1}, 4.0)
    with pytest.raises(HarnessError, match="no truth events"):
        life_of_summary({**summary, "truth_events": None})


# ------------------------------------------------------------------------------------------ khepera compare


def _invoke(*args):
    from khepera_cli.main import app

    env = {k: v for k, v in os.environ.items() if k != "KHEPERA_PORT"}
    return CliRunner().invoke(app, ["compare", *map(str, args)], env=env)


def test_compare_runs_several_genomes_for_several_lives_on_matched_starts(tmp_path, default_tables_dir):
    from harness.compare import simulate_genome
    from harness.genome import load_harness_genome
    from simulator.tables import load_tables
    from simulator.world import load_world

    genomes = [
        write_genome(tmp_path / f"g{k}.json", w, default_tables_dir) for k, w in enumerate(random_weights(2, PICKER))
    ]
    log = tmp_path / "c.csv"
    args = ["--port", "mock://?seed=3", "--epochs", "1", "--steps", "80", "--lives", "2", "--seed", "5"]
    result = _invoke(*genomes, *args, "--world", "evorobot", "--log", log)
    assert result.exit_code == 0, result.output
    assert "transfer on matched starts" in result.output and "floor (the weakest individual" in result.output
    rows = [line for line in result.output.splitlines() if line.lstrip("│ ").startswith(("g0 ", "g1 "))]
    assert len(rows) == 2  # each genome named by its file, not a cut-off folder
    data = json.loads((tmp_path / "c-transfer.json").read_text())
    assert data["robot_figures"] == "mock ground truth" and len(data["individuals"]) == 2
    tables, world = load_tables(default_tables_dir), load_world("evorobot")
    means = []
    for gi, path in enumerate(genomes):
        t = data["individuals"][str(path)]
        assert t["seeds"] == [5, 6]
        g = load_harness_genome(path)
        for k in range(2):
            summary = json.loads((tmp_path / f"c-genome{gi + 1}-life{k}.json").read_text())
            assert summary["config"]["seed"] == 5 + k and summary["world"] == "evorobot"
            sim = simulate_genome(g, tables, world, epochs=1, steps=80, seed=5 + k)
            assert t["per_life"][k]["sim_objects"] == sim["events"]["release_outside"]
            assert t["per_life"][k]["robot_objects"] == summary["truth_events"]["release_outside"]
        means.append(t["robot"]["objects"])
    assert data["overall"]["floor"]["objects"] == min(means)
    # a second run on the same logs is refused before the robot is opened
    again = _invoke(*genomes, *args, "--log", log)
    assert again.exit_code == 1 and "already exists" in one_error_line(again)


def test_compare_refuses_zero_lives_in_one_line(tmp_path, default_tables_dir):
    g = write_genome(tmp_path / "g.json", random_weights(1, PICKER)[0], default_tables_dir)
    result = _invoke(g, "--port", "mock://?seed=3", "--lives", "0", "--log", tmp_path / "x.csv")
    assert result.exit_code == 1 and "--lives must be a positive integer" in one_error_line(result)
    assert not list(tmp_path.glob("x*.csv"))


# ------------------------------------------------------------------------------------------ virtual-clock lives


def test_a_virtual_clock_life_repeats_exactly(tmp_path, default_tables_dir):
    from replication.robot import LifeTask, run_virtual_life

    g = write_genome(tmp_path / "g.json", random_weights(1, PICKER)[0], default_tables_dir)
    lives = []
    for k in range(2):
        task = LifeTask(0, 1, 1, 0, str(g), str(tmp_path / f"life{k}.csv"), 2, 150, "virtual")
        lives.append(run_virtual_life(task))
    a, b = lives
    assert a.complete and a.status == b.status and a.truth == b.truth and a.judge == b.judge
    assert a.fitness_truth == b.fitness_truth and sum(a.truth.values()) > 0
    assert (tmp_path / "life0.csv").read_bytes() == (tmp_path / "life1.csv").read_bytes()


def test_replication_settings_refuse_what_cannot_run(tmp_path):
    from replication import ReplicationError, ReplicationSettings

    assert ReplicationSettings().worlds == ("evorobot", "paper")
    assert ReplicationSettings(worlds="paper").worlds == ("paper",)
    for kw, message in (
        ({"pty_lives": 5}, "more than --lives 4"),
        ({"robot_lives": 0}, "--lives must be a positive integer"),
        ({"worlds": ("paper", "paper")}, "two worlds named 'paper'"),
        ({"worlds": ("nowhere",)}, "--world nowhere"),
        ({"worlds": ()}, "at least one world"),
    ):
        with pytest.raises(ReplicationError, match=message):
            ReplicationSettings(**kw)


def test_the_command_line_default_worlds_are_the_replications():
    from khepera_cli.replicate_cmd import DEFAULT_WORLDS
    from replication import DEFAULT_WORLDS as LIBRARY

    assert tuple(DEFAULT_WORLDS.split(",")) == LIBRARY


# ------------------------------------------------------------------------------------------ placement


class _Recording:
    """A placer that places through the mock's supervisor and records where the mock then has robot and target."""

    def __init__(self, supervisor):
        from harness.placement import SupervisorPlacer

        self.inner = SupervisorPlacer(supervisor)
        self.kind = self.inner.kind
        self.sup = supervisor
        self.starts: list[tuple[dict, dict]] = []
        self.replaced: list[tuple[float, float]] = []

    def place_epoch(self, pose, epochs):
        text = self.inner.place_epoch(pose, epochs)
        self.starts.append((self.sup.pose(), self.sup.object_state()))
        return text

    def replace_target(self, x, y):
        self.replaced.append((x, y))
        return self.inner.replace_target(x, y)


@pytest.mark.parametrize("world_name", ["evorobot", "paper"])
def test_the_mock_robot_is_placed_by_the_rule_of_the_world_given(tmp_path, default_tables_dir, world_name):
    from harness.cycle import DownloadConfig, DownloadRun
    from harness.cyclelog import CycleLog
    from harness.genome import load_harness_genome
    from harness.placement import find_supervisor, spawn_target_xy
    from khepera_hw import Khepera
    from simulator.sim import Simulator
    from simulator.tables import load_tables
    from simulator.world import load_world

    world = load_world(world_name)
    tables = load_tables(default_tables_dir)
    g = load_harness_genome(write_genome(tmp_path / "g.json", random_weights(1, PICKER)[0], default_tables_dir))
    epochs = 12
    with Khepera.open("mock://?seed=1", require_gripper=True) as robot:
        sup = find_supervisor(robot)
        placer = _Recording(sup)
        config = DownloadConfig(epochs=epochs, steps=2, seed=4, settle_s=0.0)
        summary = DownloadRun(robot, g, tables, world, config, CycleLog(tmp_path / "p.csv"), placer=placer).run()
    assert summary["status"] == "completed" and len(placer.starts) == epochs
    sim = Simulator(tables, world, n_robots=1, stream_ids=[0])
    r_robot, r_target = world.robot_radius_mm, world.target_radius_mm
    robot_min = r_robot + world.robot.start_wall_clearance_mm
    target_min = r_target + world.target.spawn_wall_clearance_mm
    w, h = world.arena.width_mm, world.arena.height_mm
    closest = math.inf
    for e, (pose, obj) in enumerate(placer.starts):
        sim.reset(seed=4, epoch=e)
        s = sim.state(0)
        # where the mock has them is where the simulator starts its epoch e, by the world's rule
        assert (pose["x"], pose["y"], obj["x"], obj["y"]) == pytest.approx(
            (s["x"], s["y"], s["target_x"], s["target_y"]), abs=1e-6
        )
        assert obj["state"] == "floor"
        assert robot_min <= pose["x"] <= w - robot_min and robot_min <= pose["y"] <= h - robot_min
        assert target_min <= obj["x"] <= w - target_min and target_min <= obj["y"] <= h - target_min
        closest = min(closest, obj["x"], obj["y"], w - obj["x"], h - obj["y"])
    if world_name == "evorobot":
        assert target_min == pytest.approx(120.0) and closest >= 120.0
    else:
        assert target_min == pytest.approx(31.5)
    # a target put back after a release outside follows the same rule
    rng = np.random.default_rng(0)
    for _ in range(200):
        x, y = spawn_target_xy(world, rng, (300.0, 175.0, 0.0))
        assert target_min <= x <= w - target_min and target_min <= y <= h - target_min
        assert math.hypot(x - 300.0, y - 175.0) >= r_robot + r_target + world.target.spawn_robot_clearance_mm
