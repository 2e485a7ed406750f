"""Progress reporting for the calibration routines: a small protocol, a silent default and a rich bar.

A routine calls ``start(total, done, what)`` once, ``update(done, status)`` after each pose or cell (``status``
is short text such as ``"distance 3/20 (9 mm), orientation 45/180"``), and ``stop()`` on every exit.
"""

from __future__ import annotations

from typing import Any, Optional, Protocol

__all__ = ["ProgressReporter", "NullProgress", "RichProgress", "RecordingProgress"]


class ProgressReporter(Protocol):
    """What a routine needs to report its progress."""

    def start(self, total: int, done: int, what: str) -> None:
        """``total`` units of work, ``done`` of them already (a resumed run)."""
        ...

    def update(self, done: int, status: str) -> None:
        """``done`` units finished; ``status`` says where the routine is."""
        ...

    def stop(self) -> None:
        """The routine ended (normally or not)."""
        ...


class NullProgress:
    """Reports nothing."""

    def start(self, total: int, done: int, what: str) -> None:
        pass

    def update(self, done: int, status: str) -> None:
        pass

    def stop(self) -> None:
        pass


class RecordingProgress:
    """Keeps every call (for tests and for callers that want to show progress their own way)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, Any]] = []

    def start(self, total: int, done: int, what: str) -> None:
        self.calls.append(("start", (total, done, what)))

    def update(self, done: int, status: str) -> None:
        self.calls.append(("update", (done, status)))

    def stop(self) -> None:
        self.calls.append(("stop", None))


class RichProgress:
    """A rich progress bar: what, bar, done/total, status (distance, orientation), elapsed and ETA.

    Args:
        console: a ``rich.console.Console`` (default: a new one on stderr).
        refresh_per_second: redraw rate.
    """

    def __init__(self, console: Optional[Any] = None, refresh_per_second: float = 5.0) -> None:
        self._console = console
        self._refresh = refresh_per_second
        self._progress: Any = None
        self._task: Any = None

    def start(self, total: int, done: int, what: str) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = self._console if self._console is not None else Console(stderr=True)
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            refresh_per_second=self._refresh,
            transient=True,  # the summary line (or the one-line error) replaces the bar
        )
        self._progress.start()
        self._task = self._progress.add_task(what, total=total, completed=done, status="")

    def update(self, done: int, status: str) -> None:
        if self._progress is not None:
            self._progress.update(self._task, completed=done, status=status)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
