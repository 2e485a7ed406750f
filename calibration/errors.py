"""Errors of the calibration package.

::

    CalibrationError            base of everything the calibration package raises on purpose
     +-- TableError (ValueError) a table file or table object is malformed, inconsistent or out of range

``str(TableError)`` is always ONE line that names the file (when there is one), the place in it and the
fault, e.g. ``tables/wall.csv: row 17 (line 20): s3_mean=1400 out of range 0..1023``, so that the command
line can print it as it is.
"""

from __future__ import annotations

from os import PathLike
from typing import Optional, Union

__all__ = ["CalibrationError", "TableError"]


def one_line(text: str) -> str:
    """Collapse any whitespace run (newlines included) to one space."""
    return " ".join(str(text).split())


class CalibrationError(Exception):
    """Base class of the calibration package's own errors."""


class TableError(CalibrationError, ValueError):
    """A calibration table (CSV, ``.sam`` or in-memory object) is malformed or inconsistent.

    Args:
        message: what is wrong, e.g. ``"s3_mean=1400 out of range 0..1023"``.
        path: the file at fault, if any.
        row: 1-based data row (CSV: rows after the column header), if the fault is in one row.
        line: 1-based line number in the file, if known.
    """

    def __init__(
        self,
        message: str,
        *,
        path: Union[str, "PathLike[str]", None] = None,
        row: Optional[int] = None,
        line: Optional[int] = None,
    ) -> None:
        self.fault = one_line(message)
        self.path = None if path is None else str(path)
        self.row = row
        self.line = line
        parts = []
        if self.path is not None:
            parts.append(self.path)
        if row is not None and line is not None:
            parts.append(f"row {row} (line {line})")
        elif row is not None:
            parts.append(f"row {row}")
        elif line is not None:
            parts.append(f"line {line}")
        parts.append(self.fault)
        super().__init__(": ".join(parts))
