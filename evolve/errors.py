"""Errors of the evolution package.

::

    EvolveError (ValueError)      base of everything the evolution package raises on purpose
     +-- GenomeError              a genome.json file (or Genome object) is malformed, of another version or shape
     +-- CheckpointError          a checkpoint or a run folder is corrupt or does not match the run
     +-- ConfigError              a GA or fitness setting is out of range

``str()`` of each is ONE line naming the thing at fault (the file, the key, the option), so the command
line prints it as it is.
"""

from __future__ import annotations

__all__ = ["EvolveError", "GenomeError", "CheckpointError", "ConfigError"]


class EvolveError(ValueError):
    """Bad input to the evolution package: a setting, a file, a run folder."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class GenomeError(EvolveError):
    """A genome file or :class:`~evolve.genome.Genome` is malformed, of another version or shape."""


class CheckpointError(EvolveError):
    """A checkpoint, a statistics file or a run manifest is corrupt or does not belong to the run."""


class ConfigError(EvolveError):
    """A :class:`~evolve.config.GAConfig` or :class:`~evolve.config.FitnessWeights` value is out of range."""
