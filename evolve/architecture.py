"""The controller a run evolves: a :class:`simulator.network.Architecture` and how genes encode its parameters.

:class:`ControllerSpec` pairs the network (the paper's 5x4 perceptron by default, or any architecture of
:mod:`simulator.network`: inputs by name, a hidden layer, Elman context, logistic or tanh) with the encoding of
its parameters in the genes: ``"8bit"`` (the paper: integers 0..255 decoded onto [-r, r]) or ``"real"`` (the
genes are the parameters themselves, for CMA-ES and the OpenAI-ES). One network implementation serves the
simulator and the robot (:mod:`simulator.network`); this module only describes and checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from evolve.config import ENCODINGS
from evolve.errors import ConfigError

__all__ = ["ControllerSpec", "paper_architecture", "architecture_from_dict", "CONTROLLER_KEYS"]

CONTROLLER_KEYS = ("inputs", "outputs", "hidden", "recurrent", "activation", "encoding")
"""The keys of an experiment's ``[controller]`` table."""


def paper_architecture() -> Any:
    """The paper's perceptron (:data:`simulator.network.PAPER`)."""
    from simulator.network import PAPER

    return PAPER


def architecture_from_dict(data: Any, where: str = "architecture") -> Any:
    """:meth:`simulator.network.Architecture.from_dict` with its fault as a :class:`ConfigError` (one line)."""
    from simulator.network import Architecture

    try:
        return Architecture.from_dict(data, where=where)
    except ValueError as exc:
        raise ConfigError(" ".join(str(exc).split())) from None


@dataclass(frozen=True)
class ControllerSpec:
    """The network and the encoding of its parameters.

    Attributes:
        architecture: a :class:`simulator.network.Architecture` (default: the paper's perceptron).
        encoding: ``"8bit"`` or ``"real"`` (:data:`evolve.config.ENCODINGS`).
    """

    architecture: Any = field(default_factory=paper_architecture)
    encoding: str = "8bit"

    def __post_init__(self) -> None:
        from simulator.network import Architecture

        if not isinstance(self.architecture, Architecture):
            raise ConfigError(
                f"architecture must be a simulator.network.Architecture, got {type(self.architecture).__name__}"
            )
        if self.encoding not in ENCODINGS:
            raise ConfigError(f"encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}")

    @property
    def n_parameters(self) -> int:
        return int(self.architecture.n_parameters)

    @property
    def is_paper(self) -> bool:
        """The paper's perceptron with 8-bit genes (what runs made before architectures evolve)."""
        return self.architecture == paper_architecture() and self.encoding == "8bit"

    @property
    def label(self) -> str:
        """A short name for tables and plots, e.g. ``perceptron 5-4``, ``elman 5-4-4 tanh``."""
        a = self.architecture
        sizes = [len(a.inputs)] + ([a.hidden] if a.hidden else []) + [len(a.outputs)]
        kind = "elman" if a.recurrent else ("feedforward" if a.hidden else "perceptron")
        text = f"{kind} {'-'.join(str(s) for s in sizes)}"
        if a.activation != "logistic":
            text += f" {a.activation}"
        return text

    def to_dict(self) -> dict[str, Any]:
        """``{"architecture": Architecture.to_dict(), "encoding": ...}`` (JSON-ready)."""
        return {"architecture": self.architecture.to_dict(), "encoding": self.encoding}

    def table(self) -> dict[str, Any]:
        """The ``[controller]`` table of an experiment file."""
        a = self.architecture
        return {
            "inputs": list(a.inputs),
            "outputs": list(a.outputs),
            "hidden": int(a.hidden),
            "recurrent": bool(a.recurrent),
            "activation": str(a.activation),
            "encoding": self.encoding,
        }

    @classmethod
    def from_table(cls, data: Any, where: str = "controller", default_encoding: str = "8bit") -> "ControllerSpec":
        """From an experiment's ``[controller]`` table (missing keys: the paper's values)."""
        from simulator.network import Architecture

        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} must be a table, got {type(data).__name__}")
        unknown = sorted(set(data) - set(CONTROLLER_KEYS))
        if unknown:
            raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(CONTROLLER_KEYS)})")
        paper = paper_architecture()
        inputs = data.get("inputs", list(paper.inputs))
        if isinstance(inputs, str):
            try:
                inputs = list(Architecture.parse_inputs(inputs))
            except ValueError as exc:
                raise ConfigError(f"{where}.inputs: {' '.join(str(exc).split())}") from None
        encoding = data.get("encoding", default_encoding)
        if encoding not in ENCODINGS:
            raise ConfigError(f"{where}.encoding must be one of {', '.join(ENCODINGS)}, got {encoding!r}")
        arch_data = {
            "inputs": inputs,
            "outputs": data.get("outputs", list(paper.outputs)),
            "hidden": data.get("hidden", paper.hidden),
            "recurrent": data.get("recurrent", paper.recurrent),
            "activation": data.get("activation", paper.activation),
        }
        return cls(architecture=architecture_from_dict(arch_data, where=where), encoding=encoding)

    @classmethod
    def from_dict(cls, data: Any, where: str = "controller") -> "ControllerSpec":
        """From :meth:`to_dict` (run.json)."""
        if not isinstance(data, Mapping) or "architecture" not in data:
            raise ConfigError(f"{where} must hold 'architecture' and 'encoding'")
        encoding = data.get("encoding")
        if encoding not in ENCODINGS:
            raise ConfigError(f"{where}.encoding must be one of {', '.join(ENCODINGS)}, got {encoding!r}")
        return cls(
            architecture=architecture_from_dict(data["architecture"], where=f"{where}.architecture"), encoding=encoding
        )
