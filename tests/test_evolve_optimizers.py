"""CMA-ES and the OpenAI-ES (evorobotpy2's): seeded, resumable from their JSON checkpoints to the uninterrupted
files, evaluated by the same evaluators as the GA (in process, worker processes, Dask), other networks; the
re-evaluation of the best; the obstacle-avoidance fitness."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from evolve import (
    FitnessWeights,
    GAConfig,
    Run,
    RunSpec,
    ga,
    load_genome,
    make_evaluator,
    optimizers,
    read_stats,
    resolve_world,
)
from evolve.architecture import ControllerSpec
from evolve.config import CMAConfig, OpenAIESConfig
from evolve.errors import CheckpointError, ConfigError
from evolve.run import STATS_COLUMNS
from evolve.sources import load_table_source
from simulator.network import Architecture

BASE = GAConfig(generations=5, epochs=2, steps=80)
HIDDEN = Architecture(hidden=3, activation="tanh")


@pytest.fixture(scope="module")
def source(default_tables_dir):
    return load_table_source(default_tables_dir)


def _spec(source, optimizer, **kw) -> RunSpec:
    base = dict(
        seed=13,
        replicates=2,
        ga=BASE,
        fitness=FitnessWeights(),
        tables=source,
        world=resolve_world(),
        date="2026-01-01T00:00:00+00:00",
        command="test",
        optimizer=optimizer,
        controller=ControllerSpec(encoding="real" if optimizer is not None else "8bit"),
    )
    base.update(kw)
    return RunSpec(**base)


def _run(folder: Path, spec: RunSpec, workers: int = 1, progress=None, **ev_kw) -> list:
    run = Run.create(folder, spec)
    with make_evaluator(
        spec.tables.tables,
        spec.world.json,
        spec.ga.epochs,
        spec.ga.steps,
        workers=workers,
        architecture=spec.architecture,
        **ev_kw,
    ) as ev:
        return run.execute(ev, progress=progress)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


class _Kill(Exception):
    pass


OPTIMIZERS = {"cma": CMAConfig(popsize=8, sigma0=1.5), "openai-es": OpenAIESConfig(samples=4, noise_std=0.5)}


@pytest.fixture(scope="module", params=sorted(OPTIMIZERS))
def reference(request, tmp_path_factory, source) -> tuple[str, Path]:
    folder = tmp_path_factory.mktemp(request.param) / "run"
    _run(folder, _spec(source, OPTIMIZERS[request.param]))
    return request.param, folder


def test_an_es_run_writes_the_gas_files_with_real_genes(reference):
    kind, folder = reference
    files = _snapshot(folder)
    manifest = json.loads(files["run.json"])
    assert manifest["optimizer"]["kind"] == kind and manifest["controller"]["encoding"] == "real"
    population = OPTIMIZERS[kind].population
    for r in ("rep00", "rep01"):
        stats = read_stats(folder / r / "stats.csv")
        assert list(stats) == list(STATS_COLUMNS) and stats["generation"].tolist() == list(range(5))
        assert np.all(stats["best_index"] < population)
        best = load_genome(folder / r / "best.json")
        assert best.encoding == "real" and best.genes.dtype == np.float64 and best.provenance["generation"] == 4
        assert best.provenance["optimizer"]["kind"] == kind
        assert best.provenance["fitness"] == stats["best"][-1]
        checkpoint = json.loads((folder / r / "checkpoint.json").read_text())
        assert checkpoint["optimizer"] == kind and checkpoint["generation"] == 5 and checkpoint["finished"]
    # the best genome scores in a new simulator what the run recorded
    from evolve.fitness import score
    from simulator import Simulator

    best = load_genome(folder / "rep00" / "best.json")
    p = best.provenance
    sim = Simulator(load_table_source(Path(manifest["tables"]["directory"])).tables, resolve_world().world)
    res = sim.evaluate(best.weights[None], epochs=2, steps=80, seed=p["evaluation_seed"], stream_ids=[0])
    assert score(res, FitnessWeights()).total[0] == p["fitness"]


def test_same_seed_same_files_other_seed_other_files(tmp_path: Path, reference, source):
    kind, folder = reference
    _run(tmp_path / "run", _spec(source, OPTIMIZERS[kind]))
    assert _snapshot(tmp_path / "run") == _snapshot(folder)
    _run(tmp_path / "other" / "run", _spec(source, OPTIMIZERS[kind], seed=14))
    assert (tmp_path / "other" / "run" / "rep00" / "stats.csv").read_bytes() != (
        folder / "rep00" / "stats.csv"
    ).read_bytes()


@pytest.mark.parametrize("k", [1, 6])
def test_an_interrupted_run_resumes_to_the_uninterrupted_files(tmp_path: Path, reference, source, k: int):
    kind, folder = reference
    seen = []

    def stop_after_k(report):
        seen.append(report)
        if len(seen) == k:
            raise _Kill()

    out = tmp_path / "run"
    with pytest.raises(_Kill):
        _run(out, _spec(source, OPTIMIZERS[kind]), progress=stop_after_k)
    assert sum(Run.open(out).replicates_state()) == k
    run = Run.open(out)
    with make_evaluator(source.tables, run.spec.world.json, 2, 80) as ev:
        run.execute(ev)
    assert _snapshot(out) == _snapshot(folder)


def test_two_worker_processes_give_the_files_of_one(tmp_path: Path, reference, source):
    kind, folder = reference
    _run(tmp_path / "run", _spec(source, OPTIMIZERS[kind]), workers=2)
    assert _snapshot(tmp_path / "run") == _snapshot(folder)


def test_an_edited_checkpoint_is_refused(tmp_path: Path, reference):
    import shutil

    kind, folder = reference
    out = tmp_path / "run"
    shutil.copytree(folder, out)
    ck = out / "rep01" / "checkpoint.json"
    data = json.loads(ck.read_text())
    if kind == "cma":
        # another ranking in generation 2 (cma uses the ranks): replaying no longer reaches the saved mean
        data["fitness_history"][2] = [-v for v in data["fitness_history"][2]]
        message = "replaying fitness_history"
    else:
        data["centre"] = data["centre"][:3]
        message = "centre must be"
    ck.write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match=message):
        Run.open(out).replicates_state()


def test_the_cma_replay_reaches_the_strategys_state():
    """What a resumed CMA-ES run relies on: a new strategy told the recorded fitness is the same strategy."""
    cfg = CMAConfig(popsize=6)
    a = optimizers.start(GAConfig(), cfg, 4, 0, 10)
    rows = []
    for _ in range(7):
        ga.evaluation_seed(a.rng)
        x = a.ask()
        f = -np.sum((x - 2.0) ** 2, axis=1)
        a.tell(f)
        rows.append(f.tolist())
    b = optimizers.restore(json.loads(json.dumps(a.checkpoint())), 7, GAConfig(), cfg, 4, 0, 10)
    ga.evaluation_seed(a.rng)
    ga.evaluation_seed(b.rng)
    assert np.array_equal(a.ask(), b.ask()) and a.sigma == b.sigma
    # and it optimizes: the mean moved towards the optimum at 2
    assert np.abs(a.mean - 2.0).mean() < 2.0


def test_openai_es_follows_evorobotpy2s_update():
    """One generation by hand: mirrored samples, centred ranks, the gradient, Adam's first step."""
    cfg = OpenAIESConfig(samples=3, stepsize=0.1, noise_std=0.5, weight_decay=0.005, init_std=0.0)
    s = optimizers.start(GAConfig(), cfg, 1, 0, 4)
    assert np.array_equal(s.centre, np.zeros(4))
    rng = ga.replicate_generator(1, 0)
    rng.standard_normal(4)  # the centre's draw (times init_std 0)
    eps = rng.standard_normal((3, 4))
    x = s.ask()
    assert np.allclose(x[0::2], 0.5 * eps) and np.allclose(x[1::2], -0.5 * eps)
    f = np.array([3.0, 1.0, 0.0, 5.0, 2.0, 4.0])
    s.tell(f)
    u = np.array([3, 1, 0, 5, 2, 4]) / 5 - 0.5  # ranks / (n - 1) - 0.5
    g = (u[0::2] - u[1::2]) @ eps / 6
    globalg = -g + 0.005 * 0.0
    m, v = 0.1 * globalg, 0.001 * globalg**2
    a = 0.1 * np.sqrt(1 - 0.999) / (1 - 0.9)
    assert np.allclose(s.centre, -a * m / (np.sqrt(v) + 1e-8))
    assert s.generation == 1


def test_a_hidden_layer_network_runs_through_every_evaluator(tmp_path: Path, source):
    distributed = pytest.importorskip("distributed")
    spec = _spec(
        source,
        OPTIMIZERS["openai-es"],
        replicates=1,
        ga=GAConfig(generations=2, epochs=1, steps=60),
        controller=ControllerSpec(architecture=HIDDEN, encoding="real"),
    )
    _run(tmp_path / "inline" / "run", spec)
    best = load_genome(tmp_path / "inline" / "run" / "rep00" / "best.json")
    assert best.architecture == HIDDEN and best.genes.shape == (HIDDEN.n_parameters,)
    _run(tmp_path / "procs" / "run", spec, workers=2)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        _run(tmp_path / "dask" / "run", spec, executor="dask", scheduler=cluster.scheduler_address)
    want = _snapshot(tmp_path / "inline" / "run")
    assert _snapshot(tmp_path / "procs" / "run") == want and _snapshot(tmp_path / "dask" / "run") == want
    # the GA evolves 8-bit genes of the same network
    ga_spec = _spec(
        source,
        None,
        replicates=1,
        ga=GAConfig(parents=3, offspring=2, generations=2, epochs=1, steps=60),
        controller=ControllerSpec(architecture=HIDDEN),
    )
    _run(tmp_path / "ga" / "run", ga_spec)
    g = load_genome(tmp_path / "ga" / "run" / "rep00" / "best.json")
    assert g.encoding == "8bit" and g.genes.shape == (HIDDEN.n_parameters,)


def test_an_optimizer_and_an_encoding_that_do_not_go_together_are_refused(source):
    with pytest.raises(ConfigError, match="optimizer cma evolves real genes"):
        _spec(source, OPTIMIZERS["cma"], controller=ControllerSpec(encoding="8bit"))
    with pytest.raises(ConfigError, match="optimizer ga evolves 8bit genes"):
        _spec(source, None, controller=ControllerSpec(encoding="real"))


# ------------------------------------------------------------------------------ re-evaluation of the best


def test_reevaluation_keeps_evolution_as_it_is_and_keeps_the_best_on_fresh_lives(tmp_path: Path, source):
    cfg = GAConfig(parents=4, offspring=3, generations=4, epochs=2, steps=150, mutation_rate=0.03)
    _run(tmp_path / "off" / "run", _spec(source, None, ga=cfg))
    _run(tmp_path / "on" / "run", _spec(source, None, ga=cfg.replace(reevaluate=3, reevaluate_lives=2)))
    from simulator import Simulator

    sim = Simulator(source.tables, resolve_world().world)
    for r in ("rep00", "rep01"):
        off, on = tmp_path / "off" / "run" / r, tmp_path / "on" / "run" / r
        # the GA's draws are the same: identical statistics, every generation
        assert (off / "stats.csv").read_bytes() == (on / "stats.csv").read_bytes()
        for gen in range(4):
            g = load_genome(on / "genomes" / f"gen{gen:04d}.json")
            re = g.provenance["reevaluation"]
            assert len(re["candidates"]) == 3 and re["lives"] == 2 and re["epochs"] == 4
            assert re["seed"] == ga.reevaluation_seed(13, int(r[-1]), gen)
            assert re["kept"] == re["candidates"][int(np.argmax(re["fitness"]))]
            # the kept fitness is what the simulator gives the kept genome on those fresh lives
            res = sim.evaluate(g.weights[None], epochs=4, steps=150, seed=re["seed"], stream_ids=[0])
            from evolve.fitness import score

            assert score(res, FitnessWeights()).total[0] == pytest.approx(re["kept_fitness"], abs=1e-12)
        # the kept individual is the in-evolution best (off's genome) exactly when the re-evaluation says so
        stats = read_stats(on / "stats.csv")
        for gen in range(4):
            kept = load_genome(on / "genomes" / f"gen{gen:04d}.json")
            best = load_genome(off / "genomes" / f"gen{gen:04d}.json")
            same = kept.provenance["reevaluation"]["kept"] == stats["best_index"][gen]
            if same:
                assert np.array_equal(kept.genes, best.genes)
    # the resumed run of a re-evaluating experiment gives the same files
    seen = []

    def stop(report):
        seen.append(report)
        if len(seen) == 3:
            raise _Kill()

    out = tmp_path / "killed" / "run"
    with pytest.raises(_Kill):
        _run(out, _spec(source, None, ga=cfg.replace(reevaluate=3, reevaluate_lives=2)), progress=stop)
    run = Run.open(out)
    with make_evaluator(source.tables, run.spec.world.json, 2, 150) as ev:
        run.execute(ev)
    assert _snapshot(out) == _snapshot(tmp_path / "on" / "run")


def test_reevaluation_seeds_are_their_own_stream():
    seeds = {ga.reevaluation_seed(0, r, g) for r in range(3) for g in range(50)}
    assert len(seeds) == 150 and all(0 <= s < 2**63 for s in seeds)
    rng = ga.replicate_generator(0, 0)
    assert ga.evaluation_seed(rng) not in seeds


# ------------------------------------------------------------------------------ obstacle avoidance


def test_the_obstacle_avoidance_fitness_is_floreano_and_mondadas(source):
    from evolve.fitness import fitness_of
    from simulator import Simulator

    world = resolve_world("obstacle")
    arch = Architecture(inputs=tuple(f"s{k}" for k in range(8)), outputs=("left_wheel", "right_wheel"))
    sim = Simulator(source.tables, world.world, architecture=arch)
    w = np.random.default_rng(3).normal(0, 2, (6, arch.n_parameters))
    res = sim.evaluate(w, epochs=3, steps=100, seed=2)
    fit = fitness_of(res, "obstacle_avoidance", FitnessWeights())
    want = (res.terms["avoidance_sum"] / 100).mean(axis=1)
    assert np.allclose(fit.total, want) and np.all((fit.total >= 0) & (fit.total <= 1))
    assert np.allclose(fit.measures["speed"], (res.terms["wheel_speed_sum"] / 100).mean(axis=1))
    assert np.allclose(fit.contributions["avoidance"], fit.total) and not np.any(fit.contributions["release"])
    assert np.all(fit.total <= fit.measures["speed"] + 1e-12)  # V (1 - sqrt dv)(1 - i) <= V
