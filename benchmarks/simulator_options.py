"""Simulator speed with the optional world settings: measured sensor noise, the noise envelope (scale and
per-epoch gain jitter), the sensing-to-action delay and the obstacle-avoidance world - beside the paper's
world measured the same way, so the cost of each option reads as the difference.

Prints one figure a line, as ``name: value unit``. Each figure is the best of ``--repeats`` runs of
``--robots`` "driving" random controllers (uniform weights in [-5, 5], pick-up and release biases lowered
by 10, so nearly every step senses and moves) x 5 epochs x 500 steps on all numba threads, after a warm-up
run (which also loads numba's compilation cache, or compiles once). The tables are the embedded defaults
(measured from the mock robot: they hold a per-pose spread), else the real .sam tables.

A second figure per option is measured in CPU time on one thread (``robot-steps/CPU-s``): on a machine
other processes share, wall-clock rates mostly measure the sharing, CPU time much less so.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402

from benchmarks.simulator import rate, tables_for_benchmark  # noqa: E402
from simulator import Simulator, load_world, random_weights  # noqa: E402

MEASURED = {"sensors.noise.kind": "measured", "sensors.noise.amplitude": 0.05}
ENVELOPE = {**MEASURED, "sensors.noise_scale": 2.0, "sensors.gain_jitter": 0.1}
OPTIONS: tuple[tuple[str, dict, str], ...] = (
    ("paper world (uniform noise)", {}, "paper"),
    ("measured noise", MEASURED, "paper"),
    ("measured noise x 2, gain jitter 0.1", ENVELOPE, "paper"),
    ("delay on (30 ms)", {"controller.action_delay_ms": 30.0}, "paper"),
    ("obstacle world", {}, "obstacle"),
    ("obstacle world, measured noise, delay 30 ms", {**MEASURED, "controller.action_delay_ms": 30.0}, "obstacle"),
)


def cpu_rate(sim: Simulator, weights, repeats: int) -> float:
    """Best robot-steps per CPU-second on one thread (time.process_time)."""
    numba.set_num_threads(1)
    best = 0.0
    for k in range(repeats):
        t0 = time.process_time()
        sim.evaluate(weights, epochs=5, steps=500, seed=k + 1)
        best = max(best, weights.shape[0] * 5 * 500 / (time.process_time() - t0))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=int, default=2000, help="controllers per measurement")
    ap.add_argument("--repeats", type=int, default=3, help="measurements per figure (the best is printed)")
    args = ap.parse_args()

    tables = tables_for_benchmark()
    print(f"simulator options, tables: {tables.source}")
    weights = random_weights(args.robots, seed=12345)
    weights[:, 22:24] -= 10.0
    threads = numba.config.NUMBA_NUM_THREADS
    for label, changes, world in OPTIONS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # .sam tables: the measured noise's fallback warning
            sim = Simulator(tables, load_world(world).override(changes) if changes else load_world(world))
        t0 = time.perf_counter()
        sim.evaluate(weights[:2], epochs=1, steps=10, seed=0)
        first = time.perf_counter() - t0
        r, _ = rate(sim, weights, threads, args.repeats)
        print(f"simulator, {threads} threads, {label}: {r:.3g} robot-steps/s")
        print(f"simulator, 1 thread CPU time, {label}: {cpu_rate(sim, weights, args.repeats):.3g} robot-steps/CPU-s")
        if first > 2.0:
            print(f"simulator, {label}, first call (numba compile): {first:.1f} s")


if __name__ == "__main__":
    main()
