"""Opening ports (only through :func:`serial.serial_for_url`) and mapping pyserial/OS errors."""

from __future__ import annotations

import errno
import os
from typing import Any

import serial

from .errors import (
    ConnectionLostError,
    KheperaTimeoutError,
    PortBusyError,
    PortError,
    PortNotFoundError,
    PortPermissionError,
)
from .settings import SerialSettings

__all__ = ["MOCK_HANDLER_PACKAGE", "register_mock_handler", "open_port", "map_open_error", "map_io_error"]

#: The package pyserial imports ``protocol_mock`` from for ``mock://`` URLs. Only named here:
#: the driver never imports it (docs/architecture.md).
MOCK_HANDLER_PACKAGE = "mock_robot.urlhandler"

_NOT_FOUND_ERRNOS = {errno.ENOENT, errno.ENODEV, errno.ENXIO}
_BUSY_ERRNOS = {errno.EBUSY}
_PERMISSION_ERRNOS = {errno.EACCES, errno.EPERM}
_NOT_FOUND_TEXTS = ("no such file or directory", "filenotfounderror", "cannot find the file", "no such device")
_BUSY_TEXTS = ("device or resource busy", "resource busy", "could not exclusively lock")
_PERMISSION_TEXTS = ("permission denied", "access is denied", "permissionerror", "operation not permitted")


def register_mock_handler() -> None:
    """Append :data:`MOCK_HANDLER_PACKAGE` to ``serial.protocol_handler_packages`` if absent."""
    if MOCK_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(MOCK_HANDLER_PACKAGE)


def _errno_of(exc: BaseException) -> int | None:
    code = getattr(exc, "errno", None)
    if isinstance(code, int):
        return code
    cause = exc.__cause__ or exc.__context__
    code = getattr(cause, "errno", None)
    return code if isinstance(code, int) else None


def map_open_error(exc: BaseException, url: str) -> PortError:
    """Translate an exception raised while opening ``url`` into the driver's PortError tree.

    Errno first (ENOENT/ENODEV/ENXIO, EBUSY, EACCES/EPERM, EAGAIN from a held exclusive lock),
    then pyserial's and the OS's message texts (Windows reports no errno).
    """
    code = _errno_of(exc)
    text = str(exc)
    low = text.lower()
    reason = os.strerror(code) if code is not None else text
    if isinstance(exc, ValueError):
        return PortError(f"cannot open {url}: {text}", port=url)
    if code in _NOT_FOUND_ERRNOS or (code is None and any(t in low for t in _NOT_FOUND_TEXTS)):
        return PortNotFoundError(f"port {url} not found ({reason})", port=url)
    if (
        code in _BUSY_ERRNOS
        or (code in (errno.EAGAIN, errno.EWOULDBLOCK) and "lock" in low)
        or (code is None and any(t in low for t in _BUSY_TEXTS))
    ):
        return PortBusyError(f"port {url} is busy, another program holds it ({reason})", port=url)
    if code in _PERMISSION_ERRNOS or (code is None and any(t in low for t in _PERMISSION_TEXTS)):
        hint = "; on Windows this usually means another program holds the port" if "access is denied" in low else ""
        return PortPermissionError(f"no permission to open port {url} ({reason}{hint})", port=url)
    return PortError(f"cannot open {url}: {text}", port=url)


def map_io_error(exc: BaseException, url: str, command: str | None) -> Exception:
    """Translate an error raised by a read/write mid-session (port gone, write stuck)."""
    if isinstance(exc, serial.SerialTimeoutException):
        return KheperaTimeoutError(f"write to {url} timed out (line blocked)", port=url, command=command)
    return ConnectionLostError(f"connection to {url} lost: {exc}", port=url, command=command)


def open_port(url: str, settings: SerialSettings | None = None, *, poll_interval: float = 0.01) -> Any:
    """Open ``url`` with ``serial.serial_for_url`` and the given line settings.

    Works for device paths (``/dev/ttyUSB0``, a pty), and every URL pyserial knows
    (``socket://``, ``spy://``, ``rfc2217://``) plus ``mock://`` (registered lazily by name).
    The port's read timeout is set to ``poll_interval``.

    Raises:
        PortNotFoundError, PortBusyError, PortPermissionError, PortError: naming ``url``.
    """
    if not isinstance(url, str) or not url:
        raise PortError(f"port must be a non-empty string, got {url!r}")
    s = settings if settings is not None else SerialSettings()
    register_mock_handler()
    kwargs: dict[str, Any] = dict(
        baudrate=s.baudrate,
        bytesize=s.bytesize,
        parity=s.parity,
        stopbits=s.stopbits,
        xonxoff=s.xonxoff,
        rtscts=s.rtscts,
        dsrdtr=s.dsrdtr,
        timeout=poll_interval,
        write_timeout=s.write_timeout,
    )
    exclusive = s.exclusive if s.exclusive is not None else ("://" not in url or None)
    if exclusive is not None:
        kwargs["exclusive"] = exclusive
    try:
        return serial.serial_for_url(url, **kwargs)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise map_open_error(exc, url) from exc
