"""The genome as the download harness needs it: weights, threshold, motor states, where it was evolved.

:func:`load_harness_genome` is the harness's one entry to genome files. The file format and its checks
(format and version, genes and their decoding, architecture and input/output mapping, thresholds) belong
to the evolution package: this delegates to :func:`evolve.genome.load_genome` and keeps what a run on the
robot needs, plus the run folder's ``run.json`` when the genome sits in one (``RUN/repNN/best.json`` or
``RUN/repNN/genomes/genNNNN.json``), which records the tables folder and the world the genome was evolved
on.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np

from harness.errors import HarnessError
from simulator.errors import SimulatorError
from simulator.network import PAPER, Architecture, check_parameters

__all__ = ["HarnessGenome", "load_harness_genome", "find_run_manifest"]

PathLike = Union[str, Path]


@dataclass(frozen=True)
class HarnessGenome:
    """What the harness runs.

    Attributes:
        weights: (n_parameters,) float64, the layout of ``architecture`` (:mod:`simulator.network`; the
            paper's perceptron: 24, the layout of :mod:`simulator.controller`).
        path: the file it was read from ("" when built in memory).
        threshold: trigger threshold of the pick-up and release outputs (None: the world's).
        speeds_left, speeds_right: the motor states the wheel outputs select (Khepera speed units); empty
            when the genome does not record them (then the tables' motor table gives them).
        provenance: the genome's provenance (run, seed, tables and world fingerprints, fitness weights...).
        run_manifest: the run folder's ``run.json`` when the genome lies in a run folder.
        architecture: the network (:class:`simulator.network.Architecture`; default the paper's perceptron).
    """

    weights: np.ndarray
    path: str = ""
    threshold: Optional[float] = None
    speeds_left: tuple[float, ...] = ()
    speeds_right: tuple[float, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)
    run_manifest: Optional[Path] = None
    architecture: Architecture = PAPER

    def __post_init__(self) -> None:
        where = self.path or "genome"
        if not isinstance(self.architecture, Architecture):
            raise HarnessError(
                f"{where}: architecture must be a simulator.network.Architecture, "
                f"got {type(self.architecture).__name__}"
            )
        try:
            w = check_parameters(self.weights, self.architecture)
        except SimulatorError as exc:
            raise HarnessError(f"{where}: {exc}") from None
        object.__setattr__(self, "weights", w)

    def run_record(self) -> Optional[dict[str, Any]]:
        """The parsed ``run.json`` of the genome's run folder, or None."""
        if self.run_manifest is None:
            return None
        try:
            data = json.loads(self.run_manifest.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return None
        return data if isinstance(data, dict) else None

    @property
    def tables_record(self) -> Optional[Mapping[str, Any]]:
        """What the provenance says about the tables (description, files' sha256), or None."""
        rec = self.provenance.get("tables")
        return rec if isinstance(rec, Mapping) else None

    @property
    def world_record(self) -> Optional[Mapping[str, Any]]:
        """What the provenance says about the world (name, file, sha256), or None."""
        rec = self.provenance.get("world")
        return rec if isinstance(rec, Mapping) else None


def find_run_manifest(genome_path: PathLike, levels: int = 3) -> Optional[Path]:
    """``run.json`` in the genome's folder or up to ``levels`` folders above it, or None."""
    p = Path(genome_path).resolve().parent
    for _ in range(levels):
        candidate = p / "run.json"
        if candidate.is_file():
            return candidate
        if p.parent == p:
            break
        p = p.parent
    return None


def load_harness_genome(path: PathLike) -> HarnessGenome:
    """Read and check a genome file (by :func:`evolve.genome.load_genome`).

    Raises:
        evolve.errors.GenomeError: the file is missing, malformed or of another version, or its network
            cannot run on a robot (one line naming the file and the fault).
    """
    from evolve.genome import load_genome, require_paper_network

    genome = load_genome(path)
    require_paper_network(genome, str(path), "the download harness")  # refuses only what cannot run
    prov = dict(genome.provenance)
    return HarnessGenome(
        weights=np.asarray(genome.weights, dtype=float),
        path=str(path),
        threshold=float(genome.threshold),
        speeds_left=tuple(genome.speeds_left),
        speeds_right=tuple(genome.speeds_right),
        provenance=prov,
        run_manifest=find_run_manifest(path),
        architecture=genome.architecture,
    )
