"""Simulator speed: robot-steps per second of the fused evaluation (full world, noise, gripper, controller).

Prints one figure a line, as ``name: value unit``. Each figure is the best of ``--repeats`` runs of
``--robots`` random controllers (uniform weights in [-5, 5]) x 5 epochs x 500 steps, after a warm-up run
(which also loads numba's compilation cache, or compiles once). "driving" controllers have their pick-up
and release biases lowered by 10, so that almost every step is a full sensing + motor step rather than a
(cheaper) procedure step. The last figures run other controllers (simulator.network): a 5-4-4 network
(the paper's inputs and outputs, 4 logistic hidden units) and the same with an Elman context, noise on,
random and driving.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from simulator import Simulator, World, load_sam_tables, load_tables, random_weights  # noqa: E402
from simulator.network import Architecture  # noqa: E402

PAPER_RUN_STEPS = 300 * 100 * 5 * 500  # generations x individuals x epochs x steps


def tables_for_benchmark():
    from calibration.errors import TableError

    try:
        return load_tables()
    except TableError as exc:
        from khepera_cli.simulate_cmd import real_samples_dir

        folder = real_samples_dir()
        if folder is None:
            raise SystemExit("no embedded default tables and no real .sam tables: nothing to benchmark on") from exc
        return load_sam_tables(folder)


def rate(sim: Simulator, weights: np.ndarray, threads: int, repeats: int) -> tuple[float, float]:
    """(best robot-steps per second, share of steps run by procedures)."""
    numba.set_num_threads(threads)
    sim.evaluate(weights[: max(2, threads)], epochs=1, steps=50, seed=0)  # warm-up / cache load
    best, busy = 0.0, 0.0
    for k in range(repeats):
        t0 = time.perf_counter()
        res = sim.evaluate(weights, epochs=5, steps=500, seed=k + 1)
        dt = time.perf_counter() - t0
        n_steps = weights.shape[0] * 5 * 500
        best = max(best, n_steps / dt)
        busy = float(res.terms["busy_steps"].sum()) / n_steps
    return best, busy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=int, default=2000, help="controllers per measurement")
    ap.add_argument("--repeats", type=int, default=3, help="measurements per figure (the best is printed)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    tables = tables_for_benchmark()
    noisy = Simulator(tables, World.paper())
    quiet = Simulator(tables, World.paper().noise_free())
    noisy.evaluate(random_weights(2, 0), epochs=1, steps=10, seed=0)
    quiet.evaluate(random_weights(2, 0), epochs=1, steps=10, seed=0)
    print(f"simulator, first call (import, tables, numba cache load or compile): {time.perf_counter() - t0:.1f} s")
    print(f"simulator, tables: {tables.source}")

    weights = random_weights(args.robots, seed=12345)
    driving = weights.copy()
    driving[:, 22:24] -= 10.0
    cores = numba.config.NUMBA_NUM_THREADS
    results = {}
    for label, sim, w in (
        ("noise on", noisy, weights),
        ("noise off", quiet, weights),
        ("noise on, driving controllers", noisy, driving),
    ):
        for threads in sorted({1, cores}):
            r, busy = rate(sim, w, threads, args.repeats)
            results[(label, threads)] = r
            name = "1 thread" if threads == 1 else f"{threads} threads"
            print(f"simulator, {name}, {label}: {r:.3g} robot-steps/s")
        print(f"simulator, {label}, share of steps inside pick-up/release procedures: {100 * busy:.0f} %")
    paper = PAPER_RUN_STEPS / results[("noise on", cores)]
    print(
        f"simulator, paper run (300 generations x 100 x 5 x 500 = 75 M steps), {cores} threads, noise on: {paper:.1f} s"
    )
    for label, arch in (
        ("5-4-4 network", Architecture(hidden=4)),
        ("Elman 5-4-4 network", Architecture(hidden=4, recurrent=True)),
    ):
        sim = Simulator(tables, World.paper(), architecture=arch)
        w = np.random.default_rng(12345).uniform(-5.0, 5.0, (args.robots, arch.n_parameters))
        drive = w.copy()
        drive[:, -2:] -= 10.0  # the pick-up and release biases (the last two parameters)
        sim.evaluate(w[:2], epochs=1, steps=10, seed=0)  # compile or load
        name = "1 thread" if cores == 1 else f"{cores} threads"
        for kind, ws in (("", w), (", driving controllers", drive)):
            r, busy = rate(sim, ws, cores, args.repeats)
            print(f"simulator, {name}, noise on, {label} ({arch.n_parameters} parameters){kind}: {r:.3g} robot-steps/s")
            print(f"simulator, {label}{kind}, share of steps inside pick-up/release procedures: {100 * busy:.0f} %")


if __name__ == "__main__":
    main()
