"""The simulator's kernel runs any architecture with the same forward pass as NetworkController (one robot)."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import Simulator, SimulatorError, World, load_tables, random_weights
from simulator.controller import decode, forward
from simulator.layout import S_PROC
from simulator.network import E_PAPER, PAPER, Architecture, NetworkController

FF = Architecture(hidden=4)
ELMAN = Architecture(hidden=4, recurrent=True)
ELMAN_TANH = Architecture(
    inputs=("s0", "s1", "s2", "s3", "s4", "s5", "mean(s6,s7)", "barrier", "holding", "ambient1", "bias"),
    hidden=3,
    recurrent=True,
    activation="tanh",
)
WHEELS = Architecture(outputs=("left_wheel", "right_wheel"), hidden=2)


@pytest.fixture(scope="module")
def tables():
    return load_tables()


def same(a, b):
    assert np.array_equal(a.events, b.events)
    assert a.terms.keys() == b.terms.keys()
    for k in a.terms:
        assert np.array_equal(a.terms[k], b.terms[k]), k


def stepped(tables, arch, weights, epochs, steps, seed, act_of, ambient=None):
    """The fused run rebuilt through reset/step: act_of(i, obs) gives robot i's action (None = no reset)."""
    n = weights.shape[0]
    kw = {} if ambient is None else {"ambient": ambient}
    sim = Simulator(tables, World.paper(), n_robots=n, architecture=arch, **kw)
    events, terms = [], []
    for e in range(epochs):
        obs = sim.reset(seed=seed, epoch=e)
        act_of(None, None)
        for _ in range(steps):
            actions = np.zeros((n, 4), dtype=np.int64)
            for i in range(n):
                if sim._st[i, S_PROC] == 0:  # the network does not run during a procedure
                    actions[i] = act_of(i, obs[i])
            obs = sim.step(actions).observation
        tot = sim.epoch_totals()
        events.append(tot.events[:, 0])
        terms.append({k: v[:, 0] for k, v in tot.terms.items()})
    ev = np.stack(events, axis=1)
    tm = {k: np.stack([t[k] for t in terms], axis=1) for k in terms[0]}
    return ev, tm


def test_the_paper_perceptron_is_todays_forward_bit_for_bit(tables):
    """evaluate(PAPER) = today's perceptron (controller.forward/decode) driving step(); the generic loops agree."""
    w = random_weights(6, seed=21)
    w[3:, 22:24] -= 10.0  # three driving controllers: almost no procedure
    sim = Simulator(tables, World.paper())
    fused = sim.evaluate(w, epochs=2, steps=150, seed=4)
    y = np.zeros(4)
    nl, nr, thr = tables.n_left, tables.n_right, World.paper().controller.threshold

    def today(i, obs):
        if i is None:
            return None
        forward(w[i], obs, y)
        li, ri, pick, rel = decode(y, nl, nr, thr)
        return li, ri, int(pick), int(rel)

    ev, tm = stepped(tables, PAPER, w, 2, 150, 4, today)
    assert np.array_equal(fused.events, ev) and all(np.array_equal(fused.terms[k], tm[k]) for k in tm)
    assert fused.events.sum() > 0
    sim._arch = sim._arch.copy()
    sim._arch[E_PAPER] = 0  # the generic path on the paper's layout
    same(sim.evaluate(w, epochs=2, steps=150, seed=4), fused)


@pytest.mark.parametrize("arch", [FF, ELMAN, ELMAN_TANH, WHEELS], ids=["ff", "elman", "elman-tanh", "wheels"])
def test_network_controller_and_kernel_agree_step_by_step(tables, arch):
    rng = np.random.default_rng(8)
    w = rng.uniform(-4, 4, (4, arch.n_parameters))
    ambient = 0.3
    sim = Simulator(tables, World.paper(), architecture=arch, ambient=ambient)
    fused = sim.evaluate(w, epochs=2, steps=150, seed=9)
    thr = World.paper().controller.threshold
    ctls = [NetworkController(arch, w[i], tables.n_left, tables.n_right, thr, ambient=ambient) for i in range(4)]

    def net(i, obs):
        if i is None:
            for c in ctls:
                c.reset()  # the Elman context at each epoch start, as the kernel
            return None
        a = ctls[i].act(obs)
        return a.left_index, a.right_index, int(a.pickup), int(a.release)

    ev, tm = stepped(tables, arch, w, 2, 150, 9, net, ambient=ambient)
    assert np.array_equal(fused.events, ev)
    for k in tm:
        assert np.array_equal(fused.terms[k], tm[k]), k
    one = Simulator(tables, World.paper(), architecture=arch, ambient=ambient)
    trace = one.run(w[2], epochs=2, steps=150, seed=9, stream_id=2)
    same(trace.result, sim.evaluate(w[2:3], epochs=2, steps=150, seed=9, stream_ids=[2]))
    for i in range(4):  # each robot's scratch is its own: a batch is its robots alone
        same(sim.evaluate(w[i : i + 1], epochs=2, steps=150, seed=9, stream_ids=[i]), _row(fused, i))
    if "pickup" not in arch.outputs:
        assert fused.event("pickup_attempt").sum() == 0


def _row(res, i):
    return type(res)(
        events=res.events[i : i + 1],
        terms={k: v[i : i + 1] for k, v in res.terms.items()},
        epochs=res.epochs,
        steps=res.steps,
        seed=res.seed,
    )


def test_the_elman_context_matters_and_is_reset_each_epoch(tables):
    """Without the reset at the epoch start, stepping would differ from the fused run (the test above would
    catch it); here: zeroing the context weights changes the run, so the context is really used."""
    rng = np.random.default_rng(2)
    w = rng.uniform(-4, 4, (8, ELMAN.n_parameters))
    flat = w.copy()
    flat[:, 20:36] = 0.0  # the 16 context weights
    sim = Simulator(tables, World.paper(), architecture=ELMAN)
    a = sim.evaluate(w, epochs=1, steps=200, seed=1)
    b = sim.evaluate(flat, epochs=1, steps=200, seed=1)
    ff = Simulator(tables, World.paper(), architecture=FF).evaluate(np.delete(flat, np.s_[20:36], axis=1), 1, 200, 1)
    same(b, ff)  # an Elman network without context weights is the feed-forward one
    assert not np.array_equal(a.events, b.events) or any(not np.array_equal(a.terms[k], b.terms[k]) for k in a.terms)


def test_ambient_is_a_constant_of_the_simulator(tables):
    arch = Architecture(inputs=("ambient0",), outputs=("left_wheel", "right_wheel"))
    w = np.array([20.0, -20.0, -5.0, 5.0])  # dark (0.49): left fast forward, right backward; bright: the reverse
    runs = {}
    for label, kw in (("default", {}), ("dark", {"ambient": 500 / 1023}), ("lit", {"ambient": [0.05] * 8})):
        sim = Simulator(tables, World.paper().noise_free(), architecture=arch, **kw)
        runs[label] = sim.run(w, epochs=1, steps=20, seed=3)
    assert np.array_equal(runs["default"].heading_deg, runs["dark"].heading_deg)
    turn = np.diff(np.unwrap(np.radians(runs["dark"].heading_deg)))
    turn_lit = np.diff(np.unwrap(np.radians(runs["lit"].heading_deg)))
    assert (turn < 0).all() and (turn_lit > 0).all()  # turning clockwise in the dark, counter-clockwise lit
    with pytest.raises(SimulatorError, match="ambient must be a number or 8 numbers in 0..1"):
        Simulator(tables, architecture=arch, ambient=1.5)


def test_weights_must_fit_the_architecture(tables):
    sim = Simulator(tables, architecture=FF)
    with pytest.raises(SimulatorError, match=r"weights must have shape \(n, 44\) for the feedforward 5-4-4"):
        sim.evaluate(np.zeros((2, 24)))
    with pytest.raises(SimulatorError, match="44 values"):
        sim.run(np.zeros(24), epochs=1, steps=1)
    with pytest.raises(SimulatorError, match="architecture must be a simulator.network.Architecture"):
        Simulator(tables, architecture="elman")
    assert Simulator(tables).architecture == PAPER


def test_an_elman_batch_is_the_same_on_one_and_two_threads_and_shuffled(tables):
    import numba

    w = np.random.default_rng(6).uniform(-4, 4, (24, ELMAN.n_parameters))
    sim = Simulator(tables, World.paper(), architecture=ELMAN)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = sim.evaluate(w, epochs=2, steps=100, seed=3)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = sim.evaluate(w, epochs=2, steps=100, seed=3)
    finally:
        numba.set_num_threads(before)
    same(one, two)
    order = np.random.default_rng(0).permutation(24)
    shuffled = sim.evaluate(w[order], epochs=2, steps=100, seed=3, stream_ids=order)
    assert np.array_equal(shuffled.events, one.events[order])
