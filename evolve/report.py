"""The report of a run: fitness and component curves, and the paper's test of the best individuals.

Section 5 of the paper tests "the best individual of the last generation" of each of the 10 runs for
one life of 5 epochs x 500 steps and reports, on average: 6.6 objects released outside the arena, 2 %
failed grasps, 10 % releases inside the arena, no wall grasps, crashes very infrequent. :func:`paper_test`
runs the same test in the simulator (on the run's own tables, world and network, checked by sha256), and
:func:`write_report` writes the curves (PNG) and the table (Markdown) beside each other.

:func:`compare_runs` puts several runs (of different optimizers, controllers or experiments) on one plot and one
table, each labelled by its experiment (``optimizer, network``) and folder, with the same fresh test for all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np

from evolve.errors import EvolveError
from evolve.fitness import COMPONENTS, fitness_of
from evolve.genome import Genome, load_genome
from evolve.run import Run, read_stats
from khepera_common.checks import positive_int
from khepera_common.files import atomic_write_text, ensure_dir

__all__ = [
    "PAPER",
    "METRICS",
    "Report",
    "ReplicateTest",
    "paper_test",
    "summarise",
    "write_report",
    "markdown_table",
    "plot_curves",
    "compare_runs",
    "Comparison",
    "RunSummary",
]

PathLike = Union[str, Path]

METRICS: tuple[tuple[str, str], ...] = (
    ("released_outside", "objects released outside"),
    ("failed_grasps_pct", "failed grasps (% of attempts)"),
    ("released_inside_pct", "releases inside (% of releases)"),
    ("wall_grasps", "wall grasps"),
    ("wall_contacts", "wall contacts"),
)
"""(key, label) of the test's figures, per life of epochs x steps."""

PAPER: dict[str, Optional[float]] = {
    "released_outside": 6.6,
    "failed_grasps_pct": 2.0,
    "released_inside_pct": 10.0,
    "wall_grasps": 0.0,
    "wall_contacts": None,  # "very unfrequently"; no figure
}
"""Nolfi & Parisi, section 5: averages over the best individuals of their 10 runs (5 x 500 steps)."""


@dataclass(frozen=True)
class ReplicateTest:
    """The test of one replicate's best individual (figures per life of ``epochs x steps``)."""

    replicate: int
    generation: int
    fitness: float
    events: dict[str, float]
    test_fitness: float = math.nan
    """The fitness on the test's lives (the run's fitness formula), averaged over them; NaN if not computed."""

    def metric(self, key: str) -> float:
        """One of :data:`METRICS` (NaN for a ratio with nothing to divide)."""
        e = self.events
        if key == "released_outside":
            return e["release_outside"]
        if key == "failed_grasps_pct":
            return 100.0 * e["pickup_nothing"] / e["pickup_attempt"] if e["pickup_attempt"] else math.nan
        if key == "released_inside_pct":
            n = e["release_inside"] + e["release_outside"]
            return 100.0 * e["release_inside"] / n if n else math.nan
        if key == "wall_grasps":
            return e["wall_grasp"]
        if key == "wall_contacts":
            return e["wall_contact"]
        raise EvolveError(f"unknown metric {key!r}")


def paper_test(
    run: Run, genomes: Sequence[Genome], *, seed: int = 0, epochs: int = 5, steps: int = 500, trials: int = 1
) -> list[ReplicateTest]:
    """Test each genome in the run's simulator: ``trials`` lives of ``epochs x steps``, events averaged per life.

    Life t of every genome uses simulator seed ``seed + t`` (all genomes meet the same starting positions).
    """
    from simulator import Simulator

    trials = positive_int("trials", trials, error=EvolveError)
    spec = run.spec
    for g in genomes:
        if g.architecture != spec.architecture:
            raise EvolveError(
                f"a genome of a {g.architecture.describe()} in a run of a {spec.architecture.describe()} "
                f"(replicate {g.provenance.get('replicate', '?')})"
            )
    sim = Simulator(spec.tables.tables, spec.world.world, n_robots=1, architecture=spec.architecture)
    weights = np.stack([g.weights for g in genomes])
    totals: dict[str, np.ndarray] = {}
    fitness = np.zeros(len(genomes))
    for t in range(trials):
        res = sim.evaluate(
            weights, epochs=epochs, steps=steps, seed=seed + t, stream_ids=np.zeros(len(genomes), dtype=np.int64)
        )
        for k, v in res.totals().items():
            totals[k] = totals.get(k, 0.0) + v.astype(np.float64)
        fitness += fitness_of(res, spec.fitness_kind, spec.fitness).total
    out = []
    for i, g in enumerate(genomes):
        prov = g.provenance
        out.append(
            ReplicateTest(
                replicate=int(prov.get("replicate", i)),
                generation=int(prov.get("generation", -1)),
                fitness=float(prov.get("fitness", math.nan)),
                events={k: float(v[i]) / trials for k, v in totals.items()},
                test_fitness=float(fitness[i]) / trials,
            )
        )
    return out


def summarise(tests: Sequence[ReplicateTest]) -> dict[str, tuple[float, float, float]]:
    """Metric -> (mean, min, max) over the replicates (ratios: over those where they are defined)."""
    out = {}
    for key, _ in METRICS:
        vals = np.array([t.metric(key) for t in tests], dtype=float)
        vals = vals[np.isfinite(vals)]
        out[key] = (float(vals.mean()), float(vals.min()), float(vals.max())) if vals.size else (math.nan,) * 3
    return out


def _num(v: Optional[float], pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.1f}" + (" %" if pct else "")


def markdown_table(
    tests: Sequence[ReplicateTest], summary: dict[str, tuple[float, float, float]], *, epochs: int, steps: int
) -> str:
    """The test table: one row per replicate, then mean, range and the paper's figures."""
    head = ["replicate", "generation", "fitness"] + [label for _, label in METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in tests:
        cells = [f"rep{t.replicate:02d}", str(t.generation), f"{t.fitness:.2f}"]
        cells += [_num(t.metric(k), k.endswith("pct")) for k, _ in METRICS]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("| **mean** | | | " + " | ".join(_num(summary[k][0], k.endswith("pct")) for k, _ in METRICS) + " |")
    lines.append(
        "| range | | | " + " | ".join(f"{_num(summary[k][1])} - {_num(summary[k][2])}" for k, _ in METRICS) + " |"
    )
    paper = [_num(PAPER[k], k.endswith("pct")) if PAPER[k] is not None else '"very unfrequent"' for k, _ in METRICS]
    lines.append("| paper (mean of 10) | 299 | | " + " | ".join(paper) + " |")
    return "\n".join(lines) + f"\n\nPer life of {epochs} epochs x {steps} steps.\n"


def plot_curves(stats: Sequence[dict[str, np.ndarray]], out: PathLike) -> list[Path]:
    """``fitness.png``, ``components.png`` and ``released.png`` in ``out`` from the replicates' stats.csv
    (:func:`evolve.run.read_stats`); returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    written = []
    n = min(len(s["generation"]) for s in stats)
    gens = np.arange(n)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, s in enumerate(stats):
        ax.plot(
            s["generation"],
            s["best"],
            color="tab:blue",
            alpha=0.25,
            lw=0.8,
            label="best (each replicate)" if k == 0 else None,
        )
        ax.plot(
            s["generation"],
            s["mean"],
            color="tab:orange",
            alpha=0.25,
            lw=0.8,
            label="mean (each replicate)" if k == 0 else None,
        )
    if n:
        best = np.stack([s["best"][:n] for s in stats])
        mean = np.stack([s["mean"][:n] for s in stats])
        ax.plot(gens, best.mean(axis=0), color="tab:blue", lw=2, label="best, pooled mean")
        ax.plot(gens, mean.mean(axis=0), color="tab:orange", lw=2, label="mean, pooled mean")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.set_title(f"Fitness ({len(stats)} replicates)")
    ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    path = out / "fitness.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for c in COMPONENTS:
        if n:
            best = np.stack([s[f"best_{c}"][:n] for s in stats]).mean(axis=0)
            mean = np.stack([s[f"mean_{c}"][:n] for s in stats]).mean(axis=0)
            axes[0].plot(gens, best, lw=1.5, label=c)
            axes[1].plot(gens, mean, lw=1.5, label=c)
    axes[0].set_title("best individual: weighted components (pooled mean)")
    axes[1].set_title("population mean: weighted components (pooled mean)")
    for ax in axes:
        ax.set_xlabel("generation")
        ax.set_ylabel("weight x measure")
        ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    path = out / "components.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for s in stats:
        ax.plot(s["generation"], s["best_count_release_outside"], lw=0.8, alpha=0.6)
    if n:
        ax.plot(
            gens,
            np.stack([s["best_count_release_outside"][:n] for s in stats]).mean(axis=0),
            color="k",
            lw=2,
            label="pooled mean",
        )
        ax.legend(loc="upper left", fontsize="small")
    ax.set_xlabel("generation")
    ax.set_ylabel("objects released outside (best individual, one life)")
    ax.set_title("Objects released outside during evolution")
    fig.tight_layout()
    path = out / "released.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` produced."""

    tests: list[ReplicateTest]
    summary: dict[str, tuple[float, float, float]]
    markdown: Path
    figures: list[Path]
    unfinished: list[int]


def write_report(
    run_dir: PathLike,
    out: PathLike,
    *,
    tables: Optional[PathLike] = None,
    seed: int = 0,
    epochs: int = 5,
    steps: int = 500,
    trials: int = 1,
) -> Report:
    """Curves and the test table of a run (see the module docstring); returns what was written."""
    run = Run.open(run_dir, tables=tables)
    out = ensure_dir(out, error=EvolveError)
    stats, genomes, unfinished = [], [], []
    for r in range(run.spec.replicates):
        folder = run.replicate_dir(r)
        if not (folder / "best.json").exists():
            raise EvolveError(f"{folder}: no best.json yet (the replicate has not finished a generation)")
        s = read_stats(folder / "stats.csv")
        stats.append(s)
        genomes.append(load_genome(folder / "best.json"))
        if len(s["generation"]) < run.spec.ga.generations:
            unfinished.append(r)
    tests = paper_test(run, genomes, seed=seed, epochs=epochs, steps=steps, trials=trials)
    summary = summarise(tests)
    figures = plot_curves(stats, out)
    md = [
        f"# Report of run `{run.spec.name or Path(run_dir).name}`",
        "",
        f"Seed {run.spec.seed}, {run.spec.replicates} replicates x {run.spec.ga.generations} generations, "
        f"population {run.spec.ga.population}, mutation rate {run.spec.ga.mutation_rate:g}, "
        f"elitism {'on' if run.spec.ga.elitism else 'off'}.",
        "",
        f"Tables: {run.spec.tables.description} (sha256 {run.spec.tables.sha256[:16]}...). "
        f"World: {run.spec.world.world.name}.",
        "",
        "Fitness weights: " + ", ".join(f"{k} {v:g}" for k, v in run.spec.fitness.to_dict().items()) + ".",
        "",
    ]
    if unfinished:
        md += [
            "**Unfinished replicates** (best of their latest generation tested): "
            + ", ".join(f"rep{r:02d}" for r in unfinished),
            "",
        ]
    md += [
        "## Test of the best individual of the last generation",
        "",
        f"Simulator seed {seed}"
        + (f" .. {seed + trials - 1} ({trials} lives, averaged)" if trials > 1 else "")
        + "; the same starting positions for every replicate.",
        "",
        markdown_table(tests, summary, epochs=epochs, steps=steps),
        "## Curves",
        "",
    ]
    md += [f"![{p.stem}]({p.name})" for p in figures]
    path = atomic_write_text(out / "report.md", "\n".join(md) + "\n", error=EvolveError)
    return Report(tests=tests, summary=summary, markdown=path, figures=figures, unfinished=unfinished)


@dataclass(frozen=True)
class RunSummary:
    """One run of a comparison: its label, its replicates' curves and the fresh test of their best."""

    directory: Path
    label: str
    run: Run
    stats: list[dict[str, np.ndarray]]
    tests: list[ReplicateTest]
    summary: dict[str, tuple[float, float, float]]

    @property
    def test_fitness(self) -> tuple[float, float, float]:
        """(mean, min, max) of the fresh test's fitness over the replicates."""
        vals = np.array([t.test_fitness for t in self.tests], dtype=float)
        return float(vals.mean()), float(vals.min()), float(vals.max())


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare_runs` produced."""

    runs: list[RunSummary]
    markdown: Path
    figures: list[Path]


def _run_summary(
    run_dir: PathLike, tables: Optional[PathLike], seed: int, epochs: int, steps: int, trials: int
) -> RunSummary:
    run = Run.open(run_dir, tables=tables)
    stats, genomes = [], []
    for r in range(run.spec.replicates):
        folder = run.replicate_dir(r)
        if not (folder / "best.json").exists():
            raise EvolveError(f"{folder}: no best.json yet (the replicate has not finished a generation)")
        stats.append(read_stats(folder / "stats.csv"))
        genomes.append(load_genome(folder / "best.json"))
    tests = paper_test(run, genomes, seed=seed, epochs=epochs, steps=steps, trials=trials)
    name = run.spec.name or Path(run_dir).name
    label = f"{run.spec.label} ({name})"
    return RunSummary(Path(run_dir), label, run, stats, tests, summarise(tests))


def _plot_comparison(runs: Sequence[RunSummary], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for name, column, ylabel, title in (
        ("comparison_fitness.png", "best", "fitness of the best individual", "Best fitness (mean over replicates)"),
        (
            "comparison_released.png",
            "best_count_release_outside",
            "objects released outside (best, its own life)",
            "Objects released outside during evolution (mean over replicates)",
        ),
    ):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for k, rs in enumerate(runs):
            n = min(len(s["generation"]) for s in rs.stats)
            if not n:
                continue
            values = np.stack([s[column][:n] for s in rs.stats]).astype(float)
            colour = colours[k % len(colours)]
            ax.plot(np.arange(n), values.mean(axis=0), color=colour, lw=2, label=rs.label)
            if len(rs.stats) > 1:
                ax.fill_between(np.arange(n), values.min(axis=0), values.max(axis=0), color=colour, alpha=0.12)
        ax.set_xlabel("generation")
        ax.set_ylabel(ylabel)
        ax.set_title(title + "; shaded: the replicates' range")
        ax.legend(loc="upper left", fontsize="small")
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def comparison_table(runs: Sequence[RunSummary], *, epochs: int, steps: int, trials: int) -> str:
    """One row per run: the experiment's label, replicates x generations, evaluations, the fresh test."""
    head = ["run", "replicates x generations", "evaluations per generation", "fresh-test fitness (range)"]
    head += [label for _, label in METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for rs in runs:
        spec = rs.run.spec
        done = min(len(s["generation"]) for s in rs.stats)
        mean, lo, hi = rs.test_fitness
        cells = [rs.label, f"{spec.replicates} x {done}", str(spec.population), f"{mean:.3f} ({lo:.3f} - {hi:.3f})"]
        cells += [
            f"{_num(rs.summary[k][0], k.endswith('pct'))} ({_num(rs.summary[k][1])} - {_num(rs.summary[k][2])})"
            for k, _ in METRICS
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return (
        "\n".join(lines)
        + f"\n\nThe best individual of each replicate's last generation, {trials} fresh "
        + f"{'life' if trials == 1 else 'lives'} of {epochs} epochs x {steps} steps (the same starting positions "
        + "for every run and replicate); mean over the replicates, their range in brackets. The fitness is each "
        + "run's own formula (its experiment's fitness kind).\n"
    )


def compare_runs(
    run_dirs: Sequence[PathLike],
    out: PathLike,
    *,
    tables: Optional[PathLike] = None,
    seed: int = 0,
    epochs: int = 5,
    steps: int = 500,
    trials: int = 1,
) -> Comparison:
    """Several runs on one plot and one table (see the module docstring); the same fresh test for each."""
    if len(run_dirs) < 1:
        raise EvolveError("compare_runs needs at least one run folder")
    trials = positive_int("trials", trials, error=EvolveError)
    runs = [_run_summary(d, tables, seed, epochs, steps, trials) for d in run_dirs]
    out = ensure_dir(out, error=EvolveError)
    figures = _plot_comparison(runs, out)
    md = [
        "# Comparison of runs",
        "",
        *(
            f"- `{rs.directory.name}`: {rs.label}; {rs.run.spec.world.world.name} world, tables "
            f"{rs.run.spec.tables.sha256[:12]}..., fitness {rs.run.spec.fitness_kind}, seed {rs.run.spec.seed}"
            + (
                f"; experiment {rs.run.spec.experiment.get('name')!r}"
                if rs.run.spec.experiment and rs.run.spec.experiment.get("name")
                else ""
            )
            for rs in runs
        ),
        "",
        "## Fresh test of the best individuals",
        "",
        comparison_table(runs, epochs=epochs, steps=steps, trials=trials),
        "## Curves",
        "",
        *(f"![{p.stem}]({p.name})" for p in figures),
    ]
    path = atomic_write_text(out / "comparison.md", "\n".join(md) + "\n", error=EvolveError)
    return Comparison(runs=runs, markdown=path, figures=figures)
