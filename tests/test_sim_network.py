"""Controller architectures (simulator.network): names, parameter layouts, files, the forward pass, one robot."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from simulator import FIXED_WEIGHTS, PerceptronController, SimulatorError
from simulator.controller import forward
from simulator.network import (
    AMBIENT_DARK,
    E_PAPER,
    PAPER,
    Architecture,
    NetworkController,
    ambient_from_readings,
    check_parameters,
    forward_network,
    new_scratch,
)

FF = Architecture(hidden=4)
ELMAN = Architecture(hidden=4, recurrent=True)
WIDE = Architecture(
    inputs=("s0", "s7", "mean(s1,s6)", "barrier", "holding", "ambient3", "bias"),
    outputs=("right_wheel", "release", "left_wheel"),
    hidden=3,
    recurrent=True,
    activation="tanh",
)


def reference_value(name, obs, holding, ambient):
    if name.startswith("mean("):
        a, b = (int(t.strip()[1]) for t in name[5:-1].split(","))
        return (obs[a] + obs[b]) / 2
    if name.startswith("ambient"):
        return ambient[int(name[7:])]
    if name.startswith("s"):
        return obs[int(name[1:])]
    return {"barrier": obs[8], "holding": holding, "bias": 1.0}[name]


def reference_forward(arch, params, obs, holding, ambient, context):
    """numpy, written from the layout in the module docstring; returns (outputs by role, new context)."""
    act = (lambda a: np.tanh(a)) if arch.activation == "tanh" else (lambda a: 1 / (1 + np.exp(-a)))
    x = np.array([reference_value(n, obs, holding, ambient) for n in arch.inputs])
    n_in, n_out, nh = arch.n_inputs, arch.n_outputs, arch.hidden
    p = np.asarray(params)
    if nh == 0:
        y = act(p[: n_in * n_out].reshape(n_out, n_in) @ x + p[n_in * n_out :])
    else:
        at = n_in * nh
        a = p[:at].reshape(nh, n_in) @ x
        if arch.recurrent:
            a = a + p[at : at + nh * nh].reshape(nh, nh) @ context
            at += nh * nh
        h = act(a + p[at : at + nh])
        at += nh
        y = act(p[at : at + n_out * nh].reshape(n_out, nh) @ h + p[at + n_out * nh :])
        context = h if arch.recurrent else context
    if arch.activation == "tanh":
        y = (y + 1) / 2
    out = np.zeros(4)
    for o, name in enumerate(arch.outputs):
        out[("left_wheel", "right_wheel", "pickup", "release").index(name)] = y[o]
    return out, context


def test_parameter_counts_and_kinds():
    assert PAPER.n_parameters == 24 and PAPER.kind == "perceptron"
    assert FF.n_parameters == 5 * 4 + 4 + 4 * 4 + 4 == 44 and FF.kind == "feedforward"
    assert ELMAN.n_parameters == 44 + 16 and ELMAN.kind == "elman"
    wheels = Architecture(outputs=("left_wheel", "right_wheel"))
    assert wheels.n_parameters == 12
    assert WIDE.n_parameters == 7 * 3 + 9 + 3 + 3 * 3 + 3
    assert ELMAN.describe() == "elman 5-4-4 (logistic), 60 parameters"
    assert WIDE.needs_ambient and not PAPER.needs_ambient


def test_the_paper_architecture_is_the_perceptron_bit_for_bit():
    """The fast path (controller.forward) and the generic loops both give today's outputs exactly."""
    rng = np.random.default_rng(3)
    arch = PAPER.encode()
    generic = arch.copy()
    generic[E_PAPER] = 0
    assert arch[E_PAPER] == 1
    mem = new_scratch(PAPER, 1)[0]
    a, b, c = np.zeros(4), np.zeros(4), np.zeros(4)
    for _ in range(200):
        p, obs = rng.uniform(-10, 10, 24), rng.uniform(0, 1, 9)
        obs[8] = float(rng.random() < 0.5)
        forward(p, obs, a)
        forward_network(arch, p, obs, obs[8], mem, b)
        forward_network(generic, p, obs, obs[8], mem, c)
        assert np.array_equal(a, b) and np.array_equal(a, c)
    assert "params[5*o + k]" in PAPER.parameter_layout and "params[20 + o]" in PAPER.parameter_layout


@pytest.mark.parametrize("arch", [FF, ELMAN, WIDE, Architecture(activation="tanh"), Architecture(hidden=2)])
def test_forward_matches_the_layout(arch):
    rng = np.random.default_rng(7)
    enc = arch.encode()
    ambient = rng.uniform(0, 1, 8)
    mem = new_scratch(arch, 1, ambient)[0]
    context = np.zeros(arch.hidden)
    p = rng.uniform(-3, 3, arch.n_parameters)
    out = np.zeros(4)
    for _ in range(30):  # a sequence: the Elman context carries over
        obs = rng.uniform(0, 1, 9)
        obs[8] = float(rng.random() < 0.5)
        holding = float(rng.random() < 0.5)
        forward_network(enc, p, obs, holding, mem, out)
        expected, context = reference_forward(arch, p, obs, holding, ambient, context)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-15)
    if "pickup" not in arch.outputs:
        assert out[2] == 0.0


def test_parameter_layout_offsets_of_an_elman_network():
    """One weight at a time lands where parameter_layout says."""
    p = np.zeros(ELMAN.n_parameters)
    obs = np.array([0, 0, 0.8, 0, 0, 0, 0, 0, 0.0])  # s2 = input 0
    enc = ELMAN.encode()
    mem = new_scratch(ELMAN, 1)[0]
    out = np.zeros(4)
    p[5 * 1 + 0] = 2.0  # input 0 -> hidden 1
    p[20 + 16 + 2] = -1.0  # bias of hidden 2 (after 20 input and 16 context weights)
    p[40 + 4 * 3 + 1] = 3.0  # hidden 1 -> output 3 (release)
    p[56 + 0] = 0.5  # bias of output 0
    forward_network(enc, p, obs, 0.0, mem, out)
    h1 = 1 / (1 + math.exp(-1.6))
    assert out[3] == pytest.approx(1 / (1 + math.exp(-(3.0 * h1))))
    assert out[0] == pytest.approx(1 / (1 + math.exp(-0.5)))
    p[20 + 4 * 0 + 1] = 5.0  # context 1 -> hidden 0: the second step sees hidden 1 of the first
    p[40 + 4 * 0 + 0] = 1.0  # hidden 0 -> output 0
    mem = new_scratch(ELMAN, 1)[0]
    logistic = lambda a: 1 / (1 + math.exp(-a))  # noqa: E731
    forward_network(enc, p, obs, 0.0, mem, out)
    assert out[0] == pytest.approx(logistic(0.5 + 0.5))  # context 0: hidden 0 = logistic(0)
    forward_network(enc, p, obs, 0.0, mem, out)
    assert out[0] == pytest.approx(logistic(0.5 + logistic(5.0 * h1)))
    assert "params[20 + 4*h + j]" in ELMAN.parameter_layout and "params[56 + o]" in ELMAN.parameter_layout


def test_dict_round_trip_is_json_safe():
    for arch in (PAPER, FF, ELMAN, WIDE):
        d = json.loads(json.dumps(arch.to_dict()))
        assert d["n_parameters"] == arch.n_parameters and d["kind"] == arch.kind
        assert Architecture.from_dict(d) == arch
    assert Architecture.from_dict({}) == PAPER
    assert Architecture.from_dict({"inputs": "s2, s3,mean(s0, s1),mean(s4,s5),barrier"}) == PAPER


@pytest.mark.parametrize(
    "data, fragment",
    [
        ([1], "architecture must be an object"),
        ({"hiden": 4}, "unknown key 'hiden'"),
        ({"hidden": -1}, "architecture.hidden must be a non-negative integer"),
        ({"hidden": True}, "architecture.hidden must be"),
        ({"recurrent": "yes"}, "architecture.recurrent must be true or false"),
        ({"recurrent": True}, "recurrent (Elman) needs hidden units"),
        ({"activation": "relu"}, "activation must be one of logistic, tanh"),
        ({"inputs": ["s2", "s9"]}, "unknown input 's9'"),
        ({"inputs": ["s2", "s2"]}, "name 's2' twice"),
        ({"inputs": "s2,mean(s1,s1)"}, "mean of a sensor with itself"),
        ({"inputs": []}, "at least one input"),
        ({"outputs": ["left_wheel"]}, "must include left_wheel and right_wheel"),
        ({"outputs": ["left_wheel", "right_wheel", "grip"]}, "unknown output 'grip'"),
        ({"kind": "elman"}, "architecture.kind is 'elman'"),
        ({"kind": "mlp"}, "architecture.kind must be one of perceptron, feedforward, elman"),
        ({"hidden": 4, "n_parameters": 24}, "architecture.n_parameters is 24 but the architecture has 44"),
    ],
)
def test_bad_architectures_are_one_line_naming_the_field(data, fragment):
    with pytest.raises(SimulatorError) as exc:
        Architecture.from_dict(data)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_parse_inputs():
    assert Architecture.parse_inputs("s2,s3,mean(s0,s1),mean(s4,s5),barrier") == PAPER.inputs
    assert Architecture.parse_inputs(" ambient0 , bias,holding ") == ("ambient0", "bias", "holding")
    for bad, fragment in (("s2,,s3", "an empty name"), ("", "no input names"), ("s2,light", "unknown input")):
        with pytest.raises(SimulatorError, match=fragment):
            Architecture.parse_inputs(bad)


def test_parameters_are_checked_against_the_architecture():
    assert check_parameters(np.zeros(44), FF).shape == (44,)
    assert check_parameters(np.zeros(44), FF, batch=True).shape == (1, 44)
    with pytest.raises(SimulatorError, match=r"shape \(n, 60\) for the elman 5-4-4"):
        check_parameters(np.zeros((3, 44)), ELMAN, batch=True)
    with pytest.raises(SimulatorError, match="44 values"):
        check_parameters(np.zeros(24), FF)


def test_network_controller_for_one_robot():
    rng = np.random.default_rng(11)
    p = rng.uniform(-3, 3, ELMAN.n_parameters)
    ctl = NetworkController(ELMAN, p, 5, 7, 0.6, speeds_left=[-2, -1, 0, 1, 2])
    obs = [rng.uniform(0, 1, 9) for _ in range(5)]
    first = [ctl.act(o) for o in obs]
    ctl.reset()
    again = [ctl.act(o) for o in obs]
    context = np.zeros(4)
    for a, b, o in zip(first, again, obs, strict=True):
        expected, context = reference_forward(ELMAN, p, o, o[8], None, context)
        np.testing.assert_allclose(a.outputs, expected, rtol=1e-12)
        assert np.array_equal(a.outputs, b.outputs)
        assert a.left_index == min(int(expected[0] * 5), 4) and a.right_index == min(int(expected[1] * 7), 6)
        assert a.left_speed == [-2, -1, 0, 1, 2][a.left_index] and math.isnan(a.right_speed)
        assert a.pickup == (expected[2] > 0.6) and a.release == (expected[3] > 0.6)
    no_reset = ctl.act(obs[0])
    assert not np.array_equal(no_reset.outputs, first[0].outputs)  # the context of the last step


def test_holding_and_ambient_inputs_on_the_robot():
    arch = Architecture(inputs=("holding", "ambient2"), outputs=("left_wheel", "right_wheel"))
    p = np.array([4.0, 0.0, 0.0, 4.0, 0.0, 0.0])  # left <- holding, right <- ambient2
    ctl = NetworkController(arch, p, 10, 10, 0.5)
    assert ctl.needs_ambient
    with pytest.raises(SimulatorError, match="reads ambient light"):
        ctl.act(np.zeros(9))
    amb = ambient_from_readings([500, 500, 1023, 500, 500, 500, 500, 500])
    act = ctl.act(np.zeros(9), holding=True, ambient=amb)
    np.testing.assert_allclose(act.outputs, [1 / (1 + math.exp(-4.0))] * 2)
    assert act.pickup is False and act.release is False and act.outputs.shape == (2,)
    fixed = NetworkController(arch, p, 10, 10, 0.5, ambient=AMBIENT_DARK)
    assert fixed.act(np.zeros(9)).outputs[1] == pytest.approx(1 / (1 + math.exp(-4.0 * 500 / 1023)))
    with pytest.raises(SimulatorError, match="ambient must be a number or 8 numbers in 0..1"):
        NetworkController(arch, p, 10, 10, 0.5, ambient=[0.5, 2.0] * 4)
    with pytest.raises(SimulatorError, match="6 values for the perceptron 2-2"):
        NetworkController(arch, np.zeros(24), 10, 10)
    with pytest.raises(SimulatorError, match="n_left must be a positive integer"):
        NetworkController(arch, p, 0, 10)


def test_perceptron_controller_is_the_paper_network():
    speeds = [-10, -5, 0, 5, 10]
    old = PerceptronController(FIXED_WEIGHTS, speeds, threshold=0.5)
    new = NetworkController(PAPER, FIXED_WEIGHTS, 5, 5, 0.5, speeds_left=speeds, speeds_right=speeds)
    rng = np.random.default_rng(5)
    for _ in range(20):
        obs = rng.uniform(0, 1, 9)
        a, b = old.act(obs), new.act(obs)
        assert a[:6] == b[:6] and np.array_equal(a.outputs, b.outputs)
