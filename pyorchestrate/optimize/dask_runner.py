"""The Dask runner: evaluations on a dask.distributed cluster (a scheduler address, or a LocalCluster),
each inside a pool worker of its own on the dask worker (timeouts and crash protection as on one machine);
evaluations lost with a dead worker are resubmitted as the pool runner retries them.

On a scheduler at an address (a real cluster: `dask scheduler`, `dask worker ADDRESS`, possibly other
machines) a task that can be shipped (`shipped()`: a simulation task's system as one .ssp archive's bytes)
is sent that way, once per worker (scattered), so the workers need no shared file system and no copy of
the FMUs or the scenario's folder."""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing as mp
import os
import pickle
import traceback
from collections.abc import Sequence
from typing import Any

from pyorchestrate.errors import UserError
from pyorchestrate.optimize.runners import (
    EvalResult,
    OnResult,
    PoolRunner,
    Runner,
    SerialRunner,
    as_job,
)

_DASK_RUNNERS: dict[tuple[str, int], Runner] = {}  # in each dask worker: (token, thread) -> its runner

DAEMONIC_WORKERS = (
    "the dask workers{where} are daemonic processes, which cannot start the process that gives each "
    "evaluation its timeout and crash protection: start the cluster inside "
    "`with dask.config.set({{'distributed.worker.daemon': False}}):` (LocalCluster(..., processes=True); "
    "for `dask worker` set DASK_DISTRIBUTED__WORKER__DAEMON=False), or pass allow_in_process=True to "
    "evaluate inside the dask workers without that protection"
)


def _worker_is_daemonic() -> bool:
    """Runs on a dask worker: True when it may not start child processes (distributed.worker.daemon)."""
    return bool(mp.current_process().daemon)


def _dask_evaluate(
    task_bytes: bytes,
    token: str,
    x: Any,
    timeout: float | None,
    recycle_after: int,
    allow_in_process: bool = False,
) -> tuple:
    """Runs on a dask worker: each worker thread keeps a one-process PoolRunner (so a segfault or a hang
    kills only that child, never the dask worker) and reuses it for every evaluation of this task. A
    daemonic worker cannot start that process: refused, or in-process if the caller allowed it."""
    import threading

    key = (token, threading.get_ident())
    runner = _DASK_RUNNERS.get(key)
    if runner is None:
        task = pickle.loads(task_bytes)
        if _worker_is_daemonic():
            if not allow_in_process:
                where = (
                    f" ({threading.current_thread().name}, started after the run began: a restarted worker?)"
                )
                return ("setup_error", DAEMONIC_WORKERS.format(where=where), "UserError", "")
            runner = SerialRunner(task, recycle_after)
        else:
            runner = PoolRunner(task, 1, timeout, recycle_after)
        _DASK_RUNNERS[key] = runner
    try:
        r = runner.map([x])[0]
    except Exception as exc:  # setup failed (missing FMU ...): the parent raises it for the user
        _DASK_RUNNERS.pop(key, None)
        return ("setup_error", str(exc), type(exc).__name__, traceback.format_exc())
    return ("result", r.f, r.info, r.status, r.seconds)


def _dask_cleanup(token: str) -> int:
    """Runs on every dask worker at close(): stop this task's evaluation processes (frees their FMUs)."""
    keys = [k for k in _DASK_RUNNERS if k[0] == token]
    for k in keys:
        with contextlib.suppress(Exception):
            _DASK_RUNNERS.pop(k).close()
    return len(keys)


class DaskRunner(Runner):
    """Evaluations on a dask.distributed cluster: `address` of a scheduler, or a LocalCluster of `workers`.

    Each dask worker thread keeps one persistent evaluation process (a one-worker PoolRunner), so the task
    is set up once per thread, a crash or hang is contained and timed out per evaluation as in
    PoolRunner, and recycling works the same. Workers must allow child processes
    (`distributed.worker.daemon: false`): daemonic ones are refused with a UserError that says how to
    start the cluster, unless `allow_in_process=True` (evaluated in the dask worker, no timeout and no
    crash protection). A dask worker lost while evaluating (e.g. out of memory) gives status "lost" (penalised, never cached;
    dask itself retries a task on another worker as configured by `distributed.scheduler.allowed-failures`).
    """

    def __init__(
        self,
        task: Any,
        address: str | None = None,
        workers: int = 2,
        timeout: float | None = None,
        recycle_after: int = 0,
        allow_in_process: bool = False,
    ) -> None:
        super().__init__(task)
        self.address = address
        self.workers = workers
        self.timeout = timeout
        self.recycle_after = recycle_after
        self.allow_in_process = allow_in_process
        self._task_bytes = self._pickled(task)
        self._token = os.urandom(8).hex()
        self._task_data: Any = None  # the task's bytes as scattered to every worker (a Future), or None
        self._client: Any = None
        self._cluster: Any = None
        self._config: Any = None
        self.max_retries = 2

    def bind(self, task: Any) -> None:
        """A new task gets a new token: the workers' evaluation processes of the old one are not reused."""
        if self._client is not None:
            with contextlib.suppress(Exception):
                self._client.run(_dask_cleanup, self._token)
        self.task = task
        self._task_bytes = self._pickled(task)
        self._token = os.urandom(8).hex()
        self._task_data = None

    @property
    def remote(self) -> bool:
        """A scheduler at an address: its workers may be on other machines."""
        return bool(self.address)

    def _pickled(self, task: Any) -> bytes:
        """The task as the workers get it: shipped with its files when the cluster is at an address."""
        shipped = getattr(task, "shipped", None) if self.remote else None
        return pickle.dumps(shipped() if shipped is not None else task)

    def _start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        if self.address:
            try:
                self._client = Client(self.address, timeout=30)
            except OSError as exc:
                raise UserError(f"--dask {self.address}: cannot connect to the scheduler ({exc})") from None
        else:
            # kept set while the cluster lives: a nanny reads it again when it restarts a worker that died
            # (kill -9, out of memory), and a restarted daemonic worker could not run its evaluations
            self._config = dask.config.set({"distributed.worker.daemon": False})
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.CRITICAL,  # failures are reported per evaluation, not as log noise
            )
            self._client = Client(self._cluster)
        if not self.allow_in_process:
            daemonic = sorted(a for a, d in self._client.run(_worker_is_daemonic).items() if d)
            if daemonic:
                self.close()
                where = f" at {', '.join(daemonic)}" if len(daemonic) <= 3 else f" ({len(daemonic)} of them)"
                raise UserError(DAEMONIC_WORKERS.format(where=where))

    @property
    def n_workers(self) -> int:
        if self._client is None:
            return self.workers
        return max(1, sum(w["nthreads"] for w in self._client.scheduler_info()["workers"].values()))

    def map(self, X: Sequence[Any], on_result: OnResult | None = None) -> list[EvalResult]:
        if self._client is None:
            self._start()
        X = [as_job(self.task, x) for x in X]

        if self._task_data is None:  # sent once to every worker, not with every evaluation
            self._task_data = self._client.scatter(self._task_bytes, broadcast=True, hash=False)

        def submit(x: Any) -> Any:
            return self._client.submit(
                _dask_evaluate, self._task_data, self._token, x, self.timeout, self.recycle_after,
                self.allow_in_process, pure=False,
            )  # fmt: skip

        futures = [submit(x) for x in X]
        out: list[EvalResult] = []
        for i in range(len(X)):  # gathered in input order
            lost = 0
            while True:
                try:
                    kind, *rest = futures[i].result()
                    break
                except (
                    Exception
                ) as exc:  # KilledWorker: the dask worker itself died (kill -9, OOM, lost node)
                    if lost < self.max_retries:  # as PoolRunner: x again, on a worker that is alive
                        lost += 1
                        self.stats["retried"] = self.stats.get("retried", 0) + 1
                        futures[i] = submit(X[i])
                        continue
                    why = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    kind, rest = (
                        "lost",
                        [f"the dask worker died {lost + 1} times while evaluating it ({why})"],
                    )
                    break
            if kind == "lost":
                out.append(EvalResult(math.nan, {"error": rest[0]}, "lost"))
                if on_result is not None:
                    on_result(i, out[-1])
                continue
            if kind == "setup_error":
                msg, typ, tb = rest
                for f in futures:
                    f.cancel()
                if typ == "UserError":
                    raise UserError(msg)
                raise RuntimeError(f"task setup failed on a dask worker: {typ}: {msg}\n{tb}")
            f, info, status, secs = rest
            out.append(EvalResult(f, info, status, secs))
            if on_result is not None:
                on_result(i, out[-1])
        self._count(out)
        return out

    def close(self) -> None:
        self._task_data = None
        if self._client is not None:
            with contextlib.suppress(Exception):
                self._client.run(_dask_cleanup, self._token)
            with contextlib.suppress(Exception):
                self._client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
        if self._config is not None:
            self._config.__exit__(None, None, None)
        self._client = self._cluster = self._config = None
