"""The replication's table sets, checked and written into the output folder before anything runs."""

from __future__ import annotations

import dataclasses
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from evolve.sources import CSV_FILES, TableSource, load_table_source
from khepera_common.files import PathLike, ensure_dir
from replication.settings import ReplicationError

__all__ = ["NamedTables", "Preparation", "prepare_replication"]


@dataclass(frozen=True)
class NamedTables:
    """One table set of the replication: its label, the tables (copied into ``OUT/<label>/tables/``) and
    where they came from."""

    label: str
    source: TableSource
    origin: str
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "origin": self.origin, "notes": list(self.notes), **self.source.to_dict()}


@dataclass(frozen=True)
class Preparation:
    """What :func:`prepare_replication` set up: the table sets to run, and notices (a set left out, why)."""

    out: Path
    table_sets: tuple[NamedTables, ...]
    notices: tuple[str, ...]


_SAM_FILES = (("wall.sam", "wall"), ("small.sam", "target"))


def _reproducible(table: Any, name: str) -> Any:
    """The imported table with a provenance that depends on the sweep alone (its file name and SHA-256), not on
    when, where or by which command it was imported: the same sweeps give the same file, and so the same
    fingerprint, in every replication (a genome evolved on them is found to match)."""
    prov = dict(table.provenance)
    source = dict(prov.get("source") or {})
    source["file"] = name
    prov.update({"source": source, "date": "", "host": "", "command": "khepera replicate (calibration.sam.import_sam)"})
    return dataclasses.replace(table, provenance=prov)


def _check_out(out: Path, force: bool, labels: Sequence[str]) -> None:
    if out.exists() and not out.is_dir():
        raise ReplicationError(f"--out {out}: exists and is not a folder")
    taken = [p for p in [out / "report.md", *(out / lb for lb in labels)] if p.exists()]
    if taken and not force:
        raise ReplicationError(
            f"--out {out}: already holds a replication ({taken[0].name}); choose another --out "
            "or pass --force to replace it"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".probe-{os.getpid()}"
        probe.write_text("", encoding="utf-8")
        probe.unlink()
    except OSError as exc:
        raise ReplicationError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    if force:
        for p in taken:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()


def prepare_replication(
    out: PathLike,
    *,
    tables: Optional[PathLike] = None,
    real_samples: Optional[PathLike] = None,
    no_real: bool = False,
    force: bool = False,
) -> Preparation:
    """Check every input, then write the table sets into ``OUT/<label>/tables/``.

    * ``mock``: the tables calibrated from the mock robot - ``tables`` (a folder of wall.csv, target.csv and
      motor.csv) or the embedded default tables (``calibration/default_tables``, measured on the mock by
      ``make tables``), copied as they are.
    * ``real``: the real Evorobot IR sweeps ``wall.sam`` and ``small.sam`` (the target) from
      ``real_samples`` (else :func:`calibration.sam.default_samples_dir`), imported into CSV tables by
      :func:`calibration.sam.import_sam` (what ``khepera tables import-sam`` does), with the mock set's
      ``motor.csv``: Evorobot's ``motor.sam`` is computed from ideal kinematics, not measured.

    When ``real_samples`` is not given and the default folder lacks the files, the real set is left out
    with a notice (not an error); ``no_real`` leaves it out too. Anything else that is wrong - a missing
    tables folder, an incomplete set, a malformed ``.sam``, an output folder that cannot be written or that
    already holds a replication (without ``force``) - raises :class:`ReplicationError` (one line), before
    anything is written.
    """
    from calibration.sam import default_samples_dir, import_sam
    from calibration.tables import default_tables_dir

    out = Path(out)
    if no_real and real_samples is not None:
        raise ReplicationError("--no-real and --real-samples exclude each other")
    # the mock set: every file there and loadable
    if tables is not None:
        mock_dir = Path(tables)
        if not mock_dir.is_dir():
            raise ReplicationError(f"--tables {mock_dir}: table folder not found")
        origin = f"tables calibrated from the mock robot, from {mock_dir} (--tables)"
    else:
        mock_dir = default_tables_dir()
        origin = (
            "the embedded default tables (calibration/default_tables), measured from the mock robot by `make tables` "
            "(the calibration routines through the driver)"
        )
    missing = [f for f in CSV_FILES if not (mock_dir / f).is_file()]
    if missing:
        raise ReplicationError(
            f"{mock_dir}: missing {', '.join(missing)} (a mock table set holds {', '.join(CSV_FILES)})"
        )
    load_table_source(mock_dir)  # a malformed table: one line naming the file
    # the real set: the samples, imported in memory first
    notices: list[str] = []
    imported: dict[str, Any] = {}
    samples: Optional[Path] = None
    if no_real:
        notices.append("real table set left out (--no-real)")
    else:
        samples = Path(real_samples) if real_samples is not None else default_samples_dir()
        absent = [name for name, _ in _SAM_FILES if not (samples / name).is_file()]
        if absent and real_samples is not None:
            raise ReplicationError(
                f"--real-samples {samples}: missing {', '.join(absent)} (the real Evorobot "
                "sweeps wall.sam and small.sam)"
            )
        if absent:
            notices.append(
                f"real table set left out: the Evorobot samples are not at {samples} "
                f"({', '.join(absent)} missing); give them with --real-samples DIR"
            )
            samples = None
        else:
            try:
                for name, obj in _SAM_FILES:
                    imported[obj] = _reproducible(import_sam(samples / name, object=obj), name)
            except ValueError as exc:
                raise ReplicationError(" ".join(str(exc).split())) from None
    labels = ["mock"] + (["real"] if samples is not None else [])
    _check_out(out, force, ["mock", "real"])
    sets = []
    mock_tables = ensure_dir(out / "mock" / "tables", error=ReplicationError)
    for f in CSV_FILES:
        shutil.copyfile(mock_dir / f, mock_tables / f)
    mock_source = load_table_source(mock_tables, f"mock: {origin}; copied to mock/tables/")
    sets.append(NamedTables("mock", mock_source, origin))
    if "real" in labels:
        assert samples is not None
        real_tables = ensure_dir(out / "real" / "tables", error=ReplicationError)
        imported["wall"].save(real_tables / "wall.csv")
        imported["target"].save(real_tables / "target.csv")
        shutil.copyfile(mock_dir / "motor.csv", real_tables / "motor.csv")
        r_origin = (
            f"the real Evorobot IR sweeps wall.sam and small.sam (the target) of the samples folder "
            f"{samples.name}/, "
            "imported into CSV tables by calibration.sam.import_sam, with the mock set's motor.csv"
        )
        note = (
            "Evorobot's motor.sam is not used: it is exactly linear in the wheel speeds (computed from ideal "
            "kinematics, not measured; shared/data/evorobot-samples/SOURCE.md), so the motor table is the "
            "one calibrated from the mock robot"
        )
        real_source = load_table_source(real_tables, f"real: {r_origin}; in real/tables/")
        sets.append(NamedTables("real", real_source, r_origin, (note,)))
    return Preparation(out=out, table_sets=tuple(sets), notices=tuple(notices))
