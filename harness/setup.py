"""What a download needs besides the robot: the tables and world the genome was evolved with, a log path.

The robot needs only the genome: its motor states (``speeds_left``/``speeds_right``) map the wheel outputs to
speeds (:func:`motor_states`), and the start poses follow the world's rules. Tables are needed to compare
with the simulator (``--compare-sim``, ``khepera compare``), when given (``--tables``), and for a genome that
records no motor states. They are found in this order:

1. ``--tables DIR`` (checked against the genome's table fingerprints when it has them: a different set
   is said, different motor states are refused);
2. the folder recorded in the genome's run folder (``run.json``), checked file by file (SHA-256);
3. the embedded default tables or ``./tables/`` when their fingerprints are the genome's;
4. no provenance at all: ``./tables/`` or the embedded default tables (:func:`evolve.sources.resolve_tables`),
   saying so.

A genome whose provenance names tables that cannot be found is refused, with the advice to pass
``--tables``. The world: ``--world``, else the run's (``run.json`` keeps its data), else the file the
provenance names, else the paper's.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from evolve.errors import EvolveError
from harness.errors import HarnessError
from harness.genome import HarnessGenome
from simulator.tables import SimTables
from simulator.world import World

__all__ = [
    "tables_for_genome",
    "world_for_genome",
    "check_motor_states",
    "motor_states",
    "has_motor_states",
    "genome_tables_origin",
    "default_log_path",
]

PathLike = Union[str, Path]


def _same_files(source: Any, record: Optional[Mapping[str, Any]]) -> Optional[bool]:
    """True / False when the record has fingerprints to compare; None when it has none."""
    if not record or not isinstance(record.get("files"), Mapping) or not record["files"]:
        return None
    return all(source.files.get(name) == digest for name, digest in record["files"].items())


def check_motor_states(genome: HarnessGenome, tables: SimTables) -> None:
    """The genome's motor states (when recorded) must be the motor table's: they map wheel outputs to speeds."""
    for side in ("left", "right"):
        mine = getattr(genome, f"speeds_{side}")
        theirs = [float(v) for v in getattr(tables.motor, f"speeds_{side}")]
        if mine and list(mine) != theirs:
            raise HarnessError(
                f"{genome.path or 'genome'}: its {side} motor states {list(mine)} are not the motor "
                f"table's {theirs} ({tables.source}); run it with the tables it was evolved on"
            )


def has_motor_states(genome: HarnessGenome) -> bool:
    """True when the genome records its motor states (then the robot needs no tables)."""
    return bool(genome.speeds_left) and bool(genome.speeds_right)


def motor_states(genome: HarnessGenome, tables: Optional[SimTables] = None) -> tuple[list[float], list[float]]:
    """The motor states (speeds, Khepera units) the wheel outputs select: the tables' motor table when tables
    are given (checked against the genome's own, :func:`check_motor_states`), else the genome's.

    Raises:
        HarnessError: no tables and a genome that records no motor states (one line: the tables are needed).
    """
    if tables is not None:
        check_motor_states(genome, tables)
        return ([float(v) for v in tables.motor.speeds_left], [float(v) for v in tables.motor.speeds_right])
    if not has_motor_states(genome):
        raise HarnessError(
            f"{genome.path or 'genome'}: records no motor states (speeds_left/speeds_right), so the "
            "robot needs the motor table it was evolved on: pass its tables (--tables DIR)"
        )
    return list(genome.speeds_left), list(genome.speeds_right)


def tables_for_genome(genome: HarnessGenome, override: Optional[PathLike] = None) -> tuple[SimTables, str]:
    """The tables to run and compare with, and a line saying where they came from (see the module doc)."""
    from evolve.sources import load_table_source
    from evolve.sources import resolve_tables as evolve_tables

    record = genome.tables_record
    try:
        if override is not None:
            source = load_table_source(override, f"tables in {override} (--tables)")
            same = _same_files(source, record)
            note = f"tables from --tables: {source.description}"
            if same is False:
                note += f" - NOT the tables the genome was evolved on ({record.get('description', '?')})"
            check_motor_states(genome, source.tables)
            return source.tables, note
        found = _evolved_on(genome)
        if found is not None:
            check_motor_states(genome, found[0].tables)
            return found[0].tables, found[1]
        source = evolve_tables(None)
        check_motor_states(genome, source.tables)
        return source.tables, f"the genome names no tables: {source.description}"
    except EvolveError as exc:
        raise HarnessError(str(exc)) from None


def _evolved_on(genome: HarnessGenome) -> Optional[tuple[Any, str]]:
    """(table source, note) of the tables the genome's run or provenance names, None when it names none.

    Raises:
        HarnessError, EvolveError: it names tables that cannot be found or changed since.
    """
    from evolve.sources import reload_tables

    record = genome.tables_record
    run = genome.run_record()
    if run is not None and isinstance(run.get("tables"), Mapping) and run["tables"].get("directory"):
        source = reload_tables(run["tables"], None, str(genome.run_manifest))
        return source, f"tables the genome was evolved on (its run.json): {source.description}"
    if record is not None and record.get("directory"):
        source = reload_tables(record, None, f"{genome.path}: provenance")
        return source, f"tables the genome was evolved on: {source.description}"
    found = _same_files_anywhere(record) if record is not None else None
    if found is not None:
        return found, f"tables the genome was evolved on (same fingerprints): {found.description}"
    if record is not None and record.get("files"):
        raise HarnessError(
            f"{genome.path}: evolved on {record.get('description', 'tables')!r}, which cannot be "
            "found (no run.json beside it, fingerprints match neither ./tables/ nor the default "
            "tables); pass the tables with --tables DIR"
        )
    return None


def genome_tables_origin(genome: HarnessGenome) -> Optional[str]:
    """One line when the tables the genome was evolved on (those its run or provenance names) were measured on
    a mock robot (:func:`calibration.origin.tables_mock_origin`); None when they were not, when it names none,
    or when they cannot be found to tell."""
    from calibration.origin import tables_mock_origin

    try:
        found = _evolved_on(genome)
    except (HarnessError, EvolveError):
        return None
    return tables_mock_origin(found[0].tables) if found is not None else None


def _same_files_anywhere(record: Mapping[str, Any]) -> Any:
    """A table source among ./tables/ and the embedded defaults whose files are the record's, or None."""
    from calibration.tables import default_tables_dir
    from evolve.sources import load_table_source

    for folder in (Path.cwd() / "tables", default_tables_dir()):
        if not folder.is_dir():
            continue
        try:
            source = load_table_source(folder)
        except EvolveError:
            continue
        if _same_files(source, record):
            return source
    return None


def _world_file(record: Optional[Mapping[str, Any]]) -> Optional[Path]:
    """The world file a genome's record names: a packaged world (``simulator/worlds/NAME.json``) wherever the
    toolkit is installed, any other file as given (relative to the working folder)."""
    from simulator.world import WorldError, world_path

    if record is None or not record.get("file"):
        return None
    try:
        return world_path(str(record["file"]))
    except WorldError:
        return Path(str(record["file"]))


def world_for_genome(genome: HarnessGenome, override: Optional[PathLike] = None) -> tuple[World, str]:
    """The world (procedure step counts, arena, trigger threshold) and where it came from."""
    from evolve.sources import resolve_world as evolve_world
    from evolve.sources import world_from_record

    try:
        if override is not None:
            ws = evolve_world(override)
            return ws.world, f"world {ws.world.name!r} from {override} (--world)"
        run = genome.run_record()
        if run is not None and isinstance(run.get("world"), Mapping) and run["world"].get("data"):
            ws = world_from_record(run["world"], str(genome.run_manifest))
            return ws.world, f"world {ws.world.name!r} of the genome's run ({genome.run_manifest})"
        record = genome.world_record
        if record is not None and isinstance(record.get("data"), Mapping):
            ws = world_from_record(record, str(genome.path))
            kept = f"kept in the genome: {record.get('file')}"
            return ws.world, f"world {ws.world.name!r} the genome was evolved in ({kept})"
        file = _world_file(record)
        if file is not None and file.is_file():
            ws = evolve_world(str(file))
            if record.get("sha256") and ws.sha256 != record["sha256"]:
                raise HarnessError(
                    f"{record['file']}: the world file changed since the genome was evolved "
                    "(sha256 differs); pass --world FILE"
                )
            return ws.world, f"world {ws.world.name!r} the genome was evolved in ({record['file']})"
        if record is not None and record.get("file"):
            raise HarnessError(
                f"{genome.path}: evolved in world file {record['file']!r}, which is gone; pass --world FILE"
            )
        ws = evolve_world(None)
        return ws.world, "the genome names no world: the paper's (simulator/worlds/paper.json)"
    except EvolveError as exc:
        raise HarnessError(str(exc)) from None


def default_log_path(genome: HarnessGenome, folder: PathLike = ".") -> Path:
    """``download-<genome name>-<YYYYmmdd-HHMMSS>.csv`` in ``folder``, never an existing run's.

    Two runs started in the same second (or a log whose summary is left) get ``-2``, ``-3``...: a log and its
    summary (``.json`` beside it) that already exist are never chosen.
    """
    from harness.cyclelog import summary_path_for

    stem = Path(genome.path).stem if genome.path else "genome"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(folder) / f"download-{stem}-{stamp}"
    path, n = base.with_name(base.name + ".csv"), 1
    while path.exists() or summary_path_for(path).exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}.csv")
    return path
