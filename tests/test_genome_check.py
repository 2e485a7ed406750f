"""One genome check for every command: ``khepera simulate`` refuses what ``khepera download`` refuses.

Both read genome files with :func:`evolve.genome.load_genome`. The malformed files a user reported running in
``simulate`` (a gene missing, a gene of 300, weights that do not match the genes, the genes deleted) and a bare
``{"weights": [...]}`` file are refused by both, with the same one line naming the file; the bare weights'
line says how to make a proper genome, and that recipe works in both commands. No line shows a numpy repr.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from evolve.errors import GenomeError
from evolve.genome import Genome, load_genome
from khepera_cli.download_cmd import download_command
from khepera_cli.simulate_cmd import simulate_command

from support import one_error_line, write_genome

WEIGHTS = np.linspace(-4.0, 4.0, 24)

runner = CliRunner()
sim_app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
sim_app.command("simulate")(simulate_command)
dl_app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
dl_app.command("download")(download_command)


@sim_app.command("version")
@dl_app.command("version")
def _version() -> None:  # a second command keeps the first a subcommand, as under `khepera`
    """(placeholder)"""


def simulate(path: Path, tables: Path):
    return runner.invoke(sim_app, ["simulate", str(path), "--tables", str(tables), "--epochs", "1", "--steps", "20"])


def download(path: Path, tables: Path, log: Path):
    return runner.invoke(
        dl_app,
        [
            "download",
            str(path),
            "--port",
            "mock://?seed=1",
            "--tables",
            str(tables),
            "--epochs",
            "1",
            "--steps",
            "5",
            "--no-placement",
            "--log",
            str(log),
        ],
    )


def _malformed(good: dict, fault: str) -> dict:
    data = json.loads(json.dumps(good))
    if fault == "a gene missing":
        data["genes"] = data["genes"][:-1]
    elif fault == "a gene of 300":
        data["genes"][3] = 300
        data.pop("bits")  # else the bits, not the gene, would be the first fault found
    elif fault == "weights that do not match the genes":
        data["weights"][5] += 0.5
    elif fault == "genes deleted":
        del data["genes"]
    elif fault == "bare weights":
        data = {"weights": data["weights"]}
    return data


FAULTS = {
    "a gene missing": ["'genes' must be a list of 24 integers 0..255", "found 23 values"],
    "a gene of 300": ["genes must be integers 0..255", "300"],
    "weights that do not match the genes": ["weights[5] =", "is not the decoded gene"],
    "genes deleted": ["missing 'genes'"],
    "bare weights": ["is not a genome file", "evolve.Genome(genes=evolve.encode_weights(weights)).save('genome.json')"],
}


@pytest.fixture
def good(tmp_path, default_tables_dir) -> dict:
    return json.loads(write_genome(tmp_path / "good.json", WEIGHTS, tables_dir=default_tables_dir).read_text())


@pytest.mark.parametrize("fault", list(FAULTS))
def test_simulate_and_download_refuse_the_same_files_with_the_same_line(tmp_path, default_tables_dir, good, fault):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_malformed(good, fault)))
    with pytest.raises(GenomeError) as caught:
        load_genome(path)
    expected = f"error: {caught.value}"
    sim_err = one_error_line(simulate(path, default_tables_dir), str(path), *FAULTS[fault])
    dl_err = one_error_line(download(path, default_tables_dir, tmp_path / "log.csv"), str(path), *FAULTS[fault])
    assert sim_err == dl_err == expected
    for err in (sim_err, dl_err):
        assert "np.float64" not in err and "np.int64" not in err and "np.uint8" not in err
    assert not (tmp_path / "log.csv").exists()  # refused before the robot was touched


def test_a_good_genome_runs_in_both(tmp_path, default_tables_dir, good):
    path = tmp_path / "good.json"
    r = simulate(path, default_tables_dir)
    assert r.exit_code == 0, r.output
    assert f"weights from {path}" in r.output
    r = download(path, default_tables_dir, tmp_path / "log.csv")
    assert r.exit_code == 0, r.output


def test_the_recipe_in_the_bare_weights_line_makes_a_genome_both_commands_run(tmp_path, default_tables_dir):
    import evolve

    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"weights": list(WEIGHTS)}))
    err = one_error_line(simulate(bare, default_tables_dir), "is not a genome file")
    assert "import evolve" in err
    weights = json.loads(bare.read_text())["weights"]
    path = evolve.Genome(genes=evolve.encode_weights(weights)).save(tmp_path / "genome.json")  # the line's call
    assert np.allclose(load_genome(path).weights, WEIGHTS, atol=5.0 / 255)
    r = simulate(path, default_tables_dir)
    assert r.exit_code == 0, r.output
    r = download(path, default_tables_dir, tmp_path / "log.csv")
    assert r.exit_code == 0, r.output


def test_random_and_fixed_still_run(default_tables_dir):
    for name in ("random", "fixed"):
        r = runner.invoke(
            sim_app, ["simulate", name, "--tables", str(default_tables_dir), "--epochs", "1", "--steps", "10"]
        )
        assert r.exit_code == 0, r.output


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda g: Genome(genes=g, weight_range=np.float64(-1.0)), "weight_range must be a positive number, got -1.0"),
        (lambda g: Genome(genes=g, threshold=np.float64(1.5)), "threshold must lie strictly between 0 and 1, got 1.5"),
    ],
)
def test_genome_errors_show_plain_numbers(make, fragment):
    genes = np.full(24, 128, dtype=np.uint8)
    with pytest.raises(GenomeError) as caught:
        make(genes)
    assert str(caught.value) == fragment


def test_a_weights_mismatch_and_a_bad_encoding_show_plain_numbers(tmp_path, good):
    data = json.loads(json.dumps(good))
    data["decoding"]["weight_range"] = -2
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    with pytest.raises(GenomeError, match=r"decoding.weight_range must be a positive number, got -2$"):
        load_genome(path)


def test_the_controller_threshold_error_shows_a_plain_number():
    from simulator import SimulatorError
    from simulator.controller import PerceptronController

    with pytest.raises(SimulatorError) as caught:
        PerceptronController(WEIGHTS, [1.0, 2.0], threshold=np.float64(1.5))
    assert str(caught.value) == "threshold must lie strictly between 0 and 1, got 1.5"
