"""Evolution: wall time of one paper run and of 10 replicates, robot-steps per second, and the paper's test;
the same single run with CMA-ES and the OpenAI-ES (100 samples a generation each), with the re-evaluation of the
best, and with a 5-4-4 network.

Prints one figure a line, as ``name: value unit``. A paper run is 300 generations of 100 individuals x
5 epochs x 500 steps (75 million robot steps). The 10 replicates run on the default executor (local
worker processes, one per core); their best individuals of the last generation are then tested as in
the paper (one life of 5 x 500 steps each) and compared with its figures: 6.6 objects released outside,
2 % failed grasps, 10 % releases inside, no wall grasps.

Tables: the embedded default tables, else (while they are not generated) the real Evorobot sweeps in
``calibration.sam.default_samples_dir()`` ($KHEPERA_SAMPLES_DIR, else
../shared/data/evorobot-samples/salsa-farsa2). ``--generations`` and ``--replicates`` shorten the runs;
``--skip-optimizers`` leaves out the CMA-ES, OpenAI-ES, re-evaluation and 5-4-4 runs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibration.sam import default_samples_dir  # noqa: E402
from evolve import (  # noqa: E402
    CMAConfig,
    ControllerSpec,
    FitnessWeights,
    GAConfig,
    OpenAIESConfig,
    Run,
    RunSpec,
    make_evaluator,
    resolve_world,
)
from evolve.errors import EvolveError  # noqa: E402
from evolve.evaluator import cores  # noqa: E402
from evolve.report import METRICS, PAPER, paper_test, summarise  # noqa: E402
from evolve.sources import load_table_source, resolve_tables  # noqa: E402


def _tables():
    try:
        return resolve_tables(cwd=tempfile.gettempdir())  # not ./tables: the embedded defaults
    except EvolveError:
        samples = default_samples_dir()
        return load_table_source(samples, f"real Evorobot sweeps ({samples}); default tables not generated")


def _timed_run(folder: Path, spec: RunSpec, workers: int) -> float:
    run = Run.create(folder, spec)
    t0 = time.perf_counter()
    with make_evaluator(
        spec.tables.tables,
        spec.world.json,
        spec.ga.epochs,
        spec.ga.steps,
        workers=workers,
        architecture=spec.architecture,
    ) as ev:
        run.execute(ev)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=300)
    ap.add_argument("--replicates", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-single", action="store_true", help="only the replicates")
    ap.add_argument("--skip-optimizers", action="store_true", help="not the CMA-ES, OpenAI-ES, ... single runs")
    args = ap.parse_args()
    source = _tables()
    print(f"evolve, tables: {source.description}", file=sys.stderr)
    cfg = GAConfig(generations=args.generations)
    steps_per_run = cfg.population * cfg.epochs * cfg.steps * cfg.generations
    world = resolve_world()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_single:
            spec = RunSpec(seed=args.seed, replicates=1, ga=cfg, fitness=FitnessWeights(), tables=source, world=world)
            dt = _timed_run(Path(tmp) / "single", spec, workers=1)
            print(f"evolve, one run of {cfg.generations} generations (in-process, {cores()} cores): {dt:.1f} s")
            print(f"evolve, robot-steps per second in one run: {steps_per_run / dt / 1e6:.2f} M steps/s")
        if not args.skip_optimizers:
            from simulator.network import Architecture

            variants = {
                "cma-es": dict(optimizer=CMAConfig(popsize=100), controller=ControllerSpec(encoding="real")),
                "openai-es": dict(optimizer=OpenAIESConfig(samples=50), controller=ControllerSpec(encoding="real")),
                "ga with re-evaluation of the best 10 on 4 lives": dict(ga=cfg.replace(reevaluate=10)),
                "ga, 5-4-4 network": dict(controller=ControllerSpec(architecture=Architecture(hidden=4))),
            }
            for name, kw in variants.items():
                base = dict(seed=args.seed, replicates=1, ga=cfg, fitness=FitnessWeights(), tables=source, world=world)
                spec = RunSpec(**{**base, **kw})
                dt = _timed_run(Path(tmp) / name.replace(" ", "_").replace(",", ""), spec, workers=1)
                print(f"evolve, {name}, one run of {cfg.generations} generations (in-process): {dt:.1f} s")
        spec = RunSpec(
            seed=args.seed, replicates=args.replicates, ga=cfg, fitness=FitnessWeights(), tables=source, world=world
        )
        workers = min(cores(), args.replicates)
        dt = _timed_run(Path(tmp) / "replicates", spec, workers=workers)
        print(f"evolve, {args.replicates} replicates of {cfg.generations} generations ({workers} workers): {dt:.1f} s")
        print(
            f"evolve, robot-steps per second over the replicates: "
            f"{steps_per_run * args.replicates / dt / 1e6:.2f} M steps/s"
        )
        run = Run.open(Path(tmp) / "replicates")
        from evolve.genome import load_genome

        genomes = [load_genome(run.replicate_dir(r) / "best.json") for r in range(args.replicates)]
        summary = summarise(paper_test(run, genomes, seed=0))
        for key, label in METRICS:
            mean, lo, hi = summary[key]
            paper = "no figure" if PAPER[key] is None else f"{PAPER[key]:g}"
            unit = "%" if key.endswith("pct") else "per 2500 steps"
            print(
                f"evolve, best of last generation, {label} (mean of {args.replicates}; range {lo:.1f}-{hi:.1f}; "
                f"paper {paper}): {mean:.2f} {unit}"
            )


if __name__ == "__main__":
    main()
