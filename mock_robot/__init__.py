"""The mock Khepera robot: protocol, virtual clock, faults and transports (``mock://`` and a pty).

Importing this package registers ``mock_robot.urlhandler`` in pyserial's
``serial.protocol_handler_packages``, so ``serial.serial_for_url("mock://?seed=3")`` opens an
in-process mock robot. The package imports nothing from ``khepera_hw`` (see docs/architecture.md).
"""

from __future__ import annotations

__all__ = ["MockRobotError", "register_url_handler"]

URL_HANDLER_PACKAGE = "mock_robot.urlhandler"


class MockRobotError(Exception):
    """Base class of the mock robot's own errors (bad URL, bad fault spec, supervisor failures)."""


def register_url_handler() -> None:
    """Add ``mock_robot.urlhandler`` to pyserial's URL handler packages (idempotent)."""
    import serial

    if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)


register_url_handler()
