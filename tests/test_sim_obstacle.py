"""The obstacle-avoidance world after Floreano & Mondada (1994) (issue 14 §4): no target, no gripper use, and
the per-step terms of their fitness V (1 - sqrt(dv)) (1 - i), summed per epoch in ``EvaluationResult.terms``
(``wheel_speed_sum``, ``wheel_difference_sum``, ``ir_max_sum``, ``avoidance_sum``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import SimTables, Simulator, SimulatorError, World, load_tables, load_world, random_weights
from simulator.sim import AVOIDANCE_TERMS

from test_sim_support import STAY, constant_ir, encoded_tables, hand_motor, park_target, quiet_world, raw

# hand_motor speed index: 0 -> -2, 1 -> -1, 2 -> 0, 3 -> +1, 4 -> +2 (the highest |speed| is 2)


def obstacle(**changes) -> World:
    return load_world("obstacle").noise_free().override(changes) if changes else load_world("obstacle").noise_free()


def test_the_packaged_obstacle_world_has_no_target_and_no_gripper():
    w = load_world("obstacle")
    assert w.name == "obstacle" and not w.target.present and not w.gripper.present
    assert (w.arena.width_mm, w.arena.height_mm) == (600.0, 350.0)
    assert w.sensors == World.paper().sensors and w.motors == World.paper().motors  # the paper's noise


def test_nothing_but_the_walls_is_sensed_and_nothing_can_be_gripped():
    sim = Simulator(encoded_tables(), obstacle())
    obs = sim.reset(seed=2)
    st = sim.state()
    assert math.isnan(st["target_x"]) and math.isnan(st["target_y"]) and st["targets_placed"] == 0
    assert st["target_state"] == "absent"
    assert np.all(sim.place_robot(0, 300.0, 175.0, 0.0) == 0.0)  # the arena's middle: nothing in range
    assert raw(sim.place_robot(0, 300.0, 27.5 + 9.0, 0.0))[0] == 3  # the bottom wall: distance bin 2 (code 3)
    res = sim.step([STAY, STAY, 1, 1])  # both triggers: ignored, the robot drives
    assert res.events.sum() == 0 and not res.info["busy"][0] and math.isnan(res.info["target_gap_mm"][0])
    with pytest.raises(SimulatorError, match="has no target"):
        sim.place_target(0, 100.0, 100.0)
    with pytest.raises(SimulatorError, match="has no target"):
        sim.set_holding(0)
    assert obs.shape == (1, 9)


def test_controllers_that_always_trigger_never_start_a_procedure(default_tables_dir):
    w = random_weights(20, seed=1)
    w[:, 22:24] = 10.0  # pick-up and release biases far above the threshold
    res = Simulator(load_tables(default_tables_dir), load_world("obstacle")).evaluate(w, epochs=2, steps=300, seed=3)
    tot = res.totals()
    for kind in ("pickup_attempt", "pickup_success", "pickup_nothing", "wall_grasp", "release_outside"):
        assert tot[kind].sum() == 0
    assert tot["busy_steps"].sum() == 0 and tot["near_steps"].sum() == 0 and tot["holding_steps"].sum() == 0
    assert tot["target_displaced"].sum() == 0 and tot["wall_contact"].sum() > 0
    # the same controllers in the paper's world do pick up
    paper = Simulator(load_tables(default_tables_dir)).evaluate(w, epochs=2, steps=300, seed=3)
    assert paper.totals()["pickup_attempt"].sum() > 0


@pytest.mark.parametrize(
    "left, right, v, dv",
    [(4, 4, 1.0, 0.0), (3, 3, 0.5, 0.0), (0, 4, 1.0, 1.0), (3, 1, 0.5, 0.5), (STAY, STAY, 0.0, 0.0), (2, 4, 0.5, 0.5)],
)
def test_the_per_step_terms_of_known_commands(left, right, v, dv):
    tables = SimTables(wall=constant_ir("wall", 511.5), target=constant_ir("target", 0.0), motor=hand_motor())
    sim = Simulator(tables, obstacle())
    sim.reset(seed=0)
    near = sim.place_robot(0, 300.0, 27.5 + 20.0, 90.0)  # only the bottom wall in range: every sensor 0.5
    assert near[:8] == pytest.approx(np.full(8, 0.5))
    info = sim.step([left, right, 0, 0]).info
    assert info["wheel_speed"][0] == pytest.approx(v) and info["wheel_difference"][0] == pytest.approx(dv)
    assert info["ir_max"][0] == pytest.approx(0.5)  # the observation the command was computed from
    assert info["avoidance"][0] == pytest.approx(v * (1 - math.sqrt(dv)) * 0.5)


def test_the_epoch_sums_are_the_sums_of_the_steps_and_evaluate_equals_stepping(default_tables_dir):
    tables = load_tables(default_tables_dir)
    sim = Simulator(tables, load_world("obstacle"))
    rng = np.random.default_rng(0)
    sim.reset(seed=9)
    sums = dict.fromkeys(("wheel_speed", "wheel_difference", "ir_max", "avoidance"), 0.0)
    for _ in range(200):
        act = [int(rng.integers(tables.n_left)), int(rng.integers(tables.n_right)), 0, 0]
        info = sim.step(act).info
        for k in sums:
            sums[k] += float(info[k][0])
    terms = sim.epoch_totals().terms
    for k, name in zip(sums, AVOIDANCE_TERMS, strict=True):
        assert terms[name][0, 0] == pytest.approx(sums[k], rel=1e-12)
    assert 0 < terms["avoidance_sum"][0, 0] < terms["wheel_speed_sum"][0, 0] <= 200
    genomes = random_weights(4, seed=6)
    res = sim.evaluate(genomes, epochs=2, steps=250, seed=1)
    one = Simulator(tables, load_world("obstacle"))
    trace = one.run(genomes[3], epochs=2, steps=250, seed=1, stream_id=3)
    for name in AVOIDANCE_TERMS:
        np.testing.assert_array_equal(trace.result.terms[name][0], res.terms[name][3])
    fitness = res.terms["avoidance_sum"].mean(axis=1) / res.steps
    assert np.all((fitness >= 0) & (fitness <= 1))


def test_procedure_steps_count_no_wheel_speed():
    tables = SimTables(wall=constant_ir("wall", 0.0), target=constant_ir("target", 0.0), motor=hand_motor())
    sim = Simulator(tables, quiet_world())
    sim.reset(seed=0)
    sim.place_robot(0, 300.0, 175.0, 0.0)
    park_target(sim)
    info = sim.step([4, 4, 1, 0]).info  # the paper's world: a pick-up starts, the procedure drives
    assert info["busy"][0] and info["wheel_speed"][0] == 0.0 and info["avoidance"][0] == 0.0


def test_target_present_must_be_a_boolean():
    from simulator import WorldError

    with pytest.raises(WorldError, match="'target.present' must be true or false"):
        World.from_dict({"format_version": 1, "target": {"present": 0}})
    assert "present" not in World.paper().to_dict()["target"]  # the paper's file is unchanged
