"""The genotype (direct encoding: 8 bits per parameter, or real-valued) and its file, ``genome.json``.

Encoding ``"8bit"`` (paper section 4.2; Evorobot): each of the controller's parameters (the paper's perceptron:
24, 20 weights and 4 biases, layout of :mod:`simulator.controller`) is one gene, an integer ``g`` in 0..255
(8 bits, most significant first in the bit string), decoded linearly onto [-r, +r]::

    w = -r + g * (2 r / 255)         (g = 0 -> -r, g = 255 -> +r; r = weight_range, default 5)

Encoding ``"real"`` (CMA-ES, the OpenAI-ES): the genes are the parameters themselves (``w = g``).

The paper says "192 bits" (24 x 8) in section 4.2 and "22 free parameters (20 weights and 2 biases)"
in section 6; the network of section 4.1 has 4 output units, each with a bias, so we use 24.

A genome file (format version 2) carries the network (``"architecture"``: a
:meth:`simulator.network.Architecture.to_dict`), the encoding, the genes, the decoded weights (key
``"weights"``, so that any tool reading a ``{"weights": [...]}`` JSON can run it), the thresholds, the motor
states and the provenance; docs/evolution.md, "genome.json", describes every key. Version-1 files (the paper's
perceptron, 8-bit genes, written before architectures) still load, as :data:`simulator.network.PAPER` and
``"8bit"``.
:func:`load_genome` validates all of it; it is the one reader of genome files of every command
(``khepera simulate``, ``download``, ``compare``, ``report``). A bare ``{"weights": [...]}`` file is not a
genome file: :data:`PLAIN_WEIGHTS_HINT` says how to make one from such weights.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from evolve.errors import EvolveError, GenomeError
from khepera_common.files import atomic_write_text

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "BITS_PER_PARAMETER",
    "N_PARAMETERS",
    "ARCHITECTURE",
    "ENCODINGS",
    "Genome",
    "decode_genes",
    "encode_weights",
    "genes_to_bits",
    "bits_to_genes",
    "load_genome",
    "require_paper_network",
    "PLAIN_WEIGHTS_HINT",
]

FORMAT = "khepera-hil genome"
FORMAT_VERSION = 2
READS_VERSIONS = (1, 2)
BITS_PER_PARAMETER = 8
N_PARAMETERS = 24
"""The paper's perceptron's parameters (:data:`simulator.network.PAPER`); other networks have
``architecture.n_parameters``."""
ENCODINGS = ("8bit", "real")
REAL_MAPPING = "w = g"
GENE_MAX = 2**BITS_PER_PARAMETER - 1  # 255
MAPPING = "w = -r + g * (2 r / 255)"

PathLike = Union[str, Path]

#: How to make a genome file from bare weights (said when a ``{"weights": [...]}`` file is given as a genome).
PLAIN_WEIGHTS_HINT = (
    "make a genome file from the 24 weights in Python: import evolve; "
    "evolve.Genome(genes=evolve.encode_weights(weights)).save('genome.json') (the weights are "
    "rounded to 8-bit genes in [-5, 5]; weight_range=R in both calls for a wider range)"
)

#: The paper's perceptron as version-1 files describe it (checked when one is read; version 2 writes
#: :meth:`simulator.network.Architecture.to_dict` instead).
ARCHITECTURE: dict[str, Any] = {
    "kind": "perceptron",
    "hidden_units": 0,
    "activation": "logistic",
    "n_inputs": 5,
    "n_outputs": 4,
    "n_parameters": N_PARAMETERS,
    "parameter_layout": "params[5*o + k] = weight from input k to output o (20 weights, output-major); "
    "params[20 + o] = bias of output o",
    "observation": "9 values: IR sensors s0..s7 as raw/1023 clipped to 0..1, then the optical barrier (0 or 1)",
    "inputs": [
        {"index": 0, "name": "front_left", "source": "s2", "formula": "obs[2]"},
        {"index": 1, "name": "front_right", "source": "s3", "formula": "obs[3]"},
        {"index": 2, "name": "left", "source": "s0,s1", "formula": "(obs[0] + obs[1]) / 2"},
        {"index": 3, "name": "right", "source": "s4,s5", "formula": "(obs[4] + obs[5]) / 2"},
        {"index": 4, "name": "barrier", "source": "gripper optical barrier", "formula": "obs[8]"},
    ],
    "outputs": [
        {"index": 0, "name": "left_wheel", "meaning": "left motor state = min(floor(y * n_left), n_left - 1)"},
        {"index": 1, "name": "right_wheel", "meaning": "right motor state = min(floor(y * n_right), n_right - 1)"},
        {"index": 2, "name": "pickup", "meaning": "y > threshold starts the pick-up procedure (gripper empty)"},
        {"index": 3, "name": "release", "meaning": "y > threshold starts the release procedure (holding)"},
    ],
}
_INPUT_KEYS = ("index", "name", "source", "formula")
_OUTPUT_KEYS = ("index", "name", "meaning")


# ----------------------------------------------------------------------------------------------- encoding


def _plain(value: Any) -> str:
    """A value as the user wrote it, for a message: plain numbers (``1.5``, not ``np.float64(1.5)``)."""
    if isinstance(value, (bool, np.bool_)) or value is None:
        return repr(bool(value) if isinstance(value, np.bool_) else value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple)):
        inner = ", ".join(_plain(v) for v in value)
        return f"[{inner}]" if isinstance(value, list) else f"({inner}{',' if len(value) == 1 else ''})"
    return repr(value)


def _check_range(weight_range: float, where: str = "weight_range") -> float:
    if (
        isinstance(weight_range, bool)
        or not isinstance(weight_range, (int, float, np.floating))
        or not math.isfinite(weight_range)
        or weight_range <= 0
    ):
        raise GenomeError(f"{where} must be a positive number, got {_plain(weight_range)}")
    return float(weight_range)


def _check_genes(genes: Any, where: str = "genes", n: Optional[int] = None) -> np.ndarray:
    """8-bit genes: integers 0..255 (``n`` per genome when given)."""
    arr = np.asarray(genes)
    if arr.ndim == 0 or (n is not None and arr.shape[-1] != n):
        raise GenomeError(f"{where} must hold {n} genes per genome, got shape {arr.shape}")
    if arr.dtype.kind not in "iu":
        raise GenomeError(f"{where} must be integers 0..{GENE_MAX}, got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() > GENE_MAX):
        raise GenomeError(f"{where} must be integers 0..{GENE_MAX}, found {int(arr.min())}..{int(arr.max())}")
    return arr.astype(np.uint8)


def _check_real(genes: Any, where: str = "genes", n: Optional[int] = None) -> np.ndarray:
    """Real genes: finite numbers (``n`` per genome when given)."""
    try:
        arr = np.asarray(genes, dtype=np.float64)
    except (TypeError, ValueError):
        raise GenomeError(f"{where} must be numbers") from None
    if arr.ndim == 0 or (n is not None and arr.shape[-1] != n):
        raise GenomeError(f"{where} must hold {n} genes per genome, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GenomeError(f"{where} must be finite numbers")
    return arr


def decode_genes(genes: Any, weight_range: float = 5.0) -> np.ndarray:
    """8-bit genes (..., n) integers 0..255 -> weights (..., n) float64: ``w = -r + g * 2r / 255``."""
    g = _check_genes(genes)
    r = _check_range(weight_range)
    return -r + g.astype(np.float64) * (2.0 * r / GENE_MAX)


def encode_weights(weights: Any, weight_range: float = 5.0) -> np.ndarray:
    """The nearest genes of weights (clipped to [-r, r]); ``decode_genes(encode_weights(w))`` rounds w."""
    r = _check_range(weight_range)
    w = np.asarray(weights, dtype=np.float64)
    if not np.all(np.isfinite(w)):
        raise GenomeError("weights must be finite")
    g = np.rint((np.clip(w, -r, r) + r) * (GENE_MAX / (2.0 * r)))
    return g.astype(np.uint8)


def genes_to_bits(genes: Any) -> str:
    """The bit string of one genome of 8-bit genes (8 bits per gene, most significant first; 192 for the paper)."""
    g = _check_genes(genes)
    if g.ndim != 1:
        raise GenomeError(f"genes must have one row, got shape {g.shape}")
    return "".join(format(int(v), "08b") for v in g)


def bits_to_genes(bits: str, n_parameters: int = N_PARAMETERS) -> np.ndarray:
    """Inverse of :func:`genes_to_bits`."""
    n = n_parameters * BITS_PER_PARAMETER
    if not isinstance(bits, str) or len(bits) != n or set(bits) - {"0", "1"}:
        raise GenomeError(f"bits must be a string of {n} characters 0/1")
    return np.array([int(bits[k : k + 8], 2) for k in range(0, n, 8)], dtype=np.uint8)


def _paper() -> Any:
    from simulator.network import PAPER

    return PAPER


# ----------------------------------------------------------------------------------------------- Genome


@dataclass(frozen=True, eq=False)
class Genome:
    """One evolved individual: genes, how to decode them, and what is needed to run it.

    Attributes:
        genes: (n_parameters,): uint8 (encoding ``"8bit"``) or float64 (``"real"``), one gene per parameter.
        weight_range: r of the 8-bit decoding (unused by real genes).
        threshold: trigger threshold of the pick-up and release outputs (the world's controller threshold).
        speeds_left, speeds_right: the motor table's states (Khepera speed units) the wheel outputs select.
        provenance: where it comes from (run, seed, replicate, generation, fitness, tables, world, ...).
        architecture: the network (:class:`simulator.network.Architecture`; None: the paper's perceptron).
        encoding: ``"8bit"`` (default) or ``"real"``.
    """

    genes: np.ndarray
    weight_range: float = 5.0
    threshold: float = 0.5
    speeds_left: tuple[float, ...] = ()
    speeds_right: tuple[float, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)
    architecture: Any = None
    encoding: str = "8bit"

    def __post_init__(self) -> None:
        from simulator.network import Architecture

        arch = _paper() if self.architecture is None else self.architecture
        if not isinstance(arch, Architecture):
            raise GenomeError(f"architecture must be a simulator.network.Architecture, got {type(arch).__name__}")
        object.__setattr__(self, "architecture", arch)
        if self.encoding not in ENCODINGS:
            raise GenomeError(f"encoding must be one of {', '.join(ENCODINGS)}, got {_plain(self.encoding)}")
        n = arch.n_parameters
        genes = _check_genes(self.genes) if self.encoding == "8bit" else _check_real(self.genes)
        if genes.shape != (n,):
            raise GenomeError(f"genes must have shape ({n},) for the {arch.describe()}, got {genes.shape}")
        genes = genes.copy()
        genes.setflags(write=False)
        object.__setattr__(self, "genes", genes)
        object.__setattr__(self, "weight_range", _check_range(self.weight_range))
        t = self.threshold
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0.0 < t < 1.0:
            raise GenomeError(f"threshold must lie strictly between 0 and 1, got {_plain(t)}")
        object.__setattr__(self, "threshold", float(t))
        for name in ("speeds_left", "speeds_right"):
            object.__setattr__(self, name, _speeds(getattr(self, name), name))
        if not isinstance(self.provenance, Mapping):
            raise GenomeError("provenance must be a mapping")

    @property
    def n_parameters(self) -> int:
        return int(self.architecture.n_parameters)

    @property
    def weights(self) -> np.ndarray:
        """The decoded parameters (for :meth:`simulator.Simulator.evaluate` with this architecture)."""
        if self.encoding == "real":
            return np.array(self.genes, dtype=np.float64)
        return decode_genes(self.genes, self.weight_range)

    @property
    def bits(self) -> str:
        """The bit string of 8-bit genes (192 bits for the paper's perceptron)."""
        if self.encoding != "8bit":
            raise GenomeError("real-valued genes have no bit string")
        return genes_to_bits(self.genes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Genome):
            return NotImplemented
        return (
            self.encoding == other.encoding
            and self.architecture == other.architecture
            and np.array_equal(self.genes, other.genes)
            and self.weight_range == other.weight_range
            and self.threshold == other.threshold
            and self.speeds_left == other.speeds_left
            and self.speeds_right == other.speeds_right
            and dict(self.provenance) == dict(other.provenance)
        )

    def to_dict(self) -> dict[str, Any]:
        """The genome.json object, format version 2 (docs/evolution.md, "genome.json")."""
        out: dict[str, Any] = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "architecture": self.architecture.to_dict(),
            "encoding": self.encoding,
            "n_parameters": self.n_parameters,
        }
        if self.encoding == "8bit":
            out["genes"] = [int(g) for g in self.genes]
            out["bits"] = self.bits
            out["decoding"] = {
                "bits_per_parameter": BITS_PER_PARAMETER,
                "weight_range": self.weight_range,
                "mapping": MAPPING,
                "bit_order": "msb-first",
            }
        else:
            out["genes"] = [float(g) for g in self.genes]
            out["decoding"] = {"mapping": REAL_MAPPING}
        out.update(
            {
                "weights": [float(w) for w in self.weights],
                "thresholds": {"pickup": self.threshold, "release": self.threshold},
                "motor_states": {
                    "speeds_left": list(self.speeds_left),
                    "speeds_right": list(self.speeds_right),
                    "unit": "Khepera speed units (D command)",
                    "rule": "state index = min(floor(y * n), n - 1), n = number of states",
                },
                "provenance": copy.deepcopy(dict(self.provenance)),
            }
        )
        return out

    def to_json(self) -> str:
        """:meth:`to_dict` as text (two-space indent, trailing newline)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def save(self, path: PathLike) -> Path:
        """Write the file atomically (temporary file + rename)."""
        return atomic_write_text(path, self.to_json(), error=EvolveError)

    @classmethod
    def from_dict(cls, data: Any, where: str = "genome") -> "Genome":
        """Validate a parsed genome.json object; every fault is a one-line :class:`GenomeError`."""
        return _from_dict(data, where)


def _speeds(values: Sequence[float], name: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise GenomeError(f"{name} must be a list of numbers") from None
    if not all(math.isfinite(v) for v in out):
        raise GenomeError(f"{name} must be finite numbers")
    return out


# ----------------------------------------------------------------------------------------------- reading


def load_genome(path: PathLike) -> Genome:
    """Read and validate a genome.json (format, version, architecture, encoding, shape, consistency).

    Raises:
        GenomeError: one line naming the file and the fault.
    """
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GenomeError(f"{where}: genome file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GenomeError(f"{where}: cannot read the genome file ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GenomeError(f"{where}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    return _from_dict(data, where)


def require_paper_network(genome: Genome, where: str, command: str) -> None:
    """Refuse, in one line, a genome ``command`` cannot run (it would otherwise run wrong weights).

    The name is historical: ``khepera simulate`` and the download harness ran the paper's perceptron only.
    Both now run every :class:`simulator.network.Architecture` through
    :class:`simulator.network.NetworkController` (the simulator's own code), so what is refused is a genome
    whose decoded weights that network cannot take (a wrong count, or not finite).
    """
    from simulator.errors import SimulatorError
    from simulator.network import check_parameters

    try:
        check_parameters(genome.weights, genome.architecture)
    except SimulatorError as exc:
        raise GenomeError(f"{where}: {command} cannot run this genome: {exc}") from None


def _need(data: Mapping[str, Any], key: str, kind: type, where: str) -> Any:
    if key not in data:
        raise GenomeError(f"{where}: missing {key!r}")
    value = data[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise GenomeError(f"{where}: {key!r} must be {kind.__name__}, got {type(value).__name__}")
    return value


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _from_dict(data: Any, where: str) -> Genome:
    if not isinstance(data, Mapping):
        raise GenomeError(f"{where}: a genome file holds a JSON object, found {type(data).__name__}")
    if "weights" in data and "format" not in data:
        raise GenomeError(
            f'{where}: a bare {{"weights": [...]}} file is not a genome file (no format, genes, '
            f"encoding or architecture); {PLAIN_WEIGHTS_HINT}"
        )
    if data.get("format") != FORMAT:
        raise GenomeError(f"{where}: format is {data.get('format')!r}, expected {FORMAT!r} (not a genome file?)")
    version = data.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise GenomeError(f"{where}: format_version must be an integer, got {_plain(version)}")
    if version not in READS_VERSIONS:
        raise GenomeError(
            f"{where}: format_version {version} is not a version this toolkit reads "
            f"({', '.join(str(v) for v in READS_VERSIONS)})"
        )
    if version == 1:
        arch, encoding, r, genes = _paper(), "8bit", *_v1_genes(data, where)
    else:
        arch, encoding, r, genes = _v2_genes(data, where)
    n = arch.n_parameters
    weights = _need(data, "weights", list, where)
    if len(weights) != n or not all(_number(w) for w in weights):
        raise GenomeError(f"{where}: 'weights' must be {n} numbers, got {len(weights)} values")
    expected = decode_genes(genes, r) if encoding == "8bit" else genes
    if not np.allclose(np.array(weights, dtype=float), expected, rtol=0.0, atol=1e-9):
        k = int(np.argmax(np.abs(np.array(weights, dtype=float) - expected)))
        shown = int(genes[k]) if encoding == "8bit" else _plain(float(genes[k]))
        raise GenomeError(
            f"{where}: weights[{k}] = {_plain(weights[k])} is not the decoded gene {shown} "
            f"({_plain(expected[k])}); the weights must be the decoded genes (change the genes, not "
            "the weights)"
        )
    thr = _need(data, "thresholds", dict, where)
    if set(thr) != {"pickup", "release"} or thr["pickup"] != thr["release"]:
        raise GenomeError(
            f"{where}: 'thresholds' must give one value for 'pickup' and 'release' "
            "(the simulator's controller has one threshold)"
        )
    motor = _need(data, "motor_states", dict, where)
    prov = data.get("provenance", {})
    if not isinstance(prov, dict):
        raise GenomeError(f"{where}: 'provenance' must be an object")
    try:
        return Genome(
            genes=genes,
            weight_range=r,
            threshold=thr["pickup"],
            speeds_left=motor.get("speeds_left", ()),
            speeds_right=motor.get("speeds_right", ()),
            provenance=prov,
            architecture=arch,
            encoding=encoding,
        )
    except GenomeError as exc:
        raise GenomeError(f"{where}: {exc}") from None


def _int_genes(data: Mapping[str, Any], n: int, where: str) -> np.ndarray:
    genes_raw = _need(data, "genes", list, where)
    if len(genes_raw) != n or not all(isinstance(g, int) and not isinstance(g, bool) for g in genes_raw):
        raise GenomeError(
            f"{where}: 'genes' must be a list of {n} integers 0..{GENE_MAX} (found {len(genes_raw)} values)"
        )
    try:
        genes = _check_genes(np.array(genes_raw, dtype=np.int64))
    except GenomeError as exc:
        raise GenomeError(f"{where}: {exc}") from None
    if "bits" in data and (not isinstance(data["bits"], str) or data["bits"] != genes_to_bits(genes)):
        raise GenomeError(f"{where}: 'bits' does not match 'genes'")
    return genes


def _v1_genes(data: Mapping[str, Any], where: str) -> tuple[float, np.ndarray]:
    """A version-1 file: the paper's perceptron, 8-bit genes, the v1 keys checked as they always were."""
    genes = _int_genes(data, N_PARAMETERS, where)
    enc = _need(data, "encoding", dict, where)
    if enc.get("bits_per_parameter") != BITS_PER_PARAMETER or enc.get("n_parameters") != N_PARAMETERS:
        raise GenomeError(
            f"{where}: encoding must be {BITS_PER_PARAMETER} bits x {N_PARAMETERS} parameters, got "
            f"{_plain(enc.get('bits_per_parameter'))} x {_plain(enc.get('n_parameters'))}"
        )
    if enc.get("mapping") != MAPPING:
        raise GenomeError(f"{where}: encoding mapping {enc.get('mapping')!r} is not {MAPPING!r}")
    try:
        r = _check_range(enc.get("weight_range"), "encoding.weight_range")
    except GenomeError as exc:
        raise GenomeError(f"{where}: {exc}") from None
    _check_architecture(_need(data, "architecture", dict, where), where)
    return r, genes


_V2_ARCH_KEYS = ("kind", "inputs", "outputs", "hidden", "recurrent", "activation", "n_parameters", "parameter_layout")


def _v2_genes(data: Mapping[str, Any], where: str) -> tuple[Any, str, float, np.ndarray]:
    from simulator.network import Architecture

    raw = _need(data, "architecture", dict, where)
    for key in raw:
        if key not in _V2_ARCH_KEYS:
            raise GenomeError(
                f"{where}: architecture.{key} is not a key of a version-2 genome's architecture "
                f"(known: {', '.join(_V2_ARCH_KEYS)})"
            )
    try:
        arch = Architecture.from_dict(raw, where=f"{where}: architecture")
    except ValueError as exc:
        raise GenomeError(" ".join(str(exc).split())) from None
    n = arch.n_parameters
    if "n_parameters" in data and data["n_parameters"] != n:
        raise GenomeError(f"{where}: n_parameters is {_plain(data['n_parameters'])}; the {arch.describe()} has {n}")
    encoding = data.get("encoding")
    if encoding not in ENCODINGS:
        raise GenomeError(f"{where}: encoding must be one of {', '.join(ENCODINGS)}, got {_plain(encoding)}")
    dec = _need(data, "decoding", dict, where)
    if encoding == "real":
        if dec.get("mapping") != REAL_MAPPING:
            raise GenomeError(f"{where}: decoding.mapping {dec.get('mapping')!r} is not {REAL_MAPPING!r}")
        genes_raw = _need(data, "genes", list, where)
        if len(genes_raw) != n or not all(_number(g) for g in genes_raw):
            raise GenomeError(f"{where}: 'genes' must be a list of {n} numbers (found {len(genes_raw)} values)")
        try:
            genes = _check_real(genes_raw)
        except GenomeError as exc:
            raise GenomeError(f"{where}: {exc}") from None
        return arch, encoding, 5.0, genes
    genes = _int_genes(data, n, where)
    if dec.get("bits_per_parameter") != BITS_PER_PARAMETER:
        raise GenomeError(
            f"{where}: decoding must be {BITS_PER_PARAMETER} bits per parameter, got "
            f"{_plain(dec.get('bits_per_parameter'))}"
        )
    if dec.get("mapping") != MAPPING:
        raise GenomeError(f"{where}: decoding.mapping {dec.get('mapping')!r} is not {MAPPING!r}")
    try:
        r = _check_range(dec.get("weight_range"), "decoding.weight_range")
    except GenomeError as exc:
        raise GenomeError(f"{where}: {exc}") from None
    return arch, encoding, r, genes


def _check_architecture(arch: Mapping[str, Any], where: str) -> None:
    for key in ("kind", "hidden_units", "activation", "n_inputs", "n_outputs", "n_parameters"):
        if arch.get(key) != ARCHITECTURE[key]:
            raise GenomeError(
                f"{where}: architecture.{key} is {_plain(arch.get(key))}; this toolkit runs {_plain(ARCHITECTURE[key])}"
            )
    for part, keys in (("inputs", _INPUT_KEYS), ("outputs", _OUTPUT_KEYS)):
        got = arch.get(part)
        want = ARCHITECTURE[part]
        if not isinstance(got, list) or len(got) != len(want):
            raise GenomeError(f"{where}: architecture.{part} must list {len(want)} entries")
        for k, (g, w) in enumerate(zip(got, want, strict=False)):
            if not isinstance(g, dict) or any(g.get(key) != w[key] for key in keys):
                raise GenomeError(
                    f"{where}: architecture.{part}[{k}] is {g!r}; expected {w!r} (another input/output mapping)"
                )
