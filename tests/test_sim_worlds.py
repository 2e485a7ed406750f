"""The packaged worlds: the paper's placement and Evorobot*'s (targets at least 120 mm from the walls)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.placement import spawn_target_xy, start_poses
from simulator import load_tables
from simulator.errors import WorldError
from simulator.world import load_world, world_names, world_path


def test_the_packaged_worlds_are_found_by_name():
    assert {"paper", "evorobot"} <= set(world_names())
    assert load_world("evorobot").name == "evorobot" and load_world("paper").name == "paper"
    with pytest.raises(WorldError, match="no packaged world of that name .*evorobot, .*paper"):
        world_path("nosuch")


def _centres(world_name: str, n: int = 200):
    world = load_world(world_name)
    poses = start_poses(load_tables(None), world, seed=11, epochs=n)
    return world, np.array([(p.x, p.y, p.target_x, p.target_y) for p in poses])


def test_evorobots_targets_start_at_least_120_mm_from_every_wall_and_the_robot_40():
    world, c = _centres("evorobot")
    w, h = world.arena.width_mm, world.arena.height_mm
    tx, ty = c[:, 2], c[:, 3]
    assert min(tx.min(), ty.min(), w - tx.max(), h - ty.max()) >= 120.0 - 1e-9
    rx, ry = c[:, 0], c[:, 1]
    assert min(rx.min(), ry.min(), w - rx.max(), h - ry.max()) >= 40.0 - 1e-9
    # and the rule is the world's: the paper's targets come closer to the walls
    _, p = _centres("paper")
    assert min(p[:, 2].min(), p[:, 3].min(), w - p[:, 2].max(), h - p[:, 3].max()) < 60.0


def test_a_target_put_back_on_the_robot_follows_the_worlds_rule():
    world = load_world("evorobot")
    rng = np.random.default_rng(3)
    for _ in range(200):
        x, y = spawn_target_xy(world, rng, (300.0, 175.0, 0.0))
        assert 120.0 - 1e-9 <= x <= world.arena.width_mm - 120.0 and 120.0 - 1e-9 <= y <= world.arena.height_mm - 120.0


def test_simulate_and_replicate_take_a_world_by_name():
    from khepera_cli.main import app
    from replication import ReplicationError, ReplicationSettings

    runner = CliRunner()
    r = runner.invoke(app, ["simulate", "fixed", "--world", "evorobot", "--epochs", "1", "--steps", "20"])
    assert r.exit_code == 0 and "world: evorobot" in r.output, r.output
    r = runner.invoke(app, ["simulate", "fixed", "--world", "nosuch", "--epochs", "1", "--steps", "20"])
    assert r.exit_code == 1 and "no packaged world of that name" in r.output
    assert ReplicationSettings(world="evorobot").to_dict()["world"] == "evorobot"
    with pytest.raises(ReplicationError, match="--world nosuch"):
        ReplicationSettings(world="nosuch")
