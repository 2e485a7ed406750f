"""Errors of the simulator package.

::

    SimulatorError (ValueError)   base of everything the simulator raises on purpose
     +-- WorldError               a world file or World object is malformed or inconsistent

``str()`` of each is one line naming the thing at fault (the file and key, the argument, the table), so
the command line prints it as it is.
"""

from __future__ import annotations

__all__ = ["SimulatorError", "WorldError"]


class SimulatorError(ValueError):
    """Bad input to the simulator: an argument, an array shape, a table set that cannot be used."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class WorldError(SimulatorError):
    """A world file (or a :class:`~simulator.world.World`) is malformed, of an unknown version, or inconsistent."""
