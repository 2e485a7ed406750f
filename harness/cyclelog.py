"""The download log: one CSV row per control cycle, flushed as it is written, and a JSON summary beside it.

``run.csv`` gets a row per 100 ms cycle (columns :data:`CYCLE_COLUMNS`); ``run.json`` (same name, ``.json``)
gets the run summary. The CSV is flushed (and fsync'ed every ``sync_every`` rows) after each row, so a
crash loses at most the cycle under way; the summary is rewritten atomically at the end of every epoch
(``status: "running"``) and once more when the run ends, saying how it ended.

Cells: numbers as plain decimals; lists (commands, events) joined with ``;``; empty where a value does not
apply (no IR reading in a procedure cycle, no ground truth on a real robot).

Columns were added at the end of the header three times, and :func:`read_cycle_log` still reads the older logs, giving
their rows empty cells for what they lack: ``true_x``, ``true_y``, ``true_heading`` (mm, mm, degrees; the mock
supervisor's pose at the end of the cycle; missing in :data:`CYCLE_COLUMNS_V1` logs), then ``enc_left``,
``enc_right`` (the position counters read with ``H`` in the cycle) and ``link_delay_s``, ``sensing_to_action_s`` (the
sensing-to-action delays of the cycle, see :mod:`harness.cycle`; missing in :data:`CYCLE_COLUMNS_V2` logs), then
``true_target_x``, ``true_target_y`` (mm; the mock's cylinder at the end of the cycle, empty when it is not on the
floor or there is no supervisor; missing in :data:`CYCLE_COLUMNS_V3` logs).

The rows are written one by one with the csv module as the robot runs (:meth:`CycleRecord.row` formats a row
in :data:`CYCLE_COLUMNS` order) and read through pandas: :func:`read_cycle_log` (the cells as text) and
:func:`load_cycle_log` (a DataFrame with the dtypes of :data:`CYCLE_DTYPES`, for analysis).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence, Union

import numpy as np

from harness.errors import HarnessError
from khepera_common.files import atomic_write_json, read_csv_records

if TYPE_CHECKING:  # pandas is imported where a log is read (it takes a while to import)
    import pandas as pd

__all__ = [
    "CYCLE_COLUMNS",
    "CYCLE_COLUMNS_V1",
    "CYCLE_COLUMNS_V2",
    "CYCLE_COLUMNS_V3",
    "CYCLE_DTYPES",
    "POSE_COLUMNS",
    "ENCODER_COLUMNS",
    "DELAY_COLUMNS",
    "TARGET_COLUMNS",
    "CycleRecord",
    "CycleLog",
    "summary_path_for",
    "read_cycle_log",
    "load_cycle_log",
]

PathLike = Union[str, Path]

CYCLE_COLUMNS_V1: tuple[str, ...] = (
    "epoch",
    "step",
    "t_s",
    "cycle_s",
    "work_s",
    "serial_s",
    "jitter_s",
    "overrun",
    "phase",
    "s0",
    "s1",
    "s2",
    "s3",
    "s4",
    "s5",
    "s6",
    "s7",
    "barrier",
    "holding",
    "y_left",
    "y_right",
    "y_pickup",
    "y_release",
    "left_state",
    "right_state",
    "left_speed",
    "right_speed",
    "commands",
    "failed",
    "judge_events",
    "truth_events",
    "keys",
    "note",
)
"""The columns of the first logs (before the ground-truth pose); :func:`read_cycle_log` still reads them."""

POSE_COLUMNS: tuple[str, ...] = ("true_x", "true_y", "true_heading")
"""The mock supervisor's true pose at the end of the cycle (mm, mm, degrees CCW from +x); empty without one."""

CYCLE_COLUMNS_V2: tuple[str, ...] = CYCLE_COLUMNS_V1 + POSE_COLUMNS
"""The columns of the logs with the true pose, before the encoders and delays; :func:`read_cycle_log` reads them."""

ENCODER_COLUMNS: tuple[str, ...] = ("enc_left", "enc_right")
"""The position counters (``H``, pulses, signed 32-bit) read in the cycle; empty when the cycle did not read them."""

DELAY_COLUMNS: tuple[str, ...] = ("link_delay_s", "sensing_to_action_s")
"""Robot seconds from the ``N`` reply's arrival (``link_delay_s``), and from the robot's reading of its sensors
(``sensing_to_action_s``), to the ``D`` command reaching the robot; empty in a cycle that sent no speeds after an
``N`` (:mod:`harness.cycle`)."""

CYCLE_COLUMNS_V3: tuple[str, ...] = CYCLE_COLUMNS_V2 + ENCODER_COLUMNS + DELAY_COLUMNS
"""The columns of the logs with encoders and delays, before the target's position; :func:`read_cycle_log` reads
them."""

TARGET_COLUMNS: tuple[str, ...] = ("true_target_x", "true_target_y")
"""The mock's cylinder (the target) at the end of the cycle (mm, ``supervisor.object_state()``); empty when it is
not on the floor (held, outside, taken off in a world without a target) or there is no supervisor."""

CYCLE_COLUMNS: tuple[str, ...] = CYCLE_COLUMNS_V3 + TARGET_COLUMNS
"""Columns of the cycle CSV, in order (docs/harness.md, "The log")."""

#: Every header a cycle log was written with, and the columns its rows lack (read as empty cells).
_HEADERS: dict[tuple[str, ...], tuple[str, ...]] = {
    CYCLE_COLUMNS: (),
    CYCLE_COLUMNS_V3: TARGET_COLUMNS,
    CYCLE_COLUMNS_V2: ENCODER_COLUMNS + DELAY_COLUMNS + TARGET_COLUMNS,
    CYCLE_COLUMNS_V1: POSE_COLUMNS + ENCODER_COLUMNS + DELAY_COLUMNS + TARGET_COLUMNS,
}

CYCLE_DTYPES: dict[str, str] = {
    "epoch": "int64",
    "step": "int64",
    **{c: "float64" for c in ("t_s", "cycle_s", "work_s", "serial_s", "jitter_s")},
    "overrun": "bool",
    "phase": "str",
    **{f"s{i}": "Int64" for i in range(8)},
    "barrier": "Int64",
    "holding": "boolean",
    **{c: "float64" for c in ("y_left", "y_right", "y_pickup", "y_release")},
    **{c: "Int64" for c in ("left_state", "right_state", "left_speed", "right_speed")},
    **{c: "str" for c in ("commands", "failed", "judge_events", "truth_events")},
    "keys": "int64",
    "note": "str",
    **{c: "float64" for c in POSE_COLUMNS},
    **{c: "Int64" for c in ENCODER_COLUMNS},
    **{c: "float64" for c in DELAY_COLUMNS},
    **{c: "float64" for c in TARGET_COLUMNS},
}
"""The pandas dtype of each column in :func:`load_cycle_log` (the nullable ``Int64`` and ``boolean`` where a
cell may be empty: no IR reading in a procedure cycle, no holding state before the first reading)."""


@dataclass
class CycleRecord:
    """One control cycle as logged.

    Times are robot seconds on the link's clock: ``t_s`` the cycle's start since the run began,
    ``cycle_s`` from this cycle's start to the next one's, ``work_s`` the part spent before the wait
    (serial traffic and the network), ``serial_s`` the part spent in serial transactions, ``jitter_s`` how
    late the cycle started against its schedule. ``overrun`` is true when ``work_s`` exceeded the period.
    ``true_pose`` is the mock supervisor's (x mm, y mm, heading degrees) read once at the end of the cycle,
    None on a real robot. ``encoders`` the position counters read in the cycle (None: not read);
    ``link_delay_s`` / ``sensing_to_action_s`` the cycle's sensing-to-action delays (None: no ``D`` sent);
    ``true_target`` the mock's cylinder (x mm, y mm) at the end of the cycle, None when not on the floor or no
    supervisor. ``outputs`` are the 4 output units in ``y_left, y_right, y_pickup, y_release`` order, None for
    an output the network does not have.
    """

    epoch: int
    step: int
    t_s: float
    phase: str = "control"
    cycle_s: float = math.nan
    work_s: float = math.nan
    serial_s: float = 0.0
    jitter_s: float = 0.0
    overrun: bool = False
    ir: Optional[Sequence[int]] = None
    barrier: Optional[int] = None
    holding: Optional[bool] = None
    outputs: Optional[Sequence[float]] = None
    states: Optional[tuple[int, int]] = None
    speeds: Optional[tuple[int, int]] = None
    commands: list[str] = field(default_factory=list)
    failed: str = ""
    judge_events: list[str] = field(default_factory=list)
    truth_events: list[str] = field(default_factory=list)
    keys: int = 0
    note: str = ""
    true_pose: Optional[tuple[float, float, float]] = None
    encoders: Optional[tuple[int, int]] = None
    link_delay_s: Optional[float] = None
    sensing_to_action_s: Optional[float] = None
    true_target: Optional[tuple[float, float]] = None

    def row(self) -> list[str]:
        """The CSV cells, in :data:`CYCLE_COLUMNS` order."""
        ir = list(self.ir) if self.ir is not None else [None] * 8
        y = list(self.outputs) if self.outputs is not None else [None] * 4
        st = self.states if self.states is not None else (None, None)
        sp = self.speeds if self.speeds is not None else (None, None)
        pose = self.true_pose if self.true_pose is not None else (None, None, None)
        enc = self.encoders if self.encoders is not None else (None, None)
        tgt = self.true_target if self.true_target is not None else (None, None)
        cells: list[Any] = [
            self.epoch,
            self.step,
            _num(self.t_s),
            _num(self.cycle_s),
            _num(self.work_s),
            _num(self.serial_s),
            _num(self.jitter_s),
            int(bool(self.overrun)),
            self.phase,
            *ir,
            self.barrier,
            None if self.holding is None else int(bool(self.holding)),
            *(_num(v, 5) for v in y),
            st[0],
            st[1],
            sp[0],
            sp[1],
            ";".join(self.commands),
            self.failed,
            ";".join(self.judge_events),
            ";".join(self.truth_events),
            self.keys or "",
            self.note,
            _num(pose[0], 3),
            _num(pose[1], 3),
            _num(pose[2], 3),
            enc[0],
            enc[1],
            _num(self.link_delay_s),
            _num(self.sensing_to_action_s),
            _num(tgt[0], 3),
            _num(tgt[1], 3),
        ]
        return ["" if c is None else str(c) for c in cells]


def _num(value: Any, digits: int = 6) -> Optional[str]:
    if value is None:
        return None
    v = float(value)
    if not math.isfinite(v):
        return None
    return f"{v:.{digits}f}".rstrip("0").rstrip(".") if v != 0 else "0"


def summary_path_for(csv_path: PathLike) -> Path:
    """The JSON summary beside a cycle log: same name, ``.json``."""
    p = Path(csv_path)
    return p.with_suffix(".json") if p.suffix.lower() == ".csv" else p.with_name(p.name + ".json")


class CycleLog:
    """The cycle CSV (opened at construction, header written) and its JSON summary.

    Args:
        path: the CSV file (its folder must exist); the summary goes to :func:`summary_path_for`.
        sync_every: fsync the CSV every this many rows (0: never; flushing happens on every row).
    """

    def __init__(self, path: PathLike, sync_every: int = 50) -> None:
        self.path = Path(path)
        self.summary_path = summary_path_for(self.path)
        if not self.path.parent.is_dir():
            raise HarnessError(f"--log {self.path}: folder {self.path.parent} does not exist")
        try:
            self._file = open(self.path, "w", newline="", encoding="utf-8")
        except OSError as exc:
            raise HarnessError(f"--log {self.path}: cannot write the log ({exc.strerror or exc})") from None
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(CYCLE_COLUMNS)
        self._file.flush()
        self.rows = 0
        self.sync_every = int(sync_every)

    def write(self, record: CycleRecord) -> None:
        """Append one cycle and flush it."""
        self._writer.writerow(record.row())
        self._file.flush()
        self.rows += 1
        if self.sync_every and self.rows % self.sync_every == 0:
            try:
                os.fsync(self._file.fileno())
            except OSError:  # pragma: no cover - e.g. a pipe
                pass

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """(Re)write the JSON summary atomically."""
        return atomic_write_json(self.summary_path, summary, safe=True, error=HarnessError)

    def close(self) -> None:
        """Flush, sync and close the CSV (idempotent)."""
        if self._file.closed:
            return
        try:
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError:  # pragma: no cover
            pass
        self._file.close()

    def __enter__(self) -> "CycleLog":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _read_cells(path: PathLike) -> dict[str, np.ndarray]:
    """The cells of a cycle CSV by column of :data:`CYCLE_COLUMNS` (object arrays of str, '' when empty),
    read by pandas with the csv module's quoting; a log with an older header gets empty cells for the columns
    it lacks."""
    import pandas as pd

    try:
        # a row with too many cells or broken quoting is skipped and named by its record number (the rows are
        # records 2, 3, ...: a quoted cell may span lines)
        records, skipped_records = read_csv_records(path)
    except FileNotFoundError:
        raise HarnessError(f"{path}: cycle log not found") from None
    except IsADirectoryError:
        raise HarnessError(f"{path}: is a folder, not a cycle log") from None
    except UnicodeDecodeError as exc:
        raise HarnessError(f"{path}: not a cycle log (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read the cycle log ({exc.strerror or exc})") from None
    if not records.size:
        raise HarnessError(f"{path}: empty cycle log")
    header = tuple(records[0]) if len(records) else ()
    if header not in _HEADERS:
        raise HarnessError(f"{path}: not a cycle log (unexpected header)")
    columns, missing = header, _HEADERS[header]
    faults = []  # (record number, fault)
    for skipped in skipped_records:
        fault = (
            f"{skipped.fields} cells, expected {len(columns)}"
            if skipped.fields is not None
            else f"malformed row ({skipped.detail})"
        )
        faults.append((skipped.record, fault))
    rows = records[1:]
    n_cells = pd.notna(rows).sum(axis=1)
    short = np.flatnonzero(n_cells != len(columns))
    if short.size:  # a record skipped before it shifts it up: then that record comes first anyway
        faults.append((int(short[0]) + 2, f"{n_cells[short[0]]} cells, expected {len(columns)}"))
    if faults:
        line, fault = min(faults, key=lambda f: f[0])
        raise HarnessError(f"{path}: line {line}: {fault}")
    cells = {name: rows[:, j] for j, name in enumerate(columns)}
    for name in missing:
        cells[name] = np.full(len(rows), "", dtype=object)
    return cells


def read_cycle_log(path: PathLike) -> list[dict[str, str]]:
    """The rows of a cycle CSV as dicts with every key of :data:`CYCLE_COLUMNS`, the cells as text (for tests;
    :func:`load_cycle_log` gives typed columns for analysis).

    Checks the header: the current one, or an older one (:data:`CYCLE_COLUMNS_V1`: no pose, encoder, delay or
    target columns; :data:`CYCLE_COLUMNS_V2`: no encoder, delay or target columns; :data:`CYCLE_COLUMNS_V3`: no
    target columns), whose rows get empty cells for the columns they lack. Anything else is refused, and so is a row
    with too few or too many cells (:class:`HarnessError`, one line naming the file and the line).
    """
    cells = _read_cells(path)
    columns = [cells[name] for name in CYCLE_COLUMNS]
    return [dict(zip(CYCLE_COLUMNS, row, strict=False)) for row in zip(*columns, strict=False)]


def load_cycle_log(path: PathLike) -> "pd.DataFrame":
    """A cycle CSV as a pandas DataFrame, one row per logged cycle, with the dtypes of :data:`CYCLE_DTYPES`.

    Numbers become ``int64``/``float64`` (NaN where a cell is empty: no value, e.g. ``cycle_s`` of the last
    cycle), the readings, states and speeds nullable ``Int64`` (``<NA>`` in procedure cycles), ``overrun``
    ``bool``, ``holding`` nullable ``boolean``, ``keys`` ``int64`` (empty = 0), the text columns strings
    ('' when empty; ``commands`` and the event columns are ``;``-separated, e.g.
    ``frame["commands"].str.split(";")``). A log with an older header (:data:`CYCLE_COLUMNS_V1`,
    :data:`CYCLE_COLUMNS_V2`, :data:`CYCLE_COLUMNS_V3`) gets NaN (``<NA>``) in the columns it lacks.

    Raises:
        HarnessError: one line naming the file (and the line): missing, not a cycle log, a row with a
            wrong number of cells, a cell that is not of its column's type.
    """
    import pandas as pd

    cells = _read_cells(path)
    data: dict[str, Any] = {}
    first: Optional[tuple[int, int, str]] = None  # (row, column order, message) of the first bad cell
    for order, name in enumerate(CYCLE_COLUMNS):
        values, bad, what = _typed(cells[name], CYCLE_DTYPES[name], 0 if name == "keys" else None)
        data[name] = values
        hits = np.flatnonzero(bad)
        if hits.size and (first is None or (hits[0], order) < first[:2]):
            first = (int(hits[0]), order, f"{name}={cells[name][hits[0]]!r} is not {what}")
    if first is not None:
        raise HarnessError(f"{path}: line {first[0] + 2}: {first[2]}")
    return pd.DataFrame(data, columns=list(CYCLE_COLUMNS))


def _typed(t: np.ndarray, dtype: str, empty_as: Optional[int] = None) -> tuple[Any, np.ndarray, str]:
    """A column's cells as ``dtype``: (values, mask of the cells not of that type, what a cell should be).

    Empty cells are NaN (``float64``), ``<NA>`` (``Int64``, ``boolean``), '' (``str``), ``empty_as``
    (``int64``; refused without it).
    """
    import pandas as pd

    empty = t == ""
    if dtype == "str":
        return pd.Series(t, dtype=str), np.zeros(len(t), dtype=bool), "text"
    if dtype in ("bool", "boolean"):
        true, false = t == "1", t == "0"
        if dtype == "bool":
            return true, ~(true | false), "0 or 1"
        return pd.arrays.BooleanArray(true, empty), ~(true | false | empty), "0, 1 or empty"
    if dtype == "float64":
        numbers = np.asarray(pd.to_numeric(t, errors="coerce"), dtype=float)
        bad = np.isnan(numbers) & ~empty
        for k in np.flatnonzero(bad):  # NaN, unless the cell spells nan
            bad[k] = t[k].lower().lstrip("+-") != "nan"
        return numbers, bad, "a number"
    ok = pd.Series(t, dtype=object).str.fullmatch(r"[+-]?[0-9]{1,18}").to_numpy(dtype=bool)
    ints = np.asarray(pd.to_numeric(np.where(ok, t, "0")), dtype=np.int64)
    if dtype == "Int64":
        return pd.arrays.IntegerArray(ints, empty), ~ok & ~empty, "an integer or empty"
    if empty_as is not None:
        return np.where(empty, empty_as, ints), ~ok & ~empty, "an integer or empty"
    return ints, ~ok, "an integer"
