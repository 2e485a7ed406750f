"""Any network on the robot (issue 14 §2): a genome file's architecture runs through the download harness on the
in-process mock with the simulator's own NetworkController, and ``khepera simulate`` runs it in the simulator."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from evolve.genome import Genome, encode_weights
from harness.cycle import DownloadConfig, DownloadRun
from harness.cyclelog import CycleLog, read_cycle_log
from harness.errors import HarnessError
from harness.genome import HarnessGenome, load_harness_genome
from harness.linkbudget import AMBIENT_READ, CYCLE, cycle_budget, cycle_exchanges
from harness.placement import SupervisorPlacer, find_supervisor
from khepera_hw import Khepera, LinkConfig
from simulator.controller import observation_from_readings
from simulator.network import OUTPUT_NAMES, PAPER, Architecture, NetworkController
from simulator.world import World

WORLD = World.paper()
HIDDEN = Architecture(hidden=4)  # the paper's inputs and outputs, 4 hidden units: 5-4-4
ELMAN = Architecture(hidden=4, recurrent=True)
AMBIENT = Architecture(inputs=("s2", "s3", "mean(s0,s1)", "mean(s4,s5)", "ambient2"), outputs=OUTPUT_NAMES[:2])


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    from simulator.tables import load_tables

    return load_tables(default_tables_dir)


def weights_for(arch: Architecture, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-5.0, 5.0, arch.n_parameters)


def download(tables, tmp_path, arch, weights, *, epochs=2, steps=40, seed=1, world=WORLD, name="run"):
    robot = Khepera.open("mock://?seed=3", link_config=LinkConfig(retries=3, reply_timeout=0.3))
    sup = find_supervisor(robot)
    g = HarnessGenome(weights=weights, path=name, threshold=0.5, architecture=arch)
    log = CycleLog(tmp_path / f"{name}.csv")
    run = DownloadRun(
        robot,
        g,
        tables,
        world,
        DownloadConfig(epochs=epochs, steps=steps, seed=seed),
        log,
        placer=SupervisorPlacer(sup),
        supervisor=sup,
    )
    summary = run.run()
    robot.close()
    return run, summary, read_cycle_log(tmp_path / f"{name}.csv")


def network_rows(rows):
    """The cycles that ran the network (an IR reading was taken)."""
    return [r for r in rows if int(r["step"]) >= 0 and r["s0"] != ""]


def replay(arch, weights, tables, rows, threshold=0.5):
    """The logged readings through a fresh NetworkController, reset at each epoch start: (outputs, states)."""
    m = tables.motor
    ctl = NetworkController(
        arch, weights, len(m.speeds_left), len(m.speeds_right), threshold, speeds_left=m.speeds_left,
        speeds_right=m.speeds_right,
    )  # fmt: skip
    outs, states, epoch = [], [], None
    for r in network_rows(rows):
        if r["epoch"] != epoch:
            ctl.reset()
            epoch = r["epoch"]
        ir = [int(r[f"s{k}"]) for k in range(8)]
        holding = r["holding"] == "1"
        act = ctl.act(observation_from_readings(ir, holding), holding=holding)
        by_name = dict(zip(arch.outputs, act.outputs, strict=True))
        outs.append([by_name.get(o, np.nan) for o in OUTPUT_NAMES])
        states.append((act.left_index, act.right_index))
    return np.array(outs), states


def logged(rows):
    outs = np.array(
        [[float(r[c]) if r[c] != "" else np.nan for c in ("y_left", "y_right", "y_pickup", "y_release")] for r in rows]
    )
    return outs, [(int(r["left_state"]), int(r["right_state"])) for r in rows]


@pytest.mark.parametrize(
    "arch, seed, min_rows",
    [(HIDDEN, 10, 80), (ELMAN, 8, 80), (ELMAN, 3, 30)],
    ids=["hidden 5-4-4", "elman 5-4-4", "elman 5-4-4 with pick-ups"],
)
def test_a_hidden_or_elman_network_runs_on_the_mock_as_the_simulators_controller_would(
    tables, tmp_path, arch, seed, min_rows
):
    weights = weights_for(arch, seed)
    run, summary, rows = download(tables, tmp_path, arch, weights)
    assert summary["status"] == "completed" and summary["steps_done"] == 80
    assert summary["genome"]["architecture"] == arch.to_dict()
    net = network_rows(rows)
    assert len(net) >= min_rows  # a procedure cycle does not run the network
    assert bool(summary["procedures"]) == (min_rows < 80)  # the third case runs pick-ups between network cycles
    want_y, want_states = replay(arch, weights, tables, rows)
    got_y, got_states = logged(net)
    assert got_states == want_states
    assert np.allclose(got_y, want_y, atol=1e-5, equal_nan=True)
    assert len(set(got_states)) > 1  # the network did something, not one constant command


def test_the_elman_context_is_cleared_at_each_epoch_start_and_matters(tables, tmp_path):
    """Without the reset at the second epoch's start the replay differs: the harness resets as the simulator."""
    weights = weights_for(ELMAN, 8)
    _, _, rows = download(tables, tmp_path, ELMAN, weights)
    net = network_rows(rows)
    m = tables.motor
    ctl = NetworkController(ELMAN, weights, len(m.speeds_left), len(m.speeds_right), 0.5)
    no_reset = []
    for r in net:  # no reset between the epochs
        ir = [int(r[f"s{k}"]) for k in range(8)]
        holding = r["holding"] == "1"
        no_reset.append(ctl.act(observation_from_readings(ir, holding), holding=holding).outputs[0])
    got, _ = logged(net)
    first = next(k for k, r in enumerate(net) if r["epoch"] == "1")
    assert np.allclose(got[:first, 0], no_reset[:first], atol=1e-5)
    assert not np.allclose(got[first, 0], no_reset[first], atol=1e-4)


def test_a_network_with_ambient_inputs_reads_O_each_network_cycle_and_the_budget_counts_it(tables, tmp_path):
    weights = weights_for(AMBIENT, 6)
    _, summary, rows = download(tables, tmp_path, AMBIENT, weights, epochs=1, steps=15)
    assert summary["status"] == "completed"
    for r in network_rows(rows):
        cmds = r["commands"].split(";")
        assert cmds[:3] == ["N", "O", "T,1,G"]
        assert r["y_pickup"] == r["y_release"] == ""  # the network has no triggers: empty cells, not zeros
    assert cycle_exchanges() == CYCLE
    with_o = cycle_budget(38400, exchanges=cycle_exchanges(ambient=True))
    assert with_o.chars == cycle_budget(38400).chars + AMBIENT_READ.chars and "O" in with_o.commands
    assert cycle_budget(38400, exchanges=cycle_exchanges(barrier=False)).commands == ("N", "D")


def test_the_paper_network_still_runs_as_before(tables, tmp_path):
    weights = weights_for(PAPER, 7)
    _, summary, rows = download(tables, tmp_path, PAPER, weights, epochs=1, steps=30)
    want_y, want_states = replay(PAPER, weights, tables, rows)
    got_y, got_states = logged(network_rows(rows))
    assert summary["status"] == "completed" and got_states == want_states
    assert np.allclose(got_y, want_y, atol=1e-5)


def test_a_genome_file_of_another_network_loads_and_wrong_weights_are_one_line(tmp_path):
    weights = weights_for(ELMAN, 8)
    path = Genome(genes=encode_weights(weights), architecture=ELMAN).save(tmp_path / "elman.json")
    g = load_harness_genome(path)
    assert g.architecture == ELMAN and g.weights.shape == (ELMAN.n_parameters,)
    with pytest.raises(HarnessError, match=r"^g.json: weights must have 60 values") as info:
        HarnessGenome(weights=np.zeros(24), path="g.json", architecture=ELMAN)
    assert "\n" not in str(info.value)
    v1 = json.loads(Genome(genes=encode_weights(weights_for(PAPER, 1))).save(tmp_path / "p.json").read_text())
    assert load_harness_genome(tmp_path / "p.json").architecture == PAPER and v1["architecture"]["kind"] == "perceptron"


def test_khepera_simulate_runs_an_elman_genome(tmp_path):
    from khepera_cli.main import app

    path = Genome(genes=encode_weights(weights_for(ELMAN, 9)), architecture=ELMAN).save(tmp_path / "e.json")
    result = CliRunner().invoke(app, ["simulate", str(path), "--epochs", "1", "--steps", "20"])
    assert result.exit_code == 0, result.output
    assert "elman 5-4-4" in result.output
