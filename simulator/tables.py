"""The calibration tables as the kernel reads them.

:class:`SimTables` holds a wall IR table, a target IR table and a motor table (``calibration.tables``
objects) and turns them into the kernel's arrays: IR means normalised to 0..1 (raw / 1023), in the
clockwise angle convention (orientation index i = the object 360/n x i degrees to the robot's right),
beside them the per-pose standard deviations when the world's sensor noise is ``measured``; motor
displacements with the turn in radians, and each cell's wheel speeds normalised to -1..1.

:func:`load_tables` reads a folder holding either a table set (``wall.csv``, ``target.csv``,
``motor.csv``: :func:`calibration.tables.load_table_set`) or Evorobot's ``.sam`` files (``wall.sam``;
``target.sam`` or else ``small.sam``, the small cylinder; ``motor.sam``). With no folder it loads the
embedded defaults, ``calibration/default_tables/``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np

from calibration.tables import RAW_MAX, IRTable, MotorTable, TableSet, default_tables_dir, load_table_set
from simulator.errors import SimulatorError

__all__ = ["SimTables", "load_tables", "load_sam_tables", "SAM_TARGET_FILES"]

PathLike = Union[str, "Path"]
SAM_TARGET_FILES = ("target.sam", "small.sam")
"""Files tried, in order, for the target's IR table in a folder of .sam files (small.sam: the small cylinder)."""


@dataclass(frozen=True, eq=False)
class SimTables:
    """The three tables the simulator looks up, checked and converted for the kernel.

    Args:
        wall, target: complete IR tables with 8 sensors, at least 2 distances, and orientations on the even
            grid 360/n x i (either angle convention).
        motor: a motor table with values in every cell (measured or :meth:`MotorTable.filled`).
        source: where the tables came from (shown by the command line).
    """

    wall: IRTable
    target: IRTable
    motor: MotorTable
    source: str = ""
    _ir: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("wall", "target"):
            table = getattr(self, name)
            if not isinstance(table, IRTable):
                raise SimulatorError(f"SimTables.{name} must be an IRTable, got {type(table).__name__}")
            self._ir[name] = _ir_arrays(table, name)
        if not isinstance(self.motor, MotorTable):
            raise SimulatorError(f"SimTables.motor must be a MotorTable, got {type(self.motor).__name__}")
        if not self.motor.has_values:
            raise SimulatorError(
                "motor table: some cells hold no values; fill them (MotorTable.filled()) or measure them"
            )
        m = self.motor
        v_max = float(max(np.abs(m.speeds_left).max(), np.abs(m.speeds_right).max()))
        if v_max <= 0:
            raise SimulatorError("motor table: every wheel speed is 0, so no state moves the robot")
        left, right = np.meshgrid(m.speeds_left / v_max, m.speeds_right / v_max, indexing="ij")
        motor = np.stack(
            [
                m.forward_mm,
                m.lateral_mm,
                np.radians(m.turn_deg),
                np.nan_to_num(m.forward_std_mm),
                np.nan_to_num(m.lateral_std_mm),
                np.radians(np.nan_to_num(m.turn_std_deg)),
                left,
                right,
            ]
        ).astype(np.float64)
        object.__setattr__(self, "_motor", np.ascontiguousarray(motor))

    @classmethod
    def from_table_set(cls, tables: TableSet, source: str = "") -> "SimTables":
        """From a :class:`calibration.tables.TableSet`."""
        return cls(wall=tables.wall, target=tables.target, motor=tables.motor, source=source)

    @property
    def n_left(self) -> int:
        """Number of left-wheel motor states."""
        return int(self.motor.speeds_left.size)

    @property
    def n_right(self) -> int:
        """Number of right-wheel motor states."""
        return int(self.motor.speeds_right.size)

    def ir_range_mm(self, name: str, binning: str = "nearest") -> float:
        """The gap (mm) from which the object ``name`` (wall or target) contributes nothing."""
        d = self._ir[name][1]
        return float(0.5 * (d[-2] + d[-1])) if binning == "nearest" else float(d[-1])

    @property
    def has_spread(self) -> bool:
        """True when the IR tables hold a measured spread: some pose of the wall or the target read more than
        once. Evorobot's ``.sam`` files hold one value per pose (std 0, count 1): no spread."""
        return any(bool((t.count >= 2).any()) for t in (self.wall, self.target))

    def spread(self, name: str, fallback_sd: float) -> np.ndarray:
        """(D, O, 8) the standard deviation of each pose and sensor of IR table ``name``, normalised (/ 1023),
        clockwise like the means; ``fallback_sd`` (normalised) where a pose holds fewer than 2 readings."""
        cw = getattr(self, name).to_convention("clockwise")
        sd = np.nan_to_num(cw.std) / float(RAW_MAX)
        return np.where(cw.count >= 2, sd, float(fallback_sd))

    def kernel_arrays(
        self, distance_binning: str = "nearest", spread_fallback: Optional[float] = None
    ) -> tuple[np.ndarray, ...]:
        """(irw, irt, dw, dt, meta, motor) for :mod:`simulator.kernel`.

        ``irw``/``irt`` are (D, O, 8) means; with ``spread_fallback`` (for the ``measured`` sensor noise) they
        are (D, O, 16): ``[..., :8]`` the means, ``[..., 8:]`` :meth:`spread` with that fallback. ``motor`` is
        (8, NL, NR): forward, lateral, turn, their stds, and the cell's left and right speeds / the highest
        |speed| of the table.
        """
        meta = np.zeros((2, 4))
        for k, name in enumerate(("wall", "target")):
            _, dists, step, n_orient = self._ir[name]
            meta[k] = (dists[0], step, self.ir_range_mm(name, distance_binning), n_orient)
        ir = [self._ir[name][0] for name in ("wall", "target")]
        if spread_fallback is not None:
            ir = [
                np.ascontiguousarray(np.concatenate([mean, self.spread(name, spread_fallback)], axis=2))
                for mean, name in zip(ir, ("wall", "target"), strict=True)
            ]
        return (
            ir[0],
            ir[1],
            self._ir["wall"][1],
            self._ir["target"][1],
            meta,
            self._motor,
        )  # type: ignore[attr-defined]


def _ir_arrays(table: IRTable, name: str) -> tuple[np.ndarray, np.ndarray, float, int]:
    where = f"IR table {name!r} (object {table.object!r})"
    if not table.is_complete:
        missing = int((~table.measured).sum())
        raise SimulatorError(f"{where} is incomplete: {missing} of {table.measured.size} poses not measured")
    if table.n_sensors != 8:
        raise SimulatorError(f"{where} has {table.n_sensors} sensors; the simulator needs the Khepera's 8")
    if table.n_distances < 2:
        raise SimulatorError(f"{where} needs at least 2 distances (it has {table.n_distances})")
    cw = table.to_convention("clockwise")
    n_o = cw.n_orientations
    if not np.allclose(cw.angles_deg, np.arange(n_o) * (360.0 / n_o), rtol=0, atol=1e-6):
        raise SimulatorError(f"{where}: orientations must be the even grid 0, {360.0 / n_o:g}, ... degrees")
    d = cw.distances_mm.astype(float)
    diffs = np.diff(d)
    uniform = bool(np.allclose(diffs, diffs[0], rtol=0, atol=1e-9))
    dists = np.append(d, d[-1] + diffs[-1])  # one virtual bin beyond the last
    values = np.ascontiguousarray(cw.mean / float(RAW_MAX), dtype=np.float64)
    return values, dists, float(diffs[0]) if uniform else 0.0, n_o


def load_sam_tables(directory: PathLike) -> SimTables:
    """Tables imported from Evorobot ``.sam`` files in ``directory`` (wall.sam, target.sam|small.sam, motor.sam)."""
    from calibration.sam import import_motor_sam, import_sam

    folder = Path(directory)
    wall = folder / "wall.sam"
    target = next((folder / f for f in SAM_TARGET_FILES if (folder / f).is_file()), None)
    motor = folder / "motor.sam"
    missing = [
        n
        for n, p in (("wall.sam", wall), (" or ".join(SAM_TARGET_FILES), target), ("motor.sam", motor))
        if p is None or not p.is_file()
    ]
    if missing:
        raise SimulatorError(
            f"{folder}: missing {', '.join(missing)} (a .sam table folder holds wall.sam, "
            f"{' or '.join(SAM_TARGET_FILES)} and motor.sam)"
        )
    assert target is not None
    return SimTables(
        wall=import_sam(wall, object="wall"),
        target=import_sam(target, object="target"),
        motor=import_motor_sam(motor),
        source=f"Evorobot .sam files in {folder} (wall.sam, {target.name}, motor.sam)",
    )


def load_tables(directory: Optional[PathLike] = None) -> SimTables:
    """Tables from a folder of CSV tables or of ``.sam`` files; with no folder, the embedded defaults.

    Raises:
        calibration.errors.TableError: a table file is missing or malformed (one line, naming the file).
        SimulatorError: the tables cannot be used by the simulator.
    """
    if directory is None:
        folder = default_tables_dir()
        return SimTables.from_table_set(
            load_table_set(folder), source="embedded default tables (calibration/default_tables)"
        )
    folder = Path(directory)
    if not folder.is_dir():
        raise SimulatorError(f"{folder}: table folder not found")
    if not (folder / "wall.csv").is_file() and (folder / "wall.sam").is_file():
        return load_sam_tables(folder)
    return SimTables.from_table_set(load_table_set(folder), source=f"tables in {folder}")
