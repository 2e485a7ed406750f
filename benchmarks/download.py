"""The download harness's control cycle against the line rate: where its 100 ms go, at 9600, 19200, 38400 baud.

Prints one figure a line, as ``name: value unit``. For each baud rate:

* the link budget (``harness.linkbudget.cycle_budget``: N, T,1,G, D and their replies at 8N2, plus the
  robot's processing, UNVERIFIED), i.e. what the command prints before a run;
* a run of ``--steps`` cycles on a pty served by ``khepera mock serve --baud B --time-scale X`` (line rate
  on, its default: 11 bit times a byte at the robot's rate) with the command's clock scaled the same: the
  cycle time (median, 99th percentile), the work part of the cycle (serial traffic + network, before the
  wait), the serial line's share of the cycle and the overrun share. Host jitter and pty latency are
  included, multiplied by X in robot time, so keep X small (the default 2 keeps the loop up at 9600);
* with ``--in-process``, the same on ``mock://?line_rate=1&baud=B`` on the virtual clock (exact, no host);
* the link delay of each run (``summary["link_delay"]``): from the ``N`` reply's arrival to the ``D`` command
  reaching the robot (``link delay``), and from the robot reading its sensors to it (``sensing to action``, what
  a simulator's sensing-to-action delay stands for), median and 95th percentile over the cycles that sent ``D``;
* the wall-contact judge's encoder reads (``H`` after ``D``): in how many cycles they fitted.

The controller is a random genome that drives about (``N``, ``T,1,G``, and ``D`` when the speeds change).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibration.sam import default_samples_dir  # noqa: E402
from harness.cycle import DownloadConfig, DownloadRun  # noqa: E402
from harness.cyclelog import CycleLog  # noqa: E402
from harness.genome import HarnessGenome  # noqa: E402
from harness.linkbudget import cycle_budget  # noqa: E402
from harness.placement import SupervisorPlacer, find_supervisor  # noqa: E402
from khepera_cli.mockproc import MockProcess  # noqa: E402
from khepera_hw import Khepera, SerialSettings, SystemClock  # noqa: E402
from simulator.controller import random_weights  # noqa: E402
from simulator.tables import load_tables  # noqa: E402
from simulator.world import World  # noqa: E402

DRIVER = 22  # random_weights(1, 22): drives about, changing speed often
BAUDS = (9600, 19200, 38400)


def report(where: str, baud: int, summary: dict) -> None:
    t = summary["timing"]
    name = f"download, {where}, {baud} baud"
    print(f"{name}, cycle median: {t['cycle_median_s'] * 1000:.1f} ms")
    print(f"{name}, cycle 99th percentile: {t['cycle_p99_s'] * 1000:.1f} ms")
    print(f"{name}, work (serial + network) median: {t['work_median_s'] * 1000:.1f} ms")
    print(f"{name}, serial line median: {t['serial_median_s'] * 1000:.1f} ms")
    print(f"{name}, serial line share of each cycle (median): {t['serial_share_median'] * 100:.1f} %")
    print(
        f"{name}, overrun share: {t['overruns'] / max(1, t['cycles']) * 100:.1f} % "
        f"({t['overruns']} of {t['cycles']} cycles)"
    )
    enc = summary["encoders"]
    print(
        f"{name}, encoder reads: {enc['reads'] / max(1, t['cycles']) * 100:.1f} % of the cycles "
        f"({enc['reads']} read, {enc['deferred']} put off)"
    )
    d = summary["link_delay"]
    tag = "pty" if where.startswith("pty") else "in-process"
    if d["cycles"]:
        print(f"link delay, {tag} {baud}: {d['link_median_s'] * 1000:.1f} ms")
        print(f"link delay, {tag} {baud}, 95th percentile: {d['link_p95_s'] * 1000:.1f} ms ({d['cycles']} cycles)")
        print(f"sensing to action delay, {tag} {baud}: {d['sensing_to_action_median_s'] * 1000:.1f} ms")
        print(f"sensing to action delay, {tag} {baud}, 95th percentile: {d['sensing_to_action_p95_s'] * 1000:.1f} ms")


def one_run(robot: Khepera, tables, steps: int, folder: Path, tag: str) -> dict:
    sup = find_supervisor(robot)
    genome = HarnessGenome(weights=random_weights(1, DRIVER)[0], path=f"random_weights(1, {DRIVER})")
    log = CycleLog(folder / f"{tag}.csv")
    run = DownloadRun(
        robot,
        genome,
        tables,
        World.paper(),
        DownloadConfig(epochs=1, steps=steps, seed=1),
        log,
        placer=SupervisorPlacer(sup) if sup is not None else None,
        supervisor=sup,
    )
    summary = run.run()
    close = getattr(sup, "close", None)
    if callable(close) and not hasattr(robot.link.port, "supervisor"):
        close()
    if summary["status"] != "completed":
        raise SystemExit(f"benchmark run {tag} ended: {summary['status']}: {summary['message']}")
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=100, help="cycles per pty run (1 epoch)")
    ap.add_argument("--time-scale", type=float, default=2.0, help="time scale of the pty runs")
    ap.add_argument("--in-process", action="store_true", help="also run on mock:// (virtual clock, exact)")
    args = ap.parse_args()
    samples = default_samples_dir()  # $KHEPERA_SAMPLES_DIR, else ../shared/... beside the checkout
    tables = load_tables(samples) if samples.is_dir() else load_tables()  # else the embedded defaults
    print(f"# tables: {tables.source}", file=sys.stderr)
    x = args.time_scale
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for baud in BAUDS:
            budget = cycle_budget(baud)
            name = f"download, link budget, {baud} baud"
            print(f"{name}, line time per cycle ({budget.chars} characters, 8N2): {budget.line_s * 1000:.1f} ms")
            print(
                f"{name}, with robot processing (UNVERIFIED, {budget.processing_s * 1000:.1f} ms): "
                f"{budget.total_s * 1000:.1f} ms"
            )
            print(
                f"{name}, share of the 100 ms step: {budget.share * 100:.0f} % "
                f"({'safe margin' if budget.safe else 'too little margin'})"
            )
            print(
                f"{name}, with the encoder read ({budget.encoder_chars} characters): "
                f"{budget.with_encoders_s * 1000:.1f} ms "
                f"({'fits' if budget.encoders_fit else 'past 90 % of the step: read only where there is room'})"
            )
            with MockProcess(["--seed", "1", "--baud", str(baud), "--time-scale", str(x)]) as server:
                t0 = time.monotonic()
                with Khepera.open(server.port, SerialSettings(baudrate=baud), clock=SystemClock(time_scale=x)) as robot:
                    summary = one_run(robot, tables, args.steps, folder, f"pty{baud}")
                wall = time.monotonic() - t0
            report(f"pty (time scale {x:g}, line rate on)", baud, summary)
            print(
                f"download, pty (time scale {x:g}, line rate on), {baud} baud, wall time of {args.steps} cycles: "
                f"{wall:.1f} s"
            )
            if args.in_process:
                url = f"mock://?seed=1&line_rate=1&baud={baud}"
                with Khepera.open(url, SerialSettings(baudrate=baud)) as robot:
                    report(
                        "in-process (virtual clock, line rate on)",
                        baud,
                        one_run(robot, tables, args.steps, folder, f"mem{baud}"),
                    )


if __name__ == "__main__":
    main()
