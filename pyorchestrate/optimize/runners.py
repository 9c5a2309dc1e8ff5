"""Runners: evaluate a batch of parameter vectors with a task spec, results always in input order.

- `SerialRunner`: in this process (no protection against a crashing FMU; for debugging and tiny jobs).
- `PoolRunner`: persistent worker processes (spawn by default). Each unpickles the task spec, calls
  `setup()` once (loads its FMUs) and reuses it; recycled after `recycle_after` evaluations; an evaluation
  running past `timeout` gets its worker killed; a worker that dies (segfault, `os._exit`) or hangs gives
  that individual status "crash"/"timeout" (the problem turns it into the penalty) and is replaced.
  A worker killed from outside (SIGKILL/SIGTERM: the OOM killer, `kill`) says nothing about x: its
  evaluation is run again on a fresh worker (`max_retries` times), then reported as "lost" (not cached).
  The temporary folders of a dead worker are removed by the parent.
- `DaskRunner`: the same interface on `distributed` (a scheduler address, or a LocalCluster). Daemonic
  dask workers (which cannot start the protecting process) are refused unless `allow_in_process=True`.

A runner's unit of work is a parameter vector x (float64) for an optimiser's task, or any picklable job
for a task that says `takes_jobs = True` (`pyorchestrate.batch`: a system, a parameter set, stop, step).

Because the GA runs in the parent and a result depends only on x, any number of workers gives the same
results as one: the order of completion never reaches the algorithm.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import math
import multiprocessing as mp
import os
import pickle
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.plain import plain

STATUSES = ("ok", "error", "crash", "timeout", "nonfinite", "lost", "infeasible")
# a worker that died of one of these was killed from outside (OOM killer, kill, a shutdown): not a
# property of x, so its evaluation is retried and never cached; SIGTERM'd workers exit 143 (cleanly)
EXTERNAL_DEATHS = (-signal.SIGKILL, -signal.SIGTERM, 128 + signal.SIGKILL, 128 + signal.SIGTERM)


@dataclass
class EvalResult:
    """One evaluation: objective value (NaN when it failed), info/summary dict, status and duration."""

    f: float
    info: dict[str, Any] = field(default_factory=dict)
    status: str = "ok"  # one of STATUSES
    seconds: float = 0.0
    cached: bool = False

    @property
    def ok(self) -> bool:
        return self.status == "ok"


#: `map(X, on_result=...)` calls it with (input index, result) as each evaluation finishes
OnResult = Callable[[int, "EvalResult"], None]


def as_job(task: Any, item: Any) -> Any:
    """What the task is called with: x as a float64 vector, or the item itself for a task that takes jobs."""
    return item if getattr(task, "takes_jobs", False) else np.asarray(item, dtype=np.float64)


def jsonable(obj: Any) -> Any:
    """An info dict as plain JSON types (NaN kept: a failed evaluation's value)."""
    return plain(obj, nan=True)


def evaluate_one(task: Any, x: Any) -> EvalResult:
    """Call the task on x; an exception or a non-finite value becomes a failed result, never a raise."""
    t0 = time.perf_counter()
    try:
        f, info = task(x)
        f = float(f)
        status = "ok" if math.isfinite(f) else "nonfinite"
        info = jsonable(dict(info or {}))
    except Exception as exc:  # a failed simulation is a result, not a crash of the optimiser
        f, status = math.nan, "error"
        info = {"error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
    return EvalResult(f, info, status, time.perf_counter() - t0)


def describe_exit(code: int | None) -> str:
    """'signal SIGSEGV' / 'exit code 3' for a dead process's exitcode."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


class Runner:
    """Base class: `map(X)` evaluates rows of X with the task, returning EvalResults in input order;
    `on_result(i, result)` is called as each one finishes (progress, writing results as they come)."""

    def __init__(self, task: Any) -> None:
        self.task = task
        self.stats = {"evaluations": 0, "crash": 0, "timeout": 0, "error": 0, "workers_started": 0}

    @property
    def n_workers(self) -> int:
        return 1

    @property
    def remote(self) -> bool:
        """True when the workers may be on other machines, without this one's files (a task is then sent
        with them: `shipped()`, a batch's archive)."""
        return False

    def bind(self, task: Any) -> None:
        """Evaluate `task` from now on, with this runner's settings (running workers are stopped first)."""
        self.close()
        self.task = task

    def map(self, X: Sequence[Any], on_result: OnResult | None = None) -> list[EvalResult]:
        raise NotImplementedError

    def close(self) -> None:
        """Stop workers and release FMUs; the runner can be used again (workers restart)."""

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _count(self, results: list[EvalResult]) -> None:
        self.stats["evaluations"] += len(results)
        for r in results:
            if r.status in ("crash", "timeout", "error"):
                self.stats[r.status] += 1


class SerialRunner(Runner):
    """Evaluates in this process; `setup()` once, `close()` + `setup()` again every `recycle_after` runs."""

    def __init__(self, task: Any, recycle_after: int = 0) -> None:
        super().__init__(task)
        self.recycle_after = recycle_after
        self._ready = False
        self._n = 0

    def map(self, X: Sequence[Any], on_result: OnResult | None = None) -> list[EvalResult]:
        out = []
        for i, x in enumerate(X):
            if not self._ready:
                self.task.setup()
                self._ready, self._n = True, 0
                self.stats["workers_started"] += 1
            out.append(evaluate_one(self.task, as_job(self.task, x)))
            if on_result is not None:
                on_result(i, out[-1])
            self._n += 1
            if self.recycle_after and self._n >= self.recycle_after:
                self.close()
        self._count(out)
        return out

    def close(self) -> None:
        if self._ready:
            getattr(self.task, "close", lambda: None)()
            self._ready = False


# ==================================================================================================
# persistent process pool
# ==================================================================================================


def _die_with_parent() -> None:
    """Linux: have the kernel SIGKILL this worker when its parent dies (e.g. the optimiser was killed)."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1


def _pool_worker(conn: Connection, task_bytes: bytes) -> None:
    """Worker process: unpickle the task, setup() once, then answer (index, x) requests until None."""
    from pyorchestrate import outdir

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))  # finally: close, clean up
    _die_with_parent()
    atexit.register(outdir.cleanup)
    try:
        task = pickle.loads(task_bytes)
        task.setup()
    except BaseException as exc:
        conn.send(
            (
                "setup_error",
                (type(exc).__name__, str(exc).splitlines()[0] if str(exc) else "", traceback.format_exc()),
            )
        )
        return
    conn.send(("ready", os.getpid()))
    try:
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                break
            if msg is None:
                break
            index, x = msg
            r = evaluate_one(task, x)
            conn.send(("result", (index, r.f, r.info, r.status, r.seconds)))
    finally:
        with contextlib.suppress(Exception):
            getattr(task, "close", lambda: None)()


class _Slot:
    """Parent-side view of one worker process."""

    def __init__(self, proc: Any, conn: Connection) -> None:
        self.proc = proc
        self.conn = conn
        self.started = time.monotonic()
        self.ready = False
        self.job: int | None = None
        self.job_t0 = 0.0
        self.n_done = 0
        self.pid: int | None = None
        self.broken = False  # its pipe is closed: the process is gone and is replaced when noticed


class PoolRunner(Runner):
    """Persistent worker processes that each set the task up once; crash/hang-tolerant, order-preserving.

    workers: number of processes; timeout: seconds per evaluation (None = no limit); recycle_after:
    restart a worker after that many evaluations (0 = never); start_method: "spawn" or "forkserver"
    (not "fork": FMU libraries and threads in the parent do not survive a fork).
    """

    def __init__(
        self,
        task: Any,
        workers: int = 2,
        timeout: float | None = None,
        recycle_after: int = 0,
        start_method: str = "spawn",
        setup_timeout: float = 600.0,
        max_setup_failures: int = 3,
        max_retries: int = 2,
    ) -> None:
        super().__init__(task)
        if workers < 1:
            raise ValueError("PoolRunner needs at least one worker")
        self.workers = workers
        self.timeout = timeout
        self.recycle_after = recycle_after
        self.setup_timeout = setup_timeout
        self.max_setup_failures = max_setup_failures
        self.max_retries = max_retries
        self._ctx = mp.get_context(start_method)
        self._slots: list[_Slot] = []
        self._setup_failures = 0
        self._task_bytes = self._pickle(task)

    @staticmethod
    def _pickle(task: Any) -> bytes:
        try:
            return pickle.dumps(task)
        except Exception as exc:
            raise TypeError(
                f"the task spec {type(task).__name__} cannot be pickled for worker processes: {exc}"
            ) from exc

    def bind(self, task: Any) -> None:
        """A task that pickles as the running one keeps the workers (and the FMUs they loaded)."""
        task_bytes = self._pickle(task)
        if task_bytes != self._task_bytes:
            super().bind(task)
        self.task, self._task_bytes = task, task_bytes

    @property
    def n_workers(self) -> int:
        return self.workers

    def worker_pids(self) -> list[int | None]:
        """Process ids of the current workers (None while a worker is still starting)."""
        return [s.pid for s in self._slots]

    # ----------------------------------------------------------------------------------------------
    def _spawn(self) -> _Slot:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(target=_pool_worker, args=(child, self._task_bytes), daemon=True)
        proc.start()
        child.close()
        self.stats["workers_started"] += 1
        return _Slot(proc, parent)

    def _kill(self, slot: _Slot) -> None:
        with contextlib.suppress(Exception):
            slot.proc.kill()
        slot.proc.join(5)
        with contextlib.suppress(Exception):
            slot.conn.close()
        if slot.proc.exitcode is not None:  # a killed worker cannot remove its extracted FMUs: do it here
            from pyorchestrate.outdir import sweep_pid

            sweep_pid(slot.proc.pid)

    def _retire(self, slot: _Slot) -> None:
        """Ask a worker to stop (it closes its FMUs), kill it if it does not within 5 s."""
        with contextlib.suppress(Exception):
            slot.conn.send(None)
        slot.proc.join(5)
        if slot.proc.is_alive():
            self._kill(slot)
        with contextlib.suppress(Exception):
            slot.conn.close()

    def _setup_failed(self, why: str) -> None:
        self._setup_failures += 1
        if self._setup_failures >= self.max_setup_failures:
            self.close()
            raise RuntimeError(
                f"worker failed to set up the task {self._setup_failures} times in a row: {why}"
            )

    def map(self, X: Sequence[Any], on_result: OnResult | None = None) -> list[EvalResult]:
        X = [as_job(self.task, x) for x in X]
        n = len(X)
        results: list[EvalResult | None] = [None] * n
        attempts = [0] * n
        queue = deque(range(n))
        remaining = n
        finished: list[int] = []  # handed to on_result outside the pipe handling (its OSErrors are its own)

        def done(i: int, r: EvalResult) -> None:
            nonlocal remaining
            results[i] = r
            remaining -= 1
            if on_result is not None:
                finished.append(i)

        while len(self._slots) < self.workers:
            self._slots.append(self._spawn())
        while remaining:
            self._hand_out(queue, X)
            now = time.monotonic()
            deadlines = [s.job_t0 + self.timeout for s in self._slots if s.job is not None and self.timeout]
            deadlines += [s.started + self.setup_timeout for s in self._slots if not s.ready]
            wait_s = max(0.0, min(deadlines) - now) if deadlines else None
            wait([s.conn for s in self._slots] + [s.proc.sentinel for s in self._slots], wait_s)
            for k, s in enumerate(list(self._slots)):
                self._receive(s, done)
                if self._check(s, attempts, queue, done):
                    self._slots[k] = self._spawn()
            while finished:
                i = finished.pop(0)
                on_result(i, results[i])
        out = [r for r in results if r is not None]
        assert len(out) == n
        self._count(out)
        return out

    def _hand_out(self, queue: deque, X: list[Any]) -> None:
        """Send the next queued jobs to the idle, ready workers."""
        for s in self._slots:
            if s.ready and not s.broken and s.job is None and queue:
                i = queue.popleft()
                try:
                    s.conn.send((i, X[i]))
                except OSError:  # the worker died while idle (killed from outside): replaced by _check
                    queue.appendleft(i)
                    s.broken = True
                    continue
                s.job, s.job_t0 = i, time.monotonic()

    def _receive(self, s: _Slot, done: Callable[[int, EvalResult], None]) -> None:
        """Read what a worker has sent: its readiness, results, a setup error (raised here)."""
        try:
            while s.conn.poll():
                kind, payload = s.conn.recv()
                if kind == "ready":
                    s.ready, s.pid, self._setup_failures = True, payload, 0
                elif kind == "result":
                    i, f, info, status, secs = payload
                    s.job = None
                    s.n_done += 1
                    done(i, EvalResult(f, info, status, secs))
                elif kind == "setup_error":
                    typ, msg, tb = payload
                    self.close()
                    if typ == "UserError":
                        raise UserError(msg)
                    raise RuntimeError(f"task setup failed in a worker: {typ}: {msg}\n{tb}")
        except (EOFError, OSError):
            pass  # the process died; its sentinel tells in _check

    def _check(
        self, s: _Slot, attempts: list[int], queue: deque, done: Callable[[int, EvalResult], None]
    ) -> bool:
        """Deal with a dead, timed-out, stuck-in-setup or worn-out worker; True when it must be replaced."""
        now = time.monotonic()
        if s.proc.exitcode is not None or (not s.proc.is_alive()):
            s.proc.join(1)
            why = describe_exit(s.proc.exitcode)
            external = s.proc.exitcode in EXTERNAL_DEATHS
            if s.job is not None and external and attempts[s.job] < self.max_retries:
                attempts[s.job] += 1  # killed from outside: run x again on a fresh worker
                self.stats["retried"] = self.stats.get("retried", 0) + 1
                queue.appendleft(s.job)
                s.job = None
            elif s.job is not None:
                status = "lost" if external else "crash"
                tries = f" {attempts[s.job] + 1} times" if external else ""
                error = {"error": f"worker process died{tries} ({why})"}
                done(s.job, EvalResult(math.nan, error, status, now - s.job_t0))
            elif not s.ready:
                self._setup_failed(f"worker died during setup ({why})")
            self._kill(s)
            return True
        if s.job is not None and self.timeout and now - s.job_t0 > self.timeout:
            self._kill(s)
            error = {"error": f"evaluation exceeded {self.timeout:g} s; worker killed"}
            done(s.job, EvalResult(math.nan, error, "timeout", now - s.job_t0))
            return True
        if not s.ready and now - s.started > self.setup_timeout:
            self._kill(s)
            self._setup_failed(f"setup took longer than {self.setup_timeout:g} s")
            return True
        if s.job is None and self.recycle_after and s.n_done >= self.recycle_after:
            self._retire(s)
            return True
        return False

    def close(self) -> None:
        slots, self._slots = self._slots, []
        for s in slots:
            with contextlib.suppress(Exception):
                s.conn.send(None)
        deadline = time.monotonic() + 5
        for s in slots:
            s.proc.join(max(0.0, deadline - time.monotonic()))
            if s.proc.is_alive():
                self._kill(s)
            elif (
                s.proc.exitcode != 0
            ):  # it died (idle, killed from outside): its temp folders are ours to remove
                from pyorchestrate.outdir import sweep_pid

                sweep_pid(s.proc.pid)
            with contextlib.suppress(Exception):
                s.conn.close()
