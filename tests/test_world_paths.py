"""Runs and genomes name a packaged world without the machine's folders, and find it again anywhere."""

from __future__ import annotations

from evolve.sources import resolve_world
from simulator.world import load_world, packaged_world_file, world_path


def test_a_packaged_world_is_recorded_by_its_package_path_and_found_from_any_folder(tmp_path, monkeypatch):
    src = resolve_world("evorobot")
    assert src.file == "simulator/worlds/evorobot.json"
    monkeypatch.chdir(tmp_path)
    assert world_path(src.file).is_file() and load_world(src.file).name == "evorobot"


def test_a_world_file_of_ones_own_keeps_its_path(tmp_path):
    own = tmp_path / "paper.json"  # named like a packaged world, but not one
    own.write_text(world_path("paper").read_text(encoding="utf-8"), encoding="utf-8")
    assert packaged_world_file(own) == str(own)
    assert resolve_world(own).file == str(own)
