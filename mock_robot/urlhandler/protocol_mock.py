"""``mock://``: an in-process mock Khepera behind a pyserial port, on a virtual clock.

URL: ``mock://?seed=N&gripper=1|0&ir_samples=DIR&line_rate=1&baud=N&k_convention=kmatlab|kiks&<fault keys>``
plus three mock-only keys: ``lowercase=1`` (also accept lower-case command letters),
``processing_time=SECONDS`` (per command, default 0.0005) and ``blocked_slip=SHARE`` (what the encoders
count of the motion a wall stops, ``MockConfig.blocked_slip``: 0 stall .. 1 spin freely; default 0.1).

``baud=N`` is the robot's baud rate (its start mode). Without it the robot follows the port's baud
rate; with it, a port opened at another rate gets what a real robot gives it: the robot reads the
host's bytes as garbage, and the host reads the robot's as garbage or nothing
(:func:`mock_robot.uart.resample`).

The port behaves like a real one, but on robot time: ``port.clock`` is a
:class:`~mock_robot.clock.VirtualClock`; a read that has to wait advances robot time (and the
robot) until bytes arrive or the timeout passes, then returns what it has (short data, like a real
port). ``timeout=None`` blocks, ``0`` never waits, ``x`` waits up to x robot seconds. With
``line_rate=1`` every byte takes 11 bit times at the port's baud rate in both directions, and
writes block (on the virtual clock) when more than :attr:`Serial.tx_buffer_size` bytes are still on
the wire, honouring ``write_timeout``. ``port.supervisor`` is the supervisor channel
(:class:`mock_robot.supervisor.Supervisor`).

Closing the port does not switch the robot off: reopening it (same URL) finds the same robot, minus
whatever it sent meanwhile. A new URL builds a new robot.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import weakref
from dataclasses import dataclass
from typing import Any, Optional
from urllib.parse import parse_qsl, urlsplit

from serial.serialutil import (
    LF,
    PortNotOpenError,
    SerialBase,
    SerialException,
    SerialTimeoutException,
    to_bytes,
)

from mock_robot import MockRobotError
from mock_robot.clock import VirtualClock
from mock_robot.config import GRIPPER_KEYS, MockConfig, MockPhysicsError, gripper_overrides
from mock_robot.faults import FAULT_KEYS, FaultSpec, FaultSpecError, parse_faults
from mock_robot.protocol import DEFAULT_PROCESSING_TIME, RobotLink
from mock_robot.supervisor import Supervisor
from mock_robot.uart import resample

BITS_PER_BYTE = 11  # 1 start + 8 data + 2 stop (8N2), as KiKS models the link time
K_CONVENTIONS = ("kmatlab", "kiks")
URL_KEYS = (
    "seed",
    "gripper",
    "ir_samples",
    "line_rate",
    "baud",
    "k_convention",
    "lowercase",
    "processing_time",
    "blocked_slip",
)


class MockURLError(MockRobotError, SerialException):
    """A ``mock://`` URL could not be understood; the message names the parameter at fault."""


@dataclass(frozen=True)
class MockOptions:
    """Everything a mock robot is built from (the ``mock://`` parameters, or the server's flags)."""

    seed: int = 0
    gripper: bool = True
    ir_samples: Optional[str] = None
    line_rate: bool = False
    baud: Optional[int] = None  # the robot's rate (its start mode); None: whatever the host uses
    k_convention: str = "kmatlab"
    lowercase: bool = False
    processing_time: float = DEFAULT_PROCESSING_TIME
    faults: FaultSpec = FaultSpec()
    gripper_geometry: tuple[tuple[str, float], ...] = ()  # MockConfig fields (config.GRIPPER_KEYS), e.g. finger_opening
    blocked_slip: Optional[float] = None  # MockConfig.blocked_slip; None: the config's default

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise MockURLError(f"mock robot 'seed' must be an integer >= 0, got {self.seed!r}")
        if self.baud is not None and (
            isinstance(self.baud, bool) or not isinstance(self.baud, int) or not 0 < self.baud < 2**32
        ):
            raise MockURLError(f"mock robot 'baud' must be a baud rate > 0, got {self.baud!r}")
        if self.k_convention not in K_CONVENTIONS:
            raise MockURLError(
                f"mock robot 'k_convention' must be one of {', '.join(K_CONVENTIONS)}, got {self.k_convention!r}"
            )
        if not (
            isinstance(self.processing_time, (int, float))
            and math.isfinite(self.processing_time)
            and self.processing_time >= 0
        ):
            raise MockURLError(f"mock robot 'processing_time' must be robot seconds >= 0, got {self.processing_time!r}")
        if self.ir_samples is not None and not os.path.isdir(self.ir_samples):
            raise MockURLError(f"mock robot 'ir_samples' must be a directory of .sam files, got {self.ir_samples!r}")


def _flag(key: str, value: str) -> bool:
    lowered = value.strip().lower()
    if lowered in ("1", "true", "yes", "on"):
        return True
    if lowered in ("0", "false", "no", "off"):
        return False
    raise MockURLError(f"mock:// parameter {key!r} must be 1 or 0, got {value!r}")


def parse_mock_url(url: str) -> MockOptions:
    """Parse a ``mock://`` URL into :class:`MockOptions` (one-line :class:`MockURLError` on error)."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "mock":
        raise MockURLError(f"expected a mock:// URL, got {url!r}")
    if parts.netloc or parts.path not in ("", "/"):
        raise MockURLError(f"mock:// takes only ?key=value parameters, got {url!r}")
    known = URL_KEYS + FAULT_KEYS + GRIPPER_KEYS
    seen: set[str] = set()
    kwargs: dict[str, Any] = {}
    faults: dict[str, str] = {}
    geometry: dict[str, str] = {}
    for key, value in parse_qsl(parts.query, keep_blank_values=True):
        if key not in known:
            raise MockURLError(f"unknown mock:// parameter {key!r}; known: {', '.join(known)}")
        if key in seen:
            raise MockURLError(f"mock:// parameter {key!r} given twice")
        seen.add(key)
        if key in FAULT_KEYS:
            faults[key] = value
        elif key in GRIPPER_KEYS:
            geometry[key] = value
        elif key == "seed":
            try:
                kwargs["seed"] = int(value)
            except ValueError:
                raise MockURLError(f"mock:// parameter 'seed' must be an integer, got {value!r}") from None
        elif key == "baud":
            try:
                kwargs["baud"] = int(value)
            except ValueError:
                raise MockURLError(f"mock:// parameter 'baud' must be a baud rate, got {value!r}") from None
        elif key in ("gripper", "line_rate", "lowercase"):
            kwargs[key] = _flag(key, value)
        elif key == "blocked_slip":
            try:
                kwargs[key] = float(value)
                MockConfig(blocked_slip=kwargs[key])
            except ValueError:
                raise MockURLError(f"mock:// parameter 'blocked_slip' must be a share 0..1, got {value!r}") from None
        elif key == "processing_time":
            try:
                kwargs[key] = float(value)
            except ValueError:
                raise MockURLError(f"mock:// parameter 'processing_time' must be seconds, got {value!r}") from None
        else:
            kwargs[key] = value
    try:
        kwargs["faults"] = parse_faults(faults)
    except FaultSpecError as exc:
        raise MockURLError(f"mock:// {exc}") from None
    try:
        kwargs["gripper_geometry"] = tuple(sorted(gripper_overrides(geometry).items()))
    except MockPhysicsError as exc:
        raise MockURLError(f"mock:// {exc}") from None
    return MockOptions(**kwargs)


def build_model(options: MockOptions) -> Any:
    """The physics model (``mock_robot.physics.RobotModel``) for these options."""
    from mock_robot.physics import MockConfig, MockPhysicsError, RobotModel

    extra = {} if options.blocked_slip is None else {"blocked_slip": options.blocked_slip}
    config = dataclasses.replace(
        MockConfig(),
        gripper=options.gripper,
        k_convention=options.k_convention,
        **dict(options.gripper_geometry),
        **extra,
    )
    try:
        return RobotModel(config, seed=options.seed, ir_samples=options.ir_samples)
    except MockPhysicsError as exc:
        raise MockURLError(f"mock robot: {exc}") from None


_OPEN_PORTS: "weakref.WeakValueDictionary[int, Serial]" = weakref.WeakValueDictionary()


def open_ports(url: Optional[str] = None) -> list["Serial"]:
    """The open in-process mock ports (with exactly this URL, if given), oldest first."""
    ports = [p for _, p in sorted(_OPEN_PORTS.items()) if p.is_open]
    return [p for p in ports if url is None or p.port == url]


class Serial(SerialBase):
    """The ``mock://`` port. Extra keyword: ``model=`` to drive a given model (tests)."""

    tx_buffer_size = 4096  # host-side output buffer (bytes on the wire beyond this block writes)
    _open_counter = 0

    def __init__(self, *args: Any, model: Any = None, **kwargs: Any) -> None:
        self._lock = threading.RLock()
        self._wakeup = threading.Condition(self._lock)
        self.clock = VirtualClock(advance_hook=self._advance, lock=self._lock)
        self.supervisor: Optional[Supervisor] = None
        self.options: Optional[MockOptions] = None
        self._model_override = model
        self._link: Optional[RobotLink] = None
        self._built_for: Optional[str] = None
        self._rx = bytearray()
        self._cancelled = False
        self._waiters = 0  # readers blocked with timeout=None
        self._disconnect_at = math.inf
        self._line_rate = False
        super().__init__(*args, **kwargs)

    # -- open / close -------------------------------------------------------------------------------

    def open(self) -> None:
        """Power the robot on (first open) or reconnect to it, per the URL in ``port``."""
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        with self._lock:
            self._reconfigure_port()
            if self._link is None or self._built_for != self._port:
                self._build(parse_mock_url(self._port))  # power-on: the banner is on its way
            else:
                now = self.clock.monotonic()
                self._link.run_until(now)
                self._link.pop_output(now)  # sent while nobody listened: lost
            self._rx.clear()
            self.is_open = True
            Serial._open_counter += 1
            _OPEN_PORTS[Serial._open_counter] = self

    def _build(self, options: MockOptions) -> None:
        model = self._model_override if self._model_override is not None else build_model(options)
        self.options = options
        self._line_rate = options.line_rate
        cut = options.faults.disconnect_after
        self._disconnect_at = math.inf if cut is None else cut
        self._link = RobotLink(
            model,
            faults=options.faults,
            seed=options.seed,
            lowercase=options.lowercase,
            processing_time=options.processing_time,
            byte_time=self._byte_time,
            start=self.clock.monotonic(),
        )
        self.supervisor = Supervisor(model, self._lock, self._sync_now)
        self._built_for = self._port
        self._link.power_on()

    def close(self) -> None:
        """Close the port (the robot keeps running on the virtual clock)."""
        with self._lock:
            if self.is_open:
                self.is_open = False
                for key, port in list(_OPEN_PORTS.items()):
                    if port is self:
                        del _OPEN_PORTS[key]
                self._rx.clear()
                self._wakeup.notify_all()

    def _reconfigure_port(self) -> None:
        if not isinstance(self._baudrate, int) or not 0 < self._baudrate < 2**32:
            raise ValueError(f"invalid baudrate: {self._baudrate!r}")

    # -- time -----------------------------------------------------------------------------------------

    def _robot_baud(self) -> int:
        """The robot's baud rate: the URL's ``baud`` (its start mode), else the port's."""
        options = self.options
        return options.baud if options is not None and options.baud is not None else self._baudrate

    def _mismatched(self) -> bool:
        return self._robot_baud() != self._baudrate

    def _byte_time(self) -> float:
        return BITS_PER_BYTE / self._robot_baud() if self._line_rate else 0.0

    def _advance(self, t: float) -> None:
        """Clock hook (lock held): run the robot up to ``t`` and collect what reached the host."""
        link = self._link
        if link is not None:
            link.run_until(t)
            received = link.pop_output(t)
            if received and self.is_open:
                if self._mismatched():  # the host's UART at another rate: garbage, or nothing
                    received = resample(received, self._robot_baud(), self._baudrate, tx_stop_bits=2)
                self._rx += received
        self.clock.set_time(t)
        if self._waiters:
            self._wakeup.notify_all()

    def _sync_now(self) -> float:
        with self._lock:
            now = self.clock.monotonic()
            self._advance(now)
            return now

    def _check(self) -> RobotLink:
        if not self.is_open or self._link is None:
            raise PortNotOpenError()
        if self.clock.monotonic() >= self._disconnect_at:
            raise SerialException(f"mock robot disconnected (disconnect_after={self._disconnect_at} s)")
        return self._link

    def _wait(self, link: RobotLink, deadline: float) -> bool:
        """Let robot time pass until the next event or ``deadline``; False once the deadline is reached."""
        now = self.clock.monotonic()
        t_next = link.next_event_time()
        cut = self._disconnect_at
        if cut <= t_next and cut <= deadline and cut != math.inf:
            self._advance(max(now, cut))
            self._check()
        if t_next <= deadline and t_next != math.inf:
            if t_next > now:
                self._advance(t_next)  # the lock is held: the clock hook, called directly
            else:
                self._advance(now)
                if link.next_event_time() <= now:  # rounding: make sure time moves on
                    self.clock.advance_to(now + 1e-9)
            return True
        if math.isinf(deadline):
            # Nothing will ever come on its own: block (really) until another thread acts.
            self._cancelled = False
            self._waiters += 1
            try:
                self._wakeup.wait()
            finally:
                self._waiters -= 1
            if not self.is_open:
                raise PortNotOpenError()
            if self._cancelled:
                self._cancelled = False
                return False
            return True
        if deadline > now:
            self._advance(deadline)
        return False

    # -- reading --------------------------------------------------------------------------------------

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        with self._lock:
            self._check()
            return len(self._rx)

    def _read(self, size: Optional[int], expected: Optional[bytes]) -> bytes:
        """Read up to ``expected`` and/or ``size`` bytes (size None = no limit), within the timeout."""
        with self._lock:
            link = self._check()  # the robot is always run up to the clock's time
            rx = self._rx
            deadline = None
            gap = self._inter_byte_timeout
            have, t_last = -1, 0.0
            while True:
                if expected is not None:
                    i = rx.find(expected)
                    if i >= 0:
                        n = i + len(expected)
                        if size is not None and size < n:
                            n = size
                        break
                if size is not None and size <= len(rx):
                    n = size
                    break
                if deadline is None:
                    deadline = math.inf if self._timeout is None else self.clock.monotonic() + self._timeout
                limit = deadline
                if gap is not None and rx:
                    if len(rx) != have:
                        have, t_last = len(rx), self.clock.monotonic()
                    limit = min(deadline, t_last + gap)
                if not self._wait(link, limit):
                    n = len(rx) if size is None else min(size, len(rx))
                    break
            data = bytes(rx[:n])
            del rx[:n]
            return data

    def read(self, size: int = 1) -> bytes:
        """Read ``size`` bytes, waiting (on robot time) as the timeout allows."""
        return self._read(max(0, size), None)

    def read_until(self, expected: bytes = LF, size: Optional[int] = None) -> bytes:
        """Read up to and including ``expected`` (or ``size`` bytes, or until the timeout)."""
        return self._read(None if size is None or size < 0 else size, bytes(expected))

    def readline(self, size: Optional[int] = -1) -> bytes:  # type: ignore[override]
        """Read one line (up to LF), like ``io.IOBase.readline`` but on robot time."""
        return self._read(None if size is None or size < 0 else size, LF)

    # -- writing --------------------------------------------------------------------------------------

    def write(self, data: Any) -> int:
        """Send bytes to the robot; returns how many were accepted."""
        data = to_bytes(data)
        with self._lock:
            link = self._check()
            now = self.clock.monotonic()
            if self._mismatched():  # the robot's UART reads the host's bytes at its own rate: garbage
                stop = 2 if self._stopbits == 2 else 1
                link.host_write(resample(data, self._baudrate, self._robot_baud(), tx_stop_bits=stop), now)
                self._advance(now)
                return len(data)
            if not self._line_rate:
                link.host_write(data, now)
                self._advance(now)
                return len(data)
            pb = self._byte_time()
            room = self.tx_buffer_size - link.pending_input(now)
            if len(data) <= room:
                link.host_write(data, now)
                self._advance(now)
                return len(data)
            # the host buffer is full: the write blocks while the wire drains
            wait = (len(data) - max(room, 0)) * pb
            wt = self._write_timeout
            if wt is not None and wait > wt:
                fits = max(0, min(len(data), max(room, 0) + int(wt / pb)))
                link.host_write(data[:fits], now)
                if wt == 0:
                    self._advance(now)
                    return fits
                self.clock.advance_to(now + wt)
                raise SerialTimeoutException("Write timeout")
            link.host_write(data, now)
            self.clock.advance_to(now + wait)
            return len(data)

    def flush(self) -> None:
        """Wait (on robot time) until every written byte has reached the robot."""
        with self._lock:
            link = self._check()
            self.clock.advance_to(link.input_drain_time())

    @property
    def out_waiting(self) -> int:
        """Written bytes still on their way to the robot."""
        with self._lock:
            link = self._check()
            return link.pending_input(self.clock.monotonic())

    def reset_input_buffer(self) -> None:
        """Discard every byte received so far."""
        with self._lock:
            self._check()
            self._rx.clear()

    def reset_output_buffer(self) -> None:
        """Discard written bytes that have not reached the robot yet."""
        with self._lock:
            link = self._check()
            link.discard_input_in_flight(self.clock.monotonic())

    def send_break(self, duration: float = 0.25) -> None:
        """A break of ``duration`` robot seconds (the mock ignores breaks)."""
        self._check()
        self.clock.sleep(duration)

    def cancel_read(self) -> None:
        """Make a reader blocked with ``timeout=None`` return what it has."""
        with self._lock:
            self._cancelled = True
            self._wakeup.notify_all()

    # -- modem lines: present but inert, as on a 3-wire robot cable -----------------------------------

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        self._check()
        return True

    @property
    def dsr(self) -> bool:
        self._check()
        return True

    @property
    def ri(self) -> bool:
        self._check()
        return False

    @property
    def cd(self) -> bool:
        self._check()
        return True
