"""Controller architectures (issue 14 §2): inputs chosen by name, a hidden layer, an Elman layer, logistic or tanh.

One implementation serves the simulator and the robot: :func:`forward_network` is numba-compiled, the
simulator's kernel inlines it (one robot per call, an architecture encoded as an int64 array by
:meth:`Architecture.encode`), and :class:`NetworkController` calls the same function for one robot at a
time (the robot harness, tests).

Inputs, by name (the "sources" a robot gives; :data:`INPUT_NAMES`):

==================  ========================================================================================
``s0`` .. ``s7``    one IR proximity sensor, raw / 1023 clipped to 0..1 (the observation's first 8 values)
``mean(sA,sB)``     the mean of two IR sensors, e.g. ``mean(s0,s1)`` (A != B)
``barrier``         the gripper's optical barrier, 0/1 (the observation's 9th value)
``holding``         1 while the gripper holds an object: in the simulator the barrier; on the robot the
                    harness's own holding state (``NetworkController.act(obs, holding=...)``)
``ambient0`` ..     ambient light of one sensor, raw / 1023 clipped to 0..1 (the Khepera's ``O`` reading:
``ambient7``        about 500 in the dark, lower = brighter). The simulator's tables have no light source:
                    it reads a constant, ``Simulator(..., ambient=AMBIENT_DARK)`` (500 / 1023)
``bias``            the constant 1
==================  ========================================================================================

Outputs (:data:`OUTPUT_NAMES`): ``left_wheel``, ``right_wheel`` (a motor state each, through the motor
table's states as the paper's perceptron), ``pickup``, ``release`` (triggers above the threshold). Both wheels
are required; a task without the gripper leaves the triggers out (they never fire).

Parameters, flat, in this order (``Architecture.parameter_layout`` writes it out for one architecture):

* ``hidden == 0`` (the paper's perceptron and its variants): ``params[n_in*o + k]`` weight input k -> output
  o (output-major), then ``params[n_in*n_out + o]`` the bias of output o. :data:`PAPER` is exactly
  :mod:`simulator.controller`'s layout (24 parameters).
* ``hidden == H > 0``: the hidden layer first - ``n_in*H`` weights ``[n_in*h + k]`` input k -> hidden h,
  then (Elman) ``H*H`` context weights ``[.. + H*h + j]`` previous hidden j -> hidden h, then H biases -
  then the output layer: ``n_out*H`` weights ``[.. + H*o + h]`` hidden h -> output o, then n_out biases.

Units compute ``act(bias + sum of weight * input)`` (the bias first, then the terms in input order). With
``activation="tanh"`` hidden units are in -1..1 and an output y in -1..1 is mapped to 0..1 as (y + 1) / 2
before the wheel / trigger decoding. The Elman context is the hidden layer's previous state: zero at each
epoch start (:meth:`NetworkController.reset`, and the simulator's reset), updated at every step the
network runs (not during a pick-up or release procedure, when the network does not run).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from numba import njit

from simulator.controller import RAW_FULL_SCALE, Action, decode
from simulator.controller import forward as perceptron_forward
from simulator.errors import SimulatorError

__all__ = [
    "AMBIENT_DARK",
    "ACTIVATIONS",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PAPER",
    "Architecture",
    "NetworkController",
    "KINDS",
    "ambient_from_readings",
    "check_ambient",
    "check_parameters",
    "forward_network",
    "new_scratch",
    "reset_context",
    "scratch_size",
]

INPUT_NAMES: tuple[str, ...] = (
    *(f"s{k}" for k in range(8)),
    "mean(sA,sB)",
    "barrier",
    "holding",
    *(f"ambient{k}" for k in range(8)),
    "bias",
)
"""The input grammar (``mean(sA,sB)`` stands for any two different IR sensors)."""
OUTPUT_NAMES: tuple[str, ...] = ("left_wheel", "right_wheel", "pickup", "release")
ACTIVATIONS: tuple[str, ...] = ("logistic", "tanh")
KINDS: tuple[str, ...] = ("perceptron", "feedforward", "elman")

AMBIENT_DARK = 500.0 / RAW_FULL_SCALE
"""The simulator's default ambient input: the Khepera's dark reading (about 500 of 1023; the mock robot's
``ambient_dark``, KSim's) normalised as the IR (raw / 1023)."""

# --- sources: what an input reads (indices into the first N_SOURCES values of the scratch) ---------------
SRC_BARRIER = 8  # 0..7 are the IR sensors, observation[0..7]
SRC_HOLDING = 9
SRC_AMBIENT = 10  # 10..17
SRC_BIAS = 18
N_SOURCES = 19

# --- the int64 encoding of an architecture (Architecture.encode) -------------------------------------------
E_PAPER = 0  # 1: the paper's perceptron exactly (simulator.controller.forward, the fast path)
E_NIN = 1
E_NHID = 2
E_NOUT = 3
E_REC = 4  # 1: Elman
E_ACT = 5  # 0 logistic, 1 tanh
E_NPAR = 6  # parameters per robot
E_HEAD = 7  # then 2 * n_in source indices (a, b: the input is src[a], or the mean when b != a), then n_out roles

# --- the per-robot scratch (float64, scratch_size(arch) values) ---------------------------------------------
# The sources first (the observation and holding, copied in at each step; the 8 ambient values and 1.0,
# constants of the run), then the n_in inputs of this step, H context values (the previous hidden state)
# and H hidden values.
M_AMBIENT = SRC_AMBIENT
M_ONE = SRC_BIAS
M_X = N_SOURCES

_SENSOR = re.compile(r"s([0-7])")
_MEAN = re.compile(r"mean\(\s*s([0-7])\s*,\s*s([0-7])\s*\)")
_AMBIENT = re.compile(r"ambient([0-7])")
_INLINE = dict(cache=True, nogil=True, inline="always", error_model="numpy")


def _sources(name: str) -> tuple[int, int]:
    """(a, b) source indices of an input name (a == b: one source); raises SimulatorError."""
    m = _SENSOR.fullmatch(name)
    if m:
        return int(m.group(1)), int(m.group(1))
    m = _MEAN.fullmatch(name)
    if m:
        a, b = int(m.group(1)), int(m.group(2))
        if a == b:
            raise SimulatorError(f"input {name!r}: the mean of a sensor with itself; write s{a}")
        return a, b
    m = _AMBIENT.fullmatch(name)
    if m:
        return SRC_AMBIENT + int(m.group(1)), SRC_AMBIENT + int(m.group(1))
    fixed = {"barrier": SRC_BARRIER, "holding": SRC_HOLDING, "bias": SRC_BIAS}
    if name in fixed:
        return fixed[name], fixed[name]
    raise SimulatorError(
        f"unknown input {name!r} (known: s0..s7, mean(sA,sB), barrier, holding, ambient0..ambient7, bias)"
    )


def _canonical(name: str) -> str:
    m = _MEAN.fullmatch(name)
    return f"mean(s{m.group(1)},s{m.group(2)})" if m else name


@dataclass(frozen=True)
class Architecture:
    """A controller network: which inputs, how many hidden units, Elman or not, which activation, which outputs.

    The default is :data:`PAPER`, Nolfi & Parisi's 5 x 4 perceptron. Invalid fields raise
    :class:`~simulator.errors.SimulatorError` with one line naming the field.
    """

    inputs: tuple[str, ...] = ("s2", "s3", "mean(s0,s1)", "mean(s4,s5)", "barrier")
    outputs: tuple[str, ...] = OUTPUT_NAMES
    hidden: int = 0
    recurrent: bool = False
    activation: str = "logistic"

    def __post_init__(self) -> None:
        ins = self.inputs
        if isinstance(ins, str) or not isinstance(ins, (tuple, list)):
            raise SimulatorError(f"architecture inputs must be a sequence of input names, got {ins!r}")
        if not ins:
            raise SimulatorError("architecture inputs must name at least one input")
        for name in ins:
            if not isinstance(name, str):
                raise SimulatorError(f"architecture inputs must be names (strings), got {name!r}")
            _sources(name.strip())
        canon = tuple(_canonical(n.strip()) for n in ins)
        dup = sorted({n for n in canon if canon.count(n) > 1})
        if dup:
            raise SimulatorError(f"architecture inputs name {dup[0]!r} twice")
        object.__setattr__(self, "inputs", canon)
        outs = self.outputs
        if isinstance(outs, str) or not isinstance(outs, (tuple, list)):
            raise SimulatorError(f"architecture outputs must be a sequence of output names, got {outs!r}")
        for name in outs:
            if name not in OUTPUT_NAMES:
                raise SimulatorError(f"unknown output {name!r} (known: {', '.join(OUTPUT_NAMES)})")
        if len(set(outs)) != len(outs):
            raise SimulatorError(f"architecture outputs name an output twice: {', '.join(outs)}")
        if "left_wheel" not in outs or "right_wheel" not in outs:
            raise SimulatorError("architecture outputs must include left_wheel and right_wheel")
        object.__setattr__(self, "outputs", tuple(outs))
        h = self.hidden
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 0:
            raise SimulatorError(f"architecture hidden must be a non-negative integer, got {h!r}")
        object.__setattr__(self, "hidden", int(h))
        if not isinstance(self.recurrent, (bool, np.bool_)):
            raise SimulatorError(f"architecture recurrent must be true or false, got {self.recurrent!r}")
        object.__setattr__(self, "recurrent", bool(self.recurrent))
        if self.recurrent and self.hidden == 0:
            raise SimulatorError("architecture recurrent (Elman) needs hidden units: set hidden > 0")
        if self.activation not in ACTIVATIONS:
            raise SimulatorError(
                f"architecture activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
            )

    # -- derived --------------------------------------------------------------------------------------

    @property
    def kind(self) -> str:
        """ "perceptron" (no hidden layer), "feedforward" or "elman"."""
        return "perceptron" if self.hidden == 0 else ("elman" if self.recurrent else "feedforward")

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)

    @property
    def n_parameters(self) -> int:
        """The number of parameters (weights and biases) of one controller."""
        n_in, n_out, h = self.n_inputs, self.n_outputs, self.hidden
        if h == 0:
            return n_out * n_in + n_out
        return h * n_in + (h * h if self.recurrent else 0) + h + n_out * h + n_out

    @property
    def needs_ambient(self) -> bool:
        """True when an input reads ambient light (the robot must read ``O`` each step)."""
        return any(n.startswith("ambient") for n in self.inputs)

    @property
    def parameter_layout(self) -> str:
        """Where each parameter goes, in words with the offsets of this architecture (for a genome's reader)."""
        n_in, n_out, h = self.n_inputs, self.n_outputs, self.hidden
        ins = f"k = 0..{n_in - 1}: {', '.join(self.inputs)}"
        outs = f"o = 0..{n_out - 1}: {', '.join(self.outputs)}"
        if h == 0:
            return (
                f"params[{n_in}*o + k]: weight input k -> output o ({ins}; {outs}); "
                f"then params[{n_in * n_out} + o]: bias of output o"
            )
        parts = [f"params[{n_in}*h + k]: weight input k -> hidden h ({ins}; h = 0..{h - 1})"]
        at = n_in * h
        if self.recurrent:
            parts.append(f"params[{at} + {h}*h + j]: weight context j (hidden j's previous value) -> hidden h")
            at += h * h
        parts.append(f"params[{at} + h]: bias of hidden h")
        at += h
        parts.append(f"params[{at} + {h}*o + h]: weight hidden h -> output o ({outs})")
        at += n_out * h
        parts.append(f"params[{at} + o]: bias of output o")
        return "; then ".join(parts)

    def describe(self) -> str:
        """One line, e.g. ``elman 5-4-4 (tanh), 60 parameters``."""
        sizes = [str(self.n_inputs)] + ([str(self.hidden)] if self.hidden else []) + [str(self.n_outputs)]
        return f"{self.kind} {'-'.join(sizes)} ({self.activation}), {self.n_parameters} parameters"

    # -- files ----------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe description (the genome file's ``"architecture"``); :meth:`from_dict` reads it back."""
        return {
            "kind": self.kind,
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "hidden": self.hidden,
            "recurrent": self.recurrent,
            "activation": self.activation,
            "n_parameters": self.n_parameters,
            "parameter_layout": self.parameter_layout,
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "architecture") -> "Architecture":
        """The architecture of a :meth:`to_dict` mapping. Missing fields take the paper's values; ``kind`` and
        ``n_parameters``, when given, must agree with the rest (``parameter_layout`` is descriptive and not
        read). Raises SimulatorError naming ``where`` and the field at fault."""
        if not isinstance(data, Mapping):
            raise SimulatorError(f"{where} must be an object (mapping), got {type(data).__name__}")
        known = ("kind", "inputs", "outputs", "hidden", "recurrent", "activation", "n_parameters", "parameter_layout")
        for key in data:
            if key not in known:
                raise SimulatorError(f"{where}: unknown key {key!r} (known: {', '.join(known)})")
        kw: dict[str, Any] = {}
        for key in ("inputs", "outputs"):
            if key in data:
                v = data[key]
                if key == "inputs" and isinstance(v, str):
                    v = cls.parse_inputs(v, where=f"{where}.inputs")
                if not isinstance(v, (list, tuple)) or not all(isinstance(n, str) for n in v):
                    raise SimulatorError(f"{where}.{key} must be a list of names, got {v!r}")
                kw[key] = tuple(v)
        if "hidden" in data:
            v = data["hidden"]
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise SimulatorError(f"{where}.hidden must be a non-negative integer, got {v!r}")
            kw["hidden"] = v
        if "recurrent" in data:
            if not isinstance(data["recurrent"], bool):
                raise SimulatorError(f"{where}.recurrent must be true or false, got {data['recurrent']!r}")
            kw["recurrent"] = data["recurrent"]
        if "activation" in data:
            kw["activation"] = data["activation"]
        try:
            arch = cls(**kw)
        except SimulatorError as exc:
            raise SimulatorError(f"{where}: {exc}") from None
        if "kind" in data and data["kind"] not in KINDS:
            raise SimulatorError(f"{where}.kind must be one of {', '.join(KINDS)}, got {data['kind']!r}")
        if "kind" in data and data["kind"] != arch.kind:
            raise SimulatorError(
                f"{where}.kind is {data['kind']!r} but hidden={arch.hidden}, recurrent={arch.recurrent} "
                f"make a {arch.kind!r}"
            )
        if "n_parameters" in data and data["n_parameters"] != arch.n_parameters:
            raise SimulatorError(
                f"{where}.n_parameters is {data['n_parameters']!r} but the architecture has {arch.n_parameters}"
            )
        return arch

    @classmethod
    def parse_inputs(cls, text: str, where: str = "inputs") -> tuple[str, ...]:
        """``"s2,s3,mean(s0,s1),mean(s4,s5),barrier"`` -> a tuple of checked names (commas inside ``mean(..)``
        do not split)."""
        if not isinstance(text, str):
            raise SimulatorError(f"{where} must be a text of comma-separated input names, got {text!r}")
        names, depth, cur = [], 0, ""
        for ch in text:
            if ch == "," and depth == 0:
                names.append(cur.strip())
                cur = ""
                continue
            depth += ch == "("
            depth -= ch == ")"
            cur += ch
        names.append(cur.strip())
        if names == [""]:
            raise SimulatorError(f"{where}: no input names in {text!r}")
        out = []
        for n in names:
            if not n:
                raise SimulatorError(f"{where}: an empty name in {text!r}")
            try:
                _sources(n)
            except SimulatorError as exc:
                raise SimulatorError(f"{where}: {exc}") from None
            out.append(_canonical(n))
        return tuple(out)

    # -- the kernel's encoding ------------------------------------------------------------------------

    def encode(self) -> np.ndarray:
        """The int64 array :func:`forward_network` reads (header ``E_*``, the inputs' sources, the output roles)."""
        head = [0] * E_HEAD
        head[E_PAPER] = 1 if self == PAPER else 0
        head[E_NIN], head[E_NHID], head[E_NOUT] = self.n_inputs, self.hidden, self.n_outputs
        head[E_REC] = 1 if self.recurrent else 0
        head[E_ACT] = ACTIVATIONS.index(self.activation)
        head[E_NPAR] = self.n_parameters
        src = [i for name in self.inputs for i in _sources(name)]
        roles = [OUTPUT_NAMES.index(o) for o in self.outputs]
        return np.array(head + src + roles, dtype=np.int64)


PAPER = Architecture()
"""The paper's 5 x 4 perceptron (§4.1): s2, s3, mean(s0,s1), mean(s4,s5), barrier -> the wheels and both
triggers, logistic, 24 parameters laid out exactly as :mod:`simulator.controller`."""


def scratch_size(architecture: Architecture) -> int:
    """Floats of per-robot scratch :func:`forward_network` needs (ambient, bias, inputs, context, hidden)."""
    return M_X + architecture.n_inputs + 2 * architecture.hidden


def new_scratch(architecture: Architecture, n: int, ambient: Any = AMBIENT_DARK) -> np.ndarray:
    """(n, scratch_size) scratch for ``n`` robots, the ambient constants and the bias source set, context zero."""
    mem = np.zeros((n, scratch_size(architecture)))
    mem[:, M_AMBIENT : M_AMBIENT + 8] = check_ambient(ambient)
    mem[:, M_ONE] = 1.0
    return mem


def check_ambient(ambient: Any, what: str = "ambient") -> np.ndarray:
    """8 ambient inputs in 0..1 from one number (every sensor) or 8; raises SimulatorError."""
    try:
        a = np.array(ambient, dtype=float)
    except (TypeError, ValueError):
        raise SimulatorError(f"{what} must be a number or 8 numbers in 0..1, got {ambient!r}") from None
    if a.ndim == 0:
        a = np.full(8, float(a))
    if a.shape != (8,) or not np.all(np.isfinite(a)) or (a < 0).any() or (a > 1).any():
        raise SimulatorError(f"{what} must be a number or 8 numbers in 0..1 (normalised readings), got {ambient!r}")
    return a


def ambient_from_readings(raw: Sequence[float]) -> np.ndarray:
    """The 8 ambient inputs of a robot's ``O`` reading: raw / 1023 clipped to 0..1 (lower = brighter)."""
    r = np.asarray(raw, dtype=float)
    if r.shape != (8,):
        raise SimulatorError(f"ambient readings must be 8 values, got shape {r.shape}")
    return np.clip(r / RAW_FULL_SCALE, 0.0, 1.0)


def check_parameters(weights: Any, architecture: Architecture, *, batch: bool = False) -> np.ndarray:
    """``weights`` as float64 of shape (n_parameters,), or (n, n_parameters) when ``batch``; raises SimulatorError."""
    n_par = architecture.n_parameters
    try:
        arr = np.array(weights, dtype=float)
    except (TypeError, ValueError):
        raise SimulatorError(f"weights must be numbers, got {type(weights).__name__}") from None
    what = f"the {architecture.describe()}"
    if batch:
        if arr.ndim == 1 and arr.size == n_par:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != n_par or arr.shape[0] < 1:
            raise SimulatorError(f"weights must have shape (n, {n_par}) for {what}, got {arr.shape}")
    elif arr.shape != (n_par,):
        raise SimulatorError(f"weights must have {n_par} values for {what}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimulatorError("weights must be finite (found NaN or inf)")
    return np.ascontiguousarray(arr)


# ----------------------------------------------------------------------------------------------- numba


@njit(**_INLINE)
def _activate(a: float, tanh: bool) -> float:
    if tanh:
        return math.tanh(a)
    return 1.0 / (1.0 + math.exp(-a))


@njit(**_INLINE)
def reset_context(arch: np.ndarray, mem: np.ndarray) -> None:
    """Zero one robot's Elman context (its hidden layer's previous state): at each epoch start."""
    base = M_X + arch[E_NIN]
    for j in range(arch[E_NHID]):
        mem[base + j] = 0.0


@njit(**_INLINE)
def forward_network(
    arch: np.ndarray, params: np.ndarray, obs: np.ndarray, holding: float, mem: np.ndarray, out: np.ndarray
) -> None:
    """One robot's forward pass: ``out[0..3]`` = left wheel, right wheel, pick-up, release in 0..1.

    ``arch`` from :meth:`Architecture.encode`; ``params`` (n_parameters,); ``obs`` the 9-value observation
    (8 IR in 0..1, the barrier); ``holding`` the holding flag; ``mem`` the robot's scratch
    (:func:`new_scratch`: the sources with the ambient constants and the bias, the inputs, the context,
    the hidden units; the context is updated here). A trigger the architecture does not have reads 0
    (never fires).
    """
    if arch[E_PAPER] != 0:
        perceptron_forward(params, obs, out)
        return
    n_in = arch[E_NIN]
    nh = arch[E_NHID]
    n_out = arch[E_NOUT]
    tanh = arch[E_ACT] == 1
    for j in range(SRC_HOLDING):  # the sources: one array (a branchy lookup per input cost ~200 ns a step)
        mem[j] = obs[j]
    mem[SRC_HOLDING] = holding
    for k in range(n_in):
        a = arch[E_HEAD + 2 * k]
        b = arch[E_HEAD + 2 * k + 1]
        mem[M_X + k] = mem[a] if a == b else 0.5 * (mem[a] + mem[b])
    roles = E_HEAD + 2 * n_in
    for r in range(4):
        out[r] = 0.0
    if nh == 0:
        nw = n_in * n_out
        for o in range(n_out):
            s = params[nw + o]
            for k in range(n_in):
                s += params[n_in * o + k] * mem[M_X + k]
            y = _activate(s, tanh)
            out[arch[roles + o]] = 0.5 * (y + 1.0) if tanh else y
        return
    ctx = M_X + n_in
    hid = ctx + nh
    p_ctx = n_in * nh
    p_hb = p_ctx + (nh * nh if arch[E_REC] != 0 else 0)
    for h in range(nh):
        s = params[p_hb + h]
        for k in range(n_in):
            s += params[n_in * h + k] * mem[M_X + k]
        if arch[E_REC] != 0:
            for j in range(nh):
                s += params[p_ctx + nh * h + j] * mem[ctx + j]
        mem[hid + h] = _activate(s, tanh)
    if arch[E_REC] != 0:
        for h in range(nh):
            mem[ctx + h] = mem[hid + h]
    p_ow = p_hb + nh
    p_ob = p_ow + n_out * nh
    for o in range(n_out):
        s = params[p_ob + o]
        for h in range(nh):
            s += params[p_ow + nh * o + h] * mem[hid + h]
        y = _activate(s, tanh)
        out[arch[roles + o]] = 0.5 * (y + 1.0) if tanh else y


# ----------------------------------------------------------------------------------------------- one robot


class NetworkController:
    """A network bound to one genome, for one robot at a time (the robot harness, tests).

    Args:
        architecture: the :class:`Architecture`.
        weights: its ``architecture.n_parameters`` parameters.
        n_left, n_right: the number of motor states of each wheel (the motor table's).
        threshold: trigger threshold of the pick-up and release outputs (strictly between 0 and 1).
        speeds_left, speeds_right: the motor states' speeds (Khepera units), to fill ``Action.left_speed`` /
            ``right_speed``; without them those are NaN.
        ambient: a constant ambient input (one number or 8, normalised 0..1) for runs without a light
            reading (the simulator's way); else pass ``act(obs, ambient=...)`` at every step.

    Call :meth:`reset` at every epoch start (it clears the Elman context).
    """

    def __init__(
        self,
        architecture: Architecture,
        weights: Sequence[float],
        n_left: int,
        n_right: int,
        threshold: float = 0.5,
        *,
        speeds_left: Optional[Sequence[float]] = None,
        speeds_right: Optional[Sequence[float]] = None,
        ambient: Any = None,
    ) -> None:
        if not isinstance(architecture, Architecture):
            raise SimulatorError(
                f"architecture must be a simulator.network.Architecture, got {type(architecture).__name__}"
            )
        self.architecture = architecture
        self.weights = check_parameters(weights, architecture)
        for name, n in (("n_left", n_left), ("n_right", n_right)):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise SimulatorError(f"{name} must be a positive integer (motor states), got {n!r}")
        self.n_left, self.n_right = int(n_left), int(n_right)
        if not (isinstance(threshold, (int, float, np.floating)) and 0.0 < float(threshold) < 1.0):
            raise SimulatorError(f"threshold must lie strictly between 0 and 1, got {threshold!r}")
        self.threshold = float(threshold)
        self.speeds_left = self._speeds("speeds_left", speeds_left, self.n_left)
        self.speeds_right = self._speeds("speeds_right", speeds_right, self.n_right)
        self._arch = architecture.encode()
        self._ambient_fixed = ambient is not None
        self._mem = new_scratch(architecture, 1, AMBIENT_DARK if ambient is None else ambient)[0]
        self._out = np.zeros(4)
        self._obs = np.zeros(9)

    @staticmethod
    def _speeds(name: str, speeds: Optional[Sequence[float]], n: int) -> Optional[np.ndarray]:
        if speeds is None:
            return None
        arr = np.asarray(speeds, dtype=float)
        if arr.shape != (n,):
            raise SimulatorError(f"{name} must be {n} motor-state speeds, got shape {arr.shape}")
        return arr

    @property
    def needs_ambient(self) -> bool:
        """True when the network reads ambient light (the robot must read it each step)."""
        return self.architecture.needs_ambient

    def reset(self) -> None:
        """Start an epoch: clear the Elman context."""
        reset_context(self._arch, self._mem)

    def act(self, observation: Sequence[float], *, holding: Optional[bool] = None, ambient: Any = None) -> Action:
        """One step: the 9-value observation (8 IR in 0..1 and the barrier, see
        :func:`simulator.controller.observation_from_readings`) -> an :class:`~simulator.controller.Action`.

        ``holding`` (default: the barrier, ``observation[8]``) feeds a ``holding`` input; ``ambient`` (8 values
        in 0..1, :func:`ambient_from_readings`) feeds ``ambient*`` inputs and is needed when the network reads
        ambient light and no constant was given. ``Action.outputs`` are the output units (0..1) in the
        architecture's output order.
        """
        obs = np.ascontiguousarray(observation, dtype=float)
        if obs.shape != (9,):
            raise SimulatorError(f"observation must have 9 values (8 IR + barrier), got shape {obs.shape}")
        if ambient is not None:
            self._mem[M_AMBIENT : M_AMBIENT + 8] = check_ambient(ambient)
        elif self.needs_ambient and not self._ambient_fixed:
            raise SimulatorError(
                f"the network reads ambient light ({', '.join(n for n in self.architecture.inputs if 'ambient' in n)})"
                ": pass act(observation, ambient=...) or NetworkController(..., ambient=...)"
            )
        hold = float(obs[8]) if holding is None else (1.0 if holding else 0.0)
        forward_network(self._arch, self.weights, obs, hold, self._mem, self._out)
        li, ri, pick, rel = decode(self._out, self.n_left, self.n_right, self.threshold)
        li, ri = int(li), int(ri)
        outputs = np.array([self._out[OUTPUT_NAMES.index(o)] for o in self.architecture.outputs])
        return Action(
            li,
            ri,
            float(self.speeds_left[li]) if self.speeds_left is not None else math.nan,
            float(self.speeds_right[ri]) if self.speeds_right is not None else math.nan,
            bool(pick),
            bool(rel),
            outputs,
        )
