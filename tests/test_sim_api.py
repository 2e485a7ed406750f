"""The batch API and the fused path: seeding and determinism (batch size, batch position, threads),
evaluate == step-by-step, reset semantics, the event vocabulary, and clear errors."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from simulator import EVENT_KINDS, EvaluationResult, Simulator, SimulatorError, World, load_tables, random_weights
from simulator.sim import PARALLEL_STEP_MIN

from test_sim_support import encoded_tables


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    return load_tables(default_tables_dir)


@pytest.fixture(scope="module")
def genomes():
    w = random_weights(24, seed=4)
    w[::3, 22] -= 8.0  # a third rarely trigger a pick-up: they drive (and meet walls and targets)
    return w


def test_event_vocabulary_equals_the_mock_robots():
    from mock_robot.events import EVENT_KINDS as MOCK_KINDS
    from simulator.events import EVENT_KINDS as SIM_KINDS

    assert SIM_KINDS == MOCK_KINDS
    assert SIM_KINDS == (
        "pickup_attempt",
        "pickup_success",
        "pickup_nothing",
        "wall_grasp",
        "release_outside",
        "release_inside",
        "wall_contact",
        "target_displaced",
    )


def test_same_seed_same_results_other_seed_other_results(tables, genomes):
    sim = Simulator(tables)
    a = sim.evaluate(genomes, epochs=2, steps=300, seed=9)
    b = sim.evaluate(genomes, epochs=2, steps=300, seed=9)
    c = sim.evaluate(genomes, epochs=2, steps=300, seed=10)
    assert a == b
    assert a != c
    assert a.events.shape == (24, 2, 8) and a.events.dtype == np.int64
    assert set(a.terms) == {
        "near_steps",
        "front_steps",
        "graspable_steps",
        "holding_steps",
        "proximity_sum",
        "blocked_steps",
        "busy_steps",
        "wheel_speed_sum",
        "wheel_difference_sum",
        "ir_max_sum",
        "avoidance_sum",
    }
    assert all(v.shape == (24, 2) for v in a.terms.values())
    assert a.events.sum() > 0 and a.terms["near_steps"].sum() > 0


def test_results_do_not_depend_on_batch_size_or_position(tables, genomes):
    sim = Simulator(tables)
    full = sim.evaluate(genomes, epochs=2, steps=300, seed=3)
    head = sim.evaluate(genomes[:5], epochs=2, steps=300, seed=3)
    one = sim.evaluate(genomes[7], epochs=2, steps=300, seed=3, stream_ids=[7])  # serial path, 1 robot
    np.testing.assert_array_equal(full.events[:5], head.events)
    np.testing.assert_array_equal(full.events[7:8], one.events)
    for k in full.terms:
        np.testing.assert_array_equal(full.terms[k][:5], head.terms[k])
        np.testing.assert_array_equal(full.terms[k][7:8], one.terms[k])
    shuffled = np.random.default_rng(0).permutation(24)
    again = sim.evaluate(genomes[shuffled], epochs=2, steps=300, seed=3, stream_ids=shuffled)
    np.testing.assert_array_equal(again.events, full.events[shuffled])


def test_results_do_not_depend_on_the_thread_count(tables, genomes):
    sim = Simulator(tables)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = sim.evaluate(genomes, epochs=2, steps=300, seed=21)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = sim.evaluate(genomes, epochs=2, steps=300, seed=21)
    finally:
        numba.set_num_threads(before)
    assert one == two


def test_stream_ids_set_the_starting_conditions(tables):
    w = np.repeat(random_weights(1, seed=8), 3, axis=0)
    sim = Simulator(tables)
    res = sim.evaluate(w, epochs=1, steps=200, seed=1, stream_ids=[5, 5, 6])
    assert np.array_equal(res.events[0], res.events[1])
    assert res.terms["blocked_steps"][0] == res.terms["blocked_steps"][1]
    sims = [Simulator(tables, stream_ids=[sid]) for sid in (5, 6)]
    starts = [s.reset(seed=1) for s in sims]
    assert not np.array_equal(starts[0], starts[1])


@pytest.mark.parametrize("noise", [True, False])
def test_evaluate_equals_stepping_the_controller(tables, genomes, noise):
    world = World.paper() if noise else World.paper().noise_free()
    sim = Simulator(tables, world, n_robots=1)
    res = sim.evaluate(genomes[:4], epochs=2, steps=250, seed=17)
    for i in range(4):
        trace = sim.run(genomes[i], epochs=2, steps=250, seed=17, stream_id=i)
        assert np.array_equal(trace.result.events[0], res.events[i])
        for k in res.terms:
            np.testing.assert_array_equal(trace.result.terms[k][0], res.terms[k][i])
        assert np.array_equal(trace.events.reshape(2, 250, 8).sum(axis=1), res.events[i])


def test_parallel_and_serial_stepping_agree():
    tables = encoded_tables()
    big = Simulator(tables, World.paper(), n_robots=PARALLEL_STEP_MIN)  # stepped on all threads
    small = Simulator(tables, World.paper(), n_robots=10)  # on one
    np.testing.assert_array_equal(big.reset(seed=5)[:10], small.reset(seed=5))
    rng = np.random.default_rng(0)
    for _ in range(30):
        act = np.column_stack(
            [
                rng.integers(0, 5, PARALLEL_STEP_MIN),
                rng.integers(0, 5, PARALLEL_STEP_MIN),
                rng.random(PARALLEL_STEP_MIN) < 0.05,
                rng.random(PARALLEL_STEP_MIN) < 0.05,
            ]
        )
        a, b = big.step(act), small.step(act[:10])
        np.testing.assert_array_equal(a.observation[:10], b.observation)
        np.testing.assert_array_equal(a.events[:10], b.events)


def test_reset_semantics(tables):
    sim = Simulator(tables, n_robots=3)
    with pytest.raises(SimulatorError, match="first reset"):
        sim.reset()
    with pytest.raises(SimulatorError, match="before reset"):
        sim.step(np.zeros((3, 4), dtype=int))
    first = sim.reset(seed=4)
    second = sim.reset()
    assert sim.epoch == 1 and sim.seed == 4
    np.testing.assert_array_equal(second, sim.reset(seed=4, epoch=1))
    np.testing.assert_array_equal(first, sim.reset(seed=4))
    assert first.shape == (3, 9) and np.all((first >= 0) & (first <= 1)) and np.all(first[:, 8] == 0)
    for i in range(3):
        st = sim.state(i)
        assert 37.5 <= st["x"] <= 562.5 and 37.5 <= st["y"] <= 312.5
        assert st["targets_placed"] == 1 and st["procedure"] == "none"


def test_evaluate_leaves_the_batch_alone(tables, genomes):
    sim = Simulator(tables, n_robots=2)
    obs = sim.reset(seed=1)
    state = sim.state(1)
    sim.evaluate(genomes[:3], epochs=1, steps=50, seed=2)
    np.testing.assert_array_equal(sim.observation, obs)
    assert sim.state(1) == state


def test_step_result_layout(tables):
    sim = Simulator(tables, n_robots=2)
    sim.reset(seed=0)
    top_l, top_r = tables.n_left - 1, tables.n_right - 1
    res = sim.step(np.array([[0, 0, 0, 0], [top_l, top_r, 0, 0]]))
    assert res.observation.shape == (2, 9) and res.events.shape == (2, 8)
    assert set(res.info) == {
        "target_gap_mm",
        "target_bearing_deg",
        "near",
        "front",
        "graspable",
        "proximity",
        "blocked",
        "busy",
        "holding",
        "wheel_speed",
        "wheel_difference",
        "ir_max",
        "avoidance",
    }
    assert res.info["near"].dtype == bool and res.info["target_gap_mm"].dtype == np.float64
    assert np.all(np.abs(res.info["target_bearing_deg"]) <= 180)


def test_evaluation_result_helpers(tables, genomes):
    res = Simulator(tables).evaluate(genomes[:3], epochs=2, steps=100, seed=0)
    assert isinstance(res, EvaluationResult) and res.n_robots == 3 and res.epochs == 2 and res.steps == 100
    tot = res.totals()
    assert set(tot) == set(EVENT_KINDS) | set(res.terms)
    np.testing.assert_array_equal(tot["pickup_attempt"], res.event("pickup_attempt").sum(axis=1))
    with pytest.raises(SimulatorError, match="unknown event kind"):
        res.event("pickup")


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda s: s.evaluate(np.zeros((2, 23))), "shape (n, 24)"),
        (lambda s: s.evaluate(np.full((1, 24), np.nan)), "finite"),
        (lambda s: s.evaluate(np.zeros(24), seed=-1), "seed must be in 0.."),
        (lambda s: s.evaluate(np.zeros(24), seed=1.5), "seed must be an integer"),
        (lambda s: s.evaluate(np.zeros(24), epochs=0), "epochs must be a positive integer"),
        (lambda s: s.evaluate(np.zeros((2, 24)), stream_ids=[1]), "stream_ids must be 2 integers"),
        (lambda s: s.place_robot(0, 10, 100, 0), "would overlap a wall"),
        (lambda s: s.place_robot(3, 100, 100, 0), "robot index must be in 0..0"),
        (lambda s: s.place_target(0, s.state()["x"], s.state()["y"]), "overlap the robot body"),
        (lambda s: s.place_robot(0, float("nan"), 100, 0), "x must be a finite number"),
    ],
)
def test_bad_input_gives_one_clear_line(tables, call, fragment):
    sim = Simulator(tables)
    sim.reset(seed=0)
    with pytest.raises(SimulatorError) as info:
        call(sim)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_constructor_checks_its_arguments(tables):
    with pytest.raises(SimulatorError, match="tables must be SimTables"):
        Simulator("tables/")
    with pytest.raises(SimulatorError, match="n_robots must be a positive integer"):
        Simulator(tables, n_robots=0)
    with pytest.raises(SimulatorError, match="world must be a World"):
        Simulator(tables, world={"arena": {}})
