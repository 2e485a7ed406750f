"""Small file helpers: atomic writes (temporary file in the same folder + rename) and strict JSON reads.

A file written with :func:`atomic_write_text` is either the old one or the complete new one, never a
half-written mix, even if the process is killed mid-write: the checkpoint, the genomes and the
statistics rely on it.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Union

from evolve.errors import CheckpointError, EvolveError

__all__ = ["atomic_write_text", "atomic_write_json", "read_json", "ensure_dir"]

PathLike = Union[str, Path]


def atomic_write_text(path: PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; an unwritable folder is an :class:`EvolveError` naming it."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise EvolveError(f"{path.parent}: cannot write there ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise EvolveError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise
    return path


def atomic_write_json(path: PathLike, data: Any) -> Path:
    """:func:`atomic_write_text` of ``json.dumps(data, indent=2)`` (NaN refused)."""
    return atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def read_json(path: PathLike, what: str, error: type[EvolveError] = CheckpointError) -> Any:
    """Parse a JSON file; a missing, unreadable or malformed file raises ``error`` naming it and ``what``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read the {what} ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{path}: corrupt {what} (not valid JSON: line {exc.lineno}: {exc.msg})") from None


def ensure_dir(path: PathLike) -> Path:
    """Create a folder (and parents); failure is an :class:`EvolveError` naming it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EvolveError(f"{path}: cannot create the folder ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK):
        raise EvolveError(f"{path}: folder is not writable")
    return path
