"""The optimisation driver: convergence on a known optimum, bit-identical determinism across worker
counts, kill-and-resume ending where an unbroken run ends, crashing workers penalised, sweeps."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.optimize import checkpoint, load_scenario
from pyorchestrate.optimize.log import LOG_FIELDS
from pyorchestrate.optimize.run import optimize
from pyorchestrate.optimize.sweep import sweep

OPTIMUM = {"p.a": 0.3, "p.b": -1.2, "p.c": 1.7, "p.d": 0.0}

QUAD = """
name = "quad"
[objective]
name = "{objective}"
penalty = 1000.0
options = {{ optimum = {{ "p.a" = 0.3, "p.b" = -1.2, "p.c" = 1.7, "p.d" = 0.0 }}{extra} }}
[variables]
"p.a" = {{ lower = -2, upper = 2, start = 1.0 }}
"p.b" = {{ lower = -2, upper = 2, start = 1.0, tie = "p.b2" }}
"p.c" = {{ lower = -2, upper = 2, start = 1.0 }}
"p.d" = {{ lower = -2, upper = 2, start = 1.0 }}
[algorithm]
method = "{method}"
pop_size = {pop}
n_gen = {gen}
seed = {seed}
workers = {workers}
pattern_max_evals = {pattern}
"""

HIST_KEYS = [k for k in LOG_FIELDS if k not in ("evals_per_s", "wall_s", "elapsed_s")]  # timings differ


def write(
    tmp_path: Path,
    name: str = "s.toml",
    objective: str = "quadratic",
    extra: str = "",
    method: str = "ga",
    pop: int = 20,
    gen: int = 20,
    seed: int = 1,
    workers: int = 0,
    pattern: int = 100,
) -> Path:
    path = tmp_path / name
    path.write_text(
        QUAD.format(
            objective=objective,
            extra=extra,
            method=method,
            pop=pop,
            gen=gen,
            seed=seed,
            workers=workers,
            pattern=pattern,
        )
    )
    return path


def final_state(out: Path) -> dict:
    return checkpoint.load(out / "checkpoint.pkl")


def evaluations(out: Path) -> list[tuple]:
    """(stage, iteration, x, f, status) of every logged evaluation (timings and cache flags differ)."""
    recs = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    return [(r["stage"], r["iteration"], r["x"], r["f"], r["status"]) for r in recs]


def history(out: Path) -> list[list]:
    doc = json.loads((out / "result.json").read_text())
    return [[row[k] for k in HIST_KEYS] for row in doc["history"]]


def test_ga_and_pattern_polish_reach_known_optimum(tmp_path: Path) -> None:
    opt = np.array(list(OPTIMUM.values()))
    ga = optimize(write(tmp_path, method="ga"), tmp_path / "ga", progress=False, echo=None)
    # GA alone, 20 x 20 evaluations: within 0.05 of the optimum in every variable (range 4)
    assert np.abs(ga.x - opt).max() < 0.05
    best = [row["best"] for row in ga.history]
    assert len(best) == 20 and all(b2 <= b1 for b1, b2 in zip(best, best[1:], strict=False))
    polished = optimize(write(tmp_path, method="ga+pattern"), tmp_path / "gp", progress=False, echo=None)
    # pattern search from the GA's best: 10x closer
    assert np.abs(polished.x - opt).max() < 0.01
    assert polished.f <= ga.f
    doc = json.loads((tmp_path / "gp" / "result.json").read_text())
    assert doc["best"]["parameters"]["p.b2"] == doc["best"]["parameters"]["p.b"] == polished.x[1]
    assert doc["ga_best"]["f"] == ga.f  # same seed: the pattern stage started from exactly the GA's result
    assert (tmp_path / "gp" / "log.csv").read_text().count("\npattern,") == len(polished.history) - 20


def test_same_seed_is_bit_identical_with_one_and_two_workers(tmp_path: Path) -> None:
    runs = {}
    for workers in (0, 1, 2):
        out = tmp_path / f"w{workers}"
        path = write(tmp_path, method="ga+pattern", pop=12, gen=5, pattern=30, workers=workers)
        res = optimize(path, out, progress=False, echo=None)
        st = final_state(out)
        runs[workers] = (res, st["ga_population"], history(out))
    ref_res, ref_pop, ref_hist = runs[0]
    for workers in (1, 2):
        res, pop, hist = runs[workers]
        np.testing.assert_array_equal(res.x, ref_res.x)
        assert res.f == ref_res.f
        np.testing.assert_array_equal(pop["X"], ref_pop["X"])
        np.testing.assert_array_equal(pop["F"], ref_pop["F"])
        assert hist == ref_hist
    other = optimize(
        write(tmp_path, method="ga+pattern", pop=12, gen=5, pattern=30, seed=2),
        tmp_path / "s2",
        progress=False,
        echo=None,
    )
    assert not np.array_equal(other.x, ref_res.x)  # the seed matters, so the comparison above can fail


class Interrupt(KeyboardInterrupt):
    """Raised from the per-generation hook to simulate Ctrl-C / a killed job after a checkpoint."""


@pytest.mark.parametrize(("stage", "at"), [("ga", 3), ("pattern", 7)])
def test_interrupted_run_resumes_bit_identically(tmp_path: Path, stage: str, at: int) -> None:
    path = write(tmp_path, method="ga+pattern", pop=12, gen=6, pattern=40, workers=1)
    whole = optimize(path, tmp_path / "whole", progress=False, echo=None)

    def stop(row: dict) -> None:
        if row["stage"] == stage and row["iteration"] == at:
            raise Interrupt

    out = tmp_path / "broken"
    with pytest.raises(Interrupt):
        optimize(path, out, progress=False, echo=None, on_generation=stop)
    assert not (out / "result.json").exists()
    with pytest.raises(UserError, match="pass --resume"):
        optimize(path, out, progress=False, echo=None)
    with pytest.raises(UserError, match="seed differs"):
        optimize(path, out, seed=5, resume=True, progress=False, echo=None)
    resumed = optimize(path, out, workers=2, resume=True, progress=False, echo=None)  # other worker count
    np.testing.assert_array_equal(resumed.x, whole.x)
    assert resumed.f == whole.f
    assert history(out) == history(tmp_path / "whole")
    assert evaluations(out) == evaluations(tmp_path / "whole")
    a, b = final_state(out)["ga_population"], final_state(tmp_path / "whole")["ga_population"]
    np.testing.assert_array_equal(a["X"], b["X"])
    np.testing.assert_array_equal(a["F"], b["F"])


PENDULUM = """
name = "pendulum"
stop_time = 20.0
step_size = 0.001
[objective]
name = "pendulum"
weights = {{ effort = 1.0e-5 }}
[variables]
"controller.K" = {{ lower = 1, upper = 500 }}
"controller.C" = {{ lower = 0.1, upper = 50 }}
[algorithm]
method = "ga"
pop_size = 8
n_gen = {gen}
seed = 3
workers = 1
"""


@pytest.mark.slow
def test_killed_process_resumes_where_unbroken_run_ends(tmp_path: Path) -> None:
    """SIGKILL the CLI after a few generations (each ~0.2 s of pendulum runs), resume, compare."""
    path = tmp_path / "p.toml"
    path.write_text(PENDULUM.format(gen=12))
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "pyorchestrate", "optimize", str(path), "--out", str(out), "--quiet"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            log = out / "log.csv"
            if log.exists() and log.read_text().count("\nga,") >= 3:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    n_done = final_state(out)["algorithm"].n_iter - 1
    assert 3 <= n_done < 12
    resumed = optimize(path, out, resume=True, progress=False, echo=None)
    whole = optimize(path, tmp_path / "whole", progress=False, echo=None)
    np.testing.assert_array_equal(resumed.x, whole.x)
    assert resumed.f == whole.f
    assert history(out) == history(tmp_path / "whole")
    assert evaluations(out) == evaluations(tmp_path / "whole")


def test_crashing_worker_gets_penalty_and_ga_continues(tmp_path: Path) -> None:
    # evaluations with p.a > 0.8 segfault their worker; the optimum (p.a = 0.3) is outside that region
    extra = ', fault = "segfault", when = "p.a", above = 0.8'
    path = write(tmp_path, objective="faulty", extra=extra, pop=10, gen=4, workers=2)
    res = optimize(path, tmp_path / "out", progress=False, echo=None)
    records = [json.loads(line) for line in (tmp_path / "out" / "evaluations.jsonl").read_text().splitlines()]
    crashed = [r for r in records if r["status"] == "crash"]
    assert crashed and all(r["x"][0] > 0.8 and r["f"] == 1000.0 for r in crashed)
    assert "SIGSEGV" in crashed[0]["info"]["error"]
    assert all(r["status"] == "ok" for r in records if r["x"][0] <= 0.8)
    assert len(records) == 40 and res.counts["failed"] == len(crashed)
    assert res.status == "ok" and res.f < 1000.0 and res.x[0] <= 0.8


def test_sweep_scales_parameters_and_collects_summaries(tmp_path: Path) -> None:
    path = write(tmp_path)
    recs = sweep(path, tmp_path / "sw", parameters=["p.a", "p.b"], factors=[0.8, 1.0, 1.2], echo=None)
    assert [r["label"] for r in recs] == ["x0.8", "x1", "x1.2"]
    scen = load_scenario(path)
    for r in recs:
        f = r["factor"]
        assert r["values"] == {"p.a": 1.0 * f, "p.b": 1.0 * f}
        d = np.array([f, f, 1.0, 1.0]) - np.array(list(OPTIMUM.values()))
        assert r["f"] == pytest.approx(float(d @ d), rel=1e-12)
        assert r["summary"]["distance"] == pytest.approx(float(np.sqrt(d @ d)), rel=1e-12)
    assert scen.sweep is None
    csv_lines = (tmp_path / "sw" / "sweep.csv").read_text().splitlines()
    assert (
        csv_lines[0] == "label,parameter,factor,p.a,p.b,f,status,run,why,dir,distance" and len(csv_lines) == 4
    )

    # around an optimisation result, one parameter at a time
    optimize(path, tmp_path / "opt", progress=False, echo=None)
    best = json.loads((tmp_path / "opt" / "result.json").read_text())["best"]["parameters"]
    each = sweep(
        path,
        tmp_path / "sw2",
        parameters=["p.a", "p.c"],
        factors=[0.5, 1.0],
        mode="each",
        base=tmp_path / "opt" / "result.json",
        echo=None,
    )
    assert [r["label"] for r in each] == ["p.a x0.5", "p.a x1", "p.c x0.5", "p.c x1"]
    assert each[0]["values"] == {"p.a": best["p.a"] * 0.5, "p.c": best["p.c"]}
    assert (
        each[1]["f"]
        == each[3]["f"]
        == json.loads((tmp_path / "opt" / "result.json").read_text())["best"]["f"]
    )
    with pytest.raises(UserError, match="no base value for 'q.z'"):
        sweep(path, tmp_path / "sw3", parameters=["q.z"], echo=None)


@pytest.mark.parametrize("method", ["pattern", "ga+pattern"])
def test_pattern_stage_stays_within_pattern_max_evals(tmp_path: Path, method: str) -> None:
    path = write(tmp_path, method=method, pop=6, gen=2, pattern=12)
    optimize(path, tmp_path / "out", progress=False, echo=None)
    stages = [stage for stage, *_ in evaluations(tmp_path / "out")]
    assert stages.count("pattern") == 12
