"""The paper's architecture comparison (evolve.architectures, `make architectures`): each packaged variant is the
paper's experiment with only the controller changed and resolves to the network it claims; tiny runs evolve,
resume and repeat exactly, and the report writes its table, the paper's claim and a verdict per variant."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from evolve.architectures import (
    BASELINE,
    PAPER_CLAIM,
    REPORT_FORMAT,
    VARIANTS,
    VariantFigures,
    architecture_experiment_path,
    architecture_experiments,
    compare_means,
    evolve_variants,
    verdict,
    write_architecture_report,
)
from evolve.errors import ConfigError, EvolveError
from evolve.experiment import load_experiment, paper_experiment_path
from khepera_cli.main import app

from support import one_error_line

runner = CliRunner()

CLAIMED = {
    # name: (kind, inputs, hidden, parameters)
    "perceptron": ("perceptron", 5, 0, 4 * 5 + 4),
    "hidden": ("feedforward", 5, 4, 4 * 5 + 4 + 4 * 4 + 4),
    "elman": ("elman", 5, 4, 4 * 5 + 4 * 4 + 4 + 4 * 4 + 4),
    "more_sensors": ("perceptron", 9, 0, 4 * 9 + 4),
    "more_sensors_hidden": ("feedforward", 9, 4, 4 * 9 + 4 + 4 * 4 + 4),
}
TINY = {"replicates": 1, "generations": 2, "epochs": 1, "steps": 30}


def test_every_variant_is_packaged_and_listed():
    folder = architecture_experiment_path(BASELINE).parent
    assert sorted(p.stem for p in folder.glob("*.toml")) == sorted(VARIANTS) == sorted(CLAIMED)
    assert VARIANTS[0] == BASELINE
    with pytest.raises(ConfigError, match="unknown architecture variant 'bigger'"):
        architecture_experiment_path("bigger")


@pytest.mark.parametrize("name", sorted(CLAIMED))
def test_each_variant_resolves_to_the_network_it_claims(name):
    kind, n_in, hidden, n_par = CLAIMED[name]
    exp = load_experiment(architecture_experiment_path(name))
    arch = exp.controller.architecture
    assert (arch.kind, arch.n_inputs, arch.hidden, arch.n_parameters) == (kind, n_in, hidden, n_par)
    assert arch.outputs == ("left_wheel", "right_wheel", "pickup", "release")
    assert exp.controller.encoding == "8bit"
    assert f"{n_par} parameters" in exp.description and exp.description
    spec = exp.run_spec()
    assert spec.architecture == arch and spec.n_parameters == n_par
    # everything but the controller (and the name and description) is the paper's experiment
    paper = load_experiment(paper_experiment_path())
    mine, theirs = exp.to_dict(), paper.to_dict()
    for key in ("controller", "name", "description"):
        mine.pop(key), theirs.pop(key)
    assert mine == theirs
    assert exp.ga == paper.ga and exp.fitness == paper.fitness and exp.seed == paper.seed


def test_the_perceptron_variant_is_the_papers_controller():
    (_, exp), *_ = architecture_experiments([BASELINE])
    assert exp.controller == load_experiment(paper_experiment_path()).controller
    more = load_experiment(architecture_experiment_path("more_sensors")).controller.architecture
    assert more.inputs == ("s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "barrier")


def _stats(folder: Path) -> list[str]:
    return [(p / "stats.csv").read_text() for p in sorted(folder.glob("rep*"))]


def test_tiny_runs_evolve_resume_repeat_and_report(tmp_path: Path):
    names = ["perceptron", "elman"]
    folders = evolve_variants(tmp_path / "runs", names=names, workers=1, **TINY)
    assert [f.name for f in folders] == names
    first = {f.name: _stats(f) for f in folders}
    assert all(len(s) == 1 and len(s[0].splitlines()) == 3 for s in first.values())  # header + 2 generations
    # a finished run is resumed, not redone; the same call in another folder gives the same runs (seeded)
    evolve_variants(tmp_path / "runs", names=names, workers=1, **TINY)
    assert {f.name: _stats(f) for f in folders} == first
    again = evolve_variants(tmp_path / "again", names=names, workers=1, **TINY)
    assert {f.name: _stats(f) for f in again} == first

    rep = write_architecture_report(folders, tmp_path / "doc", names=names, trials=1, epochs=1, steps=30)
    md = rep.markdown.read_text()
    assert PAPER_CLAIM in md and "Preliminary: 1 replicates x 2 generations" in md
    rows = [line for line in md.splitlines() if line.startswith("| `")]
    assert [r.split("|")[1].strip() for r in rows] == ["`perceptron`", "`elman`"]
    assert "| 60 | 1 x 2 |" in rows[1] and "| 24 | 1 x 2 |" in rows[0]
    assert "| paper (perceptron, 10 runs) |" in md
    assert len(rep.verdicts) == 1 and rep.verdicts[0][0] == "elman"
    assert rep.verdicts[0][1] in ("agrees", "disagrees", "partly") and rep.verdicts[0][2] in md
    assert (tmp_path / "doc" / "comparison_fitness.png").stat().st_size > 0
    assert "/" + str(Path(__file__).resolve().parents[1]) + "/calibration" not in md
    data = json.loads(rep.data.read_text())
    assert data["format"] == REPORT_FORMAT and data["format_version"] == 1 and data["preliminary"] is True
    assert [v["name"] for v in data["variants"]] == names and data["test"]["fresh"] is True
    assert data["variants"][1]["n_parameters"] == 60 and data["variants"][1]["replicates"] == 1


def test_a_run_of_another_experiment_in_the_folder_is_refused(tmp_path: Path):
    evolve_variants(tmp_path, names=["perceptron"], workers=1, **TINY)
    with pytest.raises(EvolveError, match=r"perceptron: holds a run whose optimizer.generations is 2, not 3"):
        evolve_variants(tmp_path, names=["perceptron"], workers=1, **{**TINY, "generations": 3})


def _figures(name: str, out: float, gens: list) -> VariantFigures:
    return VariantFigures(
        name=name,
        architecture=name,
        n_parameters=1,
        replicates=len(gens),
        generations=300,
        final_best=1.0,
        final_best_range=(1.0, 1.0),
        final_mean=0.5,
        test_fitness=1.0,
        test_fitness_range=(1.0, 1.0),
        released_outside=out,
        released_outside_range=(out - 0.5, out + 0.5),
        released_outside_per_replicate=[out - 0.5, out, out + 0.5][: len(gens)] + [out] * (len(gens) - 3),
        failed_grasps_pct=0.0,
        released_inside_pct=0.0,
        wall_grasps=0.0,
        level_generations=gens,
    )


def test_the_verdict_is_computed_from_the_figures():
    base = _figures("perceptron", 5.0, [40, 50, 60])
    assert base.median_level_generation == 50
    slower_worse = _figures("hidden", 3.0, [80, 90, None])
    assert slower_worse.median_level_generation == 90 and slower_worse.reached == 2
    agreement, sentence = verdict(slower_worse, base)
    assert agreement == "agrees" and "harder (fewer replicates reach the level)" in sentence and "worse" in sentence
    faster_better = _figures("elman", 7.0, [10, 20, 30])
    agreement, sentence = verdict(faster_better, base)
    assert agreement == "disagrees" and "easier (30 generations earlier" in sentence and "): better" in sentence
    assert "contradict" in sentence
    assert verdict(_figures("more_sensors", 7.0, [80, None, None]), base)[0] == "partly"
    # within twice the standard error: not distinguishable, so neither "harder" nor "better"
    close = _figures("more_sensors_hidden", 5.2, [42, 51, 63])
    agreement, sentence = verdict(close, base)
    assert agreement == "partly" and sentence.count("not distinguishable from it") == 2
    assert _figures("x", 1.0, [None, None, 5]).median_level_generation is None
    assert _figures("x", 1.0, [10, 20, 30, None]).median_level_generation == 25


def test_means_differ_only_beyond_twice_the_standard_error():
    assert compare_means([1.0, 1.1, 0.9], [2.0, 2.1, 1.9])[0] == "lower"
    assert compare_means([2.0, 2.1, 1.9], [1.0, 1.1, 0.9])[0] == "higher"
    state, d, se = compare_means([1.0, 3.0], [1.5, 2.5])
    assert state == "same" and d == 0.0 and se > 0
    with pytest.raises(EvolveError, match="needs values on both sides"):
        compare_means([], [1.0])


def test_the_command_says_what_is_missing_in_one_line(tmp_path: Path):
    result = runner.invoke(app, ["architectures", "--runs", str(tmp_path), "--out", str(tmp_path), "--report-only"])
    one_error_line(result, "--report-only: no run of perceptron", "hidden")
    result = runner.invoke(app, ["architectures", "--runs", str(tmp_path), "--variant", "perceptron"])
    one_error_line(result, "name the baseline and at least one other variant")
    result = runner.invoke(app, ["architectures", "--runs", str(tmp_path), "--variant", "x", "--variant", "y"])
    one_error_line(result, "unknown architecture variant 'x'")
