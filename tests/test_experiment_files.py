"""Experiment files: every field read and checked (one line naming the field at fault), options override fields,
the run records the resolved experiment and runs it again, --resume refuses a changed one, several runs in one
report."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from evolve.config import CMAConfig, OpenAIESConfig
from evolve.errors import ConfigError
from evolve.experiment import (
    CLI_FIELDS,
    Experiment,
    experiment_names,
    experiment_toml,
    load_experiment,
    paper_experiment_path,
)
from khepera_cli.main import app
from simulator.network import Architecture

from support import one_error_line

runner = CliRunner()

SMALL = """
format_version = 1
name = "small"
seed = 2
replicates = 2
[evaluation]
epochs = 2
steps = 80
[optimizer]
kind = "ga"
generations = 3
parents = 3
offspring = 3
"""


def _write(folder: Path, text: str, name: str = "exp.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _error(tmp_path: Path, text: str) -> str:
    path = _write(tmp_path, text, "bad.toml")
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    line = str(info.value)
    assert "\n" not in line and line.startswith(f"{path}: ")
    return line[len(str(path)) + 2 :]


@pytest.mark.parametrize(
    "text, message",
    [
        ("format_version = 1\n[optimizer]\nkind = 'cma'\nsigma0 = -1", "optimizer.sigma0 must be > 0, got -1"),
        ("format_version = 1\n[optimizer]\nkind = 'cma'\nparents = 3", "optimizer.parents is not a setting of cma"),
        ("format_version = 1\n[optimizer]\nkind = 'sgd'", "optimizer.kind must be one of ga, cma, openai-es"),
        ("format_version = 1\n[optimizer]\ngenerations = 0", "optimizer.generations must be a positive integer"),
        ("format_version = 1\n[optimizer]\nmutation_rate = 2", "optimizer.mutation_rate must lie in [0, 1], got 2"),
        ("format_version = 1\n[optimizer]\nkind = 'openai-es'\nsamples = 0", "optimizer.samples must be a positive"),
        ("format_version = 1\n[evaluation]\nsteps = -5", "evaluation.steps must be a positive integer, got -5"),
        ("format_version = 1\n[evaluation]\nseed_mode = 'x'", "evaluation.seed_mode must be one of shared, individual"),
        ("format_version = 1\n[evaluation]\nlives = 3", "lives is not a field of [evaluation]"),
        ("format_version = 1\n[evaluation]\nreevaluate = 500", "evaluation.reevaluate must be at most the population"),
        ("format_version = 1\n[fitness]\nnear = -1", "fitness.near must lie in [0, 1e+09], got -1"),
        (
            "format_version = 1\n[fitness]\nkind = 'obstacle_avoidance'\nnear = 1",
            "fitness.near is a weight of the paper",
        ),
        ("format_version = 1\n[fitness]\nspeed = 1", "fitness.speed is not a weight of the paper's fitness"),
        ("format_version = 1\n[fitness]\nkind = 'fun'", "fitness.kind must be one of paper, obstacle_avoidance"),
        ("format_version = 1\n[controller]\nrecurrent = true", "recurrent (Elman) needs hidden units"),
        ("format_version = 1\n[controller]\ninputs = ['s9']", "controller"),
        ("format_version = 1\n[controller]\nencoding = 'real'", 'controller.encoding "real" does not go with'),
        ("format_version = 1\n[controller]\nlayers = 2", "layers is not a field of [controller]"),
        ("format_version = 1\nseed = -1", "seed must be a non-negative integer, got -1"),
        ("format_version = 1\nreplicates = 0", "replicates must be an integer 1..100, got 0"),
        ("format_version = 1\ngenerations = 5", "generations is not a field of an experiment"),
        ("format_version = 1\nworld = 3", "world must be a string, got 3"),
        ("format_version = 1\nseed = 0\n[execution]\nworkers = 0", "execution.workers must be a positive integer"),
        ("format_version = 1\n[execution]\nexecutor = 'slurm'", "execution.executor must be one of local, dask"),
        ("seed = 1", "format_version is missing"),
        ("format_version = 2", "format_version must be 1, got 2"),
        ("format = 'khepera-hil world'\nformat_version = 1", "format must be"),
        ("format_version = 1\nseed = ", "not valid TOML"),
        ("format_version = 1\n[world_settings]\nwheels.size = 3", "world_settings.wheels.size: unknown key"),
        (
            "format_version = 1\n[world_settings]\ncontroller.action_delay_ms = 150",
            "world_settings.controller.action_delay_ms: controller.action_delay_ms must be at most one control step",
        ),
        ("format_version = 1\nworld_settings = 3", "[world_settings] must be a table, got 3"),
    ],
)
def test_a_malformed_or_contradictory_file_is_one_line_naming_the_field(tmp_path: Path, text: str, message: str):
    assert message in _error(tmp_path, text)


def test_every_field_is_read(tmp_path: Path):
    text = """
format_version = 1
name = "mine"
description = "an Elman network by CMA-ES"
seed = 7
replicates = 3
world = "evorobot"
tables = "default"
[evaluation]
epochs = 3
steps = 200
seed_mode = "individual"
reevaluate = 4
reevaluate_lives = 2
[controller]
inputs = "s0,s1,s2,s3,mean(s4,s5),barrier,bias"
outputs = ["left_wheel", "right_wheel", "pickup", "release"]
hidden = 4
recurrent = true
activation = "tanh"
[fitness]
kind = "paper"
release = 30.0
wall_grasp = 1.0
[optimizer]
kind = "cma"
generations = 40
popsize = 24
sigma0 = 0.5
x0 = 0.1
[execution]
workers = 2
out = "runs/mine"
"""
    exp = load_experiment(_write(tmp_path, text))
    assert (exp.name, exp.seed, exp.replicates, exp.world) == ("mine", 7, 3, "evorobot")
    assert (exp.ga.epochs, exp.ga.steps, exp.ga.seed_mode, exp.ga.reevaluate, exp.ga.reevaluate_lives) == (
        3,
        200,
        "individual",
        4,
        2,
    )
    assert exp.ga.generations == 40 and exp.optimizer == CMAConfig(popsize=24, sigma0=0.5, x0=0.1)
    assert exp.controller.encoding == "real"  # the default encoding of cma
    assert exp.controller.architecture == Architecture(
        inputs=("s0", "s1", "s2", "s3", "mean(s4,s5)", "barrier", "bias"), hidden=4, recurrent=True, activation="tanh"
    )
    assert exp.fitness.release == 30.0 and exp.fitness.wall_grasp == 1.0 and exp.fitness.near == 1.0
    assert exp.execution == {"workers": 2, "out": str(tmp_path / "runs" / "mine")}  # relative to the file
    assert exp.label == "cma, elman 7-4-4 tanh"
    # written and read back: the same experiment
    again = Experiment.from_dict(tomllib.loads(experiment_toml(exp.to_dict())), base=tmp_path)
    assert again.to_dict() == exp.to_dict()


def test_paths_are_relative_to_the_file(tmp_path: Path, default_tables_dir):
    import shutil

    folder = tmp_path / "study"
    shutil.copytree(default_tables_dir, folder / "tables")
    shutil.copy(Path(__import__("simulator").__file__).parent / "worlds" / "evorobot.json", folder / "arena.json")
    exp = load_experiment(_write(folder, 'format_version = 1\ntables = "tables"\nworld = "arena.json"'))
    assert exp.tables == str((folder / "tables").resolve()) and exp.world == str((folder / "arena.json").resolve())
    assert exp.resolve_tables().directory == (folder / "tables").resolve()
    assert exp.resolve_world().world.name == "evorobot"


def test_the_packaged_experiments_load():
    assert {"paper", "obstacle_avoidance"} <= set(experiment_names())
    for name in experiment_names():
        exp = load_experiment(name)
        assert exp.name == name
    obstacle = load_experiment("obstacle_avoidance")
    assert obstacle.fitness_kind == "obstacle_avoidance" and obstacle.world == "obstacle"
    assert obstacle.controller.architecture.outputs == ("left_wheel", "right_wheel")
    with pytest.raises(ConfigError, match="no packaged experiment of that name"):
        load_experiment("nonesuch")


def test_every_option_of_khepera_evolve_is_a_field():
    """Every option of `khepera evolve` but --experiment and --resume names a field (CLI_FIELDS)."""
    import inspect

    from khepera_cli.evolve_cmd import evolve_command

    options = set(inspect.signature(evolve_command).parameters) - {"experiment", "resume"}
    assert options == set(CLI_FIELDS)
    exp = load_experiment(paper_experiment_path())
    for name, path in CLI_FIELDS.items():
        table = exp.to_dict()
        for part in path[:-1]:
            table = table.get(part, {})
        assert path[-1] in table or path[0] in ("execution", "gripper"), name


def test_options_override_fields_and_only_those_given(tmp_path: Path):
    exp = load_experiment(_write(tmp_path, SMALL))
    changed = exp.with_options({"generations": 9, "fit_release": 3.0, "seed_mode": "individual", "steps": None})
    assert changed.ga.generations == 9 and changed.fitness.release == 3.0 and changed.ga.seed_mode == "individual"
    assert changed.ga.steps == 80 and changed.ga.parents == 3 and changed.seed == 2
    with pytest.raises(ConfigError, match="--parents is not a setting of cma"):
        cma = {k: v for k, v in exp.to_dict().items() if k != "controller"}
        Experiment.from_dict({**cma, "optimizer": {"kind": "cma"}}).with_options({"parents": 4})
    with pytest.raises(ConfigError, match=r"^--generations must be a positive integer, got 0$"):
        exp.with_options({"generations": 0})
    oa = load_experiment("obstacle_avoidance")
    with pytest.raises(ConfigError, match="fitness is obstacle_avoidance"):
        oa.with_options({"fit_near": 2.0})


def _invoke(*args):
    return runner.invoke(app, ["evolve", *map(str, args)])


def test_the_run_records_its_experiment_and_runs_it_again(tmp_path: Path, default_tables_dir):
    exp = _write(tmp_path, SMALL)
    out = tmp_path / "a"
    result = _invoke("--experiment", exp, "--tables", default_tables_dir, "--out", out, "--workers", "1", "--steps", 90)
    assert result.exit_code == 0, result.output
    recorded = tomllib.loads((out / "experiment.toml").read_text())
    assert recorded["evaluation"]["steps"] == 90 and recorded["optimizer"]["generations"] == 3
    assert recorded["tables"] == str(default_tables_dir.resolve()) and "execution" not in recorded
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["experiment"] == recorded and manifest["format_version"] == 2
    again = tmp_path / "b"
    result = _invoke("--experiment", out / "experiment.toml", "--out", again, "--workers", "1")
    assert result.exit_code == 0, result.output
    for r in ("rep00", "rep01"):
        assert (again / r / "stats.csv").read_bytes() == (out / r / "stats.csv").read_bytes()
    # resume with the same experiment is fine; a changed one is refused, naming the field
    assert _invoke("--resume", "--out", out, "--experiment", out / "experiment.toml").exit_code == 0
    changed = _write(tmp_path, SMALL.replace("generations = 3", "generations = 5"), "changed.toml")
    line = one_error_line(_invoke("--resume", "--out", out, "--experiment", changed, "--steps", 90))
    assert f"{changed}: optimizer.generations is 5, the run's is 3" in line
    line = one_error_line(_invoke("--resume", "--out", out, "--experiment", out / "experiment.toml", "--seed", 3))
    assert "seed is 3, the run's is 2" in line
    other_world = _write(tmp_path, 'world = "evorobot"\n' + SMALL.replace("steps = 80", "steps = 90"), "w.toml")
    line = one_error_line(
        _invoke("--resume", "--out", out, "--experiment", other_world, "--tables", default_tables_dir)
    )
    assert "is not the run's world" in line


def test_world_settings_change_the_world_the_run_evolves_in_and_the_genome_carries_it(
    tmp_path: Path, default_tables_dir
):
    settings = "[world_settings]\ncontroller.action_delay_ms = 13.0\npickup.backoff_mm = 8\n"
    text = 'world = "evorobot"\n' + SMALL + settings
    exp = load_experiment(_write(tmp_path, text))
    assert exp.world_settings == {"controller.action_delay_ms": 13.0, "pickup.backoff_mm": 8}
    ws = exp.resolve_world()
    assert ws.world.controller.action_delay_ms == 13.0 and ws.world.pickup.backoff_mm == 8
    assert ws.world.name == "evorobot" and "controller.action_delay_ms = 13.0" in ws.file
    plain = load_experiment(_write(tmp_path, 'world = "evorobot"\n' + SMALL, "plain.toml"))
    assert ws.sha256 != plain.resolve_world().sha256
    again = Experiment.from_dict(tomllib.loads(experiment_toml(exp.to_dict())), where="again")
    assert again.world_settings == exp.world_settings and again.resolve_world().sha256 == ws.sha256
    out = tmp_path / "run"
    exp_file = _write(tmp_path, text)
    result = _invoke("--experiment", exp_file, "--tables", default_tables_dir, "--out", out, "--workers", "1")
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["world"]["data"]["controller"]["action_delay_ms"] == 13.0
    genome = json.loads((out / "rep00" / "best.json").read_text())
    assert genome["provenance"]["world"]["data"]["pickup"]["backoff_mm"] == 8  # runs without its run folder
    # a changed setting is a changed world: --resume refuses it
    changed = _write(tmp_path, text.replace("13.0", "20.0"), "changed.toml")
    line = one_error_line(_invoke("--resume", "--out", out, "--experiment", changed, "--tables", default_tables_dir))
    assert "is not the run's world" in line


def test_an_optimizer_experiment_runs_from_the_command_line_and_reports_beside_the_ga(
    tmp_path: Path, default_tables_dir
):
    cma = _write(
        tmp_path,
        SMALL.replace('kind = "ga"', 'kind = "cma"').replace("parents = 3\noffspring = 3", "popsize = 6"),
        "cma.toml",
    )
    oes = _write(
        tmp_path,
        SMALL.replace('kind = "ga"', 'kind = "openai-es"').replace("parents = 3\noffspring = 3", "samples = 3")
        + "[controller]\nhidden = 2\n",
        "oes.toml",
    )
    for name, exp in (("ga", tmp_path / "exp.toml"), ("cma", cma), ("oes", oes)):
        if name == "ga":
            _write(tmp_path, SMALL)
        result = _invoke("--experiment", exp, "--tables", default_tables_dir, "--out", tmp_path / name, "-w", "1")
        assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "cma" / "run.json").read_text())["optimizer"] == {
        "kind": "cma",
        **CMAConfig(popsize=6).to_dict(),
    }
    assert json.loads((tmp_path / "oes" / "run.json").read_text())["optimizer"]["samples"] == 3
    assert OpenAIESConfig(samples=3).population == 6
    result = runner.invoke(
        app,
        ["report", *(str(tmp_path / n) for n in ("ga", "cma", "oes")), "--out", str(tmp_path / "cmp")]
        + ["--epochs", "1", "--steps", "60"],
        env={"COLUMNS": "200"},
    )
    assert result.exit_code == 0, result.output
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    for label in ("ga, perceptron 5-4 (ga)", "cma, perceptron 5-4 (cma)", "openai-es, feedforward 5-2-4 (oes)"):
        assert label in md and label in result.output
    for png in ("comparison_fitness.png", "comparison_released.png"):
        assert (tmp_path / "cmp" / png).read_bytes()[:4] == b"\x89PNG"
    assert "several runs need --out" in one_error_line(
        runner.invoke(app, ["report", str(tmp_path / "ga"), str(tmp_path / "cma")])
    )


def test_a_file_that_is_not_there_or_not_toml_is_one_line(tmp_path: Path):
    assert "experiment file not found" in one_error_line(_invoke("--experiment", tmp_path / "none.toml"))
    bad = _write(tmp_path, "[optimizer\n", "bad.toml")
    assert f"{bad}: not valid TOML" in one_error_line(_invoke("--experiment", bad))
    cma = _write(tmp_path, "format_version = 1\n[optimizer]\nkind = 'cma'\n", "cma.toml")
    line = one_error_line(_invoke("--experiment", cma, "--parents", "3", "--out", tmp_path / "x"))
    assert "--parents is not a setting of cma" in line and not (tmp_path / "x").exists()
