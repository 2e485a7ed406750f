"""The paper's architecture comparison: does a more complex network, or more sensors, make the task harder to evolve?

Nolfi & Parisi (1997), section 6 (:data:`PAPER_CLAIM`): "by increasing the complexity of the system on the control
side (by using more complex neural architecture, such as architectures with internal or recurrent units) or on the
body side (by allowing the neural network to rely on more sensors) makes the task harder rather than easier to
evolve and does not produce better performances." They give no figures for it.

The variants are the packaged experiment files ``evolve/experiments/architectures/*.toml`` (:data:`VARIANTS`, in
the report's order): the paper's experiment with only the ``[controller]`` changed. :func:`evolve_variants`
evolves each into ``RUNS/NAME/`` (resuming a run that is there, refusing one of another experiment), and
:func:`write_architecture_report` writes one report: the curves and the fresh test of every variant
(:func:`evolve.report.compare_runs`), the generations each needs to reach a fitness level, the paper's claim and,
for each complicated variant, whether our figures agree with it (:func:`verdict`, computed from the figures).
``make architectures`` (``khepera architectures``) does both into out/architectures/ and docs/architectures/.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np

from evolve.errors import ConfigError, EvolveError
from evolve.experiment import Experiment, load_experiment
from evolve.report import PAPER, Comparison, RunSummary, compare_runs
from evolve.run import Run
from khepera_common.checks import check_number, positive_int
from khepera_common.files import atomic_write_json, atomic_write_text, ensure_dir

__all__ = [
    "PAPER_CLAIM",
    "VARIANTS",
    "BASELINE",
    "REPORT_FORMAT",
    "REPORT_VERSION",
    "architecture_experiment_path",
    "architecture_experiments",
    "evolve_variants",
    "VariantFigures",
    "variant_figures",
    "verdict",
    "compare_means",
    "ArchitectureReport",
    "write_architecture_report",
]

PathLike = Union[str, Path]

PAPER_CLAIM = (
    "In addition we found that by increasing the complexity of the system on the control side (by using more "
    "complex neural architecture, such as architectures with internal or recurrent units) or on the body side (by "
    "allowing the neural network to rely on more sensors) makes the task harder rather than easier to evolve and "
    "does not produce better performances."
)
"""Nolfi & Parisi (1997), section 6 (Discussion), word for word."""

VARIANTS: tuple[str, ...] = ("perceptron", "hidden", "elman", "more_sensors", "more_sensors_hidden")
"""The packaged variants, in the report's order; the first is the paper's perceptron (:data:`BASELINE`)."""

BASELINE = "perceptron"
REPORT_FORMAT = "khepera-hil architecture comparison"
REPORT_VERSION = 1
PAPER_REPLICATES = 10
PAPER_GENERATIONS = 300
SMOOTH = 10
"""Generations of the moving average of the best fitness that :func:`variant_figures` compares with the level."""


def architecture_experiment_path(name: str) -> Path:
    """The packaged experiment file of a variant (``evolve/experiments/architectures/NAME.toml``)."""
    if name not in VARIANTS:
        raise ConfigError(f"unknown architecture variant {name!r} (known: {', '.join(VARIANTS)})")
    return Path(str(resources.files("evolve").joinpath("experiments", "architectures", f"{name}.toml")))


def architecture_experiments(names: Optional[Sequence[str]] = None) -> list[tuple[str, Experiment]]:
    """(name, experiment) of each variant (all of :data:`VARIANTS` by default), loaded and validated."""
    chosen = list(VARIANTS if names is None else names)
    if not chosen:
        raise ConfigError("no architecture variant chosen")
    return [(name, load_experiment(architecture_experiment_path(name))) for name in chosen]


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _open_or_create(directory: Path, exp: Experiment, date: str, command: str) -> Run:
    """The run of ``exp`` in ``directory``: the one there (checked to be this experiment), else a new one."""
    if not (directory / "run.json").exists():
        return Run.create(directory, exp.run_spec(date=date, command=command))
    run = Run.open(directory)
    want, have = _flat(exp.results_dict()), _flat(Experiment.of_spec(run.spec).results_dict())
    for key in sorted(set(want) | set(have)):
        if want.get(key) != have.get(key):
            raise EvolveError(
                f"{directory}: holds a run whose {key} is {have.get(key)!r}, not {want.get(key)!r} as asked; "
                "remove it or choose another runs folder"
            )
    if run.spec.tables.sha256 != exp.resolve_tables().sha256:
        raise EvolveError(f"{directory}: holds a run on other tables (sha256 differs); remove it or choose another")
    return run


def evolve_variants(
    runs: PathLike,
    *,
    names: Optional[Sequence[str]] = None,
    replicates: Optional[int] = None,
    generations: Optional[int] = None,
    epochs: Optional[int] = None,
    steps: Optional[int] = None,
    workers: int = 1,
    command: str = "",
    progress: Optional[Callable[[str, Any], None]] = None,
) -> list[Path]:
    """Evolve each variant into ``runs/NAME/`` (its experiment file, with the given fields overridden); a run
    already there is resumed from its checkpoints (a finished one costs nothing) if it is the same experiment.

    Each run is seeded by its experiment (seed 0, as the paper's): the same call gives the same runs.
    Returns the run folders, in the order of ``names``. ``progress(name, GenerationReport)`` sees every generation.
    """
    from evolve import make_evaluator

    workers = positive_int("workers", workers, error=EvolveError)
    options = {"replicates": replicates, "generations": generations, "epochs": epochs, "steps": steps}
    chosen = [(name, exp.with_options(options)) for name, exp in architecture_experiments(names)]
    root = ensure_dir(runs, error=EvolveError)
    date = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    runs_made = [(name, _open_or_create(root / name, exp, date, command)) for name, exp in chosen]  # check all first
    folders = []
    for name, run in runs_made:
        spec = run.spec
        evaluator = make_evaluator(
            spec.tables.tables,
            spec.world.json,
            spec.ga.epochs,
            spec.ga.steps,
            executor="local",
            workers=max(1, min(workers, spec.replicates)),
            architecture=spec.architecture,
        )
        with evaluator:
            run.execute(evaluator, progress=None if progress is None else (lambda rep, n=name: progress(n, rep)))
        folders.append(run.directory)
    return folders


@dataclass(frozen=True)
class VariantFigures:
    """One variant's figures in the report (means over its replicates; ``*_range``: their min and max)."""

    name: str
    architecture: str
    n_parameters: int
    replicates: int
    generations: int
    final_best: float
    final_best_range: tuple[float, float]
    final_mean: float
    test_fitness: float
    test_fitness_range: tuple[float, float]
    released_outside: float
    released_outside_range: tuple[float, float]
    released_outside_per_replicate: list[float]
    failed_grasps_pct: float
    released_inside_pct: float
    wall_grasps: float
    level_generations: list[Optional[int]]
    """Per replicate: the first generation whose best fitness (averaged over SMOOTH generations) reaches the level;
    None: never."""

    @property
    def reached(self) -> int:
        return sum(g is not None for g in self.level_generations)

    @property
    def median_level_generation(self) -> Optional[float]:
        """The median over the replicates, a replicate that never reached the level counting as later than all;
        None when half or more never reached it."""
        n = len(self.level_generations)
        if n == 0:
            return None
        vals = sorted(math.inf if g is None else g for g in self.level_generations)
        mid = vals[(n - 1) // 2] if n % 2 else (vals[n // 2 - 1] + vals[n // 2]) / 2
        return None if math.isinf(mid) else float(mid)

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["reached"] = self.reached
        out["median_level_generation"] = self.median_level_generation
        return out


def _smoothed(values: np.ndarray, width: int) -> np.ndarray:
    width = max(1, min(width, len(values)))
    return np.convolve(values, np.ones(width) / width, mode="valid")


def _final(values: np.ndarray, width: int) -> float:
    return float(np.mean(values[-max(1, min(width, len(values))) :]))


def variant_figures(name: str, rs: RunSummary, level: float) -> VariantFigures:
    """A variant's figures from its :class:`~evolve.report.RunSummary` (curves and fresh test) and the level."""
    bests = [np.asarray(s["best"], dtype=float) for s in rs.stats]
    means = [np.asarray(s["mean"], dtype=float) for s in rs.stats]
    finals = [_final(b, SMOOTH) for b in bests]
    level_gens: list[Optional[int]] = []
    for b in bests:
        sm = _smoothed(b, SMOOTH)
        hit = np.flatnonzero(sm >= level)
        # the smoothed value at index i covers generations i .. i+width-1: it is reached at the window's end
        level_gens.append(int(hit[0]) + min(SMOOTH, len(b)) - 1 if hit.size else None)
    test = [t.test_fitness for t in rs.tests]
    out = [t.metric("released_outside") for t in rs.tests]
    arch = rs.run.spec.architecture
    return VariantFigures(
        name=name,
        architecture=arch.describe(),
        n_parameters=arch.n_parameters,
        replicates=len(rs.stats),
        generations=min(len(b) for b in bests),
        final_best=float(np.mean(finals)),
        final_best_range=(float(min(finals)), float(max(finals))),
        final_mean=float(np.mean([_final(m, SMOOTH) for m in means])),
        test_fitness=float(np.mean(test)),
        test_fitness_range=(float(min(test)), float(max(test))),
        released_outside=float(np.mean(out)),
        released_outside_range=(float(min(out)), float(max(out))),
        released_outside_per_replicate=[float(v) for v in out],
        failed_grasps_pct=rs.summary["failed_grasps_pct"][0],
        released_inside_pct=rs.summary["released_inside_pct"][0],
        wall_grasps=rs.summary["wall_grasps"][0],
        level_generations=level_gens,
    )


def compare_means(a: Sequence[float], b: Sequence[float]) -> tuple[str, float, float]:
    """(``"higher"``, ``"lower"`` or ``"same"``, difference of the means a - b, its standard error): higher or
    lower only when the difference exceeds twice its standard error (Welch's, over the replicates)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size == 0 or y.size == 0:
        raise EvolveError("compare_means needs values on both sides")
    var = (x.var(ddof=1) / x.size if x.size > 1 else 0.0) + (y.var(ddof=1) / y.size if y.size > 1 else 0.0)
    d, se = float(x.mean() - y.mean()), float(math.sqrt(var))
    if abs(d) > 2 * se:
        return ("higher" if d > 0 else "lower"), d, se
    return "same", d, se


def verdict(variant: VariantFigures, baseline: VariantFigures) -> tuple[str, str]:
    """(agreement, sentence): does ``variant`` bear out the paper's claim against ``baseline``, from the figures?

    "Harder to evolve": a smaller share of its replicates reaches the level, or (the same share) they reach it
    later, by more than twice the difference's standard error (a replicate that never reaches it counts as
    reaching it at the end of its run). "No better performance": its fresh-test objects released outside per life
    are not higher than the baseline's by more than twice the standard error (:func:`compare_means`).
    agreement: ``"agrees"`` (both halves), ``"disagrees"`` (neither), ``"partly"`` (one of the two).
    """

    def gens(v: VariantFigures) -> list[float]:
        return [float(v.generations if g is None else g) for g in v.level_generations]

    def gen(v: VariantFigures) -> str:
        m = v.median_level_generation
        return "never (median)" if m is None else f"at generation {m:.0f} (median; mean {np.mean(gens(v)):.0f})"

    share_v = variant.reached / max(1, len(variant.level_generations))
    share_b = baseline.reached / max(1, len(baseline.level_generations))
    if share_v != share_b:
        speed = "harder" if share_v < share_b else "easier"
        why = "fewer replicates reach the level" if share_v < share_b else "more replicates reach the level"
    else:
        later, d, se = compare_means(gens(variant), gens(baseline))
        speed = {"higher": "harder", "lower": "easier", "same": "not distinguishable"}[later]
        n = round(abs(d))
        when = "later" if d > 0 else "earlier"
        why = f"{n} generation{'' if n == 1 else 's'} {when} on average, standard error {se:.0f}"
    perf, d, se = compare_means(variant.released_outside_per_replicate, baseline.released_outside_per_replicate)
    performance = {"higher": "better", "lower": "worse", "same": "not distinguishable"}[perf]
    harder, not_better = speed == "harder", performance != "better"
    agreement = "agrees" if harder and not_better else ("disagrees" if not harder and not not_better else "partly")
    words = {"agrees": "agree with", "disagrees": "contradict", "partly": "agree with one half of"}[agreement]
    sentence = (
        f"`{variant.name}` ({variant.architecture}): {variant.reached} of {len(variant.level_generations)} "
        f"replicates reach the level, {gen(variant)}, against the perceptron's {baseline.reached} of "
        f"{len(baseline.level_generations)}, {gen(baseline)}: to evolve, "
        + (f"{speed} ({why})" if speed != "not distinguishable" else f"not distinguishable from it ({why})")
        + f"; fresh test {variant.released_outside:.2f} objects out per life against "
        f"{baseline.released_outside:.2f} (difference {d:+.2f}, standard error {se:.2f}): "
        + (performance if performance != "not distinguishable" else "not distinguishable from it")
        + f". These figures {words} the paper's claim"
        + (
            " (harder to evolve, no better)."
            if agreement == "agrees"
            else (
                " (not harder to evolve, and better)."
                if agreement == "disagrees"
                else (" (no better, but not shown harder to evolve)." if not_better else " (harder, but better).")
            )
        )
    )
    return agreement, sentence


def _fresh(runs: Sequence[RunSummary], seeds: Sequence[int]) -> tuple[bool, int]:
    """Whether no test seed was an evaluation seed of any generation of any run; how many seeds were checked."""
    used: set[int] = set()
    for rs in runs:
        for s in rs.stats:
            used.update(int(v) for v in s["evaluation_seed"])
    return not used.intersection(seeds), len(used)


@dataclass(frozen=True)
class ArchitectureReport:
    """What :func:`write_architecture_report` wrote."""

    figures: list[VariantFigures]
    verdicts: list[tuple[str, str, str]]
    """(variant, agreement, sentence) for each variant but the baseline."""
    level: float
    markdown: Path
    data: Path
    comparison: Comparison
    preliminary: bool


def _here(text: str) -> str:
    """``text`` with this checkout's folder left out of its paths (the report is committed)."""
    return text.replace(str(Path(__file__).resolve().parents[1]) + "/", "")


def _cell(v: Optional[float], digits: int = 2, pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{digits}f}" + (" %" if pct else "")


def _table(figs: Sequence[VariantFigures], level: float) -> str:
    head = [
        "variant",
        "network",
        "parameters",
        "replicates x generations",
        "objects out per life (range)",
        "failed grasps",
        "releases inside",
        "wall grasps",
        "fresh-test fitness (range)",
        f"best fitness, last {SMOOTH} gen. (range)",
        f"mean fitness, last {SMOOTH} gen.",
        f"reach fitness {level:.2f}: replicates, median generation",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in figs:
        median = f.median_level_generation
        cells = [
            f"`{f.name}`",
            f.architecture.split(" (")[0],
            str(f.n_parameters),
            f"{f.replicates} x {f.generations}",
            f"{f.released_outside:.2f} ({f.released_outside_range[0]:.1f} - {f.released_outside_range[1]:.1f})",
            _cell(f.failed_grasps_pct, 1, True),
            _cell(f.released_inside_pct, 1, True),
            _cell(f.wall_grasps, 2),
            f"{f.test_fitness:.2f} ({f.test_fitness_range[0]:.2f} - {f.test_fitness_range[1]:.2f})",
            f"{f.final_best:.2f} ({f.final_best_range[0]:.2f} - {f.final_best_range[1]:.2f})",
            f"{f.final_mean:.2f}",
            f"{f.reached}/{len(f.level_generations)}, " + ("never" if median is None else f"{median:.0f}"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    paper = [
        "paper (perceptron, 10 runs)",
        "perceptron 5-4",
        "22",
        "10 x 300",
        f"{PAPER['released_outside']:.1f}",
        f"{PAPER['failed_grasps_pct']:.0f} %",
        f"{PAPER['released_inside_pct']:.0f} %",
        f"{PAPER['wall_grasps']:.0f}",
        "",
        "",
        "",
        "",
    ]
    lines.append("| " + " | ".join(paper) + " |")
    return "\n".join(lines) + "\n"


def write_architecture_report(
    run_dirs: Sequence[PathLike],
    out: PathLike,
    *,
    names: Optional[Sequence[str]] = None,
    seed: int = 0,
    trials: int = 4,
    epochs: int = 5,
    steps: int = 500,
    level_fraction: float = 0.5,
    command: str = "",
) -> ArchitectureReport:
    """One report of the variants' runs (the first is the baseline, the paper's perceptron) into ``out``:
    ``report.md``, ``architectures.json`` (format :data:`REPORT_FORMAT`, version :data:`REPORT_VERSION`) and the
    curves of :func:`~evolve.report.compare_runs` (``comparison_fitness.png``, ``comparison_released.png``, with its
    own ``comparison.md``).

    The fresh test: the best individual of each replicate's last generation, ``trials`` lives of ``epochs x steps``
    on simulator seeds ``seed .. seed + trials - 1`` (checked against every evaluation seed of the runs). The level:
    ``level_fraction`` of the baseline's best fitness (mean over its replicates of their last SMOOTH generations).
    """
    if len(run_dirs) < 2:
        raise EvolveError("the architecture report needs the baseline's run and at least one other")
    names = [Path(d).name for d in run_dirs] if names is None else list(names)
    if len(names) != len(run_dirs):
        raise EvolveError(f"{len(names)} names for {len(run_dirs)} runs")
    trials = positive_int("trials", trials, error=EvolveError)
    level_fraction = check_number("level_fraction", level_fraction, positive=True, maximum=1.0, error=EvolveError)
    out = ensure_dir(out, error=EvolveError)
    cmp = compare_runs(run_dirs, out, seed=seed, epochs=epochs, steps=steps, trials=trials)
    base_best = float(np.mean([_final(np.asarray(s["best"], dtype=float), SMOOTH) for s in cmp.runs[0].stats]))
    level = level_fraction * base_best
    figs = [variant_figures(n, rs, level) for n, rs in zip(names, cmp.runs, strict=True)]
    verdicts = [(f.name, *verdict(f, figs[0])) for f in figs[1:]]
    seeds = list(range(seed, seed + trials))
    fresh, checked = _fresh(cmp.runs, seeds)
    specs = [rs.run.spec for rs in cmp.runs]
    preliminary = any(f.replicates < PAPER_REPLICATES or f.generations < PAPER_GENERATIONS for f in figs)
    counts = {(f.replicates, f.generations) for f in figs}
    scale = ", ".join(f"{r} replicates x {g} generations" for r, g in sorted(counts))
    s0 = specs[0]
    md = ["# Architectures: the paper's comparison of networks and sensors", ""]
    if preliminary:
        md += [
            f"**Preliminary: {scale}, not the paper's {PAPER_REPLICATES} x {PAPER_GENERATIONS}.** Few replicates "
            "make every figure below uncertain; `make architectures` (10 replicates) gives the full comparison.",
            "",
        ]
    md += [
        "## The paper's claim",
        "",
        f"> {PAPER_CLAIM}",
        "",
        "Nolfi & Parisi (1997), section 6. They give no figures for it; this is the comparison run in the "
        "toolkit's simulator.",
        "",
        "## What was run",
        "",
        f"Each variant is a packaged experiment file, `evolve/experiments/architectures/NAME.toml`: the paper's "
        f"experiment (`paper.toml`) with only the controller changed. The same GA ({s0.ga.population} individuals, "
        f"the best {s0.ga.parents} make {s0.ga.offspring} copies, mutation rate {s0.ga.mutation_rate:g} per bit, "
        f"8-bit genes on [-{s0.ga.weight_range:g}, {s0.ga.weight_range:g}]), fitness, world "
        f"({s0.world.world.name}), tables ({_here(s0.tables.description)}, sha256 {s0.tables.sha256[:12]}...), lives "
        f"({s0.ga.epochs} epochs x {s0.ga.steps} steps) and seed ({s0.seed}) for all; {scale}.",
        "",
        *(f"- `{n}`: {spec.architecture.describe()}" for n, spec in zip(names, specs, strict=True)),
        "",
        "## Figures",
        "",
        f"Fresh test: the best individual of each replicate's last generation, {trials} "
        f"{'life' if trials == 1 else 'lives'} of {epochs} epochs x {steps} steps on simulator seeds "
        f"{seeds[0]}..{seeds[-1]}, the same starting positions for every variant"
        + (
            f" (none of them an evaluation seed of any generation: {checked} checked); "
            if fresh
            else " (**some of them were evaluation seeds of the runs: not fresh**); "
        )
        + "figures per life, means over the replicates, their range in brackets. Failed grasps are % of pick-up "
        "attempts, releases inside % of releases. Best and mean fitness: the best and the population's mean of each "
        f"generation, averaged over the last {SMOOTH} generations and the replicates. Level: "
        f"{level_fraction:g} x the perceptron's best fitness = {level:.2f}; a replicate reaches it at the first "
        f"generation where its best fitness, averaged over {SMOOTH} generations, is at least that.",
        "",
        _table(figs, level),
        "The paper's row: its section 5, the best of the last generation of its 10 runs, one life each (its "
        "perceptron has 22 parameters, 2 biases; ours 24, a bias for each of the 4 outputs).",
        "",
        "## Do our figures agree?",
        "",
        "A variant is called harder to evolve when fewer of its replicates reach the level than the perceptron's, "
        "or (as many) they reach it later on average by more than twice the difference's standard error (Welch's, "
        "over the replicates); better or worse when its fresh-test objects out per life differ from the "
        "perceptron's by more than twice the standard error, else not distinguishable. Both halves of the claim "
        "hold when it is harder to evolve and not better.",
        "",
        *(f"- {sentence}" for _, _, sentence in verdicts),
        "",
    ]
    agree = sum(a == "agrees" for _, a, _ in verdicts)
    md += [
        f"In all: {agree} of {len(verdicts)} variants bear out both halves of the claim"
        + (" (preliminary figures)." if preliminary else "."),
        "",
        "## Curves",
        "",
        *(f"![{p.stem}]({p.name})" for p in cmp.figures),
        "",
        "Mean over each variant's replicates; shaded: their range. `comparison.md` is `khepera report`'s table of "
        "the same runs.",
        "",
        "Made by"
        + (f" `{command}`" if command else " evolve.architectures.write_architecture_report")
        + "; runs: "
        + ", ".join(f"`{Path(d)}`" for d in run_dirs)
        + ".",
    ]
    path = atomic_write_text(out / "report.md", "\n".join(md) + "\n", error=EvolveError)
    data = atomic_write_json(
        out / "architectures.json",
        {
            "format": REPORT_FORMAT,
            "format_version": REPORT_VERSION,
            "claim": PAPER_CLAIM,
            "preliminary": preliminary,
            "test": {"seeds": seeds, "epochs": epochs, "steps": steps, "fresh": fresh},
            "level": {"fraction": level_fraction, "value": level, "smooth": SMOOTH},
            "variants": [
                {**f.to_dict(), "run": str(Path(d)), "fingerprint": spec.fingerprint, "seed": spec.seed}
                for f, d, spec in zip(figs, run_dirs, specs, strict=True)
            ],
            "verdicts": [{"variant": n, "agreement": a, "sentence": s} for n, a, s in verdicts],
            "command": command,
        },
        safe=True,
        error=EvolveError,
    )
    return ArchitectureReport(figs, verdicts, level, path, Path(data), cmp, preliminary)
