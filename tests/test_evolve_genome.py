"""The genotype encoding and genome.json: mapping, round trips, strict validation with one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evolve.errors import GenomeError
from evolve.genome import (
    ARCHITECTURE,
    FORMAT_VERSION,
    N_PARAMETERS,
    Genome,
    bits_to_genes,
    decode_genes,
    encode_weights,
    genes_to_bits,
    load_genome,
)
from simulator.network import PAPER, Architecture

GENES = np.arange(24, dtype=np.uint8) * 11  # 0, 11, ..., 253
DATA = Path(__file__).parent / "data"


def _genome(**kw) -> Genome:
    base = dict(
        genes=GENES,
        weight_range=5.0,
        threshold=0.5,
        speeds_left=(-2, -1, 1, 2),
        speeds_right=(-2, -1, 1, 2),
        provenance={"run": "t", "seed": 3, "replicate": 1, "generation": 7, "fitness": 1.5},
    )
    base.update(kw)
    return Genome(**base)


def test_mapping_endpoints_and_linearity():
    w = decode_genes(np.array([0, 255, 127, 128] + [0] * 20), 5.0)
    assert w[0] == -5.0 and w[1] == 5.0
    assert w[2] == pytest.approx(-5.0 + 127 * 10 / 255) and w[3] == pytest.approx(-5.0 + 128 * 10 / 255)
    assert w[2] < 0 < w[3]
    steps = np.diff(decode_genes(np.arange(24), 2.0))
    assert np.allclose(steps, 4.0 / 255)
    # other ranges scale linearly
    assert np.allclose(decode_genes(GENES, 10.0), 2 * decode_genes(GENES, 5.0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 255), min_size=24, max_size=24), st.floats(0.1, 50.0))
def test_genes_weights_round_trip(genes, r):
    g = np.array(genes, dtype=np.uint8)
    assert np.array_equal(encode_weights(decode_genes(g, r), r), g)
    assert np.array_equal(bits_to_genes(genes_to_bits(g)), g)


def test_bits_are_msb_first():
    g = np.zeros(24, dtype=np.uint8)
    g[0], g[23] = 128, 1
    bits = genes_to_bits(g)
    assert len(bits) == 192 and bits[0] == "1" and bits[1:191] == "0" * 190 and bits[191] == "1"


def test_bad_genes_are_refused():
    with pytest.raises(GenomeError, match=r"shape \(24,\) for the perceptron 5-4"):
        _genome(genes=np.zeros(23, dtype=np.uint8))
    with pytest.raises(GenomeError, match="0..255"):
        decode_genes(np.full(24, 256))
    with pytest.raises(GenomeError, match="integers"):
        decode_genes(np.zeros(24))
    with pytest.raises(GenomeError, match="weight_range"):
        decode_genes(GENES, 0.0)
    with pytest.raises(GenomeError, match="threshold"):
        _genome(threshold=1.0)


def test_save_load_round_trip(tmp_path: Path):
    g = _genome()
    path = g.save(tmp_path / "genome.json")
    back = load_genome(path)
    assert back == g
    assert np.array_equal(back.weights, decode_genes(GENES, 5.0))
    data = json.loads(path.read_text())
    # the file has what a reader needs: bits, weights (also for the simulator's --genome), mapping, provenance
    assert data["format_version"] == FORMAT_VERSION == 2
    assert data["bits"] == genes_to_bits(GENES)
    assert data["weights"] == [float(w) for w in decode_genes(GENES, 5.0)]
    assert data["architecture"] == PAPER.to_dict() and data["architecture"]["inputs"][2] == "mean(s0,s1)"
    assert data["encoding"] == "8bit" and data["decoding"]["weight_range"] == 5.0 and data["n_parameters"] == 24
    assert data["thresholds"] == {"pickup": 0.5, "release": 0.5}
    assert data["motor_states"]["speeds_left"] == [-2.0, -1.0, 1.0, 2.0]
    assert data["provenance"]["generation"] == 7


def test_weights_key_runs_in_the_simulator(tmp_path: Path):
    from simulator.controller import check_weights

    path = _genome().save(tmp_path / "g.json")
    w = check_weights(json.loads(path.read_text())["weights"])
    assert np.array_equal(w, load_genome(path).weights)


def _edited(tmp_path: Path, edit) -> Path:
    data = _genome().to_dict()
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(format_version=3), "format_version 3"),
        (lambda d: d.pop("format_version"), "format_version must be an integer"),
        (lambda d: d.update(format="khepera-hil world"), "not a genome file"),
        (lambda d: d.update(genes=d["genes"][:20]), "'genes' must be a list of 24 integers"),
        (lambda d: d["genes"].__setitem__(3, 300), "0..255"),
        (lambda d: d["genes"].__setitem__(3, 1.5), "'genes' must be a list of 24 integers"),
        (lambda d: d.update(bits="0" * 192), "'bits' does not match"),
        (lambda d: d["weights"].__setitem__(5, 9.0), r"weights\[5\]"),
        (lambda d: d.update(weights=d["weights"] + [0.0]), "'weights' must be 24 numbers"),
        (lambda d: d["decoding"].update(bits_per_parameter=16), "decoding must be 8 bits"),
        (lambda d: d["decoding"].update(mapping="w = g"), "mapping"),
        (lambda d: d.update(encoding="4bit"), "encoding must be one of 8bit, real"),
        (lambda d: d["architecture"].update(hidden_units=4), "architecture.hidden_units"),
        (lambda d: d["architecture"]["inputs"].__setitem__(0, "s9"), "architecture"),
        (lambda d: d["architecture"].update(outputs=d["architecture"]["outputs"][:3]), "n_parameters"),
        (lambda d: d["architecture"].update(hidden=3), "architecture.kind"),
        (lambda d: d.update(thresholds={"pickup": 0.5, "release": 0.7}), "thresholds"),
        (lambda d: d.pop("architecture"), "missing 'architecture'"),
        (lambda d: d.update(provenance=[1]), "provenance"),
    ],
)
def test_load_refuses_faults_in_one_line_naming_the_file(tmp_path: Path, edit, message):
    path = _edited(tmp_path, edit)
    with pytest.raises(GenomeError, match=message) as info:
        load_genome(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


def test_load_refuses_missing_and_malformed_files(tmp_path: Path):
    with pytest.raises(GenomeError, match="not found"):
        load_genome(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": ')
    with pytest.raises(GenomeError, match="not valid JSON"):
        load_genome(bad)
    arr = tmp_path / "list.json"
    arr.write_text("[1, 2]")
    with pytest.raises(GenomeError, match="JSON object"):
        load_genome(arr)


def test_architecture_matches_the_simulator_controller():
    """The mapping written in the file is the one simulator.controller.forward computes."""
    from simulator.controller import N_INPUTS, N_OUTPUTS, N_WEIGHTS, forward, inputs

    assert (ARCHITECTURE["n_inputs"], ARCHITECTURE["n_outputs"], ARCHITECTURE["n_parameters"]) == (
        N_INPUTS,
        N_OUTPUTS,
        N_WEIGHTS,
    )
    rng = np.random.default_rng(4)
    obs = rng.random(9)
    obs[8] = 1.0
    x = np.array([eval(e["formula"], {"obs": obs}) for e in ARCHITECTURE["inputs"]])  # noqa: S307 - our own text
    assert np.allclose(x, inputs(obs))
    w = decode_genes(rng.integers(0, 256, 24), 5.0)
    out = np.zeros(4)
    forward(w, obs, out)
    W = w[:20].reshape(4, 5)  # params[5*o + k]: output-major, as the file says
    assert np.allclose(out, 1 / (1 + np.exp(-(W @ x + w[20:]))))


def test_a_version_1_file_of_the_first_runs_loads_as_the_papers_perceptron_with_8bit_genes(tmp_path: Path):
    """tests/data/genome_v1.json was written by khepera evolve before architectures (format version 1)."""
    path = DATA / "genome_v1.json"
    raw = json.loads(path.read_text())
    assert raw["format_version"] == 1
    g = load_genome(path)
    assert g.architecture == PAPER and g.encoding == "8bit" and g.n_parameters == N_PARAMETERS
    assert g.genes.tolist() == raw["genes"] and np.allclose(g.weights, raw["weights"], atol=1e-12)
    out = g.save(tmp_path / "v2.json")  # saved again: version 2, the same genome
    assert json.loads(out.read_text())["format_version"] == 2
    assert load_genome(out) == g


def test_version_1_faults_are_still_named(tmp_path: Path):
    raw = json.loads((DATA / "genome_v1.json").read_text())
    raw["architecture"]["hidden_units"] = 4
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(raw))
    with pytest.raises(GenomeError, match="architecture.hidden_units is 4"):
        load_genome(path)


def test_real_genes_and_other_architectures_round_trip(tmp_path: Path):
    arch = Architecture(inputs=("s0", "s2", "s3", "s5", "barrier", "bias"), hidden=3, recurrent=True, activation="tanh")
    genes = np.random.default_rng(2).normal(0, 3, arch.n_parameters)
    g = Genome(genes=genes, architecture=arch, encoding="real", threshold=0.75)
    path = g.save(tmp_path / "r.json")
    data = json.loads(path.read_text())
    assert data["encoding"] == "real" and "bits" not in data and data["genes"] == data["weights"]
    assert data["architecture"]["kind"] == "elman" and data["n_parameters"] == arch.n_parameters
    back = load_genome(path)
    assert back == g and back.architecture == arch and np.array_equal(back.weights, genes)
    with pytest.raises(GenomeError, match="no bit string"):
        _ = back.bits
    # 8-bit genes of a hidden-layer network
    arch2 = Architecture(hidden=4)
    g2 = Genome(genes=np.arange(arch2.n_parameters, dtype=np.uint8), architecture=arch2)
    assert load_genome(g2.save(tmp_path / "h.json")) == g2
    # a real genome with a non-number, or a weight that is not its gene
    data["genes"][0] = "x"
    path.write_text(json.dumps(data))
    with pytest.raises(GenomeError, match=f"'genes' must be a list of {arch.n_parameters} numbers"):
        load_genome(path)
    data["genes"][0] = data["weights"][0] + 1.0
    path.write_text(json.dumps(data))
    with pytest.raises(GenomeError, match=r"weights\[0\]"):
        load_genome(path)


def test_khepera_simulate_and_the_download_harness_run_another_network_with_its_own_inputs(tmp_path: Path):
    """khepera simulate and the download harness run any network (issue 14 §2): a genome of another network
    (even one with 24 parameters, the inputs in another order) is run through its own inputs, never through the
    paper's."""
    from typer.testing import CliRunner

    from harness.genome import load_harness_genome
    from khepera_cli.main import app

    reordered = Architecture(inputs=tuple(reversed(PAPER.inputs)))
    assert reordered.n_parameters == N_PARAMETERS
    path = Genome(genes=GENES, architecture=reordered).save(tmp_path / "g.json")
    assert load_harness_genome(path).architecture == reordered
    result = CliRunner().invoke(app, ["simulate", str(path), "--epochs", "1", "--steps", "5"])
    assert result.exit_code == 0, result.output
    assert reordered.describe() in " ".join(result.output.split())
    assert load_harness_genome(_genome().save(tmp_path / "paper.json")).architecture == PAPER
