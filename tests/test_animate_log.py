"""`khepera animate LOG`: a downloaded run's cycle log as an animated GIF (issue 14 §5)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from harness.cyclelog import CycleLog, CycleRecord
from harness.errors import HarnessError
from harness.plots import animate_download_log, run_world
from khepera_cli.main import app


def _log(tmp_path, *, poses: bool = True):
    log = CycleLog(tmp_path / "run.csv")
    log.write(CycleRecord(0, -1, t_s=0.0, phase="prepare"))
    for k in range(25):
        log.write(
            CycleRecord(
                k // 13,
                k % 13,
                t_s=0.1 * k,
                true_pose=(100.0 + 3 * k, 80.0, 10.0 * k) if poses else None,
                truth_events=["release_outside"] if k in (7, 20) else [],
            )
        )
    log.close()
    return tmp_path / "run.csv"


def _frames(path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames


def test_a_log_with_true_poses_becomes_a_gif_with_a_frame_every_n_cycles(tmp_path):
    gif = animate_download_log(_log(tmp_path), tmp_path / "run.gif", every=5)
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert _frames(gif) == 6  # cycles 0, 5, 10, 15, 20 and the last one (24)
    # one frame a cycle gives one frame per logged cycle with a pose
    assert _frames(animate_download_log(tmp_path / "run.csv", tmp_path / "all.gif", every=1)) == 25


def test_a_log_without_poses_or_a_wrong_name_is_one_clear_error(tmp_path):
    blind = _log(tmp_path, poses=False)
    with pytest.raises(HarnessError, match="no ground-truth pose"):
        animate_download_log(blind, tmp_path / "x.gif")
    with pytest.raises(HarnessError, match="GIF"):
        animate_download_log(_log(tmp_path), tmp_path / "x.mp4")


def test_the_world_comes_from_the_run_summary_else_the_paper(tmp_path):
    log = _log(tmp_path)
    world, note = run_world(log)
    assert world.name == "paper" and "paper" in note
    (tmp_path / "run.json").write_text(json.dumps({"world": "evorobot"}), encoding="utf-8")
    world, note = run_world(log)
    assert world.name == "evorobot" and "summary" in note


def test_the_cli_writes_the_gif_and_refuses_bad_input_in_one_line(tmp_path):
    log = _log(tmp_path)
    runner = CliRunner()
    r = runner.invoke(app, ["animate", str(log), "--out", str(tmp_path / "a.gif"), "--every", "5"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "a.gif").is_file() and "animation written" in r.output
    r = runner.invoke(app, ["animate", str(log), "--out", str(tmp_path / "a.gif")])
    assert r.exit_code != 0 and "already exists" in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["animate", str(tmp_path / "none.csv"), "--out", str(tmp_path / "b.gif")])
    assert r.exit_code != 0 and "no such cycle log" in r.output
