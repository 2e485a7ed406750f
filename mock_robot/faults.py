"""Fault injection for the mock robot: the mini-language of docs/architecture.md and a seeded injector.

The same keys work as ``mock://`` query parameters and as ``khepera mock serve --faults k=v,k=v``:

============== ============== ====================================================================
key            value          effect
============== ============== ====================================================================
corrupt        probability    each byte robot->host is replaced by a different random byte
corrupt_in     probability    each byte host->robot likewise
drop           probability    each byte robot->host is dropped
delay          P:SECONDS      each reply is delayed by SECONDS with probability P (the robot is
                              busy meanwhile, so later replies queue behind it: order is kept)
disconnect_... robot seconds  ``disconnect_after``: from then on the port raises SerialException
silence_after  robot seconds  from then on the robot ignores its input and sends nothing
reset_after    robot seconds  the robot resets once at that time (state reset, banner sent)
fault_seed     int            seed of the fault generator (default: derived from the robot seed)
============== ============== ====================================================================

Each random fault kind draws from its own stream (spawned from one ``SeedSequence``), so turning on
``drop`` does not change which bytes ``corrupt`` hits. Same seed, same traffic -> same faults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Mapping, Optional, Union

import numpy as np

from mock_robot import MockRobotError

FAULT_KEYS: tuple[str, ...] = (
    "corrupt",
    "corrupt_in",
    "drop",
    "delay",
    "disconnect_after",
    "silence_after",
    "reset_after",
    "fault_seed",
)

# Mixed into the robot seed when no fault_seed is given ("faul"), so faults and noise differ.
_FAULT_SEED_SALT = 0x6661756C


class FaultSpecError(MockRobotError, ValueError):
    """A fault specification could not be parsed; the message names the key and value at fault."""


@dataclass(frozen=True)
class FaultSpec:
    """Parsed fault settings; the default injects nothing."""

    corrupt: float = 0.0
    corrupt_in: float = 0.0
    drop: float = 0.0
    delay: Optional[tuple[float, float]] = None  # (probability, robot seconds)
    disconnect_after: Optional[float] = None
    silence_after: Optional[float] = None
    reset_after: Optional[float] = None
    fault_seed: Optional[int] = None

    @property
    def active(self) -> bool:
        """True if any fault is configured."""
        return self != FaultSpec(fault_seed=self.fault_seed)


FaultsLike = Union[None, str, Mapping[str, object], FaultSpec]


def _probability(key: str, raw: object) -> float:
    try:
        value = float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise FaultSpecError(f"fault {key!r} must be a probability in [0, 1], got {raw!r}")
    return value


def _seconds(key: str, raw: object) -> float:
    try:
        value = float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise FaultSpecError(f"fault {key!r} must be robot seconds >= 0, got {raw!r}")
    return value


def _delay(raw: object) -> tuple[float, float]:
    if isinstance(raw, (tuple, list)) and len(raw) == 2:
        p_raw, s_raw = raw
    else:
        text = str(raw)
        if text.count(":") != 1:
            raise FaultSpecError(f"fault 'delay' must be P:SECONDS (e.g. 0.1:0.5), got {raw!r}")
        p_raw, s_raw = text.split(":")
    return _probability("delay", p_raw), _seconds("delay", s_raw)


def _seed(raw: object) -> int:
    try:
        if isinstance(raw, float) or isinstance(raw, bool):
            raise ValueError
        value = int(str(raw).strip())
    except (TypeError, ValueError):
        raise FaultSpecError(f"fault 'fault_seed' must be a non-negative integer, got {raw!r}") from None
    if value < 0:
        raise FaultSpecError(f"fault 'fault_seed' must be a non-negative integer, got {raw!r}")
    return value


_PARSERS = {
    "corrupt": lambda v: _probability("corrupt", v),
    "corrupt_in": lambda v: _probability("corrupt_in", v),
    "drop": lambda v: _probability("drop", v),
    "delay": _delay,
    "disconnect_after": lambda v: _seconds("disconnect_after", v),
    "silence_after": lambda v: _seconds("silence_after", v),
    "reset_after": lambda v: _seconds("reset_after", v),
    "fault_seed": _seed,
}


def _items(text: str) -> list[tuple[str, str]]:
    items = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "=" not in part:
            raise FaultSpecError(f"fault item {part!r} has no '=' (expected key=value, e.g. corrupt=0.01)")
        key, value = part.split("=", 1)
        items.append((key.strip(), value.strip()))
    return items


def parse_faults(spec: FaultsLike) -> FaultSpec:
    """Parse ``"corrupt=0.01,delay=0.1:0.5"``, a mapping of keys to values, None or a FaultSpec.

    Raises :class:`FaultSpecError` with a one-line message naming the offending key or value.
    """
    if spec is None:
        return FaultSpec()
    if isinstance(spec, FaultSpec):
        return spec
    if isinstance(spec, str):
        items = _items(spec)
    elif isinstance(spec, Mapping):
        items = [(str(k), v) for k, v in spec.items()]
    else:
        raise FaultSpecError(f"faults must be a 'key=value,...' string or a mapping, got {type(spec).__name__}")
    values: dict[str, object] = {}
    for key, raw in items:
        if key not in _PARSERS:
            raise FaultSpecError(f"unknown fault key {key!r}; known: {', '.join(FAULT_KEYS)}")
        if key in values:
            raise FaultSpecError(f"fault key {key!r} given twice")
        values[key] = _PARSERS[key](raw)
    return FaultSpec(**values)  # type: ignore[arg-type]


def format_faults(spec: FaultSpec) -> str:
    """The inverse of :func:`parse_faults` for a string spec (only the keys that are set)."""
    parts = []
    default = FaultSpec()
    for f in fields(FaultSpec):
        value = getattr(spec, f.name)
        if value == getattr(default, f.name):
            continue
        if f.name == "delay":
            parts.append(f"delay={value[0]!r}:{value[1]!r}")
        else:
            parts.append(f"{f.name}={value!r}")
    return ",".join(parts)


class FaultInjector:
    """Applies a :class:`FaultSpec` to traffic, with its own seeded random streams."""

    def __init__(self, spec: FaultsLike = None, seed: int = 0) -> None:
        self.spec = parse_faults(spec)
        if self.spec.fault_seed is not None:
            root = np.random.SeedSequence(self.spec.fault_seed)
        else:
            root = np.random.SeedSequence([_FAULT_SEED_SALT, int(seed)])
        streams = root.spawn(4)
        self._rng_corrupt, self._rng_corrupt_in, self._rng_drop, self._rng_delay = (
            np.random.default_rng(s) for s in streams
        )
        self._reset_done = False

    @staticmethod
    def _replace(data: bytes, p: float, rng: np.random.Generator) -> bytes:
        if p <= 0.0 or not data:
            return data
        hits = rng.random(len(data)) < p
        if not hits.any():
            return data
        arr = np.frombuffer(data, dtype=np.uint8).copy()
        shift = rng.integers(1, 256, size=int(hits.sum()))  # never 0: the byte really changes
        arr[hits] = ((arr[hits].astype(np.int16) + shift) % 256).astype(np.uint8)
        return arr.tobytes()

    def outgoing(self, data: bytes) -> bytes:
        """Robot->host bytes after ``corrupt`` then ``drop``."""
        data = self._replace(data, self.spec.corrupt, self._rng_corrupt)
        p = self.spec.drop
        if p <= 0.0 or not data:
            return data
        keep = self._rng_drop.random(len(data)) >= p
        if keep.all():
            return data
        return np.frombuffer(data, dtype=np.uint8)[keep].tobytes()

    def incoming(self, data: bytes) -> bytes:
        """Host->robot bytes after ``corrupt_in``."""
        return self._replace(data, self.spec.corrupt_in, self._rng_corrupt_in)

    def reply_delay(self) -> float:
        """Extra robot seconds before the next reply (0 unless the ``delay`` fault fires)."""
        if self.spec.delay is None:
            return 0.0
        p, seconds = self.spec.delay
        if p <= 0.0:
            return 0.0
        return seconds if self._rng_delay.random() < p else 0.0

    @property
    def pending_reset(self) -> Optional[float]:
        """The time of the one ``reset_after`` reset, if it has not happened yet."""
        if self._reset_done or self.spec.reset_after is None:
            return None
        return self.spec.reset_after

    def mark_reset_done(self) -> None:
        """Record that the ``reset_after`` reset has happened (it happens once)."""
        self._reset_done = True
