"""A run: several replicates of the GA, their files, checkpoints and resumption.

Layout of a run folder (docs/evolution.md, "Run folder")::

    RUN_DIR/run.json                  the manifest: seed, replicates, GA and fitness settings, controller,
                                      optimizer, tables (folder and sha256 of each file), world (data and
                                      sha256), the resolved experiment, date, command
    RUN_DIR/experiment.toml           the resolved experiment (khepera evolve --experiment runs it again)
    RUN_DIR/rep00/stats.csv           one row per generation (columns :data:`STATS_COLUMNS`)
    RUN_DIR/rep00/genomes/gen0000.json  the best individual of each generation (genome.json format)
    RUN_DIR/rep00/best.json           the best individual of the latest generation (the last one, once done)
    RUN_DIR/rep00/checkpoint.json     the optimizer's state for the next generation and the generator state

Per generation of a replicate, the files are written in this order: the genome, best.json, the stats
row, then the checkpoint (atomically: temporary file + rename). A run killed at any point resumes from
the last checkpoint; the rows and genomes of later generations are rewritten identically, so the folder
ends up byte-identical to an uninterrupted run's (a test checks it).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Union

import numpy as np

from evolve import ga, optimizers
from evolve.architecture import ControllerSpec
from evolve.config import FITNESS_KINDS, CMAConfig, FitnessWeights, GAConfig, OpenAIESConfig
from evolve.errors import CheckpointError, ConfigError, EvolveError
from evolve.evaluator import Evaluator
from evolve.fitness import COMPONENTS, PENALTIES, Fitness, fitness_of
from evolve.genome import Genome, load_genome
from evolve.sources import TableSource, WorldSource, reload_tables, world_from_record
from khepera_common.files import atomic_write_json, atomic_write_text, ensure_dir, read_csv_records, read_json

if TYPE_CHECKING:  # pandas is imported where stats.csv is read and written (it takes a while to import)
    import pandas as pd

__all__ = [
    "RUN_FORMAT",
    "RUN_VERSION",
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "STATS_COLUMNS",
    "RunSpec",
    "GenerationReport",
    "Run",
    "replicate_name",
    "read_stats",
    "load_stats",
]

RUN_FORMAT = "khepera-hil run"
RUN_VERSION = 2
RUN_READS = (1, 2)  # version 1: before experiments (the paper's perceptron, the GA, the paper's fitness)
CHECKPOINT_FORMAT = "khepera-hil checkpoint"
CHECKPOINT_VERSION = 1
PathLike = Union[str, Path]

_PARTS = COMPONENTS + PENALTIES
_EVENTS = (
    "pickup_attempt",
    "pickup_success",
    "pickup_nothing",
    "wall_grasp",
    "release_outside",
    "release_inside",
    "wall_contact",
    "target_displaced",
)
STATS_COLUMNS: tuple[str, ...] = (
    ("generation", "evaluation_seed", "best", "mean", "std", "median", "worst", "best_index")
    + tuple(f"best_{p}" for p in _PARTS)
    + tuple(f"mean_{p}" for p in _PARTS)
    + tuple(f"best_count_{e}" for e in _EVENTS)
)
"""Columns of stats.csv: fitness statistics, the best individual's contributions (weight x measure,
``best_<component>``), the population's mean contributions (``mean_<component>``), and the best
individual's event counts over its life (``best_count_<event>``)."""


def replicate_name(r: int) -> str:
    """The folder of replicate r: ``rep00``, ``rep01``, ..."""
    return f"rep{r:02d}"


_STATS_INTS: frozenset[str] = frozenset(
    name
    for name in STATS_COLUMNS
    if name in ("generation", "evaluation_seed", "best_index") or name.startswith("best_count_")
)
"""The integer columns of stats.csv (int64); the others are float64, written with ``repr`` (exact)."""


def _stats_frame(rows: list[list[Any]]) -> "pd.DataFrame":
    """stats.csv rows (values in :data:`STATS_COLUMNS` order) as a DataFrame with the file's dtypes."""
    import pandas as pd

    columns = list(zip(*rows, strict=False)) if rows else [()] * len(STATS_COLUMNS)
    return pd.DataFrame(
        {
            name: np.array(values, dtype=np.int64 if name in _STATS_INTS else np.float64)
            for name, values in zip(STATS_COLUMNS, columns, strict=False)
        }
    )


def _stats_text(rows: list[list[Any]], *, header: bool) -> str:
    """The stats.csv text of ``rows``: floats as ``repr`` (shortest exact), integers as integers."""
    return _stats_frame(rows).to_csv(
        header=header, index=False, lineterminator="\n", float_format=lambda v: repr(float(v))
    )


@dataclass(frozen=True)
class RunSpec:
    """What a run is: everything that determines its results, plus when and how it was started.

    ``ga`` holds what every optimizer uses (generations, epochs, steps, seed mode, re-evaluation) and the GA's
    own settings; ``optimizer`` is None for the GA, else a :class:`~evolve.config.CMAConfig` or
    :class:`~evolve.config.OpenAIESConfig`. ``controller`` (default: the paper's perceptron, 8-bit genes)
    is the network and its encoding; ``fitness_kind`` ``"paper"`` (``fitness``'s weights) or
    ``"obstacle_avoidance"``. ``experiment`` is the resolved experiment (:mod:`evolve.experiment`), recorded
    in run.json and experiment.toml, not part of the fingerprint (everything in it that matters is above).
    """

    seed: int
    replicates: int
    ga: GAConfig
    fitness: FitnessWeights
    tables: TableSource
    world: WorldSource
    date: str = ""
    command: str = ""
    name: str = ""
    controller: Optional[ControllerSpec] = None
    optimizer: Union[CMAConfig, OpenAIESConfig, None] = None
    fitness_kind: str = "paper"
    experiment: Optional[Mapping[str, Any]] = None

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise EvolveError(f"seed must be a non-negative integer, got {self.seed!r}")
        if isinstance(self.replicates, bool) or not isinstance(self.replicates, int) or not 1 <= self.replicates <= 100:
            raise EvolveError(f"replicates must be an integer 1..100, got {self.replicates!r}")
        if not isinstance(self.ga, GAConfig) or not isinstance(self.fitness, FitnessWeights):
            raise EvolveError("RunSpec needs a GAConfig and FitnessWeights")
        if self.controller is None:
            object.__setattr__(self, "controller", ControllerSpec())
        if not isinstance(self.controller, ControllerSpec):
            raise EvolveError(f"controller must be a ControllerSpec, got {type(self.controller).__name__}")
        kind = optimizers.optimizer_kind(self.optimizer)
        need = "8bit" if kind == "ga" else "real"
        if self.controller.encoding != need:
            raise ConfigError(
                f"optimizer {kind} evolves {need} genes; controller.encoding is {self.controller.encoding!r}"
            )
        if self.fitness_kind not in FITNESS_KINDS:
            raise ConfigError(f"fitness kind must be one of {', '.join(FITNESS_KINDS)}, got {self.fitness_kind!r}")
        if self.ga.reevaluate > self.population:
            raise ConfigError(
                f"reevaluate must be at most the population ({self.population}), got {self.ga.reevaluate}"
            )

    @property
    def optimizer_kind(self) -> str:
        """``"ga"``, ``"cma"`` or ``"openai-es"``."""
        return optimizers.optimizer_kind(self.optimizer)

    @property
    def population(self) -> int:
        """Individuals per generation (the GA's parents x offspring, or the optimizer's)."""
        return self.ga.population if self.optimizer is None else self.optimizer.population

    @property
    def n_parameters(self) -> int:
        return self.controller.n_parameters  # type: ignore[union-attr]

    @property
    def architecture(self) -> Any:
        """The network the simulator runs (:class:`simulator.network.Architecture`)."""
        return self.controller.architecture  # type: ignore[union-attr]

    @property
    def label(self) -> str:
        """``optimizer, network`` for reports, e.g. ``ga, perceptron 5-4``."""
        return f"{self.optimizer_kind}, {self.controller.label}"  # type: ignore[union-attr]

    def stream_ids(self) -> np.ndarray:
        """The simulator stream id of each individual: all 0 (``shared``) or 0..n-1 (``individual``)."""
        if self.ga.seed_mode == "shared":
            return np.zeros(self.population, dtype=np.int64)
        return np.arange(self.population, dtype=np.int64)

    def optimizer_dict(self) -> dict[str, Any]:
        """``{"kind": ..., settings}`` (run.json, genome provenance)."""
        return {"kind": self.optimizer_kind, **({} if self.optimizer is None else self.optimizer.to_dict())}

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what determines the results (seed, settings, tables, world), not date or command.

        A run of the paper's perceptron, GA and fitness without re-evaluation has the fingerprint it had before
        controllers, optimizers and fitness kinds were added (so such runs resume); the others add them.
        """
        data: dict[str, Any] = {
            "seed": self.seed,
            "ga": self.ga.fingerprint_dict(),
            "fitness": self.fitness.to_dict(),
            "tables": self.tables.sha256,
            "world": self.world.json,
        }
        if not self.controller.is_paper:  # type: ignore[union-attr]
            data["controller"] = self.controller.to_dict()  # type: ignore[union-attr]
        if self.optimizer is not None:
            data["optimizer"] = self.optimizer_dict()
        if self.fitness_kind != "paper":
            data["fitness_kind"] = self.fitness_kind
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()

    def manifest(self) -> dict[str, Any]:
        """The run.json object."""
        from evolve import __version__

        return {
            "format": RUN_FORMAT,
            "format_version": RUN_VERSION,
            "name": self.name,
            "seed": self.seed,
            "replicates": self.replicates,
            "replicate_seeds": "replicate r uses numpy PCG64(SeedSequence(seed).spawn(r + 1)[r])",
            "ga": self.ga.to_dict(),
            "fitness": self.fitness.to_dict(),
            "fitness_kind": self.fitness_kind,
            "controller": self.controller.to_dict(),  # type: ignore[union-attr]
            "optimizer": self.optimizer_dict(),
            "tables": self.tables.to_dict(),
            "world": self.world.to_dict(),
            "experiment": copy.deepcopy(dict(self.experiment)) if self.experiment is not None else None,
            "date": self.date,
            "command": self.command,
            "toolkit": f"khepera-hil {__version__}",
            "fingerprint": self.fingerprint,
        }


@dataclass(frozen=True)
class GenerationReport:
    """What one finished generation of one replicate tells the progress display."""

    replicate: int
    generation: int
    generations: int
    evaluation_seed: int
    best: float
    mean: float
    std: float
    contributions: dict[str, float]
    events: dict[str, int]
    elapsed_s: float
    done_generations: int
    total_generations: int

    @property
    def generations_per_s(self) -> float:
        """Generations (all replicates together) finished per second in this session."""
        return self.done_generations / self.elapsed_s if self.elapsed_s > 0 else math.nan


@dataclass
class _Replicate:
    index: int
    folder: Path
    search: optimizers.Search = field(repr=False)
    genes: Optional[np.ndarray] = field(default=None, repr=False)  # the generation being evaluated

    @property
    def stats(self) -> Path:
        return self.folder / "stats.csv"

    @property
    def checkpoint(self) -> Path:
        return self.folder / "checkpoint.json"

    @property
    def genomes(self) -> Path:
        return self.folder / "genomes"


class Run:
    """A run folder and its spec. Make one with :meth:`create` or :meth:`open`; run it with :meth:`execute`."""

    def __init__(self, directory: PathLike, spec: RunSpec) -> None:
        self.directory = Path(directory)
        self.spec = spec

    # -- creation and opening -------------------------------------------------------------------------

    @classmethod
    def create(cls, directory: PathLike, spec: RunSpec) -> "Run":
        """Start a new run in ``directory`` (created; it must not hold a run already)."""
        directory = Path(directory)
        if (directory / "run.json").exists():
            raise EvolveError(
                f"{directory}: already holds a run (run.json); continue it with --resume or choose another --out"
            )
        if directory.exists() and not directory.is_dir():
            raise EvolveError(f"{directory}: exists and is not a folder")
        ensure_dir(directory, error=EvolveError)
        if not spec.name:
            spec = dataclasses.replace(spec, name=directory.name)
        atomic_write_json(directory / "run.json", spec.manifest(), error=EvolveError)
        if spec.experiment is not None:
            from evolve.experiment import experiment_toml

            atomic_write_text(directory / "experiment.toml", experiment_toml(spec.experiment), error=EvolveError)
        return cls(directory, spec)

    @classmethod
    def open(cls, directory: PathLike, tables: Optional[PathLike] = None) -> "Run":
        """An existing run (to resume or report), with its tables checked against run.json's sha256."""
        directory = Path(directory)
        if not directory.is_dir():
            raise EvolveError(f"{directory}: run folder not found")
        path = directory / "run.json"
        data = read_json(path, "run manifest", error=CheckpointError)
        where = str(path)
        if not isinstance(data, dict) or data.get("format") != RUN_FORMAT:
            raise CheckpointError(f"{where}: not a khepera-hil run manifest")
        version = data.get("format_version")
        if version not in RUN_READS:
            raise CheckpointError(
                f"{where}: format_version {version!r} is not one this toolkit reads ({', '.join(map(str, RUN_READS))})"
            )
        try:
            cfg = GAConfig.from_dict(data.get("ga"), where=f"{where} ga")
            fw = FitnessWeights.from_dict(data.get("fitness"), where=f"{where} fitness")
            controller = (
                ControllerSpec.from_dict(data["controller"], where=f"{where} controller")
                if version >= 2
                else ControllerSpec()
            )
            optimizer = _optimizer_from_record(data.get("optimizer") if version >= 2 else None, where)
        except EvolveError as exc:
            raise CheckpointError(str(exc)) from None
        experiment = data.get("experiment") if version >= 2 else None
        if experiment is not None and not isinstance(experiment, dict):
            raise CheckpointError(f"{where}: 'experiment' must be an object")
        source = reload_tables(data.get("tables"), tables, where)
        world = world_from_record(data.get("world"), where)
        try:
            spec = RunSpec(
                seed=data.get("seed"),
                replicates=data.get("replicates"),
                ga=cfg,
                fitness=fw,
                tables=source,
                world=world,
                date=str(data.get("date", "")),
                command=str(data.get("command", "")),
                name=str(data.get("name", "")),
                controller=controller,
                optimizer=optimizer,
                fitness_kind=str(data.get("fitness_kind", "paper")) if version >= 2 else "paper",
                experiment=experiment,
            )
        except EvolveError as exc:
            raise CheckpointError(f"{where}: {exc}") from None
        if data.get("fingerprint") != spec.fingerprint:
            raise CheckpointError(f"{where}: fingerprint does not match its settings (edited by hand?)")
        return cls(directory, spec)

    # -- state ----------------------------------------------------------------------------------------

    def replicate_dir(self, r: int) -> Path:
        return self.directory / replicate_name(r)

    def _load_checkpoint(self, r: int) -> optimizers.Search:
        path = self.replicate_dir(r) / "checkpoint.json"
        spec, cfg = self.spec, self.spec.ga
        if not path.exists():
            return optimizers.start(cfg, spec.optimizer, spec.seed, r, spec.n_parameters)
        data = read_json(path, "checkpoint", error=CheckpointError)
        where = str(path)
        if (
            not isinstance(data, dict)
            or data.get("format") != CHECKPOINT_FORMAT
            or data.get("format_version") != CHECKPOINT_VERSION
        ):
            raise CheckpointError(f"{where}: corrupt checkpoint (not a {CHECKPOINT_FORMAT} v{CHECKPOINT_VERSION})")
        if data.get("replicate") != r or data.get("fingerprint") != spec.fingerprint:
            raise CheckpointError(f"{where}: checkpoint of another run or replicate")
        if data.get("optimizer", "ga") != spec.optimizer_kind:
            raise CheckpointError(f"{where}: checkpoint of another optimizer ({data.get('optimizer')!r})")
        g = data.get("generation")
        if isinstance(g, bool) or not isinstance(g, int) or not 0 <= g <= cfg.generations:
            raise CheckpointError(f"{where}: corrupt checkpoint (generation {g!r} not in 0..{cfg.generations})")
        return optimizers.restore(data, g, cfg, spec.optimizer, spec.seed, r, spec.n_parameters, where)

    def _write_checkpoint(self, rep: _Replicate) -> None:
        search = rep.search
        head: dict[str, Any] = {
            "format": CHECKPOINT_FORMAT,
            "format_version": CHECKPOINT_VERSION,
            "replicate": rep.index,
            "fingerprint": self.spec.fingerprint,
            "generation": search.generation,
            "finished": search.generation >= self.spec.ga.generations,
        }
        state = search.checkpoint()
        if isinstance(search, optimizers.GASearch):  # the layout of the first runs: the genes one row a line
            head["rng"] = state["rng"]
            text = json.dumps(head, indent=2)[:-2]  # without the closing "\n}"; the genes follow
            rows = ",\n".join("    " + json.dumps(row) for row in state["genes"])
            atomic_write_text(rep.checkpoint, f'{text},\n  "genes": [\n{rows}\n  ]\n}}\n', error=EvolveError)
            return
        head["optimizer"] = self.spec.optimizer_kind
        text = json.dumps(head, indent=2)[:-2]
        body = ",\n".join(f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in state.items())
        atomic_write_text(rep.checkpoint, f"{text},\n{body}\n}}\n", error=EvolveError)

    def _planned_stats(self, rep: _Replicate) -> Optional[str]:
        """The stats.csv a (re)start needs: the header and the rows already checkpointed; None = keep as is.

        Only reads (so that every replicate is checked before any file is touched).
        """
        header = _stats_text([], header=True)
        g = rep.search.generation
        if not rep.stats.exists():
            if g > 0:
                raise CheckpointError(f"{rep.stats}: missing, but the checkpoint is at generation {g}")
            return header
        try:
            lines = rep.stats.read_text(encoding="utf-8").splitlines(keepends=True)
        except (OSError, UnicodeDecodeError) as exc:
            raise CheckpointError(f"{rep.stats}: cannot read ({exc})") from None
        if not lines or lines[0] != header:
            raise CheckpointError(f"{rep.stats}: corrupt statistics file (unexpected header)")
        rows = lines[1:]
        complete = [ln for ln in rows[:g] if ln.endswith("\n")]
        if len(complete) < g:
            raise CheckpointError(
                f"{rep.stats}: {len(complete)} complete rows, but the checkpoint is at generation {g}"
            )
        for k, ln in enumerate(complete):
            if not ln.startswith(f"{k},"):
                raise CheckpointError(f"{rep.stats}: corrupt statistics file (row {k + 1} is not generation {k})")
        return None if len(rows) == g else header + "".join(complete)

    def replicates_state(self) -> list[int]:
        """The generation each replicate's checkpoint has reached (0 = not started)."""
        return [self._load_checkpoint(r).generation for r in range(self.spec.replicates)]

    # -- running --------------------------------------------------------------------------------------

    def execute(
        self, evaluator: Evaluator, progress: Optional[Callable[[GenerationReport], None]] = None
    ) -> list[Genome]:
        """Run (or finish) every replicate; returns the best genome of each replicate's last generation.

        All checkpoints are validated before anything is written, so a corrupt one loses nothing.
        """
        spec, cfg = self.spec, self.spec.ga
        searches = [self._load_checkpoint(r) for r in range(spec.replicates)]
        reps = [_Replicate(r, self.replicate_dir(r), searches[r]) for r in range(spec.replicates)]
        plans = [self._planned_stats(rep) for rep in reps]  # everything checked before anything is written
        for rep, plan in zip(reps, plans, strict=False):
            ensure_dir(rep.genomes, error=EvolveError)
            for folder in (rep.folder, rep.genomes):  # temporary files of writes a kill interrupted
                for stale in folder.glob(".*.tmp"):
                    stale.unlink(missing_ok=True)
            if plan is not None:
                atomic_write_text(rep.stats, plan, error=EvolveError)
        ids = spec.stream_ids()
        total = cfg.generations * spec.replicates
        done = sum(rep.search.generation for rep in reps)
        start_done = done
        t0 = time.monotonic()
        # future -> (replicate, evaluation seed, None) for a generation's evaluation, or
        #           (replicate, evaluation seed, (result, fitness, candidates, reevaluation seed)) for a re-evaluation
        pending: dict[Any, tuple[_Replicate, int, Any]] = {}

        def launch(rep: _Replicate) -> None:
            seed = ga.evaluation_seed(rep.search.rng)
            rep.genes = rep.search.ask()
            pending[evaluator.submit(rep.search.weights(rep.genes), seed, ids)] = (rep, seed, None)

        def reevaluate(rep: _Replicate, seed: int, result: Any, fit: Fitness) -> None:
            candidates = ga.ranking(fit.total)[: cfg.reevaluate]
            re_seed = ga.reevaluation_seed(spec.seed, rep.index, rep.search.generation)
            weights = rep.search.weights(rep.genes[candidates])  # type: ignore[index]
            fut = evaluator.submit(
                weights, re_seed, np.zeros(len(candidates), dtype=np.int64), epochs=cfg.epochs * cfg.reevaluate_lives
            )
            pending[fut] = (rep, seed, (result, fit, candidates, re_seed))

        try:
            for rep in reps:
                if rep.search.generation < cfg.generations:
                    launch(rep)
            while pending:
                finished = evaluator.wait_first(list(pending))
                for fut in sorted(finished, key=lambda f: pending[f][0].index):
                    rep, seed, context = pending.pop(fut)
                    if context is None:
                        result = fut.result()
                        fit = self._score(result)
                        if cfg.reevaluate > 0:
                            reevaluate(rep, seed, result, fit)
                            continue
                        report_data = self._advance(rep, seed, result, fit)
                    else:
                        result, fit, candidates, re_seed = context
                        again = self._score(fut.result())
                        report_data = self._advance(rep, seed, result, fit, (candidates, re_seed, again))
                    done += 1
                    if progress is not None:
                        progress(
                            GenerationReport(
                                **report_data,
                                elapsed_s=time.monotonic() - t0,
                                done_generations=done - start_done,
                                total_generations=total,
                            )
                        )
                    if rep.search.generation < cfg.generations:
                        launch(rep)
        finally:
            for fut in pending:
                fut.cancel()
        return [load_genome(rep.folder / "best.json") for rep in reps]

    def _score(self, result: Any) -> Fitness:
        """The fitness of an evaluation by the run's fitness kind."""
        return fitness_of(result, self.spec.fitness_kind, self.spec.fitness)

    def _advance(
        self, rep: _Replicate, seed: int, result: Any, fit: Fitness, again: Optional[tuple[Any, int, Fitness]] = None
    ) -> dict[str, Any]:
        """Write generation g's files and move the search on. ``again``: (candidates, seed, fitness) of the
        re-evaluation of the best, when on: the candidate best on those lives is the one kept."""
        cfg = self.spec.ga
        search = rep.search
        genes = rep.genes
        assert genes is not None
        g = search.generation
        order = ga.ranking(fit.total)
        b = int(order[0])
        totals = result.totals()
        events = {e: int(totals[e][b]) for e in _EVENTS}
        contrib = {p: float(fit.contributions[p][b]) for p in _PARTS}
        kept, extra = b, None
        if again is not None:
            candidates, re_seed, re_fit = again
            k = int(ga.ranking(re_fit.total)[0])
            kept = int(candidates[k])
            extra = {
                "reevaluation": {
                    "about": "beyond the paper: the best of this generation's best candidates on fresh lives "
                    "(docs/evolution.md, 'Re-evaluation of the best')",
                    "candidates": [int(c) for c in candidates],
                    "lives": cfg.reevaluate_lives,
                    "epochs": cfg.epochs * cfg.reevaluate_lives,
                    "seed": re_seed,
                    "fitness": [float(v) for v in re_fit.total],
                    "kept": kept,
                    "kept_fitness": float(re_fit.total[k]),
                }
            }
        kept_totals = {e: int(totals[e][kept]) for e in _EVENTS}
        genome = self._genome(
            genes[kept],
            rep.index,
            g,
            seed,
            float(fit.total[kept]),
            {p: float(fit.contributions[p][kept]) for p in _PARTS},
            {m: float(v[kept]) for m, v in fit.measures.items()},
            kept_totals,
            extra,
        )
        genome.save(rep.genomes / f"gen{g:04d}.json")
        genome.save(rep.folder / "best.json")
        f = fit.total
        row = [g, seed, f[b], f.mean(), f.std(), np.median(f), f.min(), b]
        row += [contrib[p] for p in _PARTS]
        row += [fit.contributions[p].mean() for p in _PARTS]
        row += [events[e] for e in _EVENTS]
        self._append(rep.stats, _stats_text([row], header=False))
        search.tell(fit.total)
        rep.genes = None
        self._write_checkpoint(rep)
        return {
            "replicate": rep.index,
            "generation": g,
            "generations": cfg.generations,
            "evaluation_seed": seed,
            "best": float(f[b]),
            "mean": float(f.mean()),
            "std": float(f.std()),
            "contributions": contrib,
            "events": events,
        }

    @staticmethod
    def _append(path: Path, line: str) -> None:
        import os

        try:
            with open(path, "a", encoding="utf-8", newline="\n") as fh:
                fh.write(line)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise EvolveError(f"{path}: cannot write ({exc.strerror or exc})") from None

    def _genome(
        self,
        genes: np.ndarray,
        r: int,
        g: int,
        seed: int,
        fitness: float,
        contrib: Mapping[str, float],
        measures: Mapping[str, float],
        events: Mapping[str, int],
        extra: Optional[Mapping[str, Any]] = None,
    ) -> Genome:
        spec = self.spec
        motor = spec.tables.tables.motor
        provenance = {
            "run": spec.name,
            "run_fingerprint": spec.fingerprint,
            "seed": spec.seed,
            "replicate": r,
            "generation": g,
            "evaluation_seed": seed,
            "evaluation": {"epochs": spec.ga.epochs, "steps": spec.ga.steps, "seed_mode": spec.ga.seed_mode},
            "fitness": fitness,
            "components": dict(contrib),
            "measures": dict(measures),
            "events": dict(events),
            "fitness_weights": spec.fitness.to_dict(),
            "fitness_kind": spec.fitness_kind,
            "ga": spec.ga.to_dict(),
            "optimizer": spec.optimizer_dict(),
            "tables": {
                "description": spec.tables.description,
                "kind": spec.tables.kind,
                "files": dict(spec.tables.files),
                "sha256": spec.tables.sha256,
            },
            "world": _world_provenance(spec.world),
            "date": spec.date,
            "command": spec.command,
            **(dict(extra) if extra else {}),
        }
        return Genome(
            genes=genes,
            architecture=spec.architecture,
            encoding=spec.controller.encoding,  # type: ignore[union-attr]
            weight_range=spec.ga.weight_range,
            threshold=spec.world.world.controller.threshold,
            speeds_left=tuple(float(v) for v in motor.speeds_left),
            speeds_right=tuple(float(v) for v in motor.speeds_right),
            provenance=provenance,
        )


def _optimizer_from_record(record: Any, where: str) -> Union[CMAConfig, OpenAIESConfig, None]:
    """The optimizer of run.json's ``{"kind": ..., settings}`` (None: the GA)."""
    if record is None:
        return None
    if not isinstance(record, Mapping) or record.get("kind") not in ("ga", "cma", "openai-es"):
        raise CheckpointError(f"{where}: 'optimizer' must be an object with kind ga, cma or openai-es")
    settings = {k: v for k, v in record.items() if k != "kind"}
    if record["kind"] == "ga":
        return None
    if record["kind"] == "cma":
        return CMAConfig.from_dict(settings, where=f"{where} optimizer")
    return OpenAIESConfig.from_dict(settings, where=f"{where} optimizer")


def load_stats(path: PathLike) -> "pd.DataFrame":
    """A stats.csv as a pandas DataFrame: one row per generation, the columns :data:`STATS_COLUMNS`
    (``int64`` for ``generation``, ``evaluation_seed``, ``best_index`` and the ``best_count_*`` columns,
    ``float64`` for the others).

    Raises:
        CheckpointError: one line naming the file (and the line): missing, unreadable, another header, a
            line with a wrong number of fields or a cell that is not a number.
    """
    import pandas as pd

    path = Path(path)
    try:
        # fields as text, never quoted, one line a row; a line with too many fields is skipped and named
        records, skipped_records = read_csv_records(path, quoted=False)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: statistics file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{path}: cannot read ({exc})") from None
    if not len(records) or list(records[0]) != list(STATS_COLUMNS):
        raise CheckpointError(f"{path}: not a stats.csv of this toolkit (unexpected header)")
    rows = records[1:]
    faults = []  # (line, precedence in a line, message): the first in the file is reported
    for skipped in skipped_records:
        if skipped.fields is not None:
            faults.append((skipped.record, 0, f"has {skipped.fields} fields, expected {len(STATS_COLUMNS)}"))
    n_fields = np.maximum(pd.notna(rows).sum(axis=1), 1)  # a blank line is one empty field
    short = np.flatnonzero(n_fields != len(STATS_COLUMNS))
    if short.size:  # (a line skipped before it shifts it up: then that line comes first anyway)
        faults.append((int(short[0]) + 2, 1, f"has {n_fields[short[0]]} fields, expected {len(STATS_COLUMNS)}"))
    data: dict[str, np.ndarray] = {}
    bad = np.zeros(len(rows), dtype=bool)
    for j, name in enumerate(STATS_COLUMNS):
        text = pd.Series(rows[:, j], dtype=object).fillna("")
        if name in _STATS_INTS:
            integer = text.str.fullmatch(r"\s*[+-]?[0-9]+\s*").to_numpy(dtype=bool)
            numbers = text.where(integer, "0").map(int)  # exact: the seeds take 63 bits
            ok = integer & numbers.between(-(2**63), 2**63 - 1).to_numpy(dtype=bool)
            data[name] = np.asarray(numbers.where(ok, 0), dtype=np.int64)
        else:
            values = np.asarray(pd.to_numeric(text, errors="coerce"), dtype=np.float64)
            ok = ~np.isnan(values) | text.str.strip().str.lower().str.lstrip("+-").eq("nan").to_numpy(dtype=bool)
            data[name] = values
        bad |= ~ok
    if bad.any():
        faults.append((int(np.flatnonzero(bad)[0]) + 2, 2, "holds a non-number"))
    if faults:
        line, _, fault = min(faults)
        raise CheckpointError(f"{path}: line {line} {fault}")
    return pd.DataFrame(data)


def read_stats(path: PathLike) -> dict[str, np.ndarray]:
    """A stats.csv as column name -> array (int64 for the integer columns; a malformed file is a
    :class:`CheckpointError`). :func:`load_stats` gives the same as a DataFrame."""
    frame = load_stats(path)
    return {name: frame[name].to_numpy() for name in STATS_COLUMNS}


def _world_provenance(ws: Any) -> dict[str, Any]:
    """The genome's record of its world: name, file, fingerprint; and the world's data when no file holds it (a
    world with a measured gripper or an experiment's ``[world_settings]``), so the genome runs without its run."""
    record: dict[str, Any] = {"name": ws.world.name, "file": ws.file, "sha256": ws.sha256}
    if not ws.file_holds_it:
        record["data"] = ws.world.to_dict()
    return record
