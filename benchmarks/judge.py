"""How well the sensor judge agrees with the mock robot's ground truth, event kind by event kind.

Part 1, downloads: each controller runs ``--epochs`` x 500 steps on the in-process mock robot (``mock://``,
virtual clock, the line at 38400 baud) for each mock seed, with the supervisor placing robot and target; the
judge's events are matched with the supervisor's (``harness.judge.judge_agreement``: pick-ups and releases by
procedure, wall contacts within 10 cycles) and pooled over the runs. Agreement per kind = events both counted /
events either counted. Printed twice: with today's judge on today's mock (wall contacts from stalled wheels,
the mock's wheels stalling at a wall, wall grasps and releases with the arm's position) and, labelled
``before``, with the judge and mock of before (wall contacts from bright IR sensors, wall grasps and releases
from the IR alone, the wheels spinning freely at a wall: ``contact_source="ir"``, ``read_arm=False``,
``blocked_slip=1``).

The controllers: the genomes given with ``--genome`` (default: the ten evolved genomes in
``benchmarks/data/judge-genomes/``, best individuals of the replication at 0f685bf, see its README), plus
``--random`` seeded random genomes (``simulator.controller.random_weights``), which drive about and grasp often
but seldom release.

Part 2, ``--releases N`` (default 300, 0 skips it): scripted releases on ``mock://``: the robot holds the
cylinder, faces the right-hand wall at a random gap (0..45 mm) and angle (+-60 deg), reads its sensors, lowers
the arm, reads the arm's position and opens; the truth's ``release_outside`` against the judge's rule (the arm
resting on the wall and a wall ahead or close at a slant: ``JudgeRules``; the touch by the wheels is not
scripted) and against the sensors alone, ``min(s2, s3) >= release_front``, for the default threshold and a few
others; and the default rule: inside when the rule at the trigger says so and s2 + s3 rose from before the release
to after it by ``release_seen`` or more.
``--no-downloads`` skips part 1.

Prints one figure a line, as ``name: value unit``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.cycle import DownloadConfig, DownloadRun  # noqa: E402
from harness.cyclelog import CycleLog  # noqa: E402
from harness.genome import HarnessGenome, load_harness_genome  # noqa: E402
from harness.judge import JUDGED_KINDS, JudgeRules  # noqa: E402
from harness.placement import SupervisorPlacer, find_supervisor  # noqa: E402
from khepera_cli.mockproc import MockProcess  # noqa: E402
from khepera_hw import Khepera, SerialSettings, SystemClock  # noqa: E402
from simulator.controller import random_weights  # noqa: E402
from simulator.tables import load_tables  # noqa: E402
from simulator.world import World  # noqa: E402

#: (label, mock:// keys, judge rules)
SETUPS = (
    ("", "", JudgeRules()),
    (
        "before (IR only, wheels spinning at a wall), ",
        "&blocked_slip=1",
        JudgeRules(contact_source="ir", read_arm=False, release_rule="trigger"),
    ),
)


def scripted_releases(n: int, seed: int) -> np.ndarray:
    """(n, 5): min(s2, s3) and max(s2, s3) before the release, the arm's position as the fingers open, 1 when
    the truth says it fell outside, and the rise of s2 + s3 from before the release to after it (the arm up)."""
    rng = np.random.default_rng(seed)
    rows = []
    with Khepera.open(f"mock://?seed={seed}") as robot:
        sup, clock, g = robot.link.port.supervisor, robot.link.clock, robot.gripper
        world = sup.world()
        radius, head = world["robot"]["diameter"] / 2, world["gripper"]["head_distance"]
        width = world["arena"]["width"]
        for _ in range(n):
            gap, angle = rng.uniform(0.0, 45.0), rng.uniform(-60.0, 60.0)
            x, y = width - radius - gap, rng.uniform(100.0, 250.0)
            sup.place_robot(300.0, 175.0, 0.0)  # pick the cylinder up in the open
            sup.place_object(300.0 + head, 175.0)
            g.open()
            g.arm_down()
            clock.sleep(0.9)
            g.close()
            clock.sleep(0.6)
            g.arm_up()
            clock.sleep(0.9)
            if sup.object_state()["state"] != "gripped":
                raise RuntimeError("the scripted pick-up failed: the mock's gripper changed?")
            sup.place_robot(x, y, angle)
            clock.sleep(0.05)
            ir = robot.read_proximity()
            before = len(sup.events())
            g.arm_down()
            clock.sleep(0.7)  # the harness's release: 7 steps of lowering, then the arm is read and the fingers open
            arm = g.read_arm_position()
            g.open()
            clock.sleep(0.6)
            g.arm_up()
            clock.sleep(0.9)
            after = robot.read_proximity()
            outside = any(e["kind"] == "release_outside" for e in sup.events()[before:])
            rise = after[2] + after[3] - ir[2] - ir[3]
            rows.append((min(ir[2], ir[3]), max(ir[2], ir[3]), arm, float(outside), rise))
    return np.asarray(rows)


def controllers(paths: Sequence[str], n_random: int) -> list[HarnessGenome]:
    """The genomes given (or the replication's best ones), then ``n_random`` seeded random ones."""
    if not paths:
        paths = [str(p) for p in sorted((ROOT / "benchmarks" / "data" / "judge-genomes").glob("*.json"))]
    out = [load_harness_genome(p) for p in paths]
    out += [
        HarnessGenome(weights=random_weights(1, seed)[0], path=f"random_weights(1, {seed})") for seed in range(n_random)
    ]
    return out


def download(
    genome: HarnessGenome, tables: Any, url: str, rules: JudgeRules, epochs: int, folder: Path, clock: Any = None
) -> dict:
    with Khepera.open(url, SerialSettings(baudrate=38400), clock=clock) as robot:
        sup = find_supervisor(robot)
        run = DownloadRun(
            robot,
            genome,
            tables,
            World.paper(),
            DownloadConfig(epochs=epochs, steps=500, seed=1, rules=rules),
            CycleLog(folder / "run.csv"),
            placer=SupervisorPlacer(sup),
            supervisor=sup,
        )
        summary = run.run()
        close = getattr(sup, "close", None)
        if callable(close) and not hasattr(robot.link.port, "supervisor"):
            close()
    if summary["status"] != "completed":
        raise SystemExit(f"benchmark run of {genome.path} on {url} ended: {summary['status']}: {summary['message']}")
    return summary


def pooled(summaries: Sequence[dict]) -> dict[str, tuple[int, int, int]]:
    """Per kind, (judge, truth, matched) summed over the runs."""
    out = {}
    for kind in JUDGED_KINDS:
        rows = [s["agreement"][kind] for s in summaries]
        out[kind] = tuple(sum(r[k] for r in rows) for k in ("judge", "truth", "matched"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--genome", action="append", default=[], help="a genome.json (repeat); default: see above")
    ap.add_argument("--random", type=int, default=10, help="seeded random genomes besides")
    ap.add_argument("--mock-seeds", type=int, default=2, help="mock robots (seeds 0..N-1) per controller")
    ap.add_argument("--epochs", type=int, default=5, help="epochs of 500 steps per download")
    ap.add_argument("--releases", type=int, default=300, help="scripted releases (0: skip)")
    ap.add_argument("--seed", type=int, default=5, help="seed of the scripted releases")
    ap.add_argument("--no-downloads", action="store_true", help="only the scripted releases")
    ap.add_argument(
        "--pty",
        type=float,
        default=None,
        metavar="X",
        help="run the downloads over a pty served by khepera mock serve at time scale X (real time / X), "
        "not in process; blocked_slip stays the mock's default there, so only the current judge is run",
    )
    args = ap.parse_args()
    tables = load_tables(None)  # the embedded default tables: the random genomes' motor states
    genomes = controllers(args.genome, args.random)
    evolved = sum(1 for g in genomes if not g.path.startswith("random_weights"))
    print(f"# controllers: {evolved} evolved, {len(genomes) - evolved} random", file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        for label, keys, rules in () if args.no_downloads else SETUPS:
            summaries = []
            if args.pty is not None and keys:
                continue  # khepera mock serve has no blocked_slip setting: the before setup runs in process only
            for genome in genomes:
                for mock_seed in range(args.mock_seeds):
                    if args.pty is None:
                        url = f"mock://?seed={mock_seed}&line_rate=1&baud=38400{keys}"
                        summaries.append(download(genome, tables, url, rules, args.epochs, Path(tmp)))
                        continue
                    serve = ["--seed", str(mock_seed), "--baud", "38400", "--time-scale", f"{args.pty:g}"]
                    with MockProcess(serve) as server:
                        clock = SystemClock(time_scale=args.pty)
                        summaries.append(download(genome, tables, server.port, rules, args.epochs, Path(tmp), clock))
            if args.pty is not None:
                label = f"pty (time scale {args.pty:g}), " + label
            n = len(summaries)
            print(
                f"judge agreement, {label}downloads: {n} ({len(genomes)} controllers x {args.mock_seeds} mock robots)"
            )
            for kind, (judge, truth, matched) in pooled(summaries).items():
                union = judge + truth - matched
                pct = f"{100 * matched / union:.1f}" if union else "n/a"
                print(
                    f"judge agreement, {label}{kind}: {pct} % "
                    f"({matched} of {union} events; judge {judge}, truth {truth})"
                )
    if args.releases:
        rows = scripted_releases(args.releases, args.seed)
        truth = rows[:, 3] > 0.5
        r = JudgeRules()
        default = r.release_front
        print(f"judge, scripted releases outside in the sample: {100 * truth.mean():.1f} %")
        rested = rows[:, 2] < r.arm_rest
        at_trigger = rested & ((rows[:, 0] >= r.release_front) | (rows[:, 1] >= r.release_oblique))
        after = at_trigger | (rows[:, 4] < r.release_seen)  # inside: both say so
        for name, judged in (
            (f"inside at the trigger and s2 + s3 up {r.release_seen} or more after: inside (default)", after),
            ("at the trigger, the arm on the wall and the sensors (release_rule trigger)", at_trigger),
        ):
            tag = "" if judged is after else "at the trigger, "
            print(
                f"judge, scripted release outcome agreement, {name}: "
                f"{100 * (judged == truth).mean():.1f} % (outside judged inside {int((truth & ~judged).sum())}, "
                f"inside judged outside {int((~truth & judged).sum())}, of {len(truth)})"
            )
            for kind, t, j in (("release_outside", truth, judged), ("release_inside", ~truth, ~judged)):
                both = int((t & j).sum())
                union = int((t | j).sum())
                print(
                    f"judge agreement, scripted releases, {tag}{kind}: {100 * both / max(1, union):.1f} % "
                    f"({both} of {union} events; judge {int(j.sum())}, truth {int(t.sum())})"
                )
        rise_in, rise_out = rows[~truth, 4], rows[truth, 4]
        if len(rise_in) and len(rise_out):
            print(f"judge, scripted releases, s2 + s3 rise after a release inside, lowest: {rise_in.min():.0f} counts")
            high = rise_out.max()
            print(f"judge, scripted releases, s2 + s3 rise after a release outside, highest: {high:.0f} counts")
        for th in sorted({default, 20, 40, 100, 200, 450}):
            agree = ((rows[:, 0] >= th) == truth).mean()
            label = " (default)" if th == default else ""
            print(
                f"judge, scripted release outcome agreement, sensors alone, min(s2,s3) >= {th}{label}: "
                f"{100 * agree:.1f} %"
            )


if __name__ == "__main__":
    main()
