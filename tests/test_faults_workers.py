"""Fault injection, worker processes: a worker killed from outside (OOM killer, `kill -9`) is not a property
of x, so the GA ends exactly as an unbroken run; killed and timed-out workers leave no temporary folders."""

from __future__ import annotations

import json
import os
import signal
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.optimize import make_task, parse_scenario
from pyorchestrate.optimize.run import optimize
from pyorchestrate.optimize.runners import PoolRunner, SerialRunner

SCEN = """
name = "faults"
[objective]
name = "{name}"
module = "{module}"
penalty = 1000.0
options = {{ optimum = {{ "p.a" = 0.3, "p.b" = -0.2 }}, {options} }}
[variables]
"p.a" = {{ lower = -1, upper = 1 }}
"p.b" = {{ lower = -1, upper = 1 }}
[algorithm]
method = "ga"
pop_size = 10
n_gen = 6
seed = 2
workers = 2
eval_timeout = 20.0
"""

MODULE = Path(__file__).with_name("fault_objective.py")


@pytest.fixture(autouse=True)
def _fault_objectives(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    monkeypatch.syspath_prepend(str(Path(__file__).parent))  # workers import fault_objective from tests/
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))  # the workers' temporary folders, watched below
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def history(out: Path) -> list[tuple]:
    doc = json.loads((out / "result.json").read_text())
    return [(r["iteration"], r["n_eval"], r["n_failed"], r["best"], r["mean"]) for r in doc["history"]]


def test_worker_killed_mid_ga_ends_with_the_unbroken_best(tmp_path: Path) -> None:
    marker = tmp_path / "killed"
    path = tmp_path / "s.toml"
    path.write_text(
        SCEN.format(module=MODULE, name="killed_once", options=f'marker = "{marker}", above = 0.5')
    )
    broken = optimize(path, tmp_path / "broken", progress=False, echo=None)
    assert marker.exists(), "the test must have killed a worker"
    marker.unlink()
    marker.touch()  # the unbroken run: nobody is killed
    whole = optimize(path, tmp_path / "whole", progress=False, echo=None)
    np.testing.assert_array_equal(broken.x, whole.x)
    assert broken.f == whole.f
    assert history(tmp_path / "broken") == history(tmp_path / "whole")
    records = (tmp_path / "broken" / "evaluations.jsonl").read_text().splitlines()
    assert not [r for r in map(json.loads, records) if r["status"] != "ok"]  # nothing cached as a crash


def _holder(fault: str) -> PoolRunner:
    scen = parse_scenario(
        SCEN.format(module=MODULE, name="temp_holder", options=f'fault = "{fault}", above = 0.5')
    )
    return PoolRunner(make_task(scen), workers=2, timeout=1.0 if fault == "hang" else None, max_retries=1)


@pytest.mark.parametrize(("fault", "status"), [("kill", "lost"), ("hang", "timeout")])
def test_killed_and_timed_out_workers_leave_no_temp_folders(
    _fault_objectives: Path, fault: str, status: str
) -> None:
    X = np.array([[0.1, 0.0], [0.9, 0.0], [0.2, 0.1]])
    with _holder(fault) as runner:
        results = runner.map(X)
        assert [r.status for r in results] == ["ok", status, "ok"]
        live = {f"pyorch_{slot.proc.pid}_" for slot in runner._slots}  # also those still starting
        left = [p.name for p in _fault_objectives.iterdir()]
        assert all(any(n.startswith(prefix) for prefix in live) for n in left), left
    assert list(_fault_objectives.iterdir()) == []  # closed workers remove theirs too


def test_lost_evaluation_is_not_cached(tmp_path: Path) -> None:
    from pyorchestrate.optimize.cache import EvaluationCache
    from pyorchestrate.optimize.problem import OptimizationProblem

    scen = parse_scenario(
        SCEN.format(module=MODULE, name="temp_holder", options='fault = "kill", above = 0.5')
    )
    cache = EvaluationCache(tmp_path / "c.sqlite")
    with PoolRunner(make_task(scen), workers=1, max_retries=1) as runner:
        problem = OptimizationProblem(scen, runner, cache, "fp")
        first = problem.evaluate_batch(np.array([[0.9, 0.0]]))
        assert first[0].status == "lost" and "2 times" in first[0].info["error"]
        assert runner.stats["retried"] == 1
    assert len(cache) == 0


def test_worker_killed_while_idle_is_replaced(_fault_objectives: Path) -> None:
    X = np.array([[0.1, 0.0], [0.2, 0.1], [0.3, 0.0], [0.0, 0.4]])
    with _holder("kill") as runner:
        assert [r.status for r in runner.map(X)] == ["ok"] * 4
        pids = [pid for pid in runner.worker_pids() if pid]
        assert pids
        for pid in pids:
            os.kill(pid, signal.SIGKILL)  # between generations, e.g. the OOM killer
        time.sleep(0.2)
        assert [r.status for r in runner.map(X)] == ["ok"] * 4
    assert list(_fault_objectives.iterdir()) == []


def test_worker_that_died_idle_leaves_no_temp_folder(_fault_objectives: Path) -> None:
    with _holder("kill") as runner:
        runner.map(np.array([[0.1, 0.0], [0.2, 0.1]]))
        for pid in [pid for pid in runner.worker_pids() if pid]:
            os.kill(pid, signal.SIGKILL)  # idle: nothing is sent to it again before close()
        time.sleep(0.5)
    assert list(_fault_objectives.iterdir()) == []


def test_dask_worker_killed_mid_run_is_retried_like_the_pool(_fault_objectives: Path) -> None:
    """kill -9 of a dask worker process: its evaluations run again (on the worker the nanny restarts, or
    another), the results equal an unbroken run's, and nothing says the workers are daemonic."""
    pytest.importorskip("distributed")
    from pyorchestrate.optimize.dask_runner import DaskRunner

    scen = parse_scenario(
        SCEN.format(module=MODULE, name="temp_holder", options='fault = "slow", above = 0.5')
    )
    task = make_task(scen)
    X = np.array([[0.1 * i - 0.4, 0.05 * i] for i in range(10)])
    killed: list[int] = []

    def kill_one(i: int, r: object) -> None:
        if not killed:
            pids = sorted(runner._client.run(os.getpid).values())
            os.kill(pids[-1], signal.SIGKILL)
            killed.append(pids[-1])

    with DaskRunner(task, workers=2, timeout=60) as runner:
        results = runner.map(X, on_result=kill_one)
        runner._client.wait_for_workers(2, timeout=60)  # the nanny has restarted the killed one
        again = runner.map(X)  # the next generation (batch chunk) runs on it too
    assert killed
    unbroken = [r.f for r in SerialRunner(task).map(X)]
    for res in (results, again):
        assert [r.status for r in res] == ["ok"] * len(X), [r.info for r in res if not r.ok]
        assert [r.f for r in res] == unbroken
