"""``khepera tables check`` and ``khepera tables refine`` on the in-process mock robot: time and effect.

Logs: a wall avoider (a hand-made perceptron, not evolved: both wheels forward, turning away from what its front
and side sensors see; it never grasps) runs 5 x 500 steps through the download harness on ``mock://`` (virtual
clock), the supervisor placing robot and target. Once on the mock as it is (the embedded default tables were swept
from it, robot seed 0; these logs are robot seed 3), and on a mock whose IR detector has another gain
(``MockConfig.ir_response_max`` 1200 instead of 1600: its readings are about 3/4 of the default's), with start seeds
1 and 2 (the logs refine the tables) and 3 (a held-out log, not used to refine).

Prints, one figure a line as ``name: value unit``:

* the time of a check of one 2500-cycle log (reading the log, predicting, binning; the heat maps apart), and of a
  refine with two;
* the check's RMS error over the cycles with an object within the tables' range (all sensors, raw units 0..1023):
  the default mock against its own tables; the other-gain mock against the default tables before refining, and
  against the refined tables after, on the logs that refined them and on the held-out log, for the sweep's own
  counts as weights and for ``--sweep-weight 1``;
* when the real Evorobot sweeps are there (``calibration.sam.default_samples_dir``): the mock as it is against
  them (wall.sam, small.sam, motor.sam), before and after refining them with two other logs of the mock (start
  seeds 2 and 3; the .sam files hold no counts, so the sweep weighs as one reading a cell), on the seed-1 log.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from calibration.tables import default_tables_dir  # noqa: E402
from harness.cycle import DownloadConfig, DownloadRun  # noqa: E402
from harness.cyclelog import CycleLog  # noqa: E402
from harness.genome import HarnessGenome  # noqa: E402
from harness.placement import SupervisorPlacer, find_supervisor  # noqa: E402
from harness.refine import refine_tables  # noqa: E402
from harness.tablecheck import check_tables, read_log_cycles, resolve_world  # noqa: E402
from khepera_hw import Khepera, LinkConfig  # noqa: E402
from simulator.tables import load_tables  # noqa: E402
from simulator.world import World  # noqa: E402

AVOIDER = np.array([5, 5, 6, -6, 0, -8, -8, -6, 6, 0] + [0] * 10 + [1.2, 1.2, -20, -20], dtype=float)


def robot(response_max: float | None) -> Khepera:
    config = LinkConfig(retries=3, reply_timeout=0.3)
    if response_max is None:
        return Khepera.open("mock://?seed=3", link_config=config)
    from mock_robot.config import MockConfig
    from mock_robot.physics import RobotModel
    from mock_robot.urlhandler.protocol_mock import Serial

    model = RobotModel(dataclasses.replace(MockConfig(), ir_response_max=response_max), seed=3)
    r = Khepera(Serial("mock://?seed=3", model=model, timeout=0.01), link_config=config, name="mock, other gain")
    r.connect()
    return r


def make_log(path: Path, tables, seed: int, epochs: int, steps: int, response_max: float | None) -> Path:
    r = robot(response_max)
    try:
        sup = find_supervisor(r)
        summary = DownloadRun(
            r,
            HarnessGenome(weights=AVOIDER, path="avoider", threshold=0.5),
            tables,
            World.paper(),
            DownloadConfig(epochs=epochs, steps=steps, seed=seed),
            CycleLog(path),
            placer=SupervisorPlacer(sup),
            supervisor=sup,
        ).run()
    finally:
        r.close()
    if summary["status"] != "completed":
        raise SystemExit(f"{path}: the download did not complete: {summary['message']}")
    return path


def real_tables():
    """The real Evorobot sweeps (wall.sam, small.sam, motor.sam) as tables, or None when they are not there."""
    from calibration.sam import default_samples_dir
    from simulator.tables import load_sam_tables

    folder = default_samples_dir()
    if not (folder / "wall.sam").is_file():
        return None
    return load_sam_tables(folder)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--response-max", type=float, default=1200.0, help="the other mock's detector maximum")
    args = ap.parse_args()
    tables = load_tables(default_tables_dir())
    n = args.epochs * args.steps
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        plain = make_log(folder / "plain.csv", tables, 1, args.epochs, args.steps, None)
        other = [
            make_log(folder / f"gain{s}.csv", tables, s, args.epochs, args.steps, args.response_max) for s in (1, 2, 3)
        ]

        def check(paths, t):
            cycles = [read_log_cycles(p) for p in paths]
            world, _ = resolve_world(cycles)
            return check_tables(cycles, t, world), cycles, world

        check([plain], tables)  # compile and import once
        t0 = time.perf_counter()
        result, _, _ = check([plain], tables)
        print(f"tables check, {n} cycles: {time.perf_counter() - t0:.2f} s")
        t0 = time.perf_counter()
        result.save(folder / "check")
        print(f"tables check, its files and heat maps: {time.perf_counter() - t0:.2f} s")
        print(f"tables check RMS, mock against its own tables: {result.rms_in_range:.1f} raw")

        train = other[:2]
        before, cycles, world = check(train, tables)
        held_before, held, _ = check(other[2:], tables)
        for label, weight in (("", None), (", sweep weight 1", 1)):
            t0 = time.perf_counter()
            refinement = refine_tables(cycles, tables, world, sweep_weight=weight)
            refinement.save(folder / "refined")
            elapsed = time.perf_counter() - t0
            refined = load_tables(folder / "refined")
            after = check_tables(cycles, refined, world)
            held_after = check_tables(held, refined, world)
            if weight is None:
                print(f"tables refine, 2 logs x {n} cycles: {elapsed:.2f} s")
                moved = refinement.cells_moved("wall") + refinement.cells_moved("target")
                cells = sum(c.size for c in refinement.log_counts.values())
                print(f"tables refine, cells moved: {moved} of {cells}")
                print(f"tables check RMS, other gain, before refine: {before.rms_in_range:.1f} raw")
                print(f"tables check RMS, other gain, held-out log, before refine: {held_before.rms_in_range:.1f} raw")
            print(f"tables check RMS, other gain, after refine{label}: {after.rms_in_range:.1f} raw")
            print(f"tables check RMS, other gain, held-out log, after refine{label}: {held_after.rms_in_range:.1f} raw")

        real = real_tables()
        if real is not None:  # the mock as it is against the real robot's sweeps (Evorobot's .sam files: no counts)
            held_plain, world = [read_log_cycles(plain)], World.paper()
            train = [
                read_log_cycles(make_log(folder / f"plain{s}.csv", tables, s, args.epochs, args.steps, None))
                for s in (2, 3)
            ]
            before = check_tables(held_plain, real, world).rms_in_range
            refine_tables(train, real, world).save(folder / "real-refined")
            after = check_tables(held_plain, load_tables(folder / "real-refined"), world).rms_in_range
            print(f"tables check RMS, mock against the Evorobot sweeps: {before:.1f} raw")
            print(f"tables check RMS, mock against the Evorobot sweeps refined with two other logs: {after:.1f} raw")


if __name__ == "__main__":
    main()
