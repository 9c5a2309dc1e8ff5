"""pymoo algorithm pieces the driver needs: a seeded pattern search, a start-point sampling, a step-size
termination. Module-level classes so that checkpoints can pickle them by reference.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.algorithms.soo.nonconvex.pattern import PatternSearch, calc_sign, exploration_move, pattern_move
from pymoo.core.population import Population
from pymoo.core.replacement import is_better
from pymoo.core.sampling import Sampling
from pymoo.core.termination import Termination
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.termination.collection import TerminationCollection
from pymoo.termination.max_eval import MaximumFunctionCallTermination

from pyorchestrate.optimize.scenario import AlgorithmSettings


class StartSampling(Sampling):
    """Uniform random initial population whose first individual is the scenario's start point (if any)."""

    def __init__(self, start: np.ndarray | None = None) -> None:
        super().__init__()
        self.start = None if start is None else np.asarray(start, dtype=np.float64)

    def _do(
        self, problem: Any, n_samples: int, *args: Any, random_state: Any = None, **kwargs: Any
    ) -> np.ndarray:
        X = FloatRandomSampling()._do(problem, n_samples, random_state=random_state)
        if self.start is not None and n_samples > 0:
            X[0] = self.start
        return X


class SeededPatternSearch(PatternSearch):
    """pymoo's Hooke-Jeeves PatternSearch, with its exploration order drawn from the algorithm's seeded RNG.

    pymoo 0.6.2 calls `exploration_move` without `random_state`, so the variable order is drawn from an
    unseeded generator and two runs with the same seed differ; this override passes the seeded one.
    """

    def _next(self):  # noqa: ANN202 - a generator, as in pymoo
        has_improved = is_better(self._explr, self._center)
        if not has_improved:
            self.n_not_improved += 1
            self._rho = self.init_rho**self.n_not_improved
            self._explr = yield from exploration_move(
                self.problem, self._center, self._sign, self._delta, self._rho, random_state=self.random_state
            )
        else:
            self._direction = self._explr.X - self._center.X
            self._center = self._explr
            self._trial = yield pattern_move(self.problem, self._center, self._direction, self.step_size)
            self._sign = calc_sign(self._direction)
            self._explr = yield from exploration_move(
                self.problem, self._trial, self._sign, self._delta, self._rho, random_state=self.random_state
            )
        self.pop = Population.create(self._center, self._explr)


class StepSizeTermination(Termination):
    """Stop a pattern search once its step has shrunk below `min_rho` times the initial step."""

    def __init__(self, min_rho: float = 1e-4) -> None:
        super().__init__()
        self.min_rho = min_rho

    def _update(self, algorithm: Any) -> float:
        rho = getattr(algorithm, "_rho", 1.0)
        return 1.0 if rho < self.min_rho else 0.0


def make_ga(settings: AlgorithmSettings, start: np.ndarray | None) -> GA:
    """pymoo GA (SBX crossover, polynomial mutation, tournament selection) seeded from the settings."""
    return GA(
        pop_size=settings.pop_size,
        sampling=StartSampling(start),
        eliminate_duplicates=True,
        seed=settings.seed,
    )


def make_nsga2(settings: AlgorithmSettings, start: np.ndarray | None) -> NSGA2:
    """pymoo NSGA-II (SBX crossover, polynomial mutation, non-dominated sorting and crowding distance) for
    a scenario with more than one objective, seeded like the GA."""
    return NSGA2(
        pop_size=settings.pop_size,
        sampling=StartSampling(start),
        eliminate_duplicates=True,
        seed=settings.seed,
    )


def ga_termination(settings: AlgorithmSettings) -> tuple[str, int]:
    return ("n_gen", settings.n_gen)


def make_pattern_search(settings: AlgorithmSettings, x0: np.ndarray) -> SeededPatternSearch:
    """Hooke-Jeeves pattern search from x0, initial step `pattern_delta` x each variable's range."""
    return SeededPatternSearch(
        x0=np.asarray(x0, dtype=np.float64), init_delta=settings.pattern_delta, seed=settings.seed
    )


def pattern_termination(settings: AlgorithmSettings) -> TerminationCollection:
    return TerminationCollection(
        MaximumFunctionCallTermination(settings.pattern_max_evals), StepSizeTermination()
    )
