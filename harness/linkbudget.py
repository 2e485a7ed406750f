"""What one control cycle costs on the serial line, before the run: the link budget.

The download loop sends, every 100 ms step, ``N`` (8 IR readings), ``T,1,G`` (the barrier) and ``D,l,r``
(the speeds; skipped when they did not change) - and ``O`` (8 ambient readings) after ``N`` for a network
with ambient inputs, no ``T,1,G`` in a world without the gripper (:func:`cycle_exchanges`) - and waits for
each reply before the next command. Each
character costs ``1 start + 8 data + stop bits`` bit times at the baud rate (11 at 8N2, as KiKS models the
link), and the robot takes some time to process each command. So the line alone needs::

    characters per cycle x bits per character / baud

With the typical lengths below (:data:`CYCLE`) that is 74 characters: ``N`` + its reply (2 + 43),
``T,1,G`` + its reply (6 + 11), ``D,-10,10`` + its reply (9 + 3). At 8N2, 74 x 11 = 814 bit times: 84.8 ms
at 9600 baud, 42.4 ms at 19200, 21.2 ms at 38400 (the protocol reference §9 gives "about 85 ms at 9600
baud, 21 ms at 38400"). The ``N`` reply is taken with 4-digit readings (``n,1023,...``), the longest it gets
(near a wall): a budget, not an average.

**The robot's processing time per command is UNVERIFIED**: no source measures it. The default
(:data:`DEFAULT_PROCESSING_S`, 0.5 ms per command) is the mock robot's; Player's driver waits 10 ms
before it reads a reply, which is an upper bound worth trying (``processing_s=0.010``). A USB serial
adapter adds its own latency to every reply it delivers (an FTDI adapter holds received bytes up to its
latency timer, 16 ms by default): ``adapter_latency_s``.

A cycle leaves a safe margin when it needs at most ``max_share`` (default half) of the step: the rest is
for the host (the network, scheduling jitter) and whatever the model leaves out.

**The encoder read.** The wall-contact judge reads the wheels' position counters after ``D``: ``H`` and its
reply, :data:`ENCODER_READ`, 18 characters with 5-digit counters (the harness zeroes them before each epoch;
50 s at 10 speed units is 50,000 pulses): 20.6 ms at 9600 baud, 10.3 at 19200, 5.2 at 38400. The harness
reads it every ``encoder_every`` cycles and puts a due read off to the next cycle when the cycle's work would
then end past ``encoder_deadline`` (0.9) of the step. With it a cycle needs 28.4 ms at 38400 (fits, safe),
54.7 at 19200 (fits; above half the step: every 2nd cycle gives 49 % on average) and 107.4 at 9600: more than
the step, so at 9600 the encoders are read only in cycles with room (no ``D``, and ``N`` replies shorter than
their 4-digit budget: near a wall most sensors read less than 1000), and fewer readings reach the judge.
:attr:`LinkBudget.message` says which.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

from harness.errors import HarnessError
from khepera_common.checks import bind
from khepera_hw.errors import KheperaValueError
from khepera_hw.settings import SerialSettings

__all__ = [
    "Exchange",
    "CYCLE",
    "ENCODER_READ",
    "AMBIENT_READ",
    "cycle_exchanges",
    "DEFAULT_PROCESSING_S",
    "DEFAULT_MAX_SHARE",
    "DEFAULT_ENCODER_DEADLINE",
    "LinkBudget",
    "cycle_budget",
]

_check = bind(HarnessError)


@dataclass(frozen=True)
class Exchange:
    """One command of the cycle and its reply, as sent on the line (terminators included)."""

    command: str  # e.g. "N\n"
    reply: str  # e.g. "n,1023,...\r\n"

    @property
    def name(self) -> str:
        return (
            self.command.strip().split(",", 1)[0]
            if not self.command.startswith("T,")
            else ",".join(self.command.strip().split(",")[:3])
        )

    @property
    def chars(self) -> int:
        return len(self.command) + len(self.reply)


#: The download loop's cycle, typical lengths: N with 4-digit readings (the longest reply), the barrier with 3
#: digits, D with two 2-digit speeds, one negative.
CYCLE: tuple[Exchange, ...] = (
    Exchange("N\n", "n," + ",".join(["1023"] * 8) + "\r\n"),
    Exchange("T,1,G\n", "t,1,g,230\r\n"),
    Exchange("D,-10,10\n", "d\r\n"),
)

#: The wall-contact judge's read of the position counters, after D: 5-digit counters, one negative.
ENCODER_READ = Exchange("H\n", "h,-12345,12345\r\n")

#: A network with ``ambient*`` inputs reads the 8 ambient-light values after N: ``O``, 4-digit readings (the
#: longest reply; about 500 in the dark).
AMBIENT_READ = Exchange("O\n", "o," + ",".join(["1023"] * 8) + "\r\n")


def cycle_exchanges(*, ambient: bool = False, barrier: bool = True) -> tuple[Exchange, ...]:
    """The cycle the download loop sends for a genome and a world: :data:`CYCLE`, with :data:`AMBIENT_READ` after
    ``N`` when the network reads ambient light (``Architecture.needs_ambient``), and without ``T,1,G`` when the
    world does not use the gripper (``gripper.present`` false)."""
    n, g, d = CYCLE
    return (n,) + ((AMBIENT_READ,) if ambient else ()) + ((g,) if barrier else ()) + (d,)


#: Robot seconds per command (UNVERIFIED: the mock robot's figure; Player waits 10 ms).
DEFAULT_PROCESSING_S = 0.0005
#: The share of the step a cycle may take and still leave a safe margin.
DEFAULT_MAX_SHARE = 0.5
#: A due encoder read is put off when the cycle would end past this share of the step (harness.cycle).
DEFAULT_ENCODER_DEADLINE = 0.9


@dataclass(frozen=True)
class LinkBudget:
    """The time one control cycle needs on the link (all times in seconds)."""

    baud: int
    stopbits: float
    chars: int
    line_s: float  # characters on the wire
    processing_s: float  # the robot's processing, all commands (UNVERIFIED)
    adapter_s: float  # a USB serial adapter's latency, all replies
    period_s: float
    max_share: float
    commands: tuple[str, ...] = field(default=())
    encoder_chars: int = 0  # the encoder read (H and its reply); 0: not read
    encoder_s: float = 0.0  # its line time, processing and adapter latency
    encoder_every: int = 0  # read every this many cycles (0: never)
    encoder_deadline: float = DEFAULT_ENCODER_DEADLINE
    speeds_s: float = 0.0  # the D exchange's part of total_s (a cycle whose speeds did not change skips it)

    @property
    def total_s(self) -> float:
        """What one cycle needs before the host can compute: line + processing + adapter latency."""
        return self.line_s + self.processing_s + self.adapter_s

    @property
    def share(self) -> float:
        """``total_s`` as a share of the step."""
        return self.total_s / self.period_s

    @property
    def safe(self) -> bool:
        """True when the cycle needs at most ``max_share`` of the step."""
        return self.share <= self.max_share

    @property
    def with_encoders_s(self) -> float:
        """A cycle that also reads the encoders (the longest)."""
        return self.total_s + self.encoder_s

    @property
    def encoders_fit(self) -> bool:
        """The encoder read fits after D, before ``encoder_deadline`` of the step."""
        return self.with_encoders_s <= self.encoder_deadline * self.period_s

    @property
    def encoders_fit_without_speeds(self) -> bool:
        """It fits in a cycle that sends no D."""
        return self.with_encoders_s - self.speeds_s <= self.encoder_deadline * self.period_s

    @property
    def mean_share(self) -> float:
        """The cycle's mean share of the step with an encoder read every ``encoder_every`` cycles."""
        extra = self.encoder_s / self.encoder_every if self.encoder_every else 0.0
        return (self.total_s + extra) / self.period_s

    @property
    def encoders_message(self) -> str:
        """One clause: what the encoder read costs and when the harness can make it ('' when not read)."""
        if not self.encoder_every:
            return ""
        every = "every cycle" if self.encoder_every == 1 else f"every {self.encoder_every} cycles"
        head = (
            f"the wall-contact judge's encoder read (H, {self.encoder_chars} characters, {every}) adds "
            f"{self.encoder_s * 1000:.1f} ms: a cycle that reads it needs {self.with_encoders_s * 1000:.1f} ms"
        )
        deadline = f"{self.encoder_deadline * 100:.0f} % of the step"
        if self.encoders_fit:
            tail = f"{self.mean_share * 100:.0f} % of the step on average"
            if self.mean_share > self.max_share:
                k = self.encoder_every
                while (self.total_s + self.encoder_s / k) / self.period_s > self.max_share and k < 10:
                    k += 1
                mean = (self.total_s + self.encoder_s / k) / self.period_s
                if mean <= self.max_share:
                    tail += (
                        f", above {self.max_share * 100:.0f} %; every {k} cycles (encoder_every={k}): "
                        f"{mean * 100:.0f} %"
                    )
            return f"{head}, {tail}"
        if self.encoders_fit_without_speeds:
            return (
                f"{head}, past {deadline}: read only in cycles that send no D (fewer readings for the judge; "
                "38400 baud reads every cycle)"
            )
        return (
            f"{head}, past {deadline} even without D: read only when the N reply is shorter than its budget "
            "(fewer readings for the judge; 38400 baud reads every cycle)"
        )

    @property
    def message(self) -> str:
        """One line for the start of a run: the figure, and a warning with what to do when it is not safe."""
        stop = f"{self.stopbits:g}"
        parts = [f"{self.line_s * 1000:.1f} ms on the line"]
        if self.processing_s:
            parts.append(f"{self.processing_s * 1000:.1f} ms robot processing, UNVERIFIED")
        if self.adapter_s:
            parts.append(f"up to {self.adapter_s * 1000:.0f} ms USB adapter latency")
        head = (
            f"link at {self.baud} baud 8N{stop}: one control cycle ({', '.join(self.commands)} and their "
            f"replies, {self.chars} characters) needs {self.total_s * 1000:.1f} ms of the "
            f"{self.period_s * 1000:.0f} ms step ({'; '.join(parts)})"
        )
        enc = f"; {self.encoders_message}" if self.encoder_every else ""
        if self.safe:
            return f"{head}: margin ok{enc}"
        advice = []
        if self.baud < 38400:
            advice.append(
                "use 38400 baud if the robot's start mode allows it (khepera info --baud auto; README, Connect)"
            )
        if self.adapter_s:
            advice.append("set the USB adapter's latency timer to 1 ms (khepera doctor)")
        if not advice:
            advice.append("expect overruns")
        return (
            f"{head}: more than {self.max_share * 100:.0f} % of the step, too little margin, cycles may overrun; "
            f"{'; '.join(advice)}{enc}"
        )


def cycle_budget(
    baud: int,
    stopbits: float = 2,
    *,
    exchanges: Sequence[Exchange] = CYCLE,
    processing_s: float = DEFAULT_PROCESSING_S,
    adapter_latency_s: float = 0.0,
    period_s: float = 0.1,
    max_share: float = DEFAULT_MAX_SHARE,
    settings: Optional[SerialSettings] = None,
    encoder_every: int = 1,
    encoder_deadline: float = DEFAULT_ENCODER_DEADLINE,
) -> LinkBudget:
    """The link budget of one control cycle at ``baud`` (see the module docstring).

    Args:
        baud, stopbits: the line (8 data bits, no parity); or ``settings`` for the whole line.
        exchanges: the commands a cycle sends and their replies (default :data:`CYCLE`: N, T,1,G, D).
        processing_s: the robot's processing time per command (UNVERIFIED; default the mock's 0.5 ms).
        adapter_latency_s: a USB serial adapter's latency per reply (an FTDI adapter's latency timer:
            up to 16 ms by default, 1 ms when set so); 0 for a plain serial port.
        period_s: the control step.
        max_share: the share of the step a cycle may take with a safe margin.
        encoder_every, encoder_deadline: the wall-contact judge's encoder read (:data:`ENCODER_READ`), as the
            download's ``DownloadConfig`` has them (0: not read). ``chars``, ``line_s``, ``total_s`` and ``safe``
            are the cycle without it (N, T,1,G, D); ``with_encoders_s``, ``mean_share``, ``encoders_fit`` and
            the message's last clause add it.
    """
    try:
        line = settings if settings is not None else SerialSettings(baudrate=baud, stopbits=stopbits)
    except KheperaValueError as exc:
        raise HarnessError(f"link budget: {exc.message}") from None
    processing_s = _check.check_number("processing_s", processing_s, minimum=0.0)
    adapter_latency_s = _check.check_number("adapter_latency_s", adapter_latency_s, minimum=0.0)
    period_s = _check.check_number("period_s", period_s, positive=True)
    max_share = _check.check_number("max_share", max_share, positive=True)
    encoder_every = _check.non_negative_int("encoder_every", encoder_every)
    encoder_deadline = _check.check_number("encoder_deadline", encoder_deadline, positive=True, maximum=1.0)
    exchanges = tuple(exchanges)
    if not exchanges:
        raise HarnessError("link budget: a cycle sends at least one command")
    chars = sum(e.chars for e in exchanges)
    per_command = processing_s + adapter_latency_s
    speeds = [e for e in exchanges if e.name == "D"]
    return LinkBudget(
        baud=line.baudrate,
        stopbits=line.stopbits,
        chars=chars,
        line_s=chars * line.char_time,
        processing_s=processing_s * len(exchanges),
        adapter_s=adapter_latency_s * len(exchanges),
        period_s=period_s,
        max_share=max_share,
        commands=tuple(e.name for e in exchanges),
        encoder_chars=ENCODER_READ.chars if encoder_every else 0,
        encoder_s=ENCODER_READ.chars * line.char_time + per_command if encoder_every else 0.0,
        encoder_every=encoder_every,
        encoder_deadline=encoder_deadline,
        speeds_s=sum(e.chars * line.char_time + per_command for e in speeds),
    )
