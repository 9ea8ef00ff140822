"""Evaluate designs in batches, the same way on every backend: serial, a local process pool, or Dask.

    with make_evaluator(cfg) as ev:
        r = ev.evaluate(X, first_id)      # X (n, v): the design variables (default rho_a, rho_f, gamma_deg)
        r.F, r.G, r.status, r.rule, r.error

A backend cuts the designs into batches (`optimise.parallel.batch_size` each; by default a generation
in one batch a worker: serial, one) and runs the same function on each, `evaluate_batch`. A design's
numbers do not depend on the batch it is in (`Objectives.evaluate` works out every design on its own,
bit for bit), so the backend never changes a result. `evaluate_batch` builds `hdopt.Objectives` once per process from the config dict (a
per-process cache: a pool initializer or a Dask actor's constructor warms it) and never raises for one design:
a design whose evaluation raises is `failed`, with its error text; one the model rejects is `invalid`,
with its rule. A batch whose worker dies is resubmitted (`optimise.parallel.retries` times, then its
designs are `failed`).

Fault injection, for tests only: the environment variable HDOPT_FAULT_INJECT, read by evaluate_batch in
the process that evaluates, holds `;`-separated entries `raise:ID[,ID...]` (the design with that
evaluation id raises RuntimeError) and `kill:ID[,ID...]` (the process evaluating it kills itself with
SIGKILL, once: it first leaves a marker `kill-ID` in the folder HDOPT_FAULT_STATE, which must be set).
Evaluation ids count the designs of a run from 0 in the order they are evaluated.
"""
from __future__ import annotations

import functools
import itertools
import json
import math
import os
import signal
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError, HdoptError

OK, INVALID, FAILED = "ok", "invalid", "failed"
# the local Dask cluster: single-threaded BLAS (as Dask sets it), but glibc's own malloc tuning - Dask's
# MALLOC_TRIM_THRESHOLD_=65536 turns every numpy temporary above 128 kB into an mmap/munmap with its page
# faults (the batched model runs 35% slower so) -, no statistical profiler (it takes the GIL every 10 ms
# from the evaluation), and the event loops' monitors less often (a generation of 100 designs on 2
# workers: 14% less wall time)
LOCAL_WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}
FAULT_ENV, FAULT_STATE_ENV = "HDOPT_FAULT_INJECT", "HDOPT_FAULT_STATE"


@dataclass(frozen=True)
class BatchResult:
    """Evaluations of n designs: F (n, k), G (n, c) NaN unless status is ok; rule for invalid, error for failed."""
    ids: np.ndarray
    F: np.ndarray
    G: np.ndarray
    status: list
    rule: list
    error: list

    def __len__(self) -> int:
        return len(self.ids)

    @staticmethod
    def failed(ids, k: int, c: int, error: str) -> "BatchResult":
        n = len(ids)
        return BatchResult(np.asarray(ids, dtype=np.int64), np.full((n, k), np.nan), np.full((n, c), np.nan),
                           [FAILED] * n, [None] * n, [error] * n)

    @staticmethod
    def concat(parts: list["BatchResult"], k: int, c: int) -> "BatchResult":
        if not parts:
            return BatchResult(np.zeros(0, dtype=np.int64), np.zeros((0, k)), np.zeros((0, c)), [], [], [])
        return BatchResult(np.concatenate([p.ids for p in parts]), np.concatenate([p.F for p in parts]),
                           np.concatenate([p.G for p in parts]), [s for p in parts for s in p.status],
                           [s for p in parts for s in p.rule], [s for p in parts for s in p.error])


# ------------------------------------------------------------------------------- the per-process model
def config_key(config: dict) -> str:
    return json.dumps(config, sort_keys=True, separators=(",", ":"))


def objectives_for(config: dict):
    """hdopt.Objectives of a config dict, built once per process (one run's model a process)."""
    return _objectives_of(config_key(config))


@functools.lru_cache(maxsize=1)
def _objectives_of(key: str):
    from ..config import load_config
    from ..problem.objectives import Objectives

    return Objectives(load_config(json.loads(key)))


def _exit_with_parent(parent: int, every_s: float = 0.5) -> None:
    """End this worker when the run that started it is gone (killed with SIGKILL, it cannot say so)."""
    def watch() -> None:
        while True:
            time.sleep(every_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="hdopt-parent-watch", daemon=True).start()


def _init_worker(config: dict, parent: int) -> None:
    """Process-pool initializer: build the model before the first batch arrives; die with the run."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is the parent's to handle
    _exit_with_parent(parent)
    objectives_for(config)


# ------------------------------------------------------------------------------------ fault injection
def _faults() -> dict[str, set[int]]:
    spec = os.environ.get(FAULT_ENV, "").strip()
    out: dict[str, set[int]] = {"raise": set(), "kill": set()}
    if not spec:
        return out
    for entry in filter(None, (e.strip() for e in spec.split(";"))):
        kind, _, ids = entry.partition(":")
        if kind not in out or not ids:
            raise ConfigError(FAULT_ENV, spec, "entries are raise:ID[,ID...] or kill:ID[,ID...], ';'-separated")
        try:
            out[kind].update(int(v) for v in ids.split(","))
        except ValueError:
            raise ConfigError(FAULT_ENV, spec, "evaluation ids must be whole numbers") from None
    return out


def _maybe_kill(ids, faults: dict[str, set[int]]) -> None:
    hit = sorted(faults["kill"] & set(int(i) for i in ids))
    if not hit:
        return
    state = os.environ.get(FAULT_STATE_ENV)
    if not state:
        raise ConfigError(FAULT_STATE_ENV, None, f"{FAULT_ENV}=kill:... needs a folder for its once-only markers")
    for i in hit:
        marker = Path(state) / f"kill-{i}"
        if not marker.exists():
            marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)


# ------------------------------------------------------------------------------------ one batch
def _from_evaluation(ids, ev) -> BatchResult:
    status = [OK if v else INVALID for v in ev.valid]
    return BatchResult(np.asarray(ids, dtype=np.int64), np.asarray(ev.F, dtype=float), np.asarray(ev.G, dtype=float),
                       status, [None if v else (r or "invalid") for v, r in zip(ev.valid, ev.rule)], [None] * len(status))


def _error_text(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    return text if len(text) <= 2000 else text[:1997] + "..."


def evaluate_batch(config: dict, X, first_id: int) -> BatchResult:
    """Evaluate designs first_id, first_id + 1, ... (rows of X) with the model of config; never raises
    for a design. The one function every backend runs."""
    obj = objectives_for(config)
    X = np.asarray(X, dtype=float).reshape(-1, len(obj.variables))
    ids = first_id + np.arange(len(X), dtype=np.int64)
    faults = _faults()
    _maybe_kill(ids, faults)
    k, c = len(obj.names), len(obj.constraint_names)
    if not (faults["raise"] & set(ids.tolist())):
        try:
            return _from_evaluation(ids, obj.evaluate(X))
        except Exception:  # noqa: BLE001 - find the design that raised, below
            pass
    parts = []
    for i, x in zip(ids, X):
        try:
            if int(i) in faults["raise"]:
                raise RuntimeError(f"injected fault ({FAULT_ENV}) in evaluation {int(i)}")
            parts.append(_from_evaluation([i], obj.evaluate(x[None, :])))
        except Exception as exc:  # noqa: BLE001 - one design's failure is recorded, the run goes on
            parts.append(BatchResult.failed([i], k, c, _error_text(exc)))
    return BatchResult.concat(parts, k, c)


def partition(n: int, batch_size: int | None, slots: int = 1) -> list[slice]:
    """The batches of n designs: batch_size each (default: one batch for each of `slots` workers)."""
    if n == 0:
        return []
    size = batch_size or max(1, math.ceil(n / max(1, slots)))
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


# ------------------------------------------------------------------------------------ the backends
class Evaluator:
    """Cuts designs into batches and evaluates them in order (serial); subclasses run batches elsewhere."""

    backend = "serial"
    slots = 1                                # batches a generation is cut into by default (its workers)

    def __init__(self, config: dict, k: int, c: int, batch_size: int | None = None, retries: int = 3):
        self.config, self.k, self.c = config, k, c
        self.batch_size, self.retries = batch_size, retries
        self.resubmitted = 0                 # batches sent again after their worker died

    def describe(self) -> dict:
        return {"backend": self.backend, "batch_size": self.batch_size, "retries": self.retries}

    def evaluate(self, X, first_id: int) -> BatchResult:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        jobs = [(X[s], first_id + s.start) for s in partition(len(X), self.batch_size, self.slots)]
        return BatchResult.concat(self._run(jobs), self.k, self.c)

    def _run(self, jobs) -> list[BatchResult]:
        return [evaluate_batch(self.config, X, i0) for X, i0 in jobs]

    def _retry(self, jobs, submit, lost) -> list[BatchResult]:
        """Run jobs through submit(job) -> future; a future failing with a `lost` error is resubmitted."""
        results: list = [None] * len(jobs)
        attempts = [0] * len(jobs)
        pending = list(range(len(jobs)))

        def send(job):
            try:
                return submit(job)
            except lost as exc:              # the worker was known lost when the batch was sent
                failed = Future()
                failed.set_exception(exc)
                return failed

        while pending:
            futures = [(j, send(jobs[j])) for j in pending]
            pending = []
            for j, fut in futures:
                try:
                    results[j] = fut.result()
                except lost as exc:
                    attempts[j] += 1
                    if attempts[j] > self.retries:
                        ids = jobs[j][1] + np.arange(len(jobs[j][0]))
                        results[j] = BatchResult.failed(
                            ids, self.k, self.c, f"worker lost {attempts[j]} times: {_error_text(exc)}")
                    else:
                        self.resubmitted += 1
                        pending.append(j)
            if pending:
                self._recover()
        return results

    def _recover(self) -> None:
        """Make the backend usable again after a worker died."""

    def close(self) -> None:
        """Release workers."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ProcessEvaluator(Evaluator):
    """A local pool of `workers` processes (spawned), each building the model once in its initializer."""

    backend = "processes"

    def __init__(self, config, k, c, batch_size=None, retries=3, workers: int = 2):
        super().__init__(config, k, c, batch_size, retries)
        self.workers = self.slots = workers
        self._pool = None
        self._start()

    def describe(self) -> dict:
        return {**super().describe(), "workers": self.workers}

    def _start(self) -> None:
        import multiprocessing

        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_init_worker, initargs=(self.config, os.getpid()))

    def _run(self, jobs):
        return self._retry(jobs, lambda job: self._pool.submit(evaluate_batch, self.config, *job), BrokenProcessPool)

    def _recover(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._start()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class BatchRunner:
    """Dask actor: evaluates batches on its worker with the model built there once (`evaluate_batch`).
    A call goes from the client straight to the worker and back, not through the scheduler: on 2 local
    workers a generation's round trip is ~3 ms instead of the ~13 ms of two tasks."""

    def __init__(self, config: dict):
        self.config = config
        objectives_for(config)

    def evaluate(self, X, first_id: int) -> BatchResult:
        return evaluate_batch(self.config, X, first_id)


class DaskEvaluator(Evaluator):
    """Batches sent to Dask workers: a LocalCluster of `workers` single-threaded processes, or the
    scheduler at `address`. Each worker holds one `BatchRunner` actor, which builds the model there once
    (actors are made on every worker at the start and after a worker is lost); batch j goes to actor j
    mod the actors.
    A batch whose worker died is sent again to the actors of the workers there are then."""

    backend = "dask"
    RECOVER_TIMEOUT_S = 60.0                 # waiting for a lost worker's replacement before going on without
    ACTOR_TIMEOUT_S = 60.0                   # starting the actors (each builds the model once)
    ACTOR_ATTEMPTS = 4

    def __init__(self, config, k, c, batch_size=None, retries=3, workers: int = 2, address: str | None = None):
        super().__init__(config, k, c, batch_size, retries)
        import logging

        import dask
        from distributed import Client, LocalCluster

        self.workers, self.address = workers, address
        self.cluster = None
        self.actors: list = []
        try:
            if address is None:
                with dask.config.set(LOCAL_WORKER_CONFIG):
                    self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                dashboard_address=None, silence_logs=logging.CRITICAL)
                self.client = Client(self.cluster)
            else:
                self.client = Client(address, timeout=20)
        except (OSError, TimeoutError) as exc:
            self.close()
            where = f"the Dask scheduler at {address}" if address else "a local Dask cluster"
            raise HdoptError(f"cannot start or reach {where}: {exc}") from None
        self._start_actors()

    def _worker_addresses(self) -> list[str]:
        return sorted(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def _start_actors(self) -> None:
        """One actor on each worker there is. A worker the scheduler still lists may be on its way out (a
        lost one's nanny restarting it): the actor asks for its worker loosely, so it goes to another where
        that one is gone, and an attempt that does not finish in ACTOR_TIMEOUT_S is made again with the
        workers there are then."""
        from distributed import TimeoutError as DaskTimeout

        for attempt in range(self.ACTOR_ATTEMPTS):
            addresses = self._worker_addresses()
            if not addresses:
                raise HdoptError(f"the Dask scheduler {self.address or 'of the local cluster'} has no workers")
            futures = [self.client.submit(BatchRunner, self.config, actor=True, pure=False, workers=[a],
                                          allow_other_workers=True) for a in addresses]
            try:
                self.actors = [f.result(timeout=self.ACTOR_TIMEOUT_S) for f in futures]
                break
            except (DaskTimeout, TimeoutError):
                for f in futures:
                    f.cancel()
        else:
            raise HdoptError(f"no Dask actor could be started on {self._worker_addresses()} in "
                             f"{self.ACTOR_ATTEMPTS} attempts of {self.ACTOR_TIMEOUT_S:g} s")
        self.slots = len(self.actors)

    def describe(self) -> dict:
        return {**super().describe(), "workers": len(self._worker_addresses()) if self.client else self.workers,
                "scheduler_address": self.address or "local cluster", "dispatch": "actors"}

    def _run(self, jobs):
        turn = itertools.count()

        def submit(job):
            return self.actors[next(turn) % len(self.actors)].evaluate(*job)

        # a dead worker: OSError (its comm) from a call under way, RuntimeError ("Worker holding Actor was
        # lost") from a call to an actor the scheduler knows lost
        return self._retry(jobs, submit, (OSError, RuntimeError))

    def _recover(self) -> None:
        """Wait for the cluster's workers (a local cluster's nannies restart theirs), then one actor on each."""
        want = self.workers if self.cluster is not None else 1
        try:
            self.client.wait_for_workers(want, timeout=self.RECOVER_TIMEOUT_S)
        except TimeoutError:
            pass                                 # go on with the workers there are
        self._start_actors()

    def close(self) -> None:
        client, cluster = getattr(self, "client", None), getattr(self, "cluster", None)
        self.client = self.cluster = None
        self.actors = []
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def make_evaluator(cfg, k: int, c: int) -> Evaluator:
    """The evaluator of cfg.optimise.parallel for the model of cfg (k objectives, c constraints)."""
    p = cfg.optimise.parallel
    config = cfg.as_dict()
    if p.backend == "processes":
        return ProcessEvaluator(config, k, c, p.batch_size, p.retries, workers=p.workers)
    if p.backend == "dask":
        return DaskEvaluator(config, k, c, p.batch_size, p.retries, workers=p.workers, address=p.scheduler_address)
    return Evaluator(config, k, c, p.batch_size, p.retries)
