"""A stale numba cache of the simulator is dropped when any source the kernel inlines changes."""

from __future__ import annotations

from simulator.numba_cache import DIGEST_FILE, SOURCES, drop_stale_cache, sources_digest


def _tree(tmp_path):
    for name in SOURCES:
        (tmp_path / name).write_text(f"# {name}\n", encoding="utf-8")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    return cache


def _cached(cache):
    for name in ("kernel.robot-701.py311.nbi", "kernel.robot-701.py311.1.nbc", "network.forward-9.py311.nbi"):
        (cache / name).write_bytes(b"x")
    (cache / "other.f-1.py311.nbi").write_bytes(b"x")  # another module's cache is left alone
    (cache / "kernel.cpython-311.pyc").write_bytes(b"x")


def test_the_cache_is_dropped_once_and_again_only_when_an_inlined_source_changes(tmp_path):
    cache = _tree(tmp_path)
    _cached(cache)
    assert drop_stale_cache(tmp_path, cache) == 3  # no digest yet: the cache cannot be trusted
    assert sorted(p.name for p in cache.iterdir()) == sorted(
        ["other.f-1.py311.nbi", "kernel.cpython-311.pyc", DIGEST_FILE]
    )
    assert (cache / DIGEST_FILE).read_text().strip() == sources_digest(tmp_path)
    _cached(cache)
    assert drop_stale_cache(tmp_path, cache) == 0  # same sources: numba's cache stays
    (tmp_path / "layout.py").write_text("# a column moved\n", encoding="utf-8")  # kernel.py itself unchanged
    assert drop_stale_cache(tmp_path, cache) == 3


def test_a_cache_folder_that_cannot_be_read_is_no_error(tmp_path):
    assert drop_stale_cache(tmp_path, tmp_path / "missing") == 0
