"""`khepera evolve` and `khepera report` as a user runs them: runs, resume after a real kill, one-line errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from khepera_cli import evolve_cmd

from support import one_error_line

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command("evolve")(evolve_cmd.evolve_command)
app.command("report")(evolve_cmd.report_command)
runner = CliRunner()

SMALL = ["--parents", "4", "--offspring", "3", "--epochs", "2", "--steps", "60", "--mutation-rate", "0.03"]
_CODE = (
    "import sys, typer; from khepera_cli import evolve_cmd; app = typer.Typer(); "
    "app.command('evolve')(evolve_cmd.evolve_command); app.command('report')(evolve_cmd.report_command); "
    "app(sys.argv[1:])"
)


@pytest.fixture
def evolve(default_tables_dir):
    """`khepera evolve` with the small settings on the embedded default tables."""

    def run(*args: str):
        return runner.invoke(app, ["evolve", "--tables", str(default_tables_dir), *SMALL, *args])

    return run


def _results(folder: Path) -> dict[str, object]:
    """Everything that depends on the evolution (genomes without the run's date and command line)."""
    out: dict[str, object] = {}
    for p in sorted(folder.rglob("rep*/**/*")):
        if not p.is_file():
            continue
        key = str(p.relative_to(folder))
        if p.suffix == ".json" and p.name != "checkpoint.json":
            data = json.loads(p.read_text())
            data["provenance"].pop("date")
            data["provenance"].pop("command")
            out[key] = data
        else:
            out[key] = p.read_bytes()
    return out


def test_help():
    for cmd in ("evolve", "report"):
        result = runner.invoke(app, [cmd, "--help"])
        assert result.exit_code == 0 and "Usage" in result.output


def test_evolve_then_report(tmp_path: Path, evolve):
    out = tmp_path / "run"
    result = evolve("--out", str(out), "--generations", "3", "--replicates", "2", "--seed", "4", "--workers", "1")
    assert result.exit_code == 0, result.output
    assert "rep01 gen 3/3" in result.output and "best of the last generation" in result.output
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["seed"] == 4 and manifest["ga"]["parents"] == 4 and manifest["command"].startswith("khepera ")
    for r in ("rep00", "rep01"):
        assert sorted(p.name for p in (out / r / "genomes").iterdir()) == [
            "gen0000.json",
            "gen0001.json",
            "gen0002.json",
        ]
    rep = runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "report"), "--epochs", "2", "--steps", "100"])
    assert rep.exit_code == 0, rep.output
    assert "released" in rep.output and "paper" in rep.output and "6.6" in rep.output
    md = (tmp_path / "report" / "report.md").read_text()
    assert "| paper (mean of 10) |" in md and "6.6" in md and "rep01" in md
    for png in ("fitness.png", "components.png", "released.png"):
        assert (tmp_path / "report" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fitness_and_ga_options_reach_the_run(tmp_path: Path, evolve):
    out = tmp_path / "run"
    result = evolve(
        "--out",
        str(out),
        "--generations",
        "1",
        "--replicates",
        "1",
        "--fit-release",
        "7",
        "--fit-wall-grasp",
        "0.5",
        "--elitism",
        "--seed-mode",
        "individual",
        "--weight-range",
        "3",
    )
    assert result.exit_code == 0, result.output
    m = json.loads((out / "run.json").read_text())
    assert m["fitness"]["release"] == 7.0 and m["fitness"]["wall_grasp"] == 0.5
    assert m["ga"]["elitism"] is True and m["ga"]["seed_mode"] == "individual" and m["ga"]["weight_range"] == 3.0
    genome = json.loads((out / "rep00" / "best.json").read_text())
    assert genome["encoding"] == "8bit" and genome["decoding"]["weight_range"] == 3.0


def test_bad_input_is_one_line(tmp_path: Path, evolve):
    assert "table folder not found" in one_error_line(
        runner.invoke(app, ["evolve", "--tables", str(tmp_path / "none"), "--out", str(tmp_path / "r")])
    )
    line = one_error_line(evolve("--out", str(tmp_path / "r"), "--mutation-rate", "2"))
    assert line == "error: --mutation-rate must lie in [0, 1], got 2.0"
    assert "--seed-mode must be one of" in one_error_line(evolve("--out", str(tmp_path / "r"), "--seed-mode", "x"))
    assert "--resume needs --out" in one_error_line(runner.invoke(app, ["evolve", "--resume"]))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert "cannot create the folder" in one_error_line(evolve("--out", str(blocker / "run"), "--generations", "1"))
    assert "--executor dask needs --scheduler" in one_error_line(
        evolve("--out", str(tmp_path / "d"), "--generations", "1", "--executor", "dask")
    )
    assert "run folder not found" in one_error_line(runner.invoke(app, ["report", str(tmp_path / "none")]))


def test_resume_rules(tmp_path: Path, evolve):
    out = tmp_path / "run"
    assert evolve("--out", str(out), "--generations", "2", "--replicates", "1").exit_code == 0
    assert "already holds a run" in one_error_line(evolve("--out", str(out), "--generations", "2"))
    line = one_error_line(runner.invoke(app, ["evolve", "--resume", "--out", str(out), "--generations", "5"]))
    assert "--generations 5 differs from the run's 2" in line
    before = (out / "rep00" / "checkpoint.json").read_bytes()
    (out / "rep00" / "checkpoint.json").write_text("{")
    assert "corrupt checkpoint" in one_error_line(runner.invoke(app, ["evolve", "--resume", "--out", str(out)]))
    (out / "rep00" / "checkpoint.json").write_bytes(before)
    done = runner.invoke(app, ["evolve", "--resume", "--out", str(out)])  # finished: nothing to do, still fine
    assert done.exit_code == 0, done.output


def test_killed_run_resumes_to_the_uninterrupted_results(tmp_path: Path, default_tables_dir):
    """SIGKILL a real `khepera evolve` process mid-run, resume it, compare with an uninterrupted run."""
    args = [
        "--tables",
        str(default_tables_dir),
        *SMALL,
        "--generations",
        "30",
        "--replicates",
        "2",
        "--seed",
        "9",
        "--workers",
        "1",
        "--steps",
        "150",
    ]
    ref = tmp_path / "ref" / "run"
    assert runner.invoke(app, ["evolve", "--out", str(ref), *args]).exit_code == 0
    killed = tmp_path / "killed" / "run"
    proc = subprocess.Popen(
        [sys.executable, "-c", _CODE, "evolve", "--out", str(killed), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, "COLUMNS": "200"},
    )
    ck = killed / "rep01" / "checkpoint.json"
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline:
            try:
                if json.loads(ck.read_text())["generation"] >= 6:
                    break
            except (OSError, ValueError):
                pass
            if proc.poll() is not None:
                pytest.fail(f"the run ended before it could be killed: {proc.stderr.read().decode()}")
            time.sleep(0.02)
        else:
            pytest.fail("the run did not reach generation 6 in time")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    gens = [json.loads((killed / r / "checkpoint.json").read_text())["generation"] for r in ("rep00", "rep01")]
    assert 0 < min(gens) and max(gens) < 30, gens
    result = runner.invoke(app, ["evolve", "--resume", "--out", str(killed)])
    assert result.exit_code == 0, result.output
    got, want = _results(killed), _results(ref)
    assert sorted(got) == sorted(want)  # no stray files (e.g. temporary files of an interrupted write)
    assert [k for k in want if got[k] != want[k]] == []


def test_report_refuses_a_genome_of_another_version_and_malformed_tables(tmp_path: Path, evolve):
    out = tmp_path / "run"
    assert evolve("--out", str(out), "--generations", "1", "--replicates", "1").exit_code == 0
    best = out / "rep00" / "best.json"
    data = json.loads(best.read_text())
    data["format_version"] = 3
    best.write_text(json.dumps(data))
    line = one_error_line(runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "rep")]))
    assert str(best) in line and "format_version 3" in line
    broken = tmp_path / "tables"
    broken.mkdir()
    for name in ("wall.csv", "target.csv", "motor.csv"):
        (broken / name).write_text("# khepera-hil table v1\nnonsense\n")
    line = one_error_line(runner.invoke(app, ["evolve", "--tables", str(broken), "--out", str(tmp_path / "r2")]))
    assert "wall.csv" in line
    assert not (tmp_path / "r2").exists()
