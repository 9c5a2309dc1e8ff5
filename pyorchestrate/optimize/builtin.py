"""Cheap built-in objectives (pure Python) so the optimiser, CLI and tests run without any FMU.

- `quadratic`: squared distance to a known optimum (`[objective.options] optimum = {name = value}`).
- `rosenbrock`: the Rosenbrock valley over all variables, minimum 0 at x = 1.
- `faulty`: `quadratic`, but an evaluation whose `when` variable exceeds `above` fails the way a broken FMU
  does: `fault = "segfault" | "exit" | "hang" | "raise" | "nan"`. Used to test that a GA survives it.
- `pendulum`: a PD-controlled pendulum tracking a sine, RK4 with the torque held over each step (a
  one-joint analogue of Eq. 4); parameters `controller.K`, `controller.C`; costs real CPU time. Its
  tracking error against its torque effort (`effort_rms_Nm`) is a two-objective trade-off (tests of nsga2).
"""

from __future__ import annotations

import ctypes
import math
import os
import time
from typing import Any

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.optimize.objectives import ScenarioTask, register_objective
from pyorchestrate.optimize.scenario import Scenario
from pyorchestrate.running.body import G

FAULTS = ("segfault", "exit", "hang", "raise", "nan")


def _options(scenario: Scenario, allowed: set[str]) -> dict[str, Any]:
    """The scenario's objective options, rejecting unknown ones with a one-line error."""
    for k in scenario.options:
        if k not in allowed:
            raise UserError(
                f"{scenario.path or '<scenario>'}: objective.options.{k}: unknown option for objective "
                f"{scenario.objective!r} (expected one of: {', '.join(sorted(allowed)) or 'none'})"
            )
    return scenario.options


class QuadraticTask(ScenarioTask):
    """F = sum over `optimum` of (p[name] - c)**2, by parameter name; minimum 0 at the optimum.

    Without an `optimum` option every optimised variable's target is the middle of its bounds. Working on
    named parameters (not on x) keeps F the same in a sweep, where other parameters are the variables.
    """

    def __init__(self, scenario: Scenario, allowed: frozenset[str] = frozenset({"optimum"})) -> None:
        super().__init__(scenario)
        opts = _options(scenario, set(allowed))
        optimum = opts.get("optimum")
        if optimum is None:
            optimum = {v.name: (v.lower + v.upper) / 2 for v in scenario.variables}
        if not isinstance(optimum, dict):
            raise UserError(f"{scenario.path}: objective.options.optimum: expected a table {{name = value}}")
        known = set(scenario.overrides(np.zeros(scenario.n_var)))
        for k, v in optimum.items():
            if k not in known:
                raise UserError(
                    f"{scenario.path}: objective.options.optimum.{k}: not a variable or parameter"
                )
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise UserError(
                    f"{scenario.path}: objective.options.optimum.{k}: expected a number, got {v!r}"
                )
        self.optimum = {k: float(v) for k, v in optimum.items()}

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        f = math.fsum((overrides[k] - c) ** 2 for k, c in self.optimum.items())
        return f, {"distance": math.sqrt(f)}


class RosenbrockTask(ScenarioTask):
    """The n-dimensional Rosenbrock function; minimum 0 at x = (1, ..., 1)."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        _options(scenario, set())
        if scenario.n_var < 2:
            raise UserError(f"{scenario.path}: variables: rosenbrock needs at least 2 variables")

    def __call__(self, x: np.ndarray) -> tuple[float, dict[str, Any]]:
        x = np.asarray(x, dtype=np.float64)
        f = float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))
        return f, {"distance_to_optimum": float(np.linalg.norm(x - 1.0))}


class FaultyTask(QuadraticTask):
    """`quadratic` that crashes, exits, hangs, raises or returns NaN when x[when] > above."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario, frozenset({"optimum", "fault", "when", "above"}))
        opts = scenario.options
        self.fault = opts.get("fault", "segfault")
        if self.fault not in FAULTS:
            raise UserError(f"{scenario.path}: objective.options.fault: expected one of {', '.join(FAULTS)}")
        when = opts.get("when", scenario.names[0])
        if when not in scenario.names:
            raise UserError(f"{scenario.path}: objective.options.when: {when!r} is not an optimised variable")
        self.when = when
        i = scenario.names.index(when)
        above = opts.get("above", 0.9 * scenario.upper[i] + 0.1 * scenario.lower[i])
        if isinstance(above, bool) or not isinstance(above, (int, float)):
            raise UserError(f"{scenario.path}: objective.options.above: expected a number, got {above!r}")
        self.above = float(above)
        self.n_since_setup = 0

    def setup(self) -> None:
        self.n_since_setup = 0

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        self.n_since_setup += 1
        if overrides[self.when] > self.above:
            if self.fault == "segfault":
                ctypes.string_at(0)  # reads address 0: SIGSEGV, as a crashing FMU would
            elif self.fault == "exit":
                os._exit(3)
            elif self.fault == "hang":
                while True:
                    time.sleep(1.0)
            elif self.fault == "raise":
                raise RuntimeError(f"injected failure at {self.when} = {overrides[self.when]}")
            else:
                return math.nan, {"pid": os.getpid(), "n_since_setup": self.n_since_setup}
        f, info = super().run(overrides)
        info.update(pid=os.getpid(), n_since_setup=self.n_since_setup)
        return f, info


class PendulumTask(ScenarioTask):
    """PD control of a pendulum (torque held over each step, RK4) tracking A sin(w t); F = mean sq. error."""

    PARAMS = {
        "controller.K": 50.0,  # N m / rad
        "controller.C": 5.0,  # N m s / rad
        "pendulum.m": 1.0,  # kg, point mass at the end of a massless rod
        "pendulum.l": 1.0,  # m
        "reference.amplitude": 0.5,  # rad
        "reference.omega": 2.0 * math.pi,  # rad/s
    }

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        _options(scenario, set())
        for name in [*scenario.names, *scenario.parameters]:
            if name not in self.PARAMS:
                raise UserError(
                    f"{scenario.path}: {name}: not a pendulum parameter "
                    f"(expected one of: {', '.join(self.PARAMS)})"
                )
        self.effort_weight = scenario.weights.get("effort", 0.0)

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        p = {**self.PARAMS, **overrides}
        kp, kd, m, ln = p["controller.K"], p["controller.C"], p["pendulum.m"], p["pendulum.l"]
        amp, w = p["reference.amplitude"], p["reference.omega"]
        g, inertia = G, m * ln * ln
        h = self.scenario.step_size
        n = int(round(self.scenario.stop_time / h))
        th, om = 0.0, 0.0
        err2 = eff2 = 0.0
        fell_at = None
        sin, cos = math.sin, math.cos
        for i in range(n):
            t = i * h
            tau = kp * (amp * sin(w * t) - th) + kd * (amp * w * cos(w * t) - om)  # held over the step

            def acc(theta: float, tau: float = tau) -> float:
                return (tau - m * g * ln * sin(theta)) / inertia

            k1t, k1o = om, acc(th)
            k2t, k2o = om + 0.5 * h * k1o, acc(th + 0.5 * h * k1t)
            k3t, k3o = om + 0.5 * h * k2o, acc(th + 0.5 * h * k2t)
            k4t, k4o = om + h * k3o, acc(th + h * k3t)
            th += h / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
            om += h / 6 * (k1o + 2 * k2o + 2 * k3o + k4o)
            e = amp * sin(w * (t + h)) - th
            err2 += e * e * h
            eff2 += tau * tau * h
            if not abs(th) < math.pi:  # went over the top or blew up: the run "falls" here
                fell_at = t + h
                break
        horizon = self.scenario.stop_time
        lost = 0.0 if fell_at is None else horizon - fell_at
        f = (
            err2 / horizon
            + self.effort_weight * eff2 / horizon
            + self.scenario.weights.get("fall", 10.0) * lost
        )
        info = {
            "rms_deg": math.degrees(math.sqrt(err2 / horizon)),
            "effort_rms_Nm": math.sqrt(eff2 / horizon),
            "fell": fell_at is not None,
            "time_lost": lost,
        }
        return f, info


register_objective("quadratic", QuadraticTask, "squared distance to a known optimum (tests)")
register_objective("rosenbrock", RosenbrockTask, "Rosenbrock valley, minimum 0 at x = 1 (tests)")
register_objective(
    "faulty", FaultyTask, "quadratic that segfaults/exits/hangs/raises past a threshold (tests)"
)
register_objective("pendulum", PendulumTask, "PD pendulum tracking a sine, RK4 in pure Python (benchmarks)")
