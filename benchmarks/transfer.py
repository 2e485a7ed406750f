"""Transfer from the simulator to the mock robot served on a pty, for a replication's 10 best individuals.

For each world and table set of a replication (default: ``docs/replication``, the committed one: its
``LABEL/WORLD/genomes/repNN.json``; or a ``make replicate`` folder such as ``out/replication``, whose
``LABEL/WORLD/run/repNN/best.json`` it reads), each replicate's best individual runs ``--lives`` lives on the mock
robot, every one over a pty (``khepera mock serve``, line rate at 38400 baud, ``--time-scale``, ``--robots-at-once``
robots at once: :func:`replication.robot.run_lives`, as ``make replicate``'s pty life); life k starts where the
simulator's seed ``--seed`` + k does, and is put against the simulator's life with that seed
(:func:`harness.compare.transfer`). The tables are the replication's own, made again by
:func:`replication.prepare_replication` (the mock set: the embedded default tables; the real set: the Evorobot
sweeps imported) and checked against each genome's record by SHA-256 (a difference is said on stderr: a real set
imported before its provenance was made reproducible differs in its meta line only).

Prints, per world and table set, one figure a line (``name: value unit``)::

    transfer, <world>, <tables>: <robot / simulation, objects released outside per life>
    transfer floor, <world>, <tables>: <objects per life of the weakest individual on the robot> objects
    transfer fitness, <world>, <tables>: <robot / simulation, the fitness of the events>
    pty overruns, <world>, <tables>: <overruns> of <cycles> cycles
    pty sensing-to-action, <world>, <tables>: <the lives' median delay from the reading to the D command> ms

then the time it took. With the defaults (the default world, the mock table set, 2 lives, 5 robots at once at time
scale 5, where the 2-core machine's loop keeps up: 10 at once overran 7 % of the cycles) about 3.5 minutes on 2
cores: 4 batches of 5 lives of 2,500 cycles of 20 ms. Time scale 5, not make replicate's 10: every ms the pty
and the operating system add is 5 robot-ms here and 10 there (the sensing-to-action delay: 19.6 ms at 5, 22.4
at 10, 14 in process, where the simulator applies 13), and the controllers feel it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.compare import Life, simulate_lives, transfer, transfer_overall  # noqa: E402
from harness.genome import load_harness_genome  # noqa: E402
from harness.setup import tables_for_genome, world_for_genome  # noqa: E402
from khepera_cli.replicate_cmd import serve_mock  # noqa: E402
from replication import NullReplicationObserver, ReplicationSettings, prepare_replication  # noqa: E402
from replication.robot import run_lives  # noqa: E402


def genomes_of(replication: Path, label: str, world: str) -> list[Path]:
    """The replicates' best genomes of one table set and world: committed copies, else a run folder's."""
    folder = replication / label / world
    found = sorted((folder / "genomes").glob("rep*.json")) or sorted((folder / "run").glob("rep*/best.json"))
    if not found:
        raise SystemExit(
            f"error: no genomes in {folder}/genomes/ nor {folder}/run/rep*/best.json: give a replication with "
            "--replication (make replicate writes out/replication)"
        )
    return found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replication", type=Path, default=ROOT / "docs" / "replication")
    ap.add_argument("--world", default="evorobot", help="worlds, comma-separated (default: the replication's)")
    ap.add_argument("--tables", default="mock", help="table sets, comma-separated (mock, real)")
    ap.add_argument("--lives", type=int, default=2, help="lives per individual, all over a pty")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-scale", type=float, default=5.0)
    ap.add_argument("--robots-at-once", type=int, default=5)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--steps", type=int, default=500)
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    worlds = [w for w in args.world.split(",") if w]
    labels = [t for t in args.tables.split(",") if t]
    with tempfile.TemporaryDirectory(prefix="transfer-") as tmp:
        prep = prepare_replication(Path(tmp) / "tables", no_real="real" not in labels)
        table_dirs = {ts.label: Path(tmp) / "tables" / ts.label / "tables" for ts in prep.table_sets}
        for world in worlds:
            for label in labels:
                if label not in table_dirs:
                    print(f"error: table set {label!r} cannot be made ({'; '.join(prep.notices)})", file=sys.stderr)
                    return 1
                genomes = genomes_of(args.replication, label, world)
                settings = ReplicationSettings(
                    replicates=len(genomes),
                    seed=args.seed,
                    time_scale=args.time_scale,
                    epochs=args.epochs,
                    steps=args.steps,
                    worlds=(world,),
                    robot_lives=args.lives,
                    pty_lives=args.lives,
                    robots_at_once=args.robots_at_once,
                )
                tables, world_obj, warned = None, None, False
                for path in genomes:
                    g = load_harness_genome(path)
                    tables, note = tables_for_genome(g, table_dirs[label])
                    if "NOT the tables" in note and not warned:
                        # a real set imported before its provenance was made reproducible (date and command in
                        # the CSV's meta line): the same sweeps, other bytes
                        print(
                            f"note: {label}: the tables made again differ in bytes from the genomes' record "
                            "(an import's provenance); the runs use the tables made again",
                            file=sys.stderr,
                        )
                        warned = True
                    world_obj, _ = world_for_genome(g, world)
                run_dir = Path(tmp) / label / world
                robot = run_lives(
                    run_dir,
                    genomes,
                    [-1] * len(genomes),
                    settings,
                    serve_mock,
                    NullReplicationObserver(),
                    f"{label}/{world}",
                    stage_virtual="virtual",
                    stage_pty="pty",
                    timings={},
                    tables=str(table_dirs[label]),
                    world=world,
                )
                per = {}
                for test, path in zip(robot, genomes, strict=True):
                    done = test.done
                    if not done:
                        continue
                    sims = simulate_lives(
                        load_harness_genome(path),
                        tables,
                        world_obj,
                        epochs=args.epochs,
                        steps=args.steps,
                        seeds=[x.seed for x in done],
                    )
                    per[path.stem if path.stem != "best" else path.parent.name] = transfer(
                        [Life(x.seed, x.truth, x.fitness_truth) for x in done],
                        [Life(int(x["seed"]), x["events"], x["fitness"]["value"]) for x in sims],
                    )
                lives = [x for t in robot for x in t.lives]
                cycles = sum(int(x.timing.get("cycles", 0)) for x in lives)
                overruns = sum(int(x.timing.get("overruns", 0)) for x in lives)
                if not per:
                    print(f"transfer, {world}, {label}: n/a (no robot life completed)")
                    continue
                o = transfer_overall(per)
                r = o["objects_ratio"]
                print(f"transfer, {world}, {label}: {'n/a' if r is None else f'{r:.3f}'}")
                print(f"transfer floor, {world}, {label}: {o['floor']['objects']:.2f} objects")
                fr = o["fitness_ratio"]
                print(f"transfer fitness, {world}, {label}: {'n/a' if fr is None else f'{fr:.3f}'}")
                print(f"robot objects per life, {world}, {label}: {o['robot']['objects']:.2f} objects")
                print(f"simulated objects per life, {world}, {label}: {o['sim']['objects']:.2f} objects")
                print(f"pty overruns, {world}, {label}: {overruns} of {cycles} cycles")
                delays = [
                    float(x.timing["sensing_to_action_median_s"])
                    for x in lives
                    if x.timing.get("sensing_to_action_median_s") is not None
                ]
                if delays:
                    ms = 1000.0 * statistics.median(delays)
                    print(f"pty sensing-to-action, {world}, {label}: {ms:.1f} ms")
                incomplete = sum(1 for x in lives if not x.complete)
                if incomplete:
                    print(f"lives not completed, {world}, {label}: {incomplete} lives")
    print(f"benchmark time: {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
