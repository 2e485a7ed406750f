"""IR tables updated from the robot's own readings: ``khepera tables refine``.

A control cycle in which exactly one object - one wall, or the target - is within the tables' range observes one
cell of that object's table: the simulator senses exactly that cell there (:func:`harness.tablecheck.objects_in_range`,
the kernel's own binning). Its eight readings are one more sample of the cell. Per cell, the log's readings are
merged with the sweep's, weighted by their numbers::

    new mean  = (n_sweep * mean_sweep + n_log * mean_log) / (n_sweep + n_log)
    new std   = the pooled standard deviation of the two sets of readings (ddof = 0)
    new n     = n_sweep + n_log

``n_sweep`` is the table's own count (the sweep's readings of the pose), or ``sweep_weight`` when given (for a
table that records no real counts: one imported from an Evorobot ``.sam`` file has ``n = 1`` and std 0 everywhere).
Cells no log observed are not touched; nor are the cycles with two objects or more in range used (their readings
mix several cells, and the tables add up what the robot does not quite add), nor those with none, nor the first
cycles after a pick-up or a release (``skip_after_procedure``, 3 by default: the arm may still be rising, and what
it reflects into the front sensors is in no table).

The refined tables keep their provenance and gain a ``refinements`` entry (which logs, with their SHA-256, when,
the command, the weight rule, and the readings each moved cell took), and are written in the table format v1
(docs/tables.md) with the motor table unchanged, so ``khepera evolve --tables OUT`` evolves on them.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from calibration.tables import RAW_MAX, TABLE_SET_FILES, IRTable, make_provenance, save_table
from harness.errors import HarnessError
from harness.tablecheck import OBJECTS, LogCycles, _check_poses, objects_in_range
from khepera_common.checks import bind
from khepera_common.files import ensure_dir
from simulator.tables import SimTables
from simulator.world import World

__all__ = ["Refinement", "refine_tables", "has_no_counts"]

PathLike = Union[str, Path]
_check = bind(HarnessError)


def has_no_counts(table: IRTable) -> bool:
    """True when a table records no real sweep counts: every pose ``n = 1`` with std 0 (a ``.sam`` import)."""
    return bool(np.all(table.count == 1) and np.all(np.nan_to_num(table.std) == 0))


@dataclass
class Refinement:
    """Refined tables and what went into them (:func:`refine_tables`).

    Attributes:
        wall, target: the refined IR tables (same grid, convention and sensors as the originals).
        motor: the motor table, unchanged.
        log_counts: object -> (D, O) readings each cell took from the logs (in the table's own index order).
        cycles_used: cycles that observed one cell; ``cycles_left_out`` reason -> cycles that did not.
        weights: object -> one line saying which sweep weight was used.
        source: the tables refined (their ``SimTables.source``).
    """

    wall: IRTable
    target: IRTable
    motor: Any
    log_counts: dict[str, np.ndarray]
    cycles_used: int
    cycles_left_out: dict[str, int]
    weights: dict[str, str]
    source: str
    logs: list[dict[str, Any]] = field(default_factory=list)

    def cells_moved(self, obj: str) -> int:
        return int((self.log_counts[obj] > 0).sum())

    def save(self, out: PathLike) -> list[Path]:
        """Write ``wall.csv``, ``target.csv`` and ``motor.csv`` into the folder ``out`` (a table set)."""
        folder = ensure_dir(out, error=HarnessError)
        return [
            save_table(self.wall, folder / TABLE_SET_FILES["wall"]),
            save_table(self.target, folder / TABLE_SET_FILES["target"]),
            save_table(self.motor, folder / TABLE_SET_FILES["motor"]),
        ]


def _cw_to_own(table: IRTable) -> np.ndarray:
    """own[o_cw]: the table's own orientation index of clockwise orientation index ``o_cw``."""
    n = table.n_orientations
    cw = table.angles_deg if table.angle_convention == "clockwise" else (360.0 - table.angles_deg) % 360.0
    grid = np.arange(n) * (360.0 / n)
    diff = np.abs(((cw[None, :] - grid[:, None]) + 180.0) % 360.0 - 180.0)
    return np.argmin(diff, axis=1)


def refine_tables(
    logs: Sequence[LogCycles],
    tables: SimTables,
    world: World,
    *,
    sweep_weight: Optional[int] = None,
    min_readings: int = 1,
    skip_after_procedure: int = 3,
    command: Optional[str] = None,
) -> Refinement:
    """The tables moved towards the robot's readings in the cells the logs observed (see the module doc).

    Args:
        logs: from :func:`harness.tablecheck.read_log_cycles`, checked by :func:`~harness.tablecheck.resolve_world`.
        tables: the tables to refine (their IR tables must be complete: ``simulator.load_tables``).
        world: the world the logs ran in (its binning says which cell a pose falls in).
        sweep_weight: the weight of the sweep's mean in every cell, instead of the table's count ``n``.
        min_readings: a cell moves only with at least this many readings from the logs.
        skip_after_procedure: the first this-many cycles after a pick-up or a release are not used: the arm may
            still be rising, and what it reflects into the front sensors belongs to no table (the mock's arm
            takes 1.0 s, 10 cycles, to travel; the paper's world gives its raise 7).
        command: for the provenance (default: this process's command line).
    """
    if not logs:
        raise HarnessError("no log to refine the tables with")
    if sweep_weight is not None:
        sweep_weight = _check.positive_int("sweep_weight", sweep_weight)
    min_readings = _check.positive_int("min_readings", min_readings)
    skip_after_procedure = _check.non_negative_int("skip_after_procedure", skip_after_procedure)
    originals = {"wall": tables.wall, "target": tables.target}
    own = {name: _cw_to_own(t) for name, t in originals.items()}
    acc_n = {name: np.zeros(t.shape[:2], dtype=np.int64) for name, t in originals.items()}
    acc_sum = {name: np.zeros(t.shape) for name, t in originals.items()}
    acc_sq = {name: np.zeros(t.shape) for name, t in originals.items()}
    per_log_n = {name: [np.zeros(t.shape[:2], dtype=np.int64) for _ in logs] for name, t in originals.items()}
    after = f"within {skip_after_procedure} cycles after a pick-up or release"
    left = {after: 0, "no object in the tables' range": 0, "two objects or more in range": 0}
    used = 0
    log_entries = []
    for li, log in enumerate(logs):
        _check_poses(log, world)  # done by resolve_world already; idempotent
        objs = objects_in_range(log, tables, world)
        used_here = 0
        for k, cells in enumerate(objs.cells):
            if log.since_procedure[k] <= skip_after_procedure:
                left[after] += 1
                continue
            if len(cells) != 1:
                left["no object in the tables' range" if not cells else "two objects or more in range"] += 1
                continue
            obj, d, o_cw = cells[0]
            name = OBJECTS[obj]
            o = int(own[name][o_cw])
            r = log.readings[k]
            acc_n[name][d, o] += 1
            per_log_n[name][li][d, o] += 1
            acc_sum[name][d, o] += r
            acc_sq[name][d, o] += r * r
            used_here += 1
        used += used_here
        log_entries.append({"file": str(log.path), "sha256": log.sha256, "cycles": log.n, "cycles_used": used_here})
    if used == 0:
        raise HarnessError(
            "no cycle of the logs had exactly one object within the tables' range: nothing to refine "
            f"({'; '.join(f'{k}: {v}' for k, v in left.items())})"
        )
    refined: dict[str, IRTable] = {}
    weights: dict[str, str] = {}
    counts: dict[str, np.ndarray] = {}
    prov_base = make_provenance(command=command)
    for name, table in originals.items():
        n_log = np.where(acc_n[name] >= min_readings, acc_n[name], 0)
        moved = n_log > 0
        counts[name] = n_log
        if sweep_weight is not None:
            weights[name] = (
                f"--sweep-weight {sweep_weight}: the sweep's mean weighs as {sweep_weight} readings per cell"
            )
        elif has_no_counts(table):
            weights[name] = (
                "the table records no sweep counts (n = 1, std 0 everywhere: an imported .sam file): the sweep's "
                "mean weighs as 1 reading per cell (--sweep-weight N to change)"
            )
        else:
            weights[name] = "per cell, the table's own count n (the sweep's readings of the pose)"
        mean, std, count = table.mean.copy(), table.std.copy(), table.count.copy()
        if moved.any():
            nl = n_log[moved][:, None].astype(float)
            m_l = acc_sum[name][moved] / nl
            var_l = np.maximum(acc_sq[name][moved] / nl - m_l**2, 0.0)
            n_table = table.count[moved].astype(float)
            w = np.full_like(n_table, float(sweep_weight)) if sweep_weight is not None else n_table
            m_s, sd_s = table.mean[moved], np.nan_to_num(table.std[moved])
            total = w + nl
            new_mean = (w * m_s + nl * m_l) / total
            second = (w * (sd_s**2 + m_s**2) + nl * (var_l + m_l**2)) / total
            mean[moved] = np.clip(new_mean, 0.0, RAW_MAX)
            std[moved] = np.sqrt(np.maximum(second - new_mean**2, 0.0))
            count[moved] = (n_table + nl).astype(np.int64)
        prov = copy.deepcopy(table.provenance)
        d_idx, o_idx = np.nonzero(moved)
        prov.setdefault("refinements", []).append(
            {
                **prov_base,
                "what": "khepera tables refine: cells merged with the robot's readings at its true poses "
                "(docs/tables.md, 'Checking and refining tables from the robot's own logs')",
                "from_tables": tables.source,
                "world": world.name,
                "logs": [{**e, "readings": int(per_log_n[name][i][moved].sum())} for i, e in enumerate(log_entries)],
                "weight": weights[name],
                "min_readings": min_readings,
                "skip_after_procedure": skip_after_procedure,
                "cells_moved": int(moved.sum()),
                "readings_used": int(n_log.sum()),
                "cells": [
                    [float(table.distances_mm[d]), int(o), int(n_log[d, o])]
                    for d, o in zip(d_idx.tolist(), o_idx.tolist(), strict=True)
                ],
                "cells_columns": ["distance_mm", "orientation_index", "log_readings"],
            }
        )
        refined[name] = IRTable(
            object=table.object,
            distances_mm=table.distances_mm.copy(),
            angles_deg=table.angles_deg.copy(),
            mean=mean,
            std=std,
            count=count,
            measured=table.measured.copy(),
            angle_convention=table.angle_convention,
            sensor_names=table.sensor_names,
            sensor_positions=table.sensor_positions,
            provenance=prov,
        )
    left_out = {k: v for k, v in left.items() if v}
    return Refinement(
        wall=refined["wall"],
        target=refined["target"],
        motor=tables.motor,
        log_counts=counts,
        cycles_used=used,
        cycles_left_out=left_out,
        weights=weights,
        source=tables.source,
        logs=log_entries,
    )
