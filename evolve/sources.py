"""Which calibration tables (and world) a run evolves on, and their fingerprints for the provenance.

:func:`resolve_tables` implements the command line's rule: ``--tables DIR`` when given (a folder of CSV
tables or of Evorobot ``.sam`` files, :func:`simulator.load_tables`); else ``tables/`` in the current
folder when it holds a complete set (wall.csv, target.csv, motor.csv); else the embedded default tables
(``calibration/default_tables/``). The choice is said in :attr:`TableSource.description`.

Every file used is fingerprinted by SHA-256, so that a resumed run or a report can check that it runs on
the very tables the run was evolved on (:func:`reload_tables`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from evolve.errors import CheckpointError, EvolveError

__all__ = [
    "TableSource",
    "WorldSource",
    "resolve_tables",
    "load_table_source",
    "reload_tables",
    "resolve_world",
    "CSV_FILES",
]

PathLike = Union[str, Path]
CSV_FILES = ("wall.csv", "target.csv", "motor.csv")


def _sha256(path: Path) -> str:
    from calibration.tables import file_sha256

    return file_sha256(path)


@dataclass(frozen=True)
class TableSource:
    """Loaded tables and where they came from.

    Attributes:
        tables: the :class:`simulator.SimTables`.
        directory: the folder read.
        kind: ``"csv"`` (a khepera-hil table set) or ``"sam"`` (Evorobot files).
        files: file name -> SHA-256 of the files read.
        description: one line for the user (which tables, and why these).
    """

    tables: Any
    directory: Path
    kind: str
    files: dict[str, str]
    description: str

    @property
    def sha256(self) -> str:
        """One fingerprint of the set: SHA-256 of the sorted ``name:sha256`` lines."""
        text = "".join(f"{name}:{digest}\n" for name, digest in sorted(self.files.items()))
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """For run.json and the genome provenance."""
        return {
            "directory": str(self.directory),
            "kind": self.kind,
            "files": dict(self.files),
            "sha256": self.sha256,
            "description": self.description,
        }


def _files_of(folder: Path) -> tuple[str, list[str]]:
    if all((folder / f).is_file() for f in CSV_FILES):
        return "csv", list(CSV_FILES)
    if (folder / "wall.sam").is_file() and not (folder / "wall.csv").is_file():
        from simulator.tables import SAM_TARGET_FILES

        target = next((f for f in SAM_TARGET_FILES if (folder / f).is_file()), SAM_TARGET_FILES[0])
        return "sam", ["wall.sam", target, "motor.sam"]
    return "csv", list(CSV_FILES)


def load_table_source(directory: PathLike, description: Optional[str] = None) -> TableSource:
    """Load the tables of one folder (CSV set or .sam files); a fault is one :class:`EvolveError` line."""
    from simulator import load_tables

    folder = Path(directory)
    if not folder.is_dir():
        raise EvolveError(f"{folder}: table folder not found")
    kind, names = _files_of(folder)
    try:
        tables = load_tables(folder)
    except ValueError as exc:  # TableError and SimulatorError are ValueErrors, one line naming the file
        raise EvolveError(" ".join(str(exc).split())) from None
    files = {name: _sha256(folder / name) for name in names if (folder / name).is_file()}
    return TableSource(
        tables=tables,
        directory=folder.resolve(),
        kind=kind,
        files=files,
        description=description or tables.source or f"tables in {folder}",
    )


def resolve_tables(tables_dir: Optional[PathLike] = None, cwd: Optional[PathLike] = None) -> TableSource:
    """The tables of a run: ``tables_dir``, else ``./tables/`` if complete, else the embedded defaults."""
    if tables_dir is not None:
        return load_table_source(tables_dir, f"tables in {tables_dir} (--tables)")
    here = Path(cwd) if cwd is not None else Path.cwd()
    local = here / "tables"
    if all((local / f).is_file() for f in CSV_FILES):
        return load_table_source(local, f"tables in {local} (a complete set in the current folder)")
    from calibration.tables import default_tables_dir

    default = default_tables_dir()
    if all((default / f).is_file() for f in CSV_FILES):
        why = "no complete set in ./tables/" if local.is_dir() else "no ./tables/ folder"
        return load_table_source(default, f"embedded default tables (calibration/default_tables; {why})")
    raise EvolveError(
        f"no tables: {local} does not hold {', '.join(CSV_FILES)} and the embedded default tables "
        f"({default}) are not generated yet; give --tables DIR (CSV tables or Evorobot .sam files)"
    )


def reload_tables(
    record: Mapping[str, Any], override: Optional[PathLike] = None, where: str = "run.json"
) -> TableSource:
    """The tables recorded in a run (``run.json["tables"]``), checked file by file against their SHA-256.

    ``override`` reads another folder instead, which must hold the same files (same fingerprints).
    """
    if not isinstance(record, Mapping) or not isinstance(record.get("files"), Mapping):
        raise CheckpointError(f"{where}: 'tables' must record the table folder and its files' sha256")
    folder = Path(override) if override is not None else Path(str(record.get("directory", "")))
    if not folder.is_dir():
        raise EvolveError(f"{folder}: the run's table folder is gone; give the tables with --tables DIR")
    source = load_table_source(folder, str(record.get("description") or f"tables in {folder}"))
    for name, digest in record["files"].items():
        got = source.files.get(name)
        if got != digest:
            state = "missing" if got is None else f"sha256 {got[:12]}... differs from the run's {str(digest)[:12]}..."
            raise EvolveError(f"{folder / name}: {state} (not the tables the run was evolved on)")
    return source


@dataclass(frozen=True)
class WorldSource:
    """The world of a run, its file and fingerprint."""

    world: Any
    file: str
    sha256: str

    @property
    def json(self) -> str:
        """The world as canonical JSON (what the evaluators rebuild it from)."""
        return json.dumps(self.world.to_dict(), sort_keys=True)

    @property
    def file_holds_it(self) -> bool:
        """False when the world is a file's with changes (:func:`resolve_world`'s "FILE with ..." names: a measured
        gripper, an experiment's ``[world_settings]``), so only its data describes it."""
        return _DERIVED not in self.file

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.world.name, "file": self.file, "sha256": self.sha256, "data": self.world.to_dict()}


_DERIVED = " with "  # how resolve_world names a world changed from its file's


def resolve_world(
    world_file: Optional[PathLike] = None,
    gripper: Optional[PathLike] = None,
    settings: Optional[Mapping[str, Any]] = None,
) -> WorldSource:
    """The world: ``world_file`` (a world JSON) or the paper's (``simulator/worlds/paper.json``); with
    ``gripper`` (a table of ``khepera calibrate gripper``), its grasp window and procedure durations come
    from that measured table (:meth:`simulator.world.World.with_gripper_table`); with ``settings`` (dotted
    world keys, an experiment's ``[world_settings]``), those fields changed (:meth:`~simulator.world.World.override`).
    With either, the fingerprint is the resulting world's (the run keeps its data, so it can be rebuilt without
    the files)."""
    from simulator import load_world, paper_world_path
    from simulator.world import packaged_world_file, world_path

    try:
        path = world_path(world_file) if world_file is not None else paper_world_path()
        world = load_world(path)
        if gripper is not None:
            world = world.with_gripper_table(Path(gripper))
        if settings:
            world = world.override(settings)
    except ValueError as exc:
        raise EvolveError(" ".join(str(exc).split())) from None
    if gripper is None and not settings:
        return WorldSource(world=world, file=packaged_world_file(path), sha256=_sha256(path))
    file = packaged_world_file(path)
    if gripper is not None:
        file += f"{_DERIVED}the gripper measured in {gripper}"
    if settings:
        file += _DERIVED + ", ".join(f"{k} = {json.dumps(v)}" for k, v in settings.items())
    data = json.dumps(world.to_dict(), sort_keys=True).encode()
    return WorldSource(world=world, file=file, sha256=hashlib.sha256(data).hexdigest())


def world_from_record(record: Any, where: str = "run.json") -> WorldSource:
    """The world stored in run.json (its full data is kept there, so the file may have moved)."""
    from simulator import World

    if not isinstance(record, Mapping) or not isinstance(record.get("data"), Mapping):
        raise CheckpointError(f"{where}: 'world' must hold the world's data")
    try:
        world = World.from_dict(record["data"], where=f"{where} world")
    except ValueError as exc:
        raise CheckpointError(" ".join(str(exc).split())) from None
    return WorldSource(world=world, file=str(record.get("file", "")), sha256=str(record.get("sha256", "")))
