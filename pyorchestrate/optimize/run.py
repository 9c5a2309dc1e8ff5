"""The optimisation driver: GA and/or pattern search, generation by generation, checkpointed, resumable.

`optimize(scenario, out_dir)` writes into out_dir:
  checkpoint.pkl      the algorithm state after the last completed generation (see checkpoint.py)
  cache.sqlite        evaluation cache (sha256 of x + FMU hashes + scenario)
  log.csv             one row per generation/iteration: best, mean, failures, evaluations/s
  evaluations.jsonl   every evaluation: stage, iteration, x, objective, status, cached, seconds, info
  result.json         best parameters (optimised, tied and fixed), objective, summary, metadata
  scenario.toml       a copy of the scenario that was run
With `resume=True` a killed run continues from its checkpoint and ends exactly (bit for bit in X and F)
where an unbroken run ends. The GA is pickled; pymoo's pattern search is a generator and cannot be, so a
resumed pattern stage replays its iterations from evaluation results stored in the checkpoint.

`sweep(scenario, out_dir)` runs a scale-factor sweep of named parameters and collects each run's summary;
`evaluate_parameter_sets()` is the generic "run these parameter sets" used by it (and by validity gates).
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pyorchestrate import outdir, progress
from pyorchestrate.errors import UserError
from pyorchestrate.optimize import checkpoint
from pyorchestrate.optimize.algorithms import (
    ga_termination,
    make_ga,
    make_pattern_search,
    pattern_termination,
)
from pyorchestrate.optimize.cache import EvaluationCache, cache_key
from pyorchestrate.optimize.objectives import make_task
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runners import EvalResult, Runner, jsonable, make_runner
from pyorchestrate.optimize.scenario import Scenario, SweepSettings, Variable, load_scenario
from pyorchestrate.optimize.simulation import SimulationTask
from pyorchestrate.provenance import versions

LOG_FIELDS = [
    "stage",
    "iteration",
    "n_eval",
    "n_fresh",
    "n_cached",
    "n_failed",
    "batch",
    "best",
    "stage_best",
    "mean",
    "evals_per_s",
    "wall_s",
    "elapsed_s",
]

Echo = Callable[[str], None] | None


@dataclass
class OptimizeResult:
    """Best point of a run (all stages) with its summary, counts and the per-generation history."""

    x: np.ndarray
    f: float
    status: str
    variables: dict[str, float]
    parameters: dict[str, float]
    info: dict[str, Any]
    counts: dict[str, int]
    history: list[dict[str, Any]] = field(default_factory=list)
    out_dir: Path | None = None
    #: variables on (within 1 % of the range of) a bound: {name, value, bound, side}
    at_bound: list[dict[str, Any]] = field(default_factory=list)


def _stages(method: str) -> list[str]:
    return {"ga": ["ga"], "pattern": ["pattern"], "ga+pattern": ["ga", "pattern"]}[method]


def _identity(scenario: Scenario, fingerprint: str) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: everything that changes the trajectory (not workers)."""
    a = scenario.algorithm
    start = scenario.start_vector()
    return {
        "evaluation_hash": scenario.evaluation_hash(),
        "fingerprint": fingerprint,
        "method": a.method,
        "pop_size": a.pop_size,
        "n_gen": a.n_gen,
        "seed": a.seed,
        "pattern_max_evals": a.pattern_max_evals,
        "pattern_delta": a.pattern_delta,
        "lower": scenario.lower.tolist(),
        "upper": scenario.upper.tolist(),
        "start": None if start is None else start.tolist(),
    }


class _Logger:
    """Writes log.csv / evaluations.jsonl and prints the per-generation line (through tqdm when a bar shows)."""

    def __init__(self, out: Path, echo: Echo, history: list[dict[str, Any]]) -> None:
        self.out = out
        self.echo = echo
        self.history = history
        self.bar: tqdm | None = None
        self.stage = ""
        self.iteration = 0
        path = out / "evaluations.jsonl"
        # a resumed run drops what the interrupted generation wrote after the last checkpoint
        offset = history[-1].get("_evals_offset") if history else None
        size = path.stat().st_size if path.exists() else 0
        if offset is not None and size > offset:
            with open(path, "r+b") as fh:
                fh.truncate(offset)
        elif offset is not None and size < offset:  # shortened or replaced since the checkpoint
            outdir.warn(
                f"{path}: holds {size} of the {offset} bytes the checkpoint recorded: the log of the "
                "earlier evaluations is incomplete (the optimisation itself resumes from the checkpoint)"
            )
        self._evals = open(path, "a", encoding="utf-8")  # noqa: SIM115
        self.muted = False
        self.first_error: str | None = None

    def on_evaluated(self, X: np.ndarray, results: list[EvalResult], values: list[float]) -> None:
        if self.muted:
            return
        for x, r, v in zip(X, results, values, strict=True):
            if not r.ok and self.first_error is None:
                self.first_error = f"{r.status}: {r.info.get('error', 'objective not finite')}"
            rec = {
                "stage": self.stage,
                "iteration": self.iteration,
                "x": [float(t) for t in x],
                "f": v,
                "raw_f": None if math.isnan(r.f) else r.f,
                "status": r.status,
                "cached": r.cached,
                "seconds": round(r.seconds, 6),
                "info": r.info,
            }
            self._evals.write(json.dumps(rec, allow_nan=True) + "\n")
            progress.detail(
                f"  {self.stage} {self.iteration}: x [{', '.join(f'{t:.6g}' for t in x)}]  f {v:.6g}  "
                f"{r.status}{' (cached)' if r.cached else ''}  {r.seconds:.2f} s"
            )
        self._evals.flush()

    def offset(self) -> int:
        """Bytes of evaluations.jsonl written so far (stored with each checkpointed row)."""
        self._evals.flush()
        return self._evals.tell()

    def row(self, row: dict[str, Any], show: bool = True) -> None:
        self.history.append(row)
        self.write_csv()
        if show and self.echo is not None:
            line = (
                f"{row['stage']:>7} {row['iteration']:4d}  best {row['best']:.6g}  mean {row['mean']:.6g}  "
                f"failed {row['n_failed']}  evals {row['n_eval']} ({row['n_cached']} cached)  "
                f"{row['evals_per_s']:.2f} evals/s"
            )
            if self.bar is not None and not self.bar.disable:
                self.bar.write(line, file=sys.stderr)
            else:
                self.echo(line)

    def write_csv(self) -> None:
        tmp = outdir.unique_tmp(self.out / "log.csv")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=LOG_FIELDS)
            w.writeheader()
            for r in self.history:
                w.writerow({k: r.get(k) for k in LOG_FIELDS})
        tmp.replace(self.out / "log.csv")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self._evals.close()


def _row(
    stage: str,
    iteration: int,
    problem: OptimizationProblem,
    before: dict[str, int],
    wall: float,
    pop_F: np.ndarray,
    stage_best: float,
    t_start: float,
) -> dict[str, Any]:
    c = problem.counts
    good = pop_F[np.isfinite(pop_F) & (pop_F < problem.penalty)]
    fresh = c["fresh"] - before["fresh"]
    return {
        "stage": stage,
        "iteration": iteration,
        "n_eval": c["evaluations"],
        "n_fresh": c["fresh"],
        "n_cached": c["cached"],
        "n_failed": c["failed"],
        "batch": c["evaluations"] - before["evaluations"],
        "best": float(problem.best["f"]) if problem.best else math.nan,
        "stage_best": float(stage_best),
        "mean": float(good.mean()) if good.size else math.nan,
        "evals_per_s": fresh / wall if wall > 0 else 0.0,
        "wall_s": round(wall, 6),
        "elapsed_s": round(time.perf_counter() - t_start, 3),
    }


def optimize(
    scenario: Scenario | str | Path,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    seed: int | None = None,
    resume: bool = False,
    force: bool = False,
    dask: str | None = None,
    runner: Runner | None = None,
    progress: bool = True,
    echo: Echo = print,
    on_generation: Callable[[dict[str, Any]], None] | None = None,
) -> OptimizeResult:
    """Run the scenario's algorithm (ga | pattern | ga+pattern) into out_dir; see the module docstring.

    workers/seed override the scenario's [algorithm]; dask is a scheduler address or "local"; runner
    replaces the runner the scenario would get (tests, custom clusters); on_generation(row) is called
    after each generation's checkpoint is on disk (raising there simulates an interruption).
    out_dir is claimed for this process alone; a non-empty out_dir without a checkpoint is refused unless
    force (which starts afresh, also over an old checkpoint: the old out_dir is moved aside to
    out_dir.previous-<timestamp>, nothing is deleted).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    scenario = scenario.with_algorithm(workers=workers, seed=seed)
    if scenario.n_var == 0:
        raise UserError(f"{scenario.path}: variables: nothing to optimise")
    settings = scenario.algorithm
    out = Path(out_dir)
    checkpoint.check_key()  # a bad key file is refused now, not at the first checkpoint
    outdir.check_writable(out)  # an unwritable --out before any work
    make_task(scenario)  # the objective (its module, names, options) is accepted before --out is touched
    held = outdir.claim(out, force=force, allow=() if force else (CHECKPOINT,))
    created = not out.exists()
    try:
        if force and not (resume and (out / CHECKPOINT).is_file()):
            held.make_way()  # a new run (also --resume without a checkpoint): nothing old is overwritten
            created = True
        return _optimize(scenario, out, resume, force, dask, runner, progress, echo, on_generation, settings)
    except BaseException:
        if created:
            outdir.remove_if_empty(out)  # refused input (e.g. the objective module): no empty --out left
        raise
    finally:
        held.release()


CHECKPOINT = "checkpoint.pkl"


def _optimize(
    scenario: Scenario,
    out: Path,
    resume: bool,
    force: bool,
    dask: str | None,
    runner: Runner | None,
    progress: bool,
    echo: Echo,
    on_generation: Callable[[dict[str, Any]], None] | None,
    settings: Any,
) -> OptimizeResult:
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / CHECKPOINT
    if resume and not ckpt_path.exists():
        print(f"note: {out}: no checkpoint to resume; starting a new run", file=sys.stderr)

    task = make_task(scenario)
    fingerprint = task.fingerprint()
    identity = _identity(scenario, fingerprint)
    stages = _stages(settings.method)

    if ckpt_path.exists():
        if not resume:
            raise UserError(
                f"{out}: holds a checkpoint of an earlier run; pass --resume to continue it, "
                f"or choose another --out"
            )
        try:
            state = checkpoint.load(ckpt_path)
        except checkpoint.CheckpointError as exc:
            raise UserError(str(exc)) from None
        except Exception as exc:
            raise UserError(f"{ckpt_path}: cannot read the checkpoint ({exc})") from None
        for key, value in identity.items():
            if state["identity"].get(key) != value:
                what = (
                    "the FMUs, the system or the objective changed"
                    if key == "fingerprint"
                    else f"{key} differs"
                )
                raise UserError(
                    f"{ckpt_path}: written for a different scenario ({what}); "
                    f"use another --out or the original scenario"
                )
    else:
        state = {
            "identity": identity,
            "stage": stages[0],
            "algorithm": None,
            "history": [],
            "counts": {"evaluations": 0, "fresh": 0, "cached": 0, "failed": 0},
            "best": None,
            "ga_best": None,
            "pattern_iterations": 0,
            "pattern_results": {},
        }
        if scenario.path is not None and scenario.path.exists():
            shutil.copyfile(scenario.path, out / "scenario.toml")
        (out / "evaluations.jsonl").write_text("")

    cache = EvaluationCache(out / "cache.sqlite") if settings.cache else None
    own_runner = runner is None
    if runner is None:
        runner = make_runner(task, settings.workers, settings.eval_timeout, settings.recycle_after, dask)
    log = _Logger(out, echo if echo is not None else None, state["history"])
    t_start = time.perf_counter()
    if echo is not None and resume and state["history"]:
        last = state["history"][-1]
        echo(f"resuming {out} after {last['stage']} iteration {last['iteration']}")
    run = _Run(scenario, state, runner, cache, fingerprint, log, ckpt_path, progress, on_generation, t_start)
    try:
        if state["stage"] == "ga":
            _run_ga(run)
            state["stage"] = "pattern" if "pattern" in stages else "done"
            checkpoint.save(ckpt_path, state)
        if state["stage"] == "pattern":
            _run_pattern(run)
            state["stage"] = "done"
            checkpoint.save(ckpt_path, state)
    finally:
        log.close()
        if own_runner:
            runner.close()
        if cache is not None:
            cache.close()

    best = state["best"]
    result = OptimizeResult(
        x=np.asarray(best["x"]),
        f=float(best["f"]),
        status=best["status"],
        variables=scenario.variables_dict(best["x"]),
        parameters=scenario.overrides(best["x"]),
        info=best["info"],
        counts=dict(state["counts"]),
        history=list(state["history"]),
        out_dir=out,
        at_bound=scenario.at_bounds(best["x"]),
    )
    _write_result(out, scenario, result, state, runner)
    if echo is not None:
        for h in result.at_bound:
            echo(
                f"warning: the best {h['name']} = {h['value']:.6g} is on its {h['side']} bound {h['bound']:g}: "
                "the bounds, not the objective, set it"
            )
        echo(best_line(result))
    return result


def best_line(result: OptimizeResult) -> str:
    """The final line of an optimisation: best value, status, counts and where result.json is."""
    c = result.counts
    return (
        f"best {result.f:.6g} ({result.status}) after {c['evaluations']} evaluations "
        f"({c['cached']} cached, {c['failed']} failed) -> {Path(result.out_dir or '.') / 'result.json'}"
    )


def _make_problem(
    scenario: Scenario,
    state: dict,
    runner: Runner,
    cache: EvaluationCache | None,
    fingerprint: str,
    log: _Logger,
) -> OptimizationProblem:
    problem = OptimizationProblem(scenario, fingerprint=fingerprint)
    problem.counts = dict(state["counts"])
    problem.best = state["best"]
    return problem.attach(runner, cache, log.on_evaluated)


@dataclass
class _Run:
    """What every stage of one optimisation shares: the scenario, the resumable state, the runner, cache,
    logger, checkpoint path and progress settings."""

    scenario: Scenario
    state: dict
    runner: Runner
    cache: EvaluationCache | None
    fingerprint: str
    log: _Logger
    ckpt_path: Path
    progress: bool
    on_generation: Callable | None
    t_start: float


def _generations(
    run: _Run,
    stage: str,
    algorithm,
    problem: OptimizationProblem,
    *,
    total: int,
    unit: str,
    more: Callable[[], bool],
    after: Callable[[int], bool],
    initial: int = 0,
    skip: Callable[[int], bool] = lambda i: False,
    bar_n: Callable[[int], int] | None = None,
) -> None:
    """The one generation loop of every stage: step the algorithm while `more()`, then (unless `skip(i)`,
    a replayed iteration) record the state, checkpoint, log a row (shown if `after(i)`), advance the bar."""
    log = run.log
    log.stage = stage
    log.bar = tqdm(total=total, initial=initial, desc=f"{run.scenario.name} {stage}", unit=unit,
                   disable=None if run.progress else True, file=sys.stderr)  # fmt: skip
    i = initial
    while more():
        before = dict(problem.counts)
        t0 = time.perf_counter()
        log.iteration = i + 1
        algorithm.next()
        wall = time.perf_counter() - t0
        i += 1
        if skip(i):
            continue
        run.state["counts"], run.state["best"] = dict(problem.counts), problem.best
        row = _row(
            stage,
            i,
            problem,
            before,
            wall,
            algorithm.pop.get("F")[:, 0],
            float(algorithm.opt.get("F")[0, 0]),
            run.t_start,
        )
        row["_evals_offset"] = log.offset()
        show = after(i)
        run.state["history"].append(row)
        checkpoint.save(run.ckpt_path, run.state)
        run.state["history"].pop()
        log.row(row, show=show)
        if bar_n is None:
            log.bar.update(1)
        else:
            log.bar.n = bar_n(i)
        log.bar.set_postfix(best=f"{row['best']:.4g}")
        log.bar.refresh()
        if run.on_generation is not None:
            run.on_generation(row)
    log.bar.close()
    log.bar = None


def _run_ga(run: _Run) -> None:
    """GA stage: resume the checkpointed algorithm or start one; checkpoint after every generation."""
    scenario, state, log = run.scenario, run.state, run.log
    settings = scenario.algorithm
    algorithm = state["algorithm"]
    if algorithm is None:
        problem = _make_problem(scenario, state, run.runner, run.cache, run.fingerprint, log)
        algorithm = make_ga(settings, scenario.start_vector())
        algorithm.setup(problem, termination=ga_termination(settings))
    else:
        algorithm.problem.attach(run.runner, run.cache, log.on_evaluated)
    problem: OptimizationProblem = algorithm.problem

    def after(gen: int) -> bool:
        if gen == 1 and problem.counts["failed"] == problem.counts["evaluations"]:
            raise UserError(
                f"{scenario.path or scenario.name}: every evaluation of the first generation failed, "
                f"e.g. {log.first_error}"
            )
        state["algorithm"] = algorithm
        return True

    done = algorithm.n_iter - 1 if algorithm.is_initialized else 0
    _generations(
        run,
        "ga",
        algorithm,
        problem,
        total=settings.n_gen,
        unit="gen",
        more=algorithm.has_next,
        after=after,
        initial=done,
    )
    opt = algorithm.opt
    state["ga_best"] = {"x": np.array(opt.get("X")[0]), "f": float(opt.get("F")[0, 0])}
    state["ga_population"] = {"X": algorithm.pop.get("X"), "F": algorithm.pop.get("F")[:, 0]}
    state["algorithm"] = None


class _ReplayFirst:
    """Runner wrapper: evaluation results recorded in the checkpoint answer before the real runner."""

    def __init__(self, problem: OptimizationProblem, recorded: dict[str, EvalResult]) -> None:
        self.problem = problem
        self.recorded = recorded
        self.inner = problem.runner
        self.n_workers = getattr(self.inner, "n_workers", 1)

    def map(self, X: list[np.ndarray]) -> list[EvalResult]:
        keys = [cache_key(x, self.problem.fingerprint) for x in X]
        missing = [x for x, k in zip(X, keys, strict=True) if k not in self.recorded]
        fresh = iter(self.inner.map(missing) if missing else [])
        return [self.recorded[k] if k in self.recorded else next(fresh) for k in keys]


def _run_pattern(run: _Run) -> None:
    """Pattern stage from the GA's best (or the scenario start); checkpointed by replayable results."""
    scenario, state, log, fingerprint = run.scenario, run.state, run.log, run.fingerprint
    settings = scenario.algorithm
    x0 = state["ga_best"]["x"] if state["ga_best"] is not None else scenario.start_vector()
    if x0 is None:
        raise UserError(f"{scenario.path}: variables: pattern search needs a start for every variable")
    replay_until = state["pattern_iterations"]
    saved_counts, saved_best = dict(state["counts"]), state["best"]
    recorded: dict[str, EvalResult] = state["pattern_results"]

    problem = _make_problem(scenario, state, run.runner, run.cache, fingerprint, log)
    problem.runner = _ReplayFirst(problem, recorded)  # cache, then the checkpoint's record, then the runner

    def record(X: np.ndarray, results: list[EvalResult], values: list[float]) -> None:
        for x, r in zip(X, results, strict=True):
            recorded.setdefault(cache_key(x, fingerprint), r)
        log.on_evaluated(X, results, values)

    problem.on_evaluated = record
    algorithm = make_pattern_search(settings, x0)
    algorithm.setup(problem, termination=pattern_termination(settings))
    log.muted = replay_until > 0
    shown = [math.inf]

    def more() -> bool:  # pymoo checks its budget only after an iteration: stop before one that exceeds it
        return algorithm.has_next() and algorithm.evaluator.n_eval < settings.pattern_max_evals

    def skip(i: int) -> bool:  # replaying what the checkpoint already holds: no new logs
        if i <= replay_until:
            if i == replay_until:
                problem.counts, problem.best = dict(saved_counts), saved_best
                log.muted = False
            return True
        return False

    def after(i: int) -> bool:
        state["pattern_iterations"] = i
        best = float(algorithm.opt.get("F")[0, 0])
        show = best < shown[0] or i % 20 == 0 or not more()
        shown[0] = min(shown[0], best)
        return show

    _generations(run, "pattern", algorithm, problem, total=settings.pattern_max_evals, unit="eval", more=more,
                 after=after, skip=skip, bar_n=lambda i: min(settings.pattern_max_evals, algorithm.evaluator.n_eval))  # fmt: skip
    problem.runner = run.runner


def _write_result(out: Path, scenario: Scenario, result: OptimizeResult, state: dict, runner: Runner) -> None:
    outdir.raise_if_interrupted()
    doc = {
        "scenario": scenario.name,
        "scenario_path": str(scenario.path) if scenario.path else None,
        "objective": scenario.objective,
        "method": scenario.algorithm.method,
        "seed": scenario.algorithm.seed,
        "workers": runner.n_workers,
        "best": {
            "f": result.f,
            "status": result.status,
            "variables": result.variables,
            "parameters": result.parameters,
            "x": [float(v) for v in result.x],
            "info": result.info,
            "at_bound": result.at_bound,
        },
        "ga_best": None
        if state.get("ga_best") is None
        else {"f": state["ga_best"]["f"], "variables": scenario.variables_dict(state["ga_best"]["x"])},
        "counts": result.counts,
        "generations": len(result.history),
        "fingerprint": state["identity"]["fingerprint"],
        "evaluation_hash": state["identity"]["evaluation_hash"],
        "versions": versions(),
        "history": [{k: v for k, v in row.items() if not k.startswith("_")} for row in result.history],
    }
    tmp = outdir.unique_tmp(out / "result.json")
    tmp.write_text(json.dumps(jsonable(doc), indent=2, allow_nan=True) + "\n", encoding="utf-8")
    tmp.replace(out / "result.json")


# ==================================================================================================
# parameter sets and sweeps
# ==================================================================================================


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
    run is also written there (report.rundir.write_run_dir); then nothing comes from the cache.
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
) -> list[dict[str, Any]]:
    """Scale `parameters` by each factor (all together, or each alone) around a base; collect summaries.

    Writes sweep.csv (one row per run: label, factor, values, objective, status, run verdict, scalar
    summary values) and sweep.json (the same with full summaries). For a system, each point's run folder
    OUT/<label> (result.csv, summary.json) and, with a prosthetic ankle, Fig. 9 (OUT/fig9_sensitivity.png).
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
        return _sweep(scenario, out, params, factors, mode, points, values, workers, dask, echo)


def _sweep(
    scenario: Scenario,
    out: Path,
    params: list[str],
    factors: list[float],
    mode: str,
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
    figure = _sweep_figure(out, records)
    doc = {
        "scenario": scenario.name,
        "mode": mode,
        "parameters": params,
        "factors": factors,
        "base": {p: values[p] for p in params},
        "figure": figure.name if figure is not None else None,
        "runs": records,
    }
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
    return records


def run_folder_name(label: str) -> str:
    """A sweep point's run folder: its label without spaces ('x0.8', 'sach.acoef_x0.8')."""
    return label.replace(" ", "_").replace("/", "_")


def run_verdict(status: str, info: dict[str, Any]) -> tuple[str, str]:
    """("ok" | "failed", why) of one sweep point: failed when the evaluation failed, the runner fell or
    the summary's gait_verdict is not "passed" (a summary without a gait verdict is judged by its status)."""
    if status != "ok":
        return "failed", f"{status}: {info.get('error', 'objective not finite')}"
    if info.get("fell"):
        return "failed", f"fell: {info.get('fall_reason') or 'fall'} at t={info.get('end_time')} s"
    verdict = info.get("gait_verdict")
    if verdict is not None and verdict != "passed":
        return "failed", "gait " + str(verdict) + ": " + "; ".join(info.get("gait_failures") or [])
    return "ok", ""


def _sweep_figure(out: Path, records: list[dict[str, Any]]) -> Path | None:
    """Fig. 9 of the sweep's run folders into OUT/fig9_sensitivity.png when the system has a prosthetic
    ankle (report.figures.sensitivity_figure); None otherwise."""
    from pyorchestrate.report.figures import sensitivity_figure
    from pyorchestrate.report.results import load_run

    runs = {r["label"]: out / r["dir"] for r in records if r["dir"]}
    if not runs or all(load_run(d).amputation is None for d in runs.values()):
        return None
    progress.detail("sweep: drawing Fig. 9")
    return sensitivity_figure(runs, out / "fig9_sensitivity.png")
