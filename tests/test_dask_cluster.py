"""A real Dask cluster, started the way a cluster starts: `dask scheduler` and two `dask worker ADDRESS`
processes of their own (each in a folder of its own). The FMUs are shipped to the workers with the task,
so evaluations run even when the scenario's folder is gone from the path the scenario names; `optimize
--dask ADDRESS` and `batch --dask ADDRESS` run end to end on it and agree with in-process runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(
    not (ROOT / "fmus" / "Body.fmu").exists(), reason="FMUs not built (make fmus)"
)

SCEN = """
name = "cluster_gains"
system = "../systems/normal.ssd"
stop_time = 0.6
step_size = 0.001
[objective]
name = "summary"
weights = { eq4_integral_rad2s = 1.0, time_lost_s = 1.0 }
[variables]
"controller.K[1]" = { lower = 50, upper = 1500, start = 400, tie = "controller.K[4]" }
"controller.C[1]" = { lower = 1, upper = 100, start = 20, tie = "controller.C[4]" }
[algorithm]
method = "ga"
pop_size = 4
n_gen = 2
seed = 1
workers = 2
"""


def _project(where: Path) -> Path:
    """A copy of the normal runner's system and FMUs with a scenario beside them."""
    (where / "systems").mkdir(parents=True)
    for f in (ROOT / "systems").glob("normal*"):
        shutil.copy(f, where / "systems" / f.name)
    shutil.copytree(ROOT / "fmus", where / "fmus", ignore=shutil.ignore_patterns("Monolithic*"))
    (where / "scenarios").mkdir()
    (where / "scenarios" / "gains.toml").write_text(SCEN)
    return where / "scenarios" / "gains.toml"


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler` and two `dask worker ADDRESS` processes (child processes allowed, as the docs say)."""
    base = tmp_path_factory.mktemp("cluster")
    file = base / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(file)],
                              cwd=base, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]  # fmt: skip
    try:
        for _ in range(300):
            if file.is_file() and file.stat().st_size > 0:
                break
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        for i in range(2):
            wdir = base / f"worker{i}"
            wdir.mkdir()
            procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                           "--no-dashboard", "--local-directory", str(wdir)],
                                          cwd=wdir, env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))  # fmt: skip
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_the_fmus_travel_with_the_task(cluster: str, tmp_path: Path) -> None:
    """The workers evaluate after the scenario's folder has moved away: they never read it."""
    from pyorchestrate.optimize import load_scenario, make_task
    from pyorchestrate.optimize.dask_runner import DaskRunner
    from pyorchestrate.optimize.runners import SerialRunner

    path = _project(tmp_path / "proj")
    X = np.array([[400.0, 20.0], [900.0, 60.0], [300.0, 10.0], [1200.0, 80.0]])
    task = make_task(load_scenario(path))
    here = SerialRunner(task).map(X)
    runner = DaskRunner(task, cluster, timeout=120)
    (tmp_path / "proj").rename(tmp_path / "moved")
    try:
        there = runner.map(X)
        assert runner.n_workers == 2
    finally:
        runner.close()
    assert [r.status for r in there] == ["ok"] * 4, [r.info for r in there]
    assert [r.f for r in there] == [r.f for r in here]  # the same FMUs and parameters, bit for bit
    assert {r.info["system"] for r in there} != {r.info["system"] for r in here}  # read from the shipped copy


def test_optimize_on_the_cluster_agrees_with_one_machine(cluster: str, tmp_path: Path) -> None:
    path = _project(tmp_path / "proj")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    base = [sys.executable, "-m", "pyorchestrate", "optimize", str(path), "-q"]
    local = subprocess.run([*base, "--out", str(tmp_path / "local"), "--workers", "0"], env=env,
                           capture_output=True, text=True, timeout=600)  # fmt: skip
    remote = subprocess.run([*base, "--out", str(tmp_path / "remote"), "--dask", cluster], env=env,
                            capture_output=True, text=True, timeout=600)  # fmt: skip
    assert local.returncode == 0 and remote.returncode == 0, remote.stderr
    a, b = (json.loads((tmp_path / d / "result.json").read_text()) for d in ("local", "remote"))
    assert b["best"]["x"] == a["best"]["x"] and b["best"]["f"] == a["best"]["f"]
    assert b["counts"]["evaluations"] == 8 and b["counts"]["failed"] == 0 and b["workers"] == 2


def test_a_batch_on_the_cluster_ships_its_system_and_writes_every_run(cluster: str, tmp_path: Path) -> None:
    """`run_batch(..., runner="dask", dask_address=ADDRESS)`: the workers get the system (with the swapped
    unit) as an archive; the runs agree with a worker pool on this machine, and each run folder is written."""
    from pyorchestrate.batch import run_batch

    path = _project(tmp_path / "proj")
    system = path.parent.parent / "systems" / "normal.ssd"
    sets = [{"controller.K[1]": k} for k in (300.0, 600.0, 900.0)]
    pool = run_batch(system, sets, stop=0.6, workers=2)
    far = run_batch(system, sets, stop=0.6, runner="dask", dask_address=cluster, out=tmp_path / "out")
    assert [r.status for r in far] == ["ok"] * 3, [r.reason for r in far]
    for a, b in zip(pool, far, strict=True):
        assert b.summary["eq4_integral_rad2s"] == a.summary["eq4_integral_rad2s"]
        assert (b.run_dir / "result.csv").is_file() and (b.run_dir / "summary.json").is_file()
    assert far[0].summary["system"] != pool[0].summary["system"]  # the shipped archive, not the .ssd


def test_run_folders_written_by_remote_workers_are_refused_in_one_line(cluster: str, tmp_path: Path) -> None:
    """A sweep's run folders would be written on the workers' machines: refused before anything runs."""
    from pyorchestrate.errors import UserError
    from pyorchestrate.optimize import load_scenario
    from pyorchestrate.optimize.sweep import evaluate_parameter_sets

    scenario = load_scenario(_project(tmp_path / "proj"))
    with pytest.raises(UserError, match="run it without --dask ADDRESS"):
        evaluate_parameter_sets(
            scenario, [{"controller.K[1]": 400.0}], dask=cluster, run_dirs=[tmp_path / "r"]
        )
    assert not (tmp_path / "r").exists()
