"""Keep numba's on-disk cache of the simulator's compiled functions in step with their sources.

numba (``cache=True``) checks a cached function against the file that defines it alone. The kernel inlines
functions and constants from other modules (:mod:`simulator.controller`, :mod:`simulator.network`, the
column numbers of :mod:`simulator.layout`, the event indices of :mod:`simulator.events`), so after any of
those changes (an edit, a ``git pull``) the old machine code would keep running, silently wrong.
:func:`drop_stale_cache` (run when this module is imported, which :mod:`simulator` does first, before
anything compiled is loaded) keeps a digest of all those sources beside the cache
(``simulator/__pycache__/numba-sources.sha256``) and deletes the simulator's cached functions when the
digest no longer matches, so they are compiled afresh.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Optional

__all__ = ["SOURCES", "sources_digest", "drop_stale_cache"]

HERE = Path(__file__).resolve().parent

SOURCES: tuple[str, ...] = ("kernel.py", "controller.py", "network.py", "layout.py", "events.py")
"""The modules whose code the compiled functions hold (the kernel and everything it inlines)."""

DIGEST_FILE = "numba-sources.sha256"


def sources_digest(folder: Path = HERE) -> str:
    """SHA-256 over the :data:`SOURCES` files' bytes, in order (a missing file counts as empty)."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update(name.encode() + b"\0")
        try:
            h.update((folder / name).read_bytes())
        except OSError:
            pass
        h.update(b"\0")
    return h.hexdigest()


def drop_stale_cache(folder: Path = HERE, cache: Optional[Path] = None) -> int:
    """Delete the cached compiled functions of ``folder``'s modules if their sources changed since they were
    cached; returns how many files were deleted. Never raises: a read-only install just keeps numba's own check."""
    cache = cache if cache is not None else folder / "__pycache__"
    digest = sources_digest(folder)
    stamp = cache / DIGEST_FILE
    try:
        if stamp.read_text(encoding="ascii").strip() == digest:
            return 0
    except OSError:
        pass
    removed = 0
    stems = tuple(Path(n).stem + "." for n in SOURCES)
    try:
        for f in cache.iterdir():
            if f.name.startswith(stems) and f.suffix in (".nbi", ".nbc"):
                try:
                    f.unlink()
                    removed += 1
                except OSError:
                    pass
        stamp.write_text(digest + "\n", encoding="ascii")
    except OSError:
        pass
    return removed


drop_stale_cache()
