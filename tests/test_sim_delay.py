"""The sensing-to-action delay (issue 12 §3, ``controller.action_delay_ms``): the first delay / 100 ms of a
step still runs the previous step's motor command, blended with this step's in the table's displacements;
the robot stands before its first command and after a procedure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import FIXED_WEIGHTS, SimTables, Simulator, World, WorldError, load_tables

from test_sim_support import STAY, constant_ir, hand_motor, park_target, quiet_world

# hand_motor speed index: 0 -> -2, 1 -> -1, 2 -> 0, 3 -> +1, 4 -> +2; forward = l + r mm,
# lateral = (r - l) / 10 mm, turn = 2 (r - l) degrees


def make(delay_ms: float, **changes) -> Simulator:
    tables = SimTables(wall=constant_ir("wall", 0.0), target=constant_ir("target", 0.0), motor=hand_motor())
    sim = Simulator(tables, quiet_world(**{"controller.action_delay_ms": delay_ms, **changes}))
    sim.reset(seed=0)
    sim.place_robot(0, 300.0, 175.0, 0.0)
    park_target(sim)
    return sim


def move(sim: Simulator, action) -> tuple[float, float, float]:
    """(forward, lateral, turn deg) of one step, in the frame of the robot before it."""
    a = sim.state()
    sim.step(action)
    b = sim.state()
    h = math.radians(a["heading_deg"])
    dx, dy = b["x"] - a["x"], b["y"] - a["y"]
    turn = (b["heading_deg"] - a["heading_deg"] + 180.0) % 360.0 - 180.0
    return dx * math.cos(h) + dy * math.sin(h), -dx * math.sin(h) + dy * math.cos(h), turn


def test_a_30_ms_delay_blends_the_previous_command_into_the_first_30_percent():
    sim = make(30.0)
    assert move(sim, [4, 4, 0, 0]) == pytest.approx((0.7 * 4.0, 0.0, 0.0))  # from standing: 70 % of the step
    assert move(sim, [3, 3, 0, 0]) == pytest.approx((0.3 * 4.0 + 0.7 * 2.0, 0.0, 0.0))
    assert move(sim, [4, 0, 0, 0]) == pytest.approx((0.3 * 2.0, 0.7 * -0.4, 0.7 * -8.0))
    assert move(sim, [4, 0, 0, 0]) == pytest.approx((0.0, -0.4, -8.0))  # the same command twice: all of it


def test_no_delay_moves_at_once_and_a_full_step_of_delay_runs_the_last_command():
    now = make(0.0)
    assert move(now, [4, 4, 0, 0]) == pytest.approx((4.0, 0.0, 0.0))
    late = make(100.0)
    assert move(late, [4, 4, 0, 0]) == pytest.approx((0.0, 0.0, 0.0))
    assert move(late, [STAY, STAY, 0, 0]) == pytest.approx((4.0, 0.0, 0.0))
    assert move(late, [1, 3, 0, 0]) == pytest.approx((0.0, 0.0, 0.0))  # the STAY of the step before
    assert move(late, [1, 3, 0, 0]) == pytest.approx((0.0, 0.2, 4.0))


def test_a_procedure_leaves_the_wheels_stopped_and_a_new_epoch_starts_standing():
    sim = make(40.0)
    move(sim, [4, 4, 0, 0])
    sim.step([4, 4, 1, 0])  # a pick-up: the procedure drives
    while sim.state()["procedure"] != "none":
        sim.step([4, 4, 0, 0])
    assert move(sim, [4, 4, 0, 0]) == pytest.approx((0.6 * 4.0, 0.0, 0.0))
    sim.reset()
    sim.place_robot(0, 300.0, 175.0, 0.0)
    park_target(sim)
    assert move(sim, [4, 4, 0, 0]) == pytest.approx((0.6 * 4.0, 0.0, 0.0))


def test_a_procedures_command_is_late_too_the_body_creeps_on_before_the_back_off():
    backoff = World.paper().pickup.backoff_mm
    for delay_ms, creep in ((0.0, 0.0), (40.0, 0.4 * 4.0)):
        sim = make(delay_ms)
        move(sim, [4, 4, 0, 0])
        assert move(sim, [4, 4, 1, 0]) == pytest.approx((creep - backoff, 0.0, 0.0))
        assert sim.state()["procedure"] == "pickup"
        assert move(sim, [4, 4, 0, 0]) == pytest.approx((0.0, 0.0, 0.0))  # lowering: the wheels stand
    sim = make(40.0)  # a pick-up from standing: nothing to creep on with
    assert move(sim, [STAY, STAY, 1, 0]) == pytest.approx((-backoff, 0.0, 0.0))


def test_with_noise_the_fused_run_equals_stepping_and_the_delay_changes_the_run(default_tables_dir):
    tables = load_tables(default_tables_dir)
    genomes = np.tile(FIXED_WEIGHTS, (3, 1))
    for motors in ("uniform", "table"):
        w = World.paper().override({"controller.action_delay_ms": 35, "motors.noise.kind": motors})
        sim = Simulator(tables, w)
        res = sim.evaluate(genomes, epochs=2, steps=300, seed=4)
        trace = sim.run(FIXED_WEIGHTS, epochs=2, steps=300, seed=4, stream_id=1)
        np.testing.assert_array_equal(trace.result.events[0], res.events[1])
        for k in res.terms:
            np.testing.assert_array_equal(trace.result.terms[k][0], res.terms[k][1])
        plain = Simulator(tables, World.paper().override({"motors.noise.kind": motors}))
        assert plain.evaluate(genomes, epochs=2, steps=300, seed=4) != res


@pytest.mark.parametrize("bad, fragment", [(150, "must be at most one control step"), (-5, "must be >= 0")])
def test_a_delay_outside_one_step_is_refused(bad, fragment):
    with pytest.raises(WorldError, match=f"controller.action_delay_ms {fragment}"):
        World.paper().override({"controller.action_delay_ms": bad})


def test_the_delay_key_is_written_only_when_set():
    assert "action_delay_ms" not in World.paper().to_dict()["controller"]
    assert World.paper().override({"controller.action_delay_ms": 20}).to_dict()["controller"]["action_delay_ms"] == 20
