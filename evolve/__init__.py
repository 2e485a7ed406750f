"""Evolution in the simulator: experiment files, genomes, the GA, CMA-ES and the OpenAI-ES, fitness, runs, reports.

Quick start::

    from evolve import GAConfig, FitnessWeights, RunSpec, Run, make_evaluator, resolve_tables, resolve_world
    spec = RunSpec(seed=0, replicates=2, ga=GAConfig(generations=50), fitness=FitnessWeights(),
                   tables=resolve_tables("tables/"), world=resolve_world())
    run = Run.create("runs/try", spec)
    with make_evaluator(spec.tables.tables, spec.world.json, spec.ga.epochs, spec.ga.steps, workers=2) as ev:
        best = run.execute(ev)                  # the best Genome of each replicate's last generation

    from evolve import load_genome
    genome = load_genome("runs/try/rep00/best.json")   # genome.weights -> simulator.Simulator.evaluate

    from evolve import load_experiment                  # an experiment file (TOML) -> a RunSpec
    spec = load_experiment("evolve/experiments/paper.toml").run_spec()

See docs/evolution.md for the GA, the fitness, the files and every choice.
"""

from evolve.architecture import ControllerSpec
from evolve.config import CMAConfig, FitnessWeights, GAConfig, OpenAIESConfig
from evolve.errors import CheckpointError, ConfigError, EvolveError, GenomeError
from evolve.evaluator import make_evaluator
from evolve.experiment import Experiment, load_experiment
from evolve.fitness import COMPONENTS, PENALTIES, Fitness, fitness_of, obstacle_avoidance, score
from evolve.genome import Genome, decode_genes, encode_weights, load_genome
from evolve.run import GenerationReport, Run, RunSpec, load_stats, read_stats
from evolve.sources import resolve_tables, resolve_world

try:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _version

    __version__ = _version("khepera-hil")
except PackageNotFoundError:  # pragma: no cover - running from a bare source tree
    __version__ = "0+unknown"

__all__ = [
    "COMPONENTS",
    "PENALTIES",
    "CheckpointError",
    "CMAConfig",
    "ConfigError",
    "ControllerSpec",
    "Experiment",
    "OpenAIESConfig",
    "fitness_of",
    "load_experiment",
    "obstacle_avoidance",
    "EvolveError",
    "Fitness",
    "FitnessWeights",
    "GAConfig",
    "GenerationReport",
    "Genome",
    "GenomeError",
    "Run",
    "RunSpec",
    "decode_genes",
    "encode_weights",
    "load_genome",
    "make_evaluator",
    "load_stats",
    "read_stats",
    "resolve_tables",
    "resolve_world",
    "score",
]
