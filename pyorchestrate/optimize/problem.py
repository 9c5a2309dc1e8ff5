"""The pymoo Problem of a scenario: a batch `_evaluate` that goes through the evaluation cache and an
injected runner, and turns every failed evaluation (error, crash, timeout, NaN) into the scenario's penalty. With
`[objective] also` it has more than one objective: F = (the objective's value, then each `also` summary
value of the evaluation's info, negated for "-key"), every one the penalty when the evaluation failed.

The same problem is what a pymoo user hands to their own `minimize` (`scenario_problem`).

The problem is a batch (not elementwise) pymoo `Problem` so that a whole generation reaches the runner at
once and can be spread over its workers. The runner, the cache and the logging hook are excluded from
pickling (`exclude_from_serialization`), so a checkpoint of the algorithm never holds worker processes,
FMU handles or open files; re-`attach()` them after loading.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from pyorchestrate.errors import UserError
from pyorchestrate.optimize.cache import EvaluationCache, cache_key
from pyorchestrate.optimize.runners import EvalResult, Runner
from pyorchestrate.optimize.scenario import Scenario, load_scenario
from pyorchestrate.running.schema import lookup

EvaluatedHook = Callable[[np.ndarray, list[EvalResult], list[float]], None]


_ABSENT = object()


class OptimizationProblem(Problem):
    """The problem over the scenario's variables; F = the objective (and `also`), or the penalty on failure."""

    def __init__(
        self,
        scenario: Scenario,
        runner: Runner | None = None,
        cache: EvaluationCache | None = None,
        fingerprint: str = "",
        on_evaluated: EvaluatedHook | None = None,
    ) -> None:
        super().__init__(
            n_var=scenario.n_var,
            n_obj=scenario.n_obj,
            xl=scenario.lower,
            xu=scenario.upper,
            exclude_from_serialization=["runner", "cache", "on_evaluated"],
        )
        self.scenario = scenario
        self.penalty = float(scenario.penalty)
        self.fingerprint = fingerprint
        self.runner = runner
        self.cache = cache
        self.on_evaluated = on_evaluated
        self.counts = {"evaluations": 0, "fresh": 0, "cached": 0, "failed": 0}
        self.best: dict[str, Any] | None = None  # {"f", "x", "status", "info"} of the best evaluation so far

    def attach(
        self, runner: Runner, cache: EvaluationCache | None = None, on_evaluated: EvaluatedHook | None = None
    ) -> OptimizationProblem:
        """Connect the runner (and cache, hook) that evaluations go through; needed after unpickling."""
        self.runner, self.cache, self.on_evaluated = runner, cache, on_evaluated
        return self

    def value(self, r: EvalResult) -> float:
        """The objective value the algorithm sees: f for a good evaluation, else the penalty (also for a
        run whose gait failed a gate, when the scenario's `require_gait`)."""
        return r.f if r.ok and not self.gait_failed(r) else self.penalty

    def gait_failed(self, r: EvalResult) -> bool:
        """True when the scenario requires the gait and this run fell or failed a gait gate."""
        from pyorchestrate.running.gates import run_verdict

        return self.scenario.require_gait and run_verdict(r.status, r.info)[0] != "ok"

    def objective_vector(self, r: EvalResult) -> list[float]:
        """Every objective of one evaluation, in the order of F: the value, then each `also` key's (the
        penalty for a failed evaluation, a run that fell — a fall's low load or effort is no merit — or
        where the summary holds no number)."""
        first = self.value(r)
        if not self.scenario.also:
            return [first]
        if not r.ok or r.info.get("fell") or self.gait_failed(r):
            return [first] + [self.penalty] * len(self.scenario.also)
        out = [first]
        for name, sign in self.scenario.objective_signs[1:]:
            v = lookup(r.info, name, _ABSENT)
            if v is _ABSENT:
                raise UserError(
                    f"{self.scenario.path or self.scenario.name}: objective.also: {name!r} is not in the "
                    f"evaluation's summary (available: {', '.join(sorted(r.info)) or 'none'})"
                )
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            out.append(sign * float(v) if ok else self.penalty)
        return out

    def infeasible(self, x: np.ndarray) -> EvalResult | None:
        """An 'infeasible' result when x violates one of the scenario's [constraints], else None."""
        if not self.scenario.constraints:
            return None
        values = self.scenario.overrides(x)
        for c in self.scenario.constraints:
            v = c.violation(values)
            if v > 0:
                info = {
                    "constraint": f"{c.unit}.Ka >= {c.min} over [{c.lower}, {c.upper}] rad",
                    "lowest": c.lowest(values),
                }
                return EvalResult(f=float("nan"), info=info, status="infeasible")
        return None

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        results = self.evaluate_batch(X)
        out["F"] = np.array([self.objective_vector(r) for r in results], dtype=np.float64)

    def evaluate_batch(self, X: np.ndarray) -> list[EvalResult]:
        """Evaluate rows of X: cache hits first, the rest (deduplicated) through the runner, in order."""
        if self.runner is None:
            raise RuntimeError("OptimizationProblem has no runner (unpickled?): call attach(runner) first")
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        keys = [cache_key(x, self.fingerprint) for x in X]
        results: list[EvalResult | None] = [None] * len(X)
        todo: dict[str, list[int]] = {}
        for i, k in enumerate(keys):
            bad = self.infeasible(X[i])
            if bad is not None:  # violates a scenario constraint: penalty, not simulated, not cached
                results[i] = bad
                continue
            hit = self.cache.get(k) if self.cache is not None and k not in todo else None
            if hit is not None:
                results[i] = hit
            else:
                todo.setdefault(k, []).append(i)
        if todo:
            fresh = self.runner.map([X[idx[0]] for idx in todo.values()])
            for idx, r in zip(todo.values(), fresh, strict=True):
                for i in idx:
                    results[i] = r
            if self.cache is not None:
                self.cache.put_many(
                    [(k, X[idx[0]], r) for (k, idx), r in zip(todo.items(), fresh, strict=True)]
                )
        done = [r for r in results if r is not None]
        values = [self.value(r) for r in done]
        self.counts["evaluations"] += len(done)
        self.counts["fresh"] += len(todo)
        self.counts["cached"] += sum(r.cached for r in done)
        self.counts["failed"] += sum(not r.ok for r in done)
        for x, r, v in zip(X, done, values, strict=True):
            if self.best is None or v < self.best["f"]:
                self.best = {"f": v, "x": x.copy(), "status": r.status, "info": r.info}
        if self.on_evaluated is not None:
            self.on_evaluated(X, done, values)
        return done


@contextmanager
def scenario_problem(scenario: Scenario | str | Path, workers: int | None = None, dask: str | None = None):
    """The scenario as a pymoo `Problem` for a user's own `minimize` call, evaluated through the scenario's
    runner (its workers, timeout and recycling, or a Dask scheduler); the workers stop on leaving the block.

        with scenario_problem("sach_pareto.toml", workers=2) as problem:
            res = minimize(problem, NSGA2(pop_size=8), ("n_gen", 3), seed=1)
    """
    from pyorchestrate.optimize.objectives import make_task
    from pyorchestrate.optimize.runner_choice import make_runner

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    scenario = scenario.with_algorithm(workers=workers)
    task = make_task(scenario)
    a = scenario.algorithm
    runner = make_runner(task, a.workers, a.eval_timeout, a.recycle_after, dask)
    try:
        yield OptimizationProblem(scenario, runner, fingerprint=task.fingerprint())
    finally:
        runner.close()
