"""The optimisation driver: GA and/or pattern search, generation by generation, checkpointed, resumable.

`optimize(scenario, out_dir)` writes into out_dir:
  checkpoint.pkl      the algorithm state after the last completed generation (see checkpoint.py)
  cache.sqlite        evaluation cache (sha256 of x + FMU hashes + scenario)
  log.csv             one row per generation/iteration: best, mean, failures, evaluations/s
  evaluations.jsonl   every evaluation: stage, iteration, x, objective, status, cached, seconds, info
  result.json         best parameters (optimised, tied and fixed), objective, summary, metadata; with
                      more than one objective (method "nsga2") also the Pareto front ("pareto_front")
  pareto.csv          the Pareto front, one row per point: every objective and every variable (nsga2)
  scenario.toml       a copy of the scenario that was run
With `resume=True` a killed run continues from its checkpoint and ends exactly (bit for bit in X and F)
where an unbroken run ends. The GA is pickled; pymoo's pattern search is a generator and cannot be, so a
resumed pattern stage replays its iterations from evaluation results stored in the checkpoint.

The log (log.csv, evaluations.jsonl) is optimize.log's; sweeps and parameter sets are optimize.sweep's.
"""

from __future__ import annotations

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

from pyorchestrate import outdir
from pyorchestrate.errors import UserError
from pyorchestrate.optimize import checkpoint
from pyorchestrate.optimize.algorithms import (
    ga_termination,
    make_ga,
    make_nsga2,
    make_pattern_search,
    pattern_termination,
)
from pyorchestrate.optimize.cache import EvaluationCache, cache_key
from pyorchestrate.optimize.log import Echo, RunLog, log_row
from pyorchestrate.optimize.objectives import make_task
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runner_choice import make_runner
from pyorchestrate.optimize.runners import EvalResult, Runner, jsonable
from pyorchestrate.optimize.scenario import MULTI_OBJECTIVE, Scenario, load_scenario
from pyorchestrate.provenance import versions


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
    #: with more than one objective: the final population's non-dominated points (none failed), by the
    #: first objective: {"variables", "objectives" {name: value}, "x", "f"}
    pareto_front: list[dict[str, Any]] = field(default_factory=list)


def _stages(method: str) -> list[str]:
    return {"ga": ["ga"], "pattern": ["pattern"], "ga+pattern": ["ga", "pattern"], "nsga2": ["nsga2"]}[method]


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
        **({"also": list(scenario.also)} if scenario.also else {}),
        **({"require_gait": True} if scenario.require_gait else {}),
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


def _load_or_start(
    scenario: Scenario, out: Path, ckpt_path: Path, resume: bool, identity: dict[str, Any], stages: list[str]
) -> dict[str, Any]:
    """The resumable state: the checkpoint's (it must match `identity`) when there is one, else a fresh state
    (the scenario copied into out, an empty evaluations.jsonl)."""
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
        return state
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
    return state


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

    state = _load_or_start(scenario, out, ckpt_path, resume, identity, stages)

    cache = EvaluationCache(out / "cache.sqlite") if settings.cache else None
    own_runner = runner is None
    if runner is None:
        runner = make_runner(task, settings.workers, settings.eval_timeout, settings.recycle_after, dask)
    log = RunLog(out, echo if echo is not None else None, state["history"])
    t_start = time.perf_counter()
    if echo is not None and resume and state["history"]:
        last = state["history"][-1]
        echo(f"resuming {out} after {last['stage']} iteration {last['iteration']}")
    run = _Run(scenario, state, runner, cache, fingerprint, log, ckpt_path, progress, on_generation, t_start)
    try:
        if state["stage"] in ("ga", MULTI_OBJECTIVE):
            _run_ga(run, state["stage"])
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
        pareto_front=_front(scenario, state.get("front"), out / "evaluations.jsonl"),
    )
    _write_result(out, scenario, result, state, runner)
    if echo is not None:
        for h in result.at_bound:
            echo(
                f"warning: the best {h['name']} = {h['value']:.6g} is on its {h['side']} bound {h['bound']:g}: "
                "the bounds, not the objective, set it"
            )
        if result.pareto_front:
            echo(front_text(scenario, result.pareto_front, out))
        elif scenario.also:
            echo("Pareto front: empty (every evaluation of the final population got the penalty: "
                 f"failed{', fell or failed a gait gate' if scenario.require_gait else ' or fell'})")  # fmt: skip
        echo(best_line(result, scenario.penalty))
    return result


def _front(scenario: Scenario, front: dict[str, Any] | None, evaluations: Path) -> list[dict[str, Any]]:
    """The stored final front as points (failed evaluations, at the penalty, dropped), by objective 1;
    a maximised objective ("-key") is reported with its own sign, and each point carries its run's
    verdict from evaluations.jsonl ("ok", or "FAILED: why" for a run whose gait failed a gate)."""
    from pyorchestrate.running.gates import run_verdict

    if not front:
        return []
    signs = scenario.objective_signs
    runs = {}
    if evaluations.is_file():
        for line in evaluations.read_text(encoding="utf-8").splitlines():
            try:
                rec = json.loads(line)
                runs[tuple(float(v) for v in rec["x"])] = run_verdict(rec["status"], rec.get("info") or {})
            except (ValueError, KeyError, TypeError):
                continue
    points = []
    for x, f in zip(front["X"], front["F"], strict=True):
        f = [float(v) for v in f]
        if any(not math.isfinite(v) or v >= scenario.penalty for v in f):
            continue
        shown = {n: sign * v for (n, sign), v in zip(signs, f, strict=True)}
        status, why = runs.get(tuple(float(v) for v in x), ("ok", ""))
        verdict = "ok" if status == "ok" else f"FAILED: {why}"
        points.append({"variables": scenario.variables_dict(x), "objectives": shown, "verdict": verdict,
                       "x": [float(v) for v in x], "f": f})  # fmt: skip
    return sorted(points, key=lambda p: p["f"])


def front_text(scenario: Scenario, points: list[dict[str, Any]], out: Path, most: int = 12) -> str:
    """The Pareto front as a small table for the terminal (every point is in pareto.csv)."""
    names = list(points[0]["objectives"])
    head = f"Pareto front: {len(points)} non-dominated points -> {out / 'pareto.csv'}"
    cols = [*names, *scenario.names]
    w = [max(10, len(c)) for c in cols]
    lines = [head, "  " + "  ".join(f"{c:>{n}}" for c, n in zip(cols, w, strict=True)) + "  run"]
    for p in points[:most]:
        vals = [*p["objectives"].values(), *p["variables"].values()]
        row = "  ".join(f"{v:>{n}.5g}" for v, n in zip(vals, w, strict=True))
        lines.append(f"  {row}  {p['verdict']}")
    if len(points) > most:
        lines.append(f"  … {len(points) - most} more in pareto.csv")
    return "\n".join(lines)


def best_line(result: OptimizeResult, penalty: float = math.inf) -> str:
    """The final line of an optimisation: best value, status, counts and where result.json is (and that
    nothing met the objective's requirements when even the best got the penalty)."""
    c = result.counts
    what = f"{result.f:.6g} ({result.status})"
    if result.f >= penalty:
        what = (
            f"{result.f:.6g}: the penalty — no evaluation met the objective's requirements ({result.status})"
        )
    return (
        f"best {what} after {c['evaluations']} evaluations "
        f"({c['cached']} cached, {c['failed']} failed) -> {Path(result.out_dir or '.') / 'result.json'}"
    )


def _make_problem(
    scenario: Scenario,
    state: dict,
    runner: Runner,
    cache: EvaluationCache | None,
    fingerprint: str,
    log: RunLog,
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
    log: RunLog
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
        row = log_row(
            stage,
            i,
            problem,
            before,
            wall,
            algorithm.pop.get("F")[:, 0],
            float(np.min(algorithm.opt.get("F")[:, 0])),
            run.t_start,
        )
        if problem.n_obj > 1:
            row["front"] = len(algorithm.opt)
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


def _run_ga(run: _Run, stage: str = "ga") -> None:
    """GA (or NSGA-II) stage: resume the checkpointed algorithm or start one; checkpoint after every
    generation. NSGA-II keeps its final non-dominated front in the state."""
    scenario, state, log = run.scenario, run.state, run.log
    settings = scenario.algorithm
    algorithm = state["algorithm"]
    if algorithm is None:
        problem = _make_problem(scenario, state, run.runner, run.cache, run.fingerprint, log)
        make = make_nsga2 if stage == MULTI_OBJECTIVE else make_ga
        algorithm = make(settings, scenario.start_vector())
        algorithm.setup(problem, termination=ga_termination(settings))
    else:
        algorithm.problem.attach(run.runner, run.cache, log.on_evaluated)
    problem: OptimizationProblem = algorithm.problem
    if problem.n_obj > 1:
        log.objectives = problem.objective_vector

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
        stage,
        algorithm,
        problem,
        total=settings.n_gen,
        unit="gen",
        more=algorithm.has_next,
        after=after,
        initial=done,
    )
    opt = algorithm.opt
    i = int(np.argmin(opt.get("F")[:, 0]))  # the GA's one best; NSGA-II's front point best in objective 1
    state["ga_best"] = {"x": np.array(opt.get("X")[i]), "f": float(opt.get("F")[i, 0])}
    state["ga_population"] = {"X": algorithm.pop.get("X"), "F": algorithm.pop.get("F")[:, 0]}
    if problem.n_obj > 1:
        state["front"] = {"X": np.array(opt.get("X")), "F": np.array(opt.get("F"))}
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
        **(_front_doc(scenario, result.pareto_front) if scenario.also else {}),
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
    if scenario.also:
        _write_front_csv(out / "pareto.csv", scenario, result.pareto_front)
    tmp = outdir.unique_tmp(out / "result.json")
    tmp.write_text(json.dumps(jsonable(doc), indent=2, allow_nan=True) + "\n", encoding="utf-8")
    tmp.replace(out / "result.json")


def _front_doc(scenario: Scenario, points: list[dict[str, Any]]) -> dict[str, Any]:
    """result.json's multi-objective part: the objectives in F's order and the front."""
    return {
        "penalty": scenario.penalty,
        "objectives": [
            {"name": n, "sense": "maximise" if sign < 0 else "minimise"}
            for n, sign in scenario.objective_signs
        ],
        "pareto_front": [{k: p[k] for k in ("objectives", "variables", "verdict")} for p in points],
    }


def _write_front_csv(path: Path, scenario: Scenario, points: list[dict[str, Any]]) -> None:
    """pareto.csv: one row per front point, every objective (its own sign) then every variable."""
    import csv

    names = [n for n, _ in scenario.objective_signs]
    tmp = outdir.unique_tmp(path)
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([*names, *scenario.names, "run"])
        for p in points:
            w.writerow(
                [*(repr(v) for v in (*p["objectives"].values(), *p["variables"].values())), p["verdict"]]
            )
    tmp.replace(path)
