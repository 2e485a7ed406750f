"""Link statistics: what the transaction layer saw, per command."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, fields

__all__ = ["LinkStats"]


@dataclass
class LinkStats:
    """Counters kept by :class:`~khepera_hw.link.Link`, each a Counter keyed by command.

    Keys are the command letter (``"N"``, ``"D"``) or, for turret commands, ``"T,<id>,<X>"``
    (``"T,1,G"``). Lines are charged to the command whose reply was being awaited (stale lines:
    to the command about to be sent).

    Attributes:
        transactions: commands issued (each counted once, however many attempts it took).
        retries: resends.
        timeouts: attempts that ended with no complete line (nothing, or a partial line).
        partial_replies: of those timeouts, attempts that had received an incomplete line.
        garbage_lines: lines outside the reply grammar (noise, banner text, cut-off lines).
        mismatched_lines: well-formed replies to a different command.
        invalid_replies: the right reply with a wrong field count or an out-of-range value.
        error_replies: ``z,...`` and ``Command not found`` replies.
        blank_lines: empty lines.
        resyncs: replies recovered from behind junk on the same line.
        stale_lines: lines already waiting before a command was sent (drained, not used).
        drained_lines: lines read while draining before a resend.
        failures: commands that gave up and raised.
        banner_lines: lines read while draining the start-up banner (key ``"banner"``).
    """

    transactions: Counter[str] = field(default_factory=Counter)
    retries: Counter[str] = field(default_factory=Counter)
    timeouts: Counter[str] = field(default_factory=Counter)
    partial_replies: Counter[str] = field(default_factory=Counter)
    garbage_lines: Counter[str] = field(default_factory=Counter)
    mismatched_lines: Counter[str] = field(default_factory=Counter)
    invalid_replies: Counter[str] = field(default_factory=Counter)
    error_replies: Counter[str] = field(default_factory=Counter)
    blank_lines: Counter[str] = field(default_factory=Counter)
    resyncs: Counter[str] = field(default_factory=Counter)
    stale_lines: Counter[str] = field(default_factory=Counter)
    drained_lines: Counter[str] = field(default_factory=Counter)
    failures: Counter[str] = field(default_factory=Counter)
    banner_lines: Counter[str] = field(default_factory=Counter)

    def total(self, name: str) -> int:
        """Sum of one counter over all commands, e.g. ``stats.total("retries")``."""
        counter = getattr(self, name, None)
        if not isinstance(counter, Counter):
            raise AttributeError(f"LinkStats has no counter {name!r}")
        return sum(counter.values())

    @property
    def total_retries(self) -> int:
        """All resends."""
        return sum(self.retries.values())

    @property
    def total_timeouts(self) -> int:
        """All attempts that timed out."""
        return sum(self.timeouts.values())

    @property
    def total_garbage(self) -> int:
        """All garbage lines."""
        return sum(self.garbage_lines.values())

    def reset(self) -> None:
        """Zero every counter."""
        for f in fields(self):
            getattr(self, f.name).clear()

    def as_dict(self) -> dict[str, dict[str, int]]:
        """Plain nested dict of the non-empty counters (for logs and JSON)."""
        return {f.name: dict(getattr(self, f.name)) for f in fields(self) if getattr(self, f.name)}
