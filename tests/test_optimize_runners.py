"""Runners: results in input order, equal across runners; crashed, exiting, hung and raising evaluations
become failed results and the pool carries on; workers are recycled; the cache avoids re-evaluation."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.optimize import make_task, parse_scenario
from pyorchestrate.optimize.cache import EvaluationCache
from pyorchestrate.optimize.dask_runner import DaskRunner
from pyorchestrate.optimize.objectives import ScenarioTask
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runners import EvalResult, PoolRunner, Runner, SerialRunner

FAULTY = """
name = "faulty"
[objective]
name = "faulty"
penalty = 1000.0
options = {{ fault = "{fault}", when = "p.x", above = 0.5, optimum = {{ "p.x" = 0.2, "p.y" = -0.3 }} }}
[variables]
"p.x" = {{ lower = -1, upper = 1 }}
"p.y" = {{ lower = -1, upper = 1 }}
"""


def faulty_task(fault: str):
    return make_task(parse_scenario(FAULTY.format(fault=fault)))


# rows 1 and 4 trip the fault (x > 0.5)
X = np.array([[0.1, 0.2], [0.9, 0.0], [-0.5, 0.5], [0.3, -0.3], [0.7, 0.7], [0.0, 0.0]])
BAD_ROWS = [1, 4]


def expected_f(x: np.ndarray) -> float:
    return math.fsum((x - np.array([0.2, -0.3])) ** 2)


@pytest.mark.parametrize(
    ("fault", "status", "words"),
    [
        ("segfault", "crash", "signal SIGSEGV"),
        ("exit", "crash", "exit code 3"),
        ("raise", "error", "RuntimeError: injected failure"),
        ("nan", "nonfinite", ""),
    ],
)
def test_pool_survives_failing_evaluations(fault: str, status: str, words: str) -> None:
    with PoolRunner(faulty_task(fault), workers=2, timeout=60) as runner:
        results = runner.map(X)
        for i, (x, r) in enumerate(zip(X, results, strict=True)):
            if i in BAD_ROWS:
                assert r.status == status and math.isnan(r.f)
                assert words in r.info.get("error", ""), r.info
            else:
                assert r.status == "ok"
                assert r.f == expected_f(x)  # in input order, whatever worker ran it
        # the pool still works afterwards with its replaced workers
        again = runner.map(X[[0, 2]])
        assert [r.f for r in again] == [expected_f(X[0]), expected_f(X[2])]
        crashed = fault in ("segfault", "exit")
        assert runner.stats["workers_started"] == (2 + len(BAD_ROWS) if crashed else 2)


def test_hung_evaluation_times_out_and_worker_is_replaced() -> None:
    with PoolRunner(faulty_task("hang"), workers=2, timeout=1.0) as runner:
        t0 = time.monotonic()
        results = runner.map(X)
        elapsed = time.monotonic() - t0
        assert [r.status for r in results] == ["ok", "timeout", "ok", "ok", "timeout", "ok"]
        assert all(r.seconds >= 1.0 for i, r in enumerate(results) if i in BAD_ROWS)
        assert elapsed < 20.0  # two 1 s timeouts plus replacement workers, not an hour
        assert runner.map(X[[3]])[0].f == expected_f(X[3])


def test_recycle_after_n_evaluations() -> None:
    with PoolRunner(faulty_task("nan"), workers=1, recycle_after=2) as runner:
        good = X[[0, 2, 3, 5, 0, 2]]
        results = runner.map(good)
    assert all(r.ok for r in results)
    assert [r.info["n_since_setup"] for r in results] == [1, 2, 1, 2, 1, 2]
    pids = [r.info["pid"] for r in results]
    assert len(set(pids)) == 3 and pids[0] == pids[1] != pids[2]


def test_serial_pool_and_dask_agree_bit_for_bit() -> None:
    task = faulty_task("raise")
    good = X[[0, 2, 3, 5]]
    serial = [r.f for r in SerialRunner(task).map(good)]
    with PoolRunner(task, workers=2) as pool:
        pooled = [r.f for r in pool.map(good)]
    assert serial == pooled == [expected_f(x) for x in good]


def test_dask_local_cluster_same_results_and_crash_is_penalised() -> None:
    pytest.importorskip("distributed")
    task = faulty_task("segfault")
    with DaskRunner(task, workers=2, timeout=60) as runner:
        results = runner.map(X)
    assert [r.status for r in results] == ["ok", "crash", "ok", "ok", "crash", "ok"]
    assert [r.f for i, r in enumerate(results) if i not in BAD_ROWS] == [
        expected_f(x) for i, x in enumerate(X) if i not in BAD_ROWS
    ]


def test_on_result_sees_each_result_once_and_its_errors_reach_the_caller() -> None:
    seen: list[tuple[int, float]] = []
    with PoolRunner(faulty_task("nan"), workers=2) as runner:
        results = runner.map(X[[0, 2, 3]], on_result=lambda i, r: seen.append((i, r.f)))
        assert sorted(seen) == [(i, r.f) for i, r in enumerate(results)]

        def disk_full(i: int, r: EvalResult) -> None:
            raise OSError(28, "No space left on device")

        with pytest.raises(OSError, match="No space left"):  # not mistaken for a dead worker's pipe
            runner.map(X[[0]], on_result=disk_full)


def test_dask_daemonic_workers_are_refused_not_run_unprotected() -> None:
    pytest.importorskip("distributed")
    import logging

    from distributed import LocalCluster

    task = faulty_task("segfault")
    with LocalCluster(  # a plain LocalCluster: daemonic worker processes, no child processes allowed
        n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=logging.CRITICAL
    ) as cluster:
        with pytest.raises(UserError, match=r"daemonic.*processes=True.*allow_in_process=True"):
            DaskRunner(task, cluster.scheduler_address, timeout=60).map(X[:1])
        with DaskRunner(task, cluster.scheduler_address, allow_in_process=True) as runner:
            results = runner.map(X[[0, 2]])
    assert [r.f for r in results] == [expected_f(X[0]), expected_f(X[2])]


class BadSetupTask(ScenarioTask):
    """A task whose FMU 'cannot be found' when the worker sets it up."""

    def setup(self) -> None:
        raise UserError("systems/missing.ssd: file not found")

    def run(self, overrides: dict[str, float]) -> tuple[float, dict]:
        return 0.0, {}


def test_setup_error_in_worker_reaches_the_user() -> None:
    task = BadSetupTask(parse_scenario(FAULTY.format(fault="nan")))
    runner = PoolRunner(task, workers=1)
    with pytest.raises(UserError, match="missing.ssd: file not found"):
        runner.map(X[:1])
    runner.close()


class CountingRunner(Runner):
    """Serial runner that records how many evaluations really ran."""

    def __init__(self, task) -> None:  # noqa: ANN001
        super().__init__(task)
        self.calls = 0

    def map(self, X) -> list[EvalResult]:  # noqa: ANN001
        self.calls += len(X)
        return SerialRunner(self.task).map(X)


def test_cache_hit_avoids_reevaluation(tmp_path: Path) -> None:
    scen = parse_scenario(FAULTY.format(fault="raise"))
    task = make_task(scen)
    runner = CountingRunner(task)
    db = tmp_path / "cache.sqlite"
    problem = OptimizationProblem(scen, runner, EvaluationCache(db), task.fingerprint())
    batch = np.vstack([X, X[:1]])  # a duplicate inside the batch runs once
    first = problem.evaluate(batch)
    assert runner.calls == len(X)
    assert first[1, 0] == first[4, 0] == 1000.0  # failed rows get the penalty
    # same problem, and a fresh cache object on the same file: nothing runs again, same bits
    second = problem.evaluate(batch)
    problem2 = OptimizationProblem(scen, runner, EvaluationCache(db), task.fingerprint())
    third = problem2.evaluate(batch)
    assert runner.calls == len(X)
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first, third)
    assert problem2.counts["cached"] == len(batch) and problem2.counts["fresh"] == 0
    # another fingerprint (a rebuilt FMU, an edited scenario) misses
    problem3 = OptimizationProblem(scen, runner, EvaluationCache(db), "other")
    problem3.evaluate(X[:2])
    assert runner.calls == len(X) + 2
