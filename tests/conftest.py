"""Shared fixtures: one driver suite, two transports (in-process mock:// and a real pty)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
SAMPLES = SHARED / "data" / "evorobot-samples" / "salsa-farsa2"


def shared_samples() -> Path:
    """The real Evorobot sweeps; skip (saying why) only where ../shared is absent, as in a user's clone."""
    if not SAMPLES.is_dir():
        pytest.skip(f"real Evorobot samples not found at {SAMPLES} (../shared is absent in this clone)")
    return SAMPLES


@pytest.fixture(scope="session")
def pty_mock():
    """A `khepera mock serve` child process on a pty, shared by the session's pty tests."""
    if os.name != "posix":
        pytest.skip("pty transport needs a POSIX system")
    from khepera_cli.mockproc import MockProcess

    with MockProcess(["--seed", "7", "--time-scale", "5"]) as server:
        yield server
