"""Experiment files: one TOML file holds an experiment (world, tables, controller, fitness, optimizer, lives).

``khepera evolve --experiment FILE`` runs one; ``khepera evolve`` alone runs the paper's,
``evolve/experiments/paper.toml`` (:data:`PAPER_EXPERIMENT`). The format (version 1) is documented in
docs/evolution.md, "Experiment files"; in short::

    format = "khepera-hil experiment"     # optional
    format_version = 1                    # required
    name = "paper"
    description = "..."
    seed = 0
    replicates = 10
    world = "paper"                       # a packaged world (paper, evorobot, ...) or a world file
    tables = "default"                    # "default" (./tables/ when complete, else the embedded tables) or a folder
    gripper = "gripper.csv"               # optional: a measured gripper table

    [world_settings]  world fields changed from the world file's, dotted (controller.action_delay_ms = 13.0)

    [evaluation]   epochs, steps, seed_mode, reevaluate, reevaluate_lives
    [controller]   inputs, outputs, hidden, recurrent, activation, encoding
    [fitness]      kind = "paper" and its weights and penalties, or kind = "obstacle_avoidance"
    [optimizer]    kind = "ga" | "cma" | "openai-es", generations, and the optimizer's own settings
    [execution]    out, workers, executor, scheduler (how to run: never part of the results)

Relative paths are relative to the file's folder. Every fault is one :class:`~evolve.errors.ConfigError` line
naming the file and the field (``paper.toml: optimizer.sigma0 must be > 0, got -1``).

:meth:`Experiment.to_dict` is the resolved experiment (every field, paths as used); a run records it in run.json
and as ``experiment.toml`` (:func:`experiment_toml`), which ``khepera evolve --experiment`` runs again.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from evolve.architecture import CONTROLLER_KEYS, ControllerSpec
from evolve.config import FITNESS_KINDS, OPTIMIZERS, CMAConfig, FitnessWeights, GAConfig, OpenAIESConfig
from evolve.errors import ConfigError, EvolveError

__all__ = [
    "EXPERIMENT_FORMAT",
    "EXPERIMENT_VERSION",
    "Experiment",
    "load_experiment",
    "paper_experiment_path",
    "experiment_toml",
    "experiment_names",
    "experiment_path",
    "CLI_FIELDS",
]

EXPERIMENT_FORMAT = "khepera-hil experiment"
EXPERIMENT_VERSION = 1
PathLike = Union[str, Path]

TOP_KEYS = ("format", "format_version", "name", "description", "seed", "replicates", "world", "tables", "gripper")
SECTIONS = ("evaluation", "controller", "fitness", "optimizer", "execution", "world_settings")
EVALUATION_KEYS = ("epochs", "steps", "seed_mode", "reevaluate", "reevaluate_lives")
GA_KEYS = ("parents", "offspring", "mutation_rate", "elitism", "weight_range")
EXECUTION_KEYS = ("out", "workers", "executor", "scheduler")
OPTIMIZER_KEYS = {
    "ga": ("kind", "generations") + GA_KEYS,
    "cma": ("kind", "generations") + tuple(f.name for f in fields(CMAConfig)),
    "openai-es": ("kind", "generations") + tuple(f.name for f in fields(OpenAIESConfig)),
}
FITNESS_KEYS = {"paper": ("kind",) + tuple(f.name for f in fields(FitnessWeights)), "obstacle_avoidance": ("kind",)}
NOT_RESULTS = ("name", "description", "execution", "format")
"""Fields that do not change a run's results: a resumed run may differ in them."""

CLI_FIELDS: dict[str, tuple[str, ...]] = {
    "tables": ("tables",),
    "world": ("world",),
    "gripper": ("gripper",),
    "seed": ("seed",),
    "replicates": ("replicates",),
    "generations": ("optimizer", "generations"),
    "parents": ("optimizer", "parents"),
    "offspring": ("optimizer", "offspring"),
    "mutation_rate": ("optimizer", "mutation_rate"),
    "elitism": ("optimizer", "elitism"),
    "weight_range": ("optimizer", "weight_range"),
    "epochs": ("evaluation", "epochs"),
    "steps": ("evaluation", "steps"),
    "seed_mode": ("evaluation", "seed_mode"),
    "reevaluate": ("evaluation", "reevaluate"),
    "reevaluate_lives": ("evaluation", "reevaluate_lives"),
    **{f"fit_{f.name}": ("fitness", f.name) for f in fields(FitnessWeights)},
    "out": ("execution", "out"),
    "workers": ("execution", "workers"),
    "executor": ("execution", "executor"),
    "scheduler": ("execution", "scheduler"),
}
"""``khepera evolve``'s options (their Python names) -> the experiment field each sets."""


def experiment_names() -> list[str]:
    """The packaged experiments (``evolve/experiments/NAME.toml``)."""
    folder = resources.files("evolve").joinpath("experiments")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def experiment_path(name_or_path: PathLike) -> Path:
    """An experiment file: an existing path as it is, else the packaged experiment of that name."""
    path = Path(name_or_path)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    if str(name_or_path) in experiment_names():
        return Path(str(resources.files("evolve").joinpath("experiments", f"{name_or_path}.toml")))
    raise ConfigError(
        f"{name_or_path}: no such experiment file, and no packaged experiment of that name "
        f"(the packaged experiments: {', '.join(experiment_names())})"
    )


def paper_experiment_path() -> Path:
    """``evolve/experiments/paper.toml``: the paper's experiment, what ``khepera evolve`` runs by default."""
    return experiment_path("paper")


def _str(where: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{where} must be a string, got {_show(value)}")
    return value


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    return str(value) if isinstance(value, (int, float)) else f"a {type(value).__name__}"


def _section(data: Mapping[str, Any], name: str, where: str) -> dict[str, Any]:
    value = data.get(name, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: [{name}] must be a table, got {_show(value)}")
    return dict(value)


def _unknown(table: Mapping[str, Any], known: tuple[str, ...], where: str, what: str) -> None:
    for key in table:
        if key not in known:
            raise ConfigError(f"{where}: {key} is not {what} (known: {', '.join(known)})")


def _checked(where: str, section: str, build: Any) -> Any:
    """Run a dataclass constructor; its one-line fault gets the file and the section as prefix."""
    try:
        return build()
    except EvolveError as exc:
        raise ConfigError(f"{where}: {section}.{exc}" if section else f"{where}: {exc}") from None
    except TypeError as exc:  # pragma: no cover - keys are checked before
        raise ConfigError(f"{where}: {section}: {exc}") from None


def _path_value(value: str, base: Optional[Path]) -> str:
    """A relative path as given, resolved against the experiment file's folder when it names something there."""
    p = Path(value)
    if base is not None and not p.is_absolute() and (base / p).exists():
        return str((base / p).resolve())
    return value


@dataclass(frozen=True)
class Experiment:
    """One experiment (see the module docstring): validated, with every default filled in."""

    name: str = "paper"
    description: str = ""
    seed: int = 0
    replicates: int = 10
    world: str = "paper"
    tables: str = "default"
    gripper: Optional[str] = None
    world_settings: dict[str, Any] = field(default_factory=dict)
    ga: GAConfig = field(default_factory=GAConfig)
    fitness: FitnessWeights = field(default_factory=FitnessWeights)
    fitness_kind: str = "paper"
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    optimizer: Union[CMAConfig, OpenAIESConfig, None] = None
    execution: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def optimizer_kind(self) -> str:
        from evolve.optimizers import optimizer_kind

        return optimizer_kind(self.optimizer)

    @property
    def population(self) -> int:
        return self.ga.population if self.optimizer is None else self.optimizer.population

    @property
    def label(self) -> str:
        """``optimizer, network``, e.g. ``cma, perceptron 5-4``."""
        return f"{self.optimizer_kind}, {self.controller.label}"

    # -- reading --------------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Any, where: str = "experiment", base: Optional[Path] = None) -> "Experiment":
        """Validate a parsed experiment; ``base`` is the folder relative paths start from."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: an experiment is a table of settings, got {_show(data)}")
        for key, value in data.items():
            if key in SECTIONS:
                continue
            if key not in TOP_KEYS:
                known = TOP_KEYS + tuple(f"[{s}]" for s in SECTIONS)
                raise ConfigError(f"{where}: {key} is not a field of an experiment (known: {', '.join(known)})")
            if isinstance(value, Mapping):
                raise ConfigError(f"{where}: {key} must be a value, not a table")
        if "format" in data and data["format"] != EXPERIMENT_FORMAT:
            raise ConfigError(f"{where}: format must be {json.dumps(EXPERIMENT_FORMAT)}, got {_show(data['format'])}")
        if "format_version" not in data:
            raise ConfigError(f"{where}: format_version is missing (this toolkit reads {EXPERIMENT_VERSION})")
        if data["format_version"] != EXPERIMENT_VERSION or isinstance(data["format_version"], bool):
            raise ConfigError(
                f"{where}: format_version must be {EXPERIMENT_VERSION}, got {_show(data['format_version'])}"
            )
        top: dict[str, Any] = {}
        for key in ("name", "description", "world", "tables", "gripper"):
            if key in data:
                top[key] = _str(f"{where}: {key}", data[key])
        if top.get("gripper") == "":
            top.pop("gripper")
        for key in ("world", "tables", "gripper"):
            if key in top and not (key == "tables" and top[key] == "default"):
                top[key] = _path_value(top[key], base)
        seed = data.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"{where}: seed must be a non-negative integer, got {_show(seed)}")
        replicates = data.get("replicates", 10)
        if isinstance(replicates, bool) or not isinstance(replicates, int) or not 1 <= replicates <= 100:
            raise ConfigError(f"{where}: replicates must be an integer 1..100, got {_show(replicates)}")

        evaluation = _section(data, "evaluation", where)
        _unknown(evaluation, EVALUATION_KEYS, where, "a field of [evaluation]")
        optimizer = _section(data, "optimizer", where)
        kind = optimizer.get("kind", "ga")
        if kind not in OPTIMIZERS:
            raise ConfigError(f"{where}: optimizer.kind must be one of {', '.join(OPTIMIZERS)}, got {_show(kind)}")
        for key in optimizer:
            if key not in OPTIMIZER_KEYS[kind]:
                owners = [k for k, keys in OPTIMIZER_KEYS.items() if key in keys]
                hint = f" (a setting of {', '.join(owners)})" if owners else ""
                raise ConfigError(
                    f"{where}: optimizer.{key} is not a setting of {kind}{hint}; {kind}'s settings: "
                    f"{', '.join(OPTIMIZER_KEYS[kind][1:])}"
                )
        ga_cfg = _ga_config(where, optimizer, evaluation)
        settings = {k: v for k, v in optimizer.items() if k not in ("kind", "generations")}
        opt: Union[CMAConfig, OpenAIESConfig, None] = None
        if kind == "cma":
            opt = _checked(where, "optimizer", lambda: CMAConfig(**settings))
        elif kind == "openai-es":
            opt = _checked(where, "optimizer", lambda: OpenAIESConfig(**settings))
        population = ga_cfg.population if opt is None else opt.population
        if ga_cfg.reevaluate > population:
            raise ConfigError(
                f"{where}: evaluation.reevaluate must be at most the population ({population}), got {ga_cfg.reevaluate}"
            )

        controller_table = _section(data, "controller", where)
        need = "8bit" if kind == "ga" else "real"
        if controller_table.get("encoding", need) != need and controller_table.get("encoding") in ("8bit", "real"):
            raise ConfigError(
                f"{where}: controller.encoding {_show(controller_table['encoding'])} does not go with optimizer.kind "
                f"{_show(kind)}, which evolves {need} genes"
            )
        _unknown(controller_table, CONTROLLER_KEYS, where, "a field of [controller]")
        controller = ControllerSpec.from_table(controller_table, where=f"{where}: controller", default_encoding=need)

        fitness = _section(data, "fitness", where)
        fkind = fitness.get("kind", "paper")
        if fkind not in FITNESS_KINDS:
            raise ConfigError(f"{where}: fitness.kind must be one of {', '.join(FITNESS_KINDS)}, got {_show(fkind)}")
        for key in fitness:
            if key not in FITNESS_KEYS[fkind]:
                if fkind == "obstacle_avoidance" and key in FITNESS_KEYS["paper"]:
                    raise ConfigError(
                        f"{where}: fitness.{key} is a weight of the paper's fitness; kind obstacle_avoidance has none"
                    )
                raise ConfigError(
                    f"{where}: fitness.{key} is not a weight of the paper's fitness (known: "
                    f"{', '.join(FITNESS_KEYS['paper'])})"
                )
        weights = {k: v for k, v in fitness.items() if k != "kind"}
        fw = _checked(where, "fitness", lambda: FitnessWeights(**weights))

        world_settings = _world_settings(_section(data, "world_settings", where), where)
        execution = _section(data, "execution", where)
        _unknown(execution, EXECUTION_KEYS, where, "a field of [execution]")
        execution = _execution(execution, where, base)
        return cls(
            name=top.get("name", "experiment"),
            description=top.get("description", ""),
            seed=seed,
            replicates=replicates,
            world=top.get("world", "paper"),
            tables=top.get("tables", "default"),
            gripper=top.get("gripper"),
            world_settings=world_settings,
            ga=ga_cfg,
            fitness=fw,
            fitness_kind=fkind,
            controller=controller,
            optimizer=opt,
            execution=execution,
            source=where,
        )

    # -- writing --------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The experiment with every field (the TOML's structure; None values left out)."""
        top: dict[str, Any] = {
            "format": EXPERIMENT_FORMAT,
            "format_version": EXPERIMENT_VERSION,
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "replicates": self.replicates,
            "world": self.world,
            "tables": self.tables,
        }
        if self.gripper is not None:
            top["gripper"] = self.gripper
        ga = self.ga.to_dict()
        if self.world_settings:
            top["world_settings"] = dict(self.world_settings)
        top["evaluation"] = {k: ga[k] for k in EVALUATION_KEYS}
        top["controller"] = self.controller.table()
        top["fitness"] = {"kind": self.fitness_kind}
        if self.fitness_kind == "paper":
            top["fitness"].update(self.fitness.to_dict())
        optimizer: dict[str, Any] = {"kind": self.optimizer_kind, "generations": ga["generations"]}
        if self.optimizer is None:
            optimizer.update({k: ga[k] for k in GA_KEYS})
        else:
            optimizer.update(self.optimizer.to_dict())
        top["optimizer"] = optimizer
        if self.execution:
            top["execution"] = dict(self.execution)
        return top

    def with_options(self, options: Mapping[str, Any], where: str = "command line") -> "Experiment":
        """A copy with the fields of ``khepera evolve``'s options (Python names, :data:`CLI_FIELDS`; None: not
        given) changed and validated again; a fault names the option (``--generations``)."""
        changes = {CLI_FIELDS[k]: v for k, v in options.items() if v is not None}
        if not changes:
            return self
        data = self.to_dict()
        for path, value in changes.items():
            table = data
            for part in path[:-1]:
                table = table.setdefault(part, {})
            table[path[-1]] = str(value) if isinstance(value, Path) else value
        try:
            if self.fitness_kind == "obstacle_avoidance":
                for path in changes:
                    if path[0] == "fitness":
                        raise ConfigError(
                            f"{where}: fitness.{path[1]} is a weight of the paper's fitness; this experiment's "
                            "fitness is obstacle_avoidance"
                        )
            out = Experiment.from_dict(data, where=where, base=Path.cwd())
        except ConfigError as exc:
            text = str(exc)
            for name, path in CLI_FIELDS.items():
                if path in changes:
                    text = text.replace(f"{where}: {'.'.join(path)} ", f"--{name.replace('_', '-')} ")
            raise ConfigError(text) from None
        return dataclasses.replace(out, source=self.source)

    def results_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without what does not change the results (:data:`NOT_RESULTS`) and without the
        tables, world, gripper and world settings (compared by the world's and the tables' fingerprints)."""
        data = self.to_dict()
        for key in NOT_RESULTS + ("tables", "world", "gripper", "world_settings"):
            data.pop(key, None)
        return data

    # -- running --------------------------------------------------------------------------------------

    def resolve_tables(self) -> Any:
        """The :class:`~evolve.sources.TableSource` (``"default"``: ./tables/ when complete, else the embedded)."""
        from evolve.sources import resolve_tables

        return resolve_tables(None if self.tables == "default" else self.tables)

    def resolve_world(self) -> Any:
        from evolve.sources import resolve_world

        return resolve_world(self.world, self.gripper, self.world_settings)

    def run_spec(self, *, tables: Any = None, world: Any = None, date: str = "", command: str = "") -> Any:
        """The :class:`~evolve.run.RunSpec` of this experiment (tables and world resolved unless given); the
        spec records this experiment with the tables' folder as used."""
        from evolve.run import RunSpec

        tables = tables if tables is not None else self.resolve_tables()
        world = world if world is not None else self.resolve_world()
        recorded = dataclasses.replace(self, tables=str(tables.directory)).to_dict()
        recorded.pop("execution", None)
        return RunSpec(
            seed=self.seed,
            replicates=self.replicates,
            ga=self.ga,
            fitness=self.fitness,
            tables=tables,
            world=world,
            date=date,
            command=command,
            controller=self.controller,
            optimizer=self.optimizer,
            fitness_kind=self.fitness_kind,
            experiment=recorded,
        )

    @classmethod
    def of_spec(cls, spec: Any) -> "Experiment":
        """The experiment a run's :class:`~evolve.run.RunSpec` runs (also of runs made before experiment files)."""
        recorded = spec.experiment or {}
        return cls(
            name=str(recorded.get("name", spec.name or "run")),
            description=str(recorded.get("description", "")),
            seed=spec.seed,
            replicates=spec.replicates,
            world=str(recorded.get("world", spec.world.file)),
            tables=str(spec.tables.directory),
            gripper=recorded.get("gripper"),
            world_settings=dict(recorded.get("world_settings") or {}),
            ga=spec.ga,
            fitness=spec.fitness,
            fitness_kind=spec.fitness_kind,
            controller=spec.controller,
            optimizer=spec.optimizer,
        )


def _world_settings(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """[world_settings] as dotted world keys (``controller.action_delay_ms``), each checked on the paper's world
    (:meth:`simulator.world.World.override`: an unknown key or a bad value is one line naming it)."""
    from simulator.world import World, WorldError

    flat: dict[str, Any] = {}

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, Mapping):
                walk(value, f"{prefix}{key}.")
            else:
                flat[f"{prefix}{key}"] = value

    walk(table, "")
    for key, value in flat.items():
        try:
            World.paper().override({key: value})
        except WorldError as exc:
            text = str(exc).replace("World.override: ", "")
            raise ConfigError(f"{where}: world_settings.{key}: {text}") from None
    return flat


def _ga_config(where: str, optimizer: Mapping[str, Any], evaluation: Mapping[str, Any]) -> GAConfig:
    """The GAConfig of [optimizer] (generations, the GA's fields) and [evaluation]; a fault names its section."""
    ga = {k: optimizer[k] for k in ("generations",) + GA_KEYS if k in optimizer}
    cfg = _checked(where, "optimizer", lambda: GAConfig(**ga))
    return _checked(where, "evaluation", lambda: cfg.replace(**dict(evaluation)))


def _execution(table: Mapping[str, Any], where: str, base: Optional[Path]) -> dict[str, Any]:
    from khepera_common.checks import positive_int

    out: dict[str, Any] = {}
    if "out" in table:
        value = _str(f"{where}: execution.out", table["out"])
        p = Path(value)
        out["out"] = str(base / p) if base is not None and not p.is_absolute() else value
    if "workers" in table:
        out["workers"] = positive_int(f"{where}: execution.workers", table["workers"], error=ConfigError)
    if "executor" in table:
        value = _str(f"{where}: execution.executor", table["executor"])
        if value not in ("local", "dask"):
            raise ConfigError(f"{where}: execution.executor must be one of local, dask, got {_show(value)}")
        out["executor"] = value
    if "scheduler" in table:
        out["scheduler"] = _str(f"{where}: execution.scheduler", table["scheduler"])
    return out


def load_experiment(path: PathLike) -> Experiment:
    """Read and validate an experiment file (or a packaged experiment by name: ``paper``)."""
    path = experiment_path(path)
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{where}: experiment file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{where}: cannot read the experiment file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML ({' '.join(str(exc).split())})") from None
    return Experiment.from_dict(data, where=where, base=Path(path).resolve().parent)


# --------------------------------------------------------------------------------------------------- TOML


def _toml_value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: the same escapes
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, where) for v in value) + "]"
    raise EvolveError(f"{where}: cannot write {type(value).__name__} to TOML")


def experiment_toml(data: Mapping[str, Any], header: str = "") -> str:
    """An experiment dict (:meth:`Experiment.to_dict`) as TOML text; ``tomllib`` reads back the same dict."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    tables = []
    for key, value in data.items():
        if value is None:
            continue
        if isinstance(value, Mapping):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value, key)}")
    for name, table in tables:
        lines += ["", f"[{name}]"]
        for key, value in table.items():
            if value is not None:
                lines.append(f"{key} = {_toml_value(value, f'{name}.{key}')}")
    return "\n".join(lines) + "\n"
