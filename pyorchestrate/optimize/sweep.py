"""Parameter sets and sweeps: `evaluate_parameter_sets` runs given parameter sets (sweeps, validity
gates); `sweep` scales named parameters by factors around a base and collects each run's summary and
verdict (sweep.csv, sweep.json, one run folder per point). A figure over the run folders (the study's
Fig. 9) is the caller's: `sweep(..., figure=f)` calls f(out, records) and records the file it returns."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate import outdir
from pyorchestrate.errors import UserError
from pyorchestrate.optimize.cache import EvaluationCache
from pyorchestrate.optimize.log import Echo
from pyorchestrate.optimize.objectives import make_task
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runner_choice import make_runner
from pyorchestrate.optimize.runners import EvalResult, Runner, jsonable
from pyorchestrate.optimize.scenario import Scenario, SweepSettings, Variable, load_scenario
from pyorchestrate.optimize.simulation import SimulationTask
from pyorchestrate.running.gates import run_verdict

#: a figure over a sweep's run folders: (OUT, records) -> the file written, or None
SweepFigure = Callable[[Path, list[dict[str, Any]]], "Path | None"]


def evaluate_parameter_sets(
    scenario: Scenario,
    sets: list[dict[str, float]],
    *,
    workers: int | None = None,
    dask: str | None = None,
    cache_path: str | Path | None = None,
    runner: Runner | None = None,
    run_dirs: list[Path] | None = None,
) -> list[EvalResult]:
    """Evaluate each `{unit.parameter: value}` set (on top of the scenario's fixed [parameters]).

    All sets must name the same parameters. Failed runs come back as EvalResults with their status;
    the `f` of a failed run is the scenario's penalty. With `run_dirs` (one folder per set) a system's
    run is also written there (pyorchestrate.rundir.write_run_dir); then nothing comes from the cache.
    """
    if not sets:
        return []
    names = list(sets[0])
    for i, s in enumerate(sets):
        if list(s) != names:
            raise ValueError(f"parameter set {i} names {sorted(s)}, set 0 names {sorted(names)}")
    ties = {v.name: v.tied for v in scenario.variables}
    tied_away = {t for n in names for t in ties.get(n, ())}
    fixed = {k: v for k, v in scenario.parameters.items() if k not in names and k not in tied_away}
    for v in scenario.variables:  # optimised variables not in the sets keep their start value
        if v.name not in names and v.start is not None:
            fixed[v.name] = v.start
            fixed.update({t: v.start for t in v.tied if t not in names})
    X = np.array([[float(s[n]) for n in names] for s in sets], dtype=np.float64)
    lo, hi = X.min(axis=0), X.max(axis=0)
    variables = tuple(
        Variable(n, float(a), float(b) if b > a else float(a) + max(1.0, abs(a)), None, ties.get(n, ()))
        for n, a, b in zip(names, lo, hi, strict=True)
    )
    derived = scenario.replace(variables=variables, parameters=fixed)
    settings = derived.algorithm if workers is None else derived.with_algorithm(workers=workers).algorithm
    task = make_task(derived)
    if run_dirs is not None and isinstance(task, SimulationTask):
        folders: dict[tuple[float, ...], list[str]] = {}
        for row, d in zip(X, run_dirs, strict=True):
            folders.setdefault(tuple(float(v) for v in row), []).append(str(Path(d).resolve()))
        task.write_run_dirs(names, folders)
        cache_path = None  # a cached result has no run folder
    cache = EvaluationCache(cache_path) if cache_path is not None else None
    own = runner is None
    runner = runner or make_runner(
        task, settings.workers, settings.eval_timeout, settings.recycle_after, dask
    )
    problem = OptimizationProblem(derived, runner, cache, task.fingerprint())
    try:
        results = problem.evaluate_batch(X)
    finally:
        if own:
            runner.close()
        if cache is not None:
            cache.close()
    return [EvalResult(problem.value(r), r.info, r.status, r.seconds, r.cached) for r in results]


def sweep_base(scenario: Scenario, base: str | Path | None) -> dict[str, float]:
    """Base parameter values of a sweep: variable starts, then [parameters], then a result.json's best."""
    values: dict[str, float] = {}
    for v in scenario.variables:
        if v.start is not None:
            values[v.name] = v.start
            values.update({t: v.start for t in v.tied})
    values.update(scenario.parameters)
    if base is not None:
        path = Path(base)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            values.update({k: float(v) for k, v in doc["best"]["parameters"].items()})
        except FileNotFoundError:
            raise UserError(f"{path}: sweep base not found (run `pyorchestrate optimize` first)") from None
        except (KeyError, TypeError, ValueError, json.JSONDecodeError):
            raise UserError(
                f"{path}: best.parameters: expected a result.json written by `optimize`"
            ) from None
    return values


def sweep(
    scenario: Scenario | str | Path,
    out_dir: str | Path,
    *,
    parameters: list[str] | None = None,
    factors: list[float] | None = None,
    mode: str | None = None,
    base: str | Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    echo: Echo = print,
    force: bool = False,
    figure: SweepFigure | None = None,
) -> list[dict[str, Any]]:
    """Scale `parameters` by each factor (all together, or each alone) around a base; collect summaries.

    Writes sweep.csv (one row per run: label, factor, values, objective, status, run verdict, scalar
    summary values) and sweep.json (the same with full summaries). For a system, each point's run folder
    OUT/<label> (result.csv, summary.json); `figure(OUT, records)` draws a figure over them (its file is
    sweep.json's "figure").
    A run's verdict (`run`) is "failed" when its evaluation failed, it fell or its gait verdict is not
    "passed". With force a non-empty OUT is first moved aside (outdir.move_aside). Returns the records.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    where = scenario.path or "<scenario>"
    s = scenario.sweep or SweepSettings()
    params = list(parameters) if parameters else list(s.parameters)
    factors = list(factors) if factors else list(s.factors)
    mode = mode or s.mode
    base_path = base if base is not None else s.base
    if not params:
        raise UserError(
            f"{where}: sweep.parameters: no parameters to sweep (give [sweep] parameters or --params)"
        )
    if mode not in ("together", "each"):
        raise UserError(f"{where}: sweep.mode: expected 'together' or 'each', got {mode!r}")
    bad = [f for f in factors if not math.isfinite(f)]
    if bad:
        raise UserError(f"{where}: sweep.factors: expected finite numbers, got {bad[0]!r}")
    values = sweep_base(scenario, base_path)
    for p in params:
        if p not in values:
            raise UserError(
                f"{where}: sweep.parameters: no base value for {p!r} (give --base RESULT.json, "
                f"a [parameters] value or a variable start)"
            )
    points: list[tuple[str, str | None, float, dict[str, float]]] = []
    if mode == "together":
        for f in factors:
            points.append((f"x{f:g}", None, f, {p: values[p] * f for p in params}))
    else:
        for p in params:
            for f in factors:
                points.append((f"{p} x{f:g}", p, f, {q: values[q] * (f if q == p else 1.0) for q in params}))
    out = Path(out_dir)
    with outdir.claimed(out, force=force) as held:
        held.make_way()
        out.mkdir(parents=True, exist_ok=True)
        records = _sweep(scenario, out, params, factors, points, values, workers, dask, echo)
        drawn = figure(out, records) if figure is not None else None
        doc = {
            "scenario": scenario.name,
            "mode": mode,
            "parameters": params,
            "factors": factors,
            "base": {p: values[p] for p in params},
            "figure": drawn.name if drawn is not None else None,
            "runs": records,
        }
        _write_sweep(out, doc, params)
        return records


def _sweep(
    scenario: Scenario,
    out: Path,
    params: list[str],
    factors: list[float],
    points: list[tuple[str, str | None, float, dict[str, float]]],
    values: dict[str, float],
    workers: int | None,
    dask: str | None,
    echo: Echo,
) -> list[dict[str, Any]]:
    fixed_base = {k: v for k, v in values.items() if k not in params}
    scen = scenario.replace(
        parameters={**fixed_base},
        variables=tuple(
            Variable(v.name, v.lower, v.upper, v.start, tuple(t for t in v.tied if t not in params))
            for v in scenario.variables
            if v.name in params
        ),
    )
    dirs = [out / run_folder_name(p[0]) for p in points]
    if echo is not None:
        echo(
            f"sweep: {len(points)} runs of {', '.join(params)} x {', '.join(f'{f:g}' for f in factors)} -> {out}"
        )
    results = evaluate_parameter_sets(
        scen,
        [p[3] for p in points],
        workers=workers,
        dask=dask,
        cache_path=out / "cache.sqlite",
        run_dirs=dirs if scenario.system is not None else None,
    )
    records = []
    for (label, param, factor, vals), r, d in zip(points, results, dirs, strict=True):
        verdict, why = run_verdict(r.status, r.info)
        summary = {k: v for k, v in r.info.items() if k != "status"}  # the run's verdict replaces it
        records.append(
            {
                "label": label,
                "parameter": param,
                "factor": factor,
                "values": vals,
                "f": r.f,
                "status": r.status,
                "run": verdict,
                "why": why,
                "dir": d.name if (d / "summary.json").is_file() else None,
                "cached": r.cached,
                "seconds": r.seconds,
                "summary": summary,
            }
        )
        if echo is not None:
            echo(f"{label:>24}  f {r.f:.6g}  {r.status}  run {verdict}" + (f" ({why})" if why else ""))
    return records


def _write_sweep(out: Path, doc: dict[str, Any], params: list[str]) -> None:
    """sweep.json (the whole document) and sweep.csv (one row per run, the scalar summary values)."""
    records = doc["runs"]
    tmp = outdir.unique_tmp(out / "sweep.json")
    tmp.write_text(json.dumps(jsonable(doc), indent=2, allow_nan=True) + "\n", encoding="utf-8")
    tmp.replace(out / "sweep.json")
    scalar_keys: list[str] = []
    for rec in records:
        for k, v in rec["summary"].items():
            if isinstance(v, (int, float, str, bool)) and k not in scalar_keys:
                scalar_keys.append(k)
    with open(out / "sweep.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        fixed_cols = {"label", "parameter", "factor", "f", "status", "run", "why", "dir", *params}
        w.writerow(
            [
                "label",
                "parameter",
                "factor",
                *params,
                "f",
                "status",
                "run",
                "why",
                "dir",
                *[f"summary_{k}" if k in fixed_cols else k for k in scalar_keys],
            ]
        )
        for rec in records:
            w.writerow(
                [
                    rec["label"],
                    rec["parameter"] or "",
                    rec["factor"],
                    *[rec["values"][p] for p in params],
                    rec["f"],
                    rec["status"],
                    rec["run"],
                    rec["why"],
                    rec["dir"] or "",
                    *[rec["summary"].get(k, "") for k in scalar_keys],
                ]
            )


def run_folder_name(label: str) -> str:
    """A sweep point's run folder: its label without spaces ('x0.8', 'sach.acoef_x0.8')."""
    return label.replace(" ", "_").replace("/", "_")
