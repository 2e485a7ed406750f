"""The paper's replication, one table set in one world at a time: evolve, test in simulation, run on the robot.

For one table set (:func:`prepare_replication` makes them, in ``OUT/<label>/tables/``) and one world (``evorobot``,
``paper`` or a world file), :func:`replicate`, into ``OUT/<label>/<world>/``:

a. evolves R replicates x G generations with the paper's settings in that world, exactly as ``khepera evolve``
   does (:class:`~evolve.run.RunSpec`, :class:`~evolve.run.Run`, :func:`~evolve.evaluator.make_evaluator`, the
   default :class:`~evolve.config.GAConfig` and :class:`~evolve.config.FitnessWeights`, seed S, workers
   ``min(cores, R)`` unless given), into ``run/``; each replicate's best of the last generation keeps its figure
   in evolution (the life it was selected in: biased upwards);
b. tests those individuals in the simulator on fresh lives, ``trials`` lives of epochs x steps
   (:func:`evolve.report.paper_test`, simulator seeds S .. S + trials - 1, every replicate meeting the same
   starting positions; the seeds are checked against every evaluation seed of the run), into ``sim_test.json``;
c. runs each on the mock robot for ``robot_lives`` lives in the robot's 100 ms loop
   (:class:`harness.cycle.DownloadRun` with :class:`~harness.placement.SupervisorPlacer`, as ``khepera
   download`` does on a mock): life k with placement seed S + k, so that its epochs start where the simulator's
   life S + k starts them; the first ``pty_lives`` over a pty at the time scale (the ``serve_robot`` callable
   the caller gives - the command line's: a ``khepera mock serve`` child process - several at once), the
   others on the in-process mock's virtual clock (several processes) - :mod:`replication.robot`; logs in
   ``download/repNN/lifeK.csv`` and ``.json``;
d. puts the robot against the simulation on matched starts - each robot life against the simulator's life
   with the same seed, objects released outside and fitness, per individual and over all, and the floor
   (:func:`harness.compare.transfer`);
e. draws ``fitness.png``, ``components.png``, ``released.png`` (:func:`evolve.report.plot_curves`), and the
   trajectory of the best individual - the replicate that released most objects outside in the simulation
   test (ties: the lower replicate) - in simulation (``trajectory-sim.png``, :func:`simulator.plot.plot_trace`,
   simulator seed S) and on the robot (``trajectory-robot.png``, its life 0, :func:`harness.plots.plot_download_log`);

and writes everything it measured to ``results.json``. :func:`replication.markdown.replicate_report` then writes
``OUT/report.md``: how it was made, the worlds side by side, and per table set and world the simulation and the
robot with the paper's figures (docs/replication.md).

The robot's figures are the mock's ground truth (its supervisor's events, the ``truth_events`` of the log);
the harness judge's (what a real robot's sensors would tell) are given beside.
"""

from __future__ import annotations

import datetime as _dt
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Protocol

import numpy as np

from evolve.report import METRICS, ReplicateTest, paper_test, plot_curves, summarise
from evolve.run import read_stats
from khepera_common.files import PathLike, atomic_write_json, ensure_dir
from replication.prepare import NamedTables
from replication.robot import RobotLife, RobotTest, run_lives, timed_stage
from replication.settings import RESULTS_FORMAT, ReplicationError, ReplicationSettings, RobotServer

__all__ = [
    "ReplicationObserver",
    "NullReplicationObserver",
    "RobotLife",
    "RobotTest",
    "SetResult",
    "replicate",
    "relative_paths",
]


class ReplicationObserver(Protocol):
    """What a display gets from :func:`replicate` (stages of :data:`STAGES`)."""

    def stage_started(self, label: str, stage: str, total: int) -> None: ...

    def stage_advanced(self, label: str, stage: str, done: int, detail: str = "") -> None: ...

    def stage_done(self, label: str, stage: str, seconds: float, detail: str = "") -> None: ...

    def warn(self, message: str) -> None: ...


class NullReplicationObserver:
    """Shows nothing."""

    def stage_started(self, label: str, stage: str, total: int) -> None:
        pass

    def stage_advanced(self, label: str, stage: str, done: int, detail: str = "") -> None:
        pass

    def stage_done(self, label: str, stage: str, seconds: float, detail: str = "") -> None:
        pass

    def warn(self, message: str) -> None:
        pass


# ------------------------------------------------------------------------------------------ results


@dataclass
class SetResult:
    """Everything :func:`replicate` measured for one table set in one world (also in
    ``OUT/<label>/<world>/results.json``)."""

    label: str
    world: str
    directory: Path
    table_set: NamedTables
    settings: ReplicationSettings
    run_dir: Path
    evolution: list[dict[str, Any]]
    sim: list[ReplicateTest]
    robot: list[RobotTest]
    best_replicate: int
    figures: list[Path]
    transfer: dict[str, Any] = field(default_factory=dict)
    fresh: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    evaluator: str = ""
    world_file: str = ""
    action_delay_ms: float = 0.0  # the simulator's sensing-to-action delay in this world (controller.action_delay_ms)

    @property
    def name(self) -> str:
        """``<label>/<world>``: the folder inside the replication, and the name in the progress and report."""
        return f"{self.label}/{self.world}"

    @property
    def sim_summary(self) -> dict[str, tuple[float, float, float]]:
        return summarise(self.sim)

    def robot_tests(self, which: str = "truth") -> list[ReplicateTest]:
        """The individuals with a completed robot life, as tests of their mean per life (a life that did not
        complete is left out of means and ranges)."""
        return [t.as_test(which) for t in self.robot if t.complete]

    def robot_summary(self, which: str = "truth") -> dict[str, tuple[float, float, float]]:
        tests = self.robot_tests(which)
        return summarise(tests) if tests else {k: (math.nan,) * 3 for k, _ in METRICS}

    def evolution_mean(self) -> float:
        """Objects released outside by the last generation's best in its own life in evolution (the life it was
        selected in), the mean over the replicates."""
        return float(np.mean([e["released_outside_in_evolution"] for e in self.evolution]))

    def robot_best(self) -> Optional[RobotTest]:
        """The individual that did best on the robot: most objects outside per life, then fewest failed grasps,
        then the lower replicate."""
        done = [t for t in self.robot if t.complete]
        if not done:
            return None

        def key(t: RobotTest) -> tuple[float, float, int]:
            failed = t.as_test().metric("failed_grasps_pct")
            return (-t.mean_events()["release_outside"], failed if failed == failed else 0.0, t.replicate)

        return min(done, key=key)

    def pty_timing(self) -> dict[str, Any]:
        """Cycles and overruns of the pty lives, over all individuals; the median over the lives of each life's
        median sensing-to-action delay, per clock (robot seconds; None where no life logged one)."""
        lives = [x for t in self.robot for x in t.lives if x.clock == "pty"]
        delays: dict[str, Optional[float]] = {}
        for clock in ("pty", "virtual"):
            d = [
                float(x.timing["sensing_to_action_median_s"])
                for t in self.robot
                for x in t.lives
                if x.clock == clock and x.timing.get("sensing_to_action_median_s") is not None
            ]
            delays[clock] = statistics.median(d) if d else None
        return {
            "lives": len(lives),
            "cycles": sum(int(x.timing.get("cycles", 0)) for x in lives),
            "overruns": sum(int(x.timing.get("overruns", 0)) for x in lives),
            "sensing_to_action_median_s": delays,
        }

    def to_dict(self) -> dict[str, Any]:
        s = self.settings
        return {
            "format": RESULTS_FORMAT,
            "format_version": 2,
            "label": self.label,
            "world": {"name": self.world, "file": self.world_file, "action_delay_ms": self.action_delay_ms},
            "tables": self.table_set.to_dict(),
            "settings": s.to_dict(),
            "run": str(self.run_dir),
            "evaluator": self.evaluator,
            "evolution": self.evolution,
            "evolution_note": "released_outside_in_evolution: the last generation's best in the life it was "
            "selected in (biased upwards: selection picked its lucky life)",
            "simulation": {
                "seeds": list(range(s.seed, s.seed + s.trials)),
                "trials": s.trials,
                "epochs": s.epochs,
                "steps": s.steps,
                "fresh": self.fresh,
                "note": "events per life (mean over the trials); fresh lives: none of these seeds was an "
                "evaluation seed of the evolution",
                "tests": [
                    {
                        "replicate": t.replicate,
                        "generation": t.generation,
                        "fitness": t.fitness,
                        "events": t.events,
                        "metrics": _metrics(t),
                    }
                    for t in self.sim
                ],
            },
            "robot": {
                "lives": s.robot_lives,
                "pty_lives": s.pty_lives,
                "placement_seeds": s.robot_seeds,
                "mock_seed": s.seed,
                "time_scale": s.time_scale,
                "robots_at_once": s.robots_at_once,
                "epochs": s.epochs,
                "steps": s.steps,
                "judge": "sensors",
                "figures_from": "mock ground truth (truth_events), mean per life over the completed lives",
                "pty_timing": self.pty_timing(),
                "individuals": [
                    {**t.to_dict(), "metrics": _metrics(t.as_test()), "judge_metrics": _metrics(t.as_test("judge"))}
                    for t in self.robot
                ],
            },
            "transfer": self.transfer,
            "best_replicate": self.best_replicate,
            "figures": [str(p) for p in self.figures],
            "timings_s": self.timings,
        }


def _metrics(t: ReplicateTest) -> dict[str, Optional[float]]:
    out: dict[str, Optional[float]] = {}
    for key, _ in METRICS:
        v = t.metric(key)
        out[key] = None if v != v else v
    return out


# ------------------------------------------------------------------------------------------ the stages


_stage = timed_stage


def _evolve(
    directory: Path,
    ts: NamedTables,
    settings: ReplicationSettings,
    world: str,
    observer: ReplicationObserver,
    name: str,
    command: str,
    date: str,
) -> tuple[Any, list[Any], str]:
    from evolve import Run, RunSpec, make_evaluator, resolve_world
    from replication.settings import experiment_of

    experiment = experiment_of(settings.experiment)
    cfg = experiment.ga.replace(generations=settings.generations)
    spec = RunSpec(
        seed=settings.seed,
        replicates=settings.replicates,
        ga=cfg,
        fitness=experiment.fitness,
        tables=ts.source,
        world=resolve_world(world, settings=experiment.world_settings),
        date=date,
        command=command,
    )
    run = Run.create(directory / "run", spec)
    evaluator = make_evaluator(
        spec.tables.tables,
        spec.world.json,
        spec.ga.epochs,
        spec.ga.steps,
        executor="local",
        workers=settings.worker_count(),
    )
    described = evaluator.describe()

    def progress(rep: Any) -> None:
        observer.stage_advanced(
            name,
            "evolution",
            rep.done_generations,
            f"rep{rep.replicate:02d} gen {rep.generation + 1}: best {rep.best:.2f}, {rep.generations_per_s:.1f} gen/s",
        )

    with evaluator:
        best = run.execute(evaluator, progress=progress)
    return run, best, described


def _fresh(run: Any, settings: ReplicationSettings, seeds: list[int]) -> dict[str, Any]:
    """Whether the test's seeds are fresh lives: none is an evaluation seed of any generation of the run."""
    from evolve.run import read_stats

    used: set[int] = set()
    for k in range(settings.replicates):
        used.update(int(v) for v in read_stats(run.replicate_dir(k) / "stats.csv")["evaluation_seed"])
    clash = sorted(used.intersection(seeds))
    return {
        "fresh": not clash,
        "seeds": seeds,
        "evaluation_seeds_checked": len(used),
        "clashes": clash,
    }


def _transfer(run: Any, genomes: list[Path], robot: list[RobotTest], settings: ReplicationSettings) -> dict[str, Any]:
    """Robot / simulation per individual and over all, on matched starts: each completed robot life k against
    the simulator's life with the same seed S + k (the mock's ground truth, and the fitness of the events alone,
    :mod:`harness.scoring`, on both sides)."""
    from harness.compare import Life, simulate_lives, transfer, transfer_overall
    from harness.genome import load_harness_genome

    s = settings
    per: dict[str, Any] = {}
    for test, path in zip(robot, genomes, strict=True):
        done = test.done
        if not done:
            continue
        g = load_harness_genome(path)
        seeds = [x.seed for x in done]
        tables, world = run.spec.tables.tables, run.spec.world.world
        sims = simulate_lives(g, tables, world, epochs=s.epochs, steps=s.steps, seeds=seeds)
        per[f"rep{test.replicate:02d}"] = transfer(
            [Life(x.seed, x.truth, x.fitness_truth) for x in done],
            [Life(int(x["seed"]), x["events"], x["fitness"]["value"]) for x in sims],
        )
    return {"individuals": per, "overall": transfer_overall(per) if per else None}


def replicate(
    out: PathLike,
    table_set: NamedTables,
    settings: ReplicationSettings,
    serve_robot: Optional[RobotServer],
    *,
    world: Optional[str] = None,
    observer: Optional[ReplicationObserver] = None,
    command: str = "",
    date: Optional[str] = None,
) -> SetResult:
    """Run the replication for one table set in one world into ``OUT/<label>/<world>/`` (see the module doc);
    returns the results.

    Args:
        out: the replication's folder (:func:`prepare_replication` made ``OUT/<label>/tables/``).
        table_set: one of :attr:`Preparation.table_sets`.
        settings: replicates, generations, seed, trials, time scale, test epochs and steps, robot lives.
        serve_robot: serves the mock robot for a pty life (:data:`RobotServer`); None only with no pty lives.
        world: one of ``settings.worlds`` (default: the first).
        observer: the progress display.
        command: the command line, for the run's manifest and the report.
        date: when the replication started (ISO 8601; default now).

    Raises:
        KeyboardInterrupt: Ctrl-C; the robot runs under way were stopped first (motors stopped, gripper open,
            arm up) and their logs and summaries are kept.
    """
    from harness.plots import plot_download_log
    from replication.settings import world_name
    from simulator.plot import plot_trace
    from simulator.sim import Simulator

    obs: ReplicationObserver = observer if observer is not None else NullReplicationObserver()
    s = settings
    world = world if world is not None else s.world
    wname = world_name(world)
    label = table_set.label
    name = f"{label}/{wname}"
    directory = ensure_dir(Path(out) / label / wname, error=ReplicationError)
    date = date or _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    timings: dict[str, float] = {}

    with _stage(obs, name, "evolution", s.replicates * s.generations, timings) as info:
        run, best, described = _evolve(directory, table_set, s, world, obs, name, command, date)
        info["detail"] = f"{s.replicates} x {s.generations} generations; evaluator: {described}"
    evolution = [
        {
            "replicate": int(g.provenance["replicate"]),
            "generation": int(g.provenance["generation"]),
            "fitness": float(g.provenance["fitness"]),
            "released_outside_in_evolution": int(g.provenance["events"]["release_outside"]),
            "genome": str(run.replicate_dir(k) / "best.json"),
        }
        for k, g in enumerate(best)
    ]

    genome_paths = [run.replicate_dir(k) / "best.json" for k in range(s.replicates)]
    genomes = [relative_paths(str(p), Path(out)) for p in genome_paths]
    test_seeds = list(range(s.seed, s.seed + s.trials))
    with _stage(obs, name, "simulation test", s.replicates, timings) as info:
        sim_tests = paper_test(run, best, seed=s.seed, epochs=s.epochs, steps=s.steps, trials=s.trials)
        fresh = _fresh(run, s, sorted(set(test_seeds) | set(s.robot_seeds)))
        if not fresh["fresh"]:
            obs.warn(f"{name}: test seeds {fresh['clashes']} were evaluation seeds of the evolution: not fresh lives")
        obs.stage_advanced(name, "simulation test", s.replicates)
        atomic_write_json(
            directory / "sim_test.json",
            error=ReplicationError,
            data={
                "seeds": test_seeds,
                "epochs": s.epochs,
                "steps": s.steps,
                "trials": s.trials,
                "fresh": fresh,
                "note": "events per life: the sum over the trials divided by the trials",
                "tests": [
                    {
                        "replicate": t.replicate,
                        "generation": t.generation,
                        "fitness": t.fitness,
                        "events": t.events,
                        "genome": genomes[k],
                    }
                    for k, t in enumerate(sim_tests)
                ],
            },
        )
        info["detail"] = f"{s.trials} lives of {s.epochs} x {s.steps} steps each, fresh: {fresh['fresh']}"
    released = [t.metric("released_outside") for t in sim_tests]
    best_rep = int(np.argmax(released))  # the first of the best on a tie

    robot = run_lives(
        directory,
        genome_paths,
        [e["generation"] for e in evolution],
        s,
        serve_robot,
        obs,
        name,
        stage_virtual="robot: virtual clock",
        stage_pty="robot: pty",
        timings=timings,
        stage=_stage,
    )
    figures: list[Path] = []
    with _stage(obs, name, "figures", 5, timings) as info:
        transfer = _transfer(run, genome_paths, robot, s)
        stats = [read_stats(run.replicate_dir(k) / "stats.csv") for k in range(s.replicates)]
        figures += plot_curves(stats, directory)
        obs.stage_advanced(name, "figures", 3)
        sim = Simulator(run.spec.tables.tables, run.spec.world.world, n_robots=1)
        trace = sim.run(best[best_rep].weights, epochs=s.epochs, steps=s.steps, seed=s.seed)
        figures.append(
            plot_trace(
                trace,
                directory / "trajectory-sim.png",
                title=f"{name}: rep{best_rep:02d}'s best in simulation (seed {s.seed})",
            )
        )
        obs.stage_advanced(name, "figures", 4)
        first = robot[best_rep].lives[0]
        figures.append(
            plot_download_log(
                first.log,
                directory / "trajectory-robot.png",
                world=run.spec.world.world,
                title=f"{name}: rep{best_rep:02d}'s best on the mock robot, life 0 ({first.clock}; ground truth, "
                f"seed {first.seed})",
            )
        )
        obs.stage_advanced(name, "figures", 5)
        info["detail"] = ", ".join(p.name for p in figures)

    result = SetResult(
        label=label,
        world=wname,
        directory=directory,
        table_set=table_set,
        settings=s,
        run_dir=run.directory,
        evolution=evolution,
        sim=sim_tests,
        robot=robot,
        best_replicate=best_rep,
        figures=figures,
        transfer=transfer,
        fresh=fresh,
        timings=timings,
        evaluator=described,
        world_file=portable_world_file(run.spec.world.file),
        action_delay_ms=float(run.spec.world.world.controller.action_delay_ms),
    )
    atomic_write_json(
        directory / "results.json", relative_paths(result.to_dict(), Path(out)), safe=True, error=ReplicationError
    )
    return result


def portable_world_file(path: str) -> str:
    """A world file named without the machine's folders: a packaged world as ``simulator/worlds/NAME.json``, any
    other by its file name."""
    p = Path(path)
    if p.parent.name == "worlds" and p.parent.parent.name == "simulator":
        return f"simulator/worlds/{p.name}"
    return p.name


def relative_paths(value: Any, base: Path) -> Any:
    """``value`` with every string that is a path inside ``base`` (absolute or as given) written relative to
    ``base``, so that the files of a replication name no folder of the machine they were made on."""
    roots = sorted({str(base).rstrip("/") + "/", str(base.resolve()).rstrip("/") + "/"}, key=len, reverse=True)
    if isinstance(value, Mapping):
        return {k: relative_paths(v, base) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [relative_paths(v, base) for v in value]
    if isinstance(value, Path):
        value = str(value)
    if isinstance(value, str):
        for root in roots:
            if value.startswith(root):
                return value[len(root) :]
    return value
