"""Where populations are evaluated: in this process, in local worker processes, or on a Dask cluster.

The GA itself (selection, mutation, files) always runs in the calling process; only the evaluation of a
population - one call of :meth:`simulator.Simulator.evaluate`, the expensive part - is sent out. The
simulator's result depends only on (tables, world, weights, seed, stream ids), never on the process or
the number of threads, so every evaluator gives identical results.

* :class:`InlineEvaluator` evaluates at once, here (``--workers 1``).
* :class:`ProcessEvaluator`: a ``concurrent.futures.ProcessPoolExecutor`` (``spawn`` start method: numba's
  thread pool does not survive ``fork``); each worker loads the tables once and runs numba with
  ``cores // workers`` threads, so the machine is not oversubscribed.
* :class:`DaskEvaluator`: an existing ``dask.distributed`` scheduler (``--executor dask --scheduler
  tcp://HOST:PORT``); the tables are sent once (scattered), the tasks carry weights and seeds.

Each has ``submit(weights, seed, stream_ids) -> future`` (a future with ``result()``), ``wait_first(futures)``
(the ones done, blocking until at least one is) and ``close()``.
"""

from __future__ import annotations

import abc
import concurrent.futures as cf
import multiprocessing
import os
import threading
from typing import Any, Iterable, Optional

import numpy as np

from evolve.errors import EvolveError
from khepera_common.checks import one_of, positive_int

__all__ = [
    "Evaluator",
    "InlineEvaluator",
    "ProcessEvaluator",
    "DaskEvaluator",
    "make_evaluator",
    "evaluate_population",
    "check_executor",
    "EXECUTORS",
]

EXECUTORS = ("local", "dask")

_LOCK = threading.Lock()  # numba's default (workqueue) threading layer must not be entered by two threads
_SIMS: dict[tuple[int, str, Any], Any] = {}
_WORKER: dict[str, Any] = {}


def _simulator(tables: Any, world_json: str, architecture: Any = None) -> Any:
    """A Simulator for (tables, world, architecture), cached per process (keeps a reference so the id stays
    valid); ``architecture`` None is the simulator's default (the paper's perceptron)."""
    import json

    from simulator import Simulator, World

    key = (id(tables), world_json, architecture)
    sim = _SIMS.get(key)
    if sim is None:
        if len(_SIMS) > 8:
            _SIMS.clear()
        world = World.from_dict(json.loads(world_json), where="run world")
        if architecture is None:  # the simulator's default, the paper's perceptron
            sim = Simulator(tables, world, n_robots=1)
        else:
            sim = Simulator(tables, world, n_robots=1, architecture=architecture)
        _SIMS[key] = sim
    return sim


def evaluate_population(
    tables: Any,
    world_json: str,
    weights: np.ndarray,
    epochs: int,
    steps: int,
    seed: int,
    stream_ids: np.ndarray,
    architecture: Any = None,
) -> Any:
    """One population through the simulator (:meth:`simulator.Simulator.evaluate`); returns its result."""
    with _LOCK:
        sim = _simulator(tables, world_json, architecture)
        return sim.evaluate(weights, epochs=epochs, steps=steps, seed=seed, stream_ids=stream_ids)


def cores() -> int:
    """Cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def set_numba_threads(n: int) -> int:
    """Limit numba's parallel kernels in this process to ``n`` threads (clamped to what numba has)."""
    import numba

    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


class Evaluator(abc.ABC):
    """Base class: see the module docstring."""

    name = "evaluator"

    def __init__(self, tables: Any, world_json: str, epochs: int, steps: int, architecture: Any = None) -> None:
        self.tables = tables
        self.world_json = world_json
        self.epochs = int(epochs)
        self.steps = int(steps)
        self.architecture = architecture

    @abc.abstractmethod
    def submit(self, weights: np.ndarray, seed: int, stream_ids: np.ndarray, epochs: Optional[int] = None) -> Any:
        """Start evaluating ``weights`` (n, n_parameters of the architecture) for ``epochs`` (default: the
        evaluator's) x ``steps``; returns a future whose result is the evaluation."""

    def wait_first(self, futures: Iterable[Any]) -> list[Any]:
        done, _ = cf.wait(list(futures), return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self) -> None:  # noqa: B027 - a hook with nothing to release by default, not an abstract method
        """Release the workers (pending evaluations are cancelled)."""

    def __enter__(self) -> "Evaluator":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def describe(self) -> str:
        return self.name


class InlineEvaluator(Evaluator):
    """Evaluates in the calling process at submit time (the numba threads of this process)."""

    name = "inline"

    def submit(self, weights: np.ndarray, seed: int, stream_ids: np.ndarray, epochs: Optional[int] = None) -> cf.Future:
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(
                evaluate_population(
                    self.tables,
                    self.world_json,
                    weights,
                    epochs or self.epochs,
                    self.steps,
                    seed,
                    stream_ids,
                    self.architecture,
                )
            )
        except Exception as exc:  # delivered through result(), like the other evaluators
            fut.set_exception(exc)
        return fut

    def describe(self) -> str:
        import numba

        return f"in this process ({numba.get_num_threads()} numba threads)"


def _worker_init(tables: Any, world_json: str, threads: int) -> None:
    set_numba_threads(threads)
    _WORKER["tables"] = tables
    _WORKER["world_json"] = world_json


def _worker_evaluate(
    weights: np.ndarray, epochs: int, steps: int, seed: int, stream_ids: np.ndarray, architecture: Any = None
) -> Any:
    return evaluate_population(
        _WORKER["tables"], _WORKER["world_json"], weights, epochs, steps, seed, stream_ids, architecture
    )


class ProcessEvaluator(Evaluator):
    """Local worker processes (``spawn``), each with ``threads`` numba threads."""

    name = "local"

    def __init__(
        self,
        tables: Any,
        world_json: str,
        epochs: int,
        steps: int,
        workers: int,
        threads: Optional[int] = None,
        architecture: Any = None,
    ) -> None:
        super().__init__(tables, world_json, epochs, steps, architecture)
        self.workers = workers = positive_int("workers", workers, error=EvolveError)
        self.threads = threads if threads is not None else max(1, cores() // workers)
        ctx = multiprocessing.get_context("spawn")
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(tables, world_json, self.threads)
        )

    def submit(self, weights: np.ndarray, seed: int, stream_ids: np.ndarray, epochs: Optional[int] = None) -> cf.Future:
        return self._pool.submit(
            _worker_evaluate, weights, epochs or self.epochs, self.steps, seed, stream_ids, self.architecture
        )

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def describe(self) -> str:
        return f"{self.workers} local worker processes x {self.threads} numba threads"


class DaskEvaluator(Evaluator):
    """Tasks on an existing Dask cluster (``distributed.Client(scheduler)``)."""

    name = "dask"

    def __init__(
        self,
        tables: Any,
        world_json: str,
        epochs: int,
        steps: int,
        scheduler: Any,
        connect_timeout: float = 10.0,
        architecture: Any = None,
    ) -> None:
        super().__init__(tables, world_json, epochs, steps, architecture)
        try:
            import distributed
        except ImportError:
            raise EvolveError("--executor dask needs dask.distributed: pip install 'dask[distributed]'") from None
        self._distributed = distributed
        self._own_client = not isinstance(scheduler, distributed.Client)
        try:
            self._client = (
                distributed.Client(scheduler, timeout=f"{connect_timeout}s") if self._own_client else scheduler
            )
        except (OSError, TimeoutError) as exc:
            raise EvolveError(f"cannot reach the Dask scheduler {scheduler!r} ({exc})") from None
        self._tables = self._client.scatter(tables, broadcast=True)
        self.scheduler = str(getattr(self._client, "scheduler", scheduler))

    def submit(self, weights: np.ndarray, seed: int, stream_ids: np.ndarray, epochs: Optional[int] = None) -> Any:
        return self._client.submit(
            evaluate_population,
            self._tables,
            self.world_json,
            weights,
            epochs or self.epochs,
            self.steps,
            seed,
            stream_ids,
            self.architecture,
            pure=False,
        )

    def wait_first(self, futures: Iterable[Any]) -> list[Any]:
        done, _ = self._distributed.wait(list(futures), return_when="FIRST_COMPLETED")
        return list(done)

    def close(self) -> None:
        if self._own_client:
            self._client.close()

    def describe(self) -> str:
        return f"Dask cluster at {self.scheduler}"


def check_executor(executor: str, workers: int = 1, scheduler: Optional[Any] = None) -> None:
    """Refuse inconsistent ``--executor/--workers/--scheduler`` (before a run folder is made)."""
    one_of("--executor", executor, EXECUTORS, error=EvolveError)
    if executor == "dask" and scheduler is None:
        raise EvolveError("--executor dask needs --scheduler tcp://HOST:PORT")
    if executor != "dask" and scheduler is not None:
        raise EvolveError("--scheduler goes with --executor dask")
    positive_int("--workers", workers, error=EvolveError)


def make_evaluator(
    tables: Any,
    world_json: str,
    epochs: int,
    steps: int,
    *,
    executor: str = "local",
    workers: int = 1,
    scheduler: Optional[Any] = None,
    connect_timeout: float = 10.0,
    architecture: Any = None,
) -> Evaluator:
    """The evaluator for the command line's ``--executor/--workers/--scheduler``.

    ``local`` with one worker evaluates in this process; with more, in worker processes. ``dask`` needs
    ``scheduler`` (an address such as ``tcp://127.0.0.1:8786`` or a ``distributed.Client``). ``architecture``
    (a :class:`simulator.network.Architecture`, e.g. ``RunSpec.controller.architecture``) is the network the
    simulator runs; None is the simulator's default, the paper's perceptron.
    """
    check_executor(executor, workers, scheduler)
    if executor == "dask":
        return DaskEvaluator(tables, world_json, epochs, steps, scheduler, connect_timeout, architecture=architecture)
    if workers == 1:
        return InlineEvaluator(tables, world_json, epochs, steps, architecture)
    return ProcessEvaluator(tables, world_json, epochs, steps, workers, architecture=architecture)
