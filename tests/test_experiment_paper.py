"""The paper's experiment file gives exactly the results `khepera evolve` gave before experiment files existed.

tests/data/evolve_paper_baseline.json holds stats.csv and the best genes of two short runs of `khepera evolve`,
made with the toolkit of the commit it names (before evolve/experiment.py). The same command lines today - without
an experiment (so through evolve/experiments/paper.toml), with `--experiment paper`, and with an experiment file
that sets in its fields what the command line set in options - must give the same bytes.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from evolve.config import FitnessWeights, GAConfig
from evolve.experiment import experiment_toml, load_experiment, paper_experiment_path
from khepera_cli.main import app

runner = CliRunner()

BASELINE = json.loads((Path(__file__).parent / "data" / "evolve_paper_baseline.json").read_text())

# option -> (section, field) of an experiment file, for the options the baseline runs use
_FIELD = {
    "--seed": (None, "seed"),
    "--replicates": (None, "replicates"),
    "--generations": ("optimizer", "generations"),
    "--parents": ("optimizer", "parents"),
    "--offspring": ("optimizer", "offspring"),
    "--mutation-rate": ("optimizer", "mutation_rate"),
    "--weight-range": ("optimizer", "weight_range"),
    "--epochs": ("evaluation", "epochs"),
    "--steps": ("evaluation", "steps"),
    "--seed-mode": ("evaluation", "seed_mode"),
    "--fit-failed-pickup": ("fitness", "failed_pickup"),
    "--fit-near": ("fitness", "near"),
    "--world": (None, "world"),
}


def _as_file(args: list[str], folder: Path) -> Path:
    """The paper's experiment with the fields the options set; returns the file."""
    data = tomllib.loads(paper_experiment_path().read_text())
    k = 0
    while k < len(args):
        flag = args[k]
        if flag == "--elitism":
            data["optimizer"]["elitism"] = True
            k += 1
            continue
        section, name = _FIELD[flag]
        raw = args[k + 1]
        table = data if section is None else data[section]
        old = table[name]
        table[name] = type(old)(raw) if not isinstance(old, bool) else raw == "true"
        k += 2
    path = folder / "exp.toml"
    path.write_text(experiment_toml(data))
    return path


def _check(out: Path, run: dict) -> None:
    for rep, want in run["replicates"].items():
        assert (out / rep / "stats.csv").read_text() == want["stats_csv"], rep
        best = json.loads((out / rep / "best.json").read_text())
        assert best["genes"] == want["best_genes"]
        assert best["provenance"]["fitness"] == want["best_fitness"]
        assert best["provenance"]["generation"] == want["best_generation"]
    assert sorted(p.name for p in out.glob("rep*")) == sorted(run["replicates"])


@pytest.mark.parametrize("name", sorted(BASELINE["runs"]))
@pytest.mark.parametrize("how", ["no experiment", "--experiment paper", "experiment fields"])
def test_the_paper_experiment_gives_the_results_of_before(tmp_path: Path, default_tables_dir, name, how):
    run = BASELINE["runs"][name]
    args = list(run["args"])
    out = tmp_path / "run"
    common = ["evolve", "--tables", str(default_tables_dir), "--out", str(out), "--workers", "1"]
    if how == "no experiment":
        cmd = common + args
    elif how == "--experiment paper":
        cmd = common + ["--experiment", "paper"] + args
    else:
        cmd = common + ["--experiment", str(_as_file(args, tmp_path))]
    result = runner.invoke(app, cmd)
    assert result.exit_code == 0, result.output
    _check(out, run)
    recorded = tomllib.loads((out / "experiment.toml").read_text())
    assert recorded["tables"] == str(default_tables_dir.resolve())
    assert json.loads((out / "run.json").read_text())["experiment"] == recorded


def test_paper_toml_holds_the_toolkits_defaults():
    exp = load_experiment(paper_experiment_path())
    assert exp.ga == GAConfig() and exp.fitness == FitnessWeights() and exp.fitness_kind == "paper"
    assert exp.controller.is_paper and exp.optimizer is None
    assert (exp.seed, exp.replicates, exp.world, exp.tables, exp.gripper) == (0, 10, "paper", "default", None)
