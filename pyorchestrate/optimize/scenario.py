"""Optimisation scenarios in TOML: what to simulate, what to minimise, which `unit.parameter`s to vary.

Each optimised variable carries its bounds next to it (SCONE style), optionally tied to other parameters
that take the same value (symmetric left/right legs). Every mistake in a file raises a one-line
`UserError` that names the file, the key and what was expected.

    name = "normal_gains"
    system = "../systems/normal.ssd"              # relative to this file
    stop_time = 8.0
    step_size = 0.001

    [objective]
    name = "summary"                              # see pyorchestrate.optimize.objectives
    penalty = 1.0e6                               # objective value of a failed/crashed evaluation
    weights = { eq4_integral_rad2s = 1.0, residual_rms_N = 1.0e-3, time_lost_s = 100.0 }
    require_gait = true                           # a run that fails a gait gate gets the penalty
    also = ["intact_grf_peak_bw", "-ankle_work.net_J_per_stride"]   # more objectives (method "nsga2"):
                                                  # summary values minimised ("-key": maximised)

    [parameters]                                  # fixed overrides, not optimised
    "residual.by" = 200.0

    [variables]
    "controller.K[1]" = { lower = 50, upper = 800, start = 300, tie = "controller.K[4]" }

    [constraints]                                 # optional: candidates violating one are not simulated
    "sach.Ka" = { min = 20.0, lower = -0.48, upper = 0.49 }   # SACH secant stiffness >= min over theta

    [algorithm]
    method = "ga+pattern"                         # ga | pattern | ga+pattern | nsga2 (objective.also)
    pop_size = 40
    n_gen = 30
    seed = 1
    workers = 2
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate.errors import UserError

METHODS = ("ga", "pattern", "ga+pattern", "nsga2")
#: the method of a scenario with more than one objective (`[objective] also`): pymoo's NSGA-II
MULTI_OBJECTIVE = "nsga2"
SWEEP_MODES = ("together", "each")
#: a best value within this fraction of its variable's range from a bound is reported as on the bound
BOUND_TOLERANCE = 0.01
# `unit.parameter`, the parameter possibly indexed (`K[1]`, `a[2,3]`) or dotted (`body.contact.k`)
_NAME_RE = re.compile(r"^[A-Za-z_]\w*\.[A-Za-z_][\w]*(\[\d+(,\d+)*\])?(\.[A-Za-z_]\w*(\[\d+(,\d+)*\])?)*$")

_TOP_KEYS = {
    "name",
    "description",
    "system",
    "stop_time",
    "step_size",
    "objective",
    "parameters",
    "variables",
    "algorithm",
    "sweep",
    "constraints",
}
_CONSTRAINT_KEYS = {"min", "lower", "upper"}
_OBJECTIVE_KEYS = {"name", "penalty", "weights", "module", "options", "also", "require_gait"}
# a further objective: a (dotted) summary key, "-" in front to maximise it
_ALSO_RE = re.compile(r"^-?[A-Za-z_][\w\-\[\]]*(\.[A-Za-z_][\w\-\[\]]*)*$")
_VARIABLE_KEYS = {"lower", "upper", "start", "tie"}
_SWEEP_KEYS = {"parameters", "factors", "mode", "base"}


@dataclass(frozen=True)
class Variable:
    """One optimised parameter: FMI name `unit.parameter`, bounds, start value and tied parameters."""

    name: str
    lower: float
    upper: float
    start: float | None = None
    tied: tuple[str, ...] = ()


@dataclass(frozen=True)
class AlgorithmSettings:
    """GA / pattern-search settings and how evaluations are run (workers, timeout, recycling, cache)."""

    method: str = "ga"
    pop_size: int = 40
    n_gen: int = 30
    seed: int = 1
    workers: int = 1
    pattern_max_evals: int = 200
    pattern_delta: float = 0.1  # initial pattern step as a fraction of each variable's range
    eval_timeout: float = 600.0  # seconds one evaluation may take before its worker is killed
    recycle_after: int = 0  # restart a worker after this many evaluations (0 = never)
    cache: bool = True


@dataclass(frozen=True)
class SweepSettings:
    """A scale-factor sweep: `parameters` multiplied by each of `factors` (together, or one at a time)."""

    parameters: tuple[str, ...] = ()
    factors: tuple[float, ...] = (0.8, 1.0, 1.2)
    mode: str = "together"
    base: Path | None = None  # result.json of an optimisation run whose best parameters are the base


@dataclass(frozen=True)
class KaConstraint:
    """`"<unit>.Ka" = { min, lower, upper }`: the SACH unit's secant stiffness Ka = acoef u^2 + bcoef u + ccoef
    (u = theta - theta0, Eq. 6) stays >= `min` [N m/rad] for every theta in [lower, upper] [rad] (the lock's
    range). Its coefficients come from the evaluation's parameter values (variables or [parameters])."""

    unit: str
    min: float
    lower: float
    upper: float

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"{self.unit}.{n}" for n in ("acoef", "bcoef", "ccoef", "theta0"))

    def lowest(self, values: dict[str, float]) -> float:
        """min of Ka over [lower, upper] for these parameter values (exact: ends and the vertex)."""
        a, b, c, th0 = (values[n] for n in self.names)
        lo, hi = self.lower - th0, self.upper - th0
        us = [lo, hi]
        if a > 0 and lo < -b / (2 * a) < hi:
            us.append(-b / (2 * a))
        return min(a * u * u + b * u + c for u in us)

    def violation(self, values: dict[str, float]) -> float:
        """How far below `min` the lowest Ka is (0 when satisfied)."""
        return max(0.0, self.min - self.lowest(values))


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario. Paths are resolved relative to the scenario file."""

    name: str
    objective: str
    stop_time: float
    step_size: float
    variables: tuple[Variable, ...]
    path: Path | None = None
    description: str = ""
    system: Path | None = None
    penalty: float = 1.0e6
    weights: dict[str, float] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    objective_module: str | None = None
    parameters: dict[str, float] = field(default_factory=dict)
    algorithm: AlgorithmSettings = field(default_factory=AlgorithmSettings)
    sweep: SweepSettings | None = None
    constraints: tuple[KaConstraint, ...] = ()
    #: further objectives after the objective's own value: summary keys, minimised ("-key": maximised)
    also: tuple[str, ...] = ()
    #: an evaluation whose run fails a gait gate (falls, slows, stutters, needs help) gets the penalty
    require_gait: bool = False

    # ----------------------------------------------------------------------------------------------
    @property
    def n_obj(self) -> int:
        """Number of objectives: the objective's value and each of `also`."""
        return 1 + len(self.also)

    @property
    def objective_names(self) -> list[str]:
        """A label per objective, in the order of F: the objective's name, then `also` as written."""
        return [self.objective, *self.also]

    @property
    def objective_signs(self) -> list[tuple[str, float]]:
        """(name, sign) per objective, in the order of F: F = sign × the value, sign −1 for a maximised
        `also` key ("-key"), +1 otherwise; the one place that reads the "-" rule."""
        return [(n.removeprefix("-"), -1.0 if n.startswith("-") else 1.0) for n in self.objective_names]

    @property
    def n_var(self) -> int:
        """Number of optimised variables (tied parameters do not count)."""
        return len(self.variables)

    @property
    def names(self) -> list[str]:
        """Names of the optimised variables, in the order of the parameter vector x."""
        return [v.name for v in self.variables]

    @property
    def lower(self) -> np.ndarray:
        return np.array([v.lower for v in self.variables], dtype=np.float64)

    @property
    def upper(self) -> np.ndarray:
        return np.array([v.upper for v in self.variables], dtype=np.float64)

    def start_vector(self) -> np.ndarray | None:
        """The start point if every variable has a `start`, else None."""
        if not self.variables or any(v.start is None for v in self.variables):
            return None
        return np.array([v.start for v in self.variables], dtype=np.float64)

    def overrides(self, x: np.ndarray | list[float]) -> dict[str, float]:
        """All parameter values one evaluation sets: fixed `[parameters]`, then x (and its ties)."""
        x = np.asarray(x, dtype=np.float64).ravel()
        if x.size != self.n_var:
            raise ValueError(f"parameter vector has {x.size} values, scenario {self.name!r} has {self.n_var}")
        out = dict(self.parameters)
        for var, value in zip(self.variables, x, strict=True):
            out[var.name] = float(value)
            for other in var.tied:
                out[other] = float(value)
        return out

    def variables_dict(self, x: np.ndarray | list[float]) -> dict[str, float]:
        """x as a `{name: value}` map of the optimised variables only."""
        return {v.name: float(val) for v, val in zip(self.variables, np.asarray(x).ravel(), strict=True)}

    def at_bounds(self, x: np.ndarray | list[float], tol: float = BOUND_TOLERANCE) -> list[dict[str, Any]]:
        """The variables of x within `tol` × their range of a bound: an optimum there is the bounds', not
        the objective's (widen them, or read the result as constrained)."""
        hits = []
        for v, val in zip(self.variables, np.asarray(x, dtype=float).ravel(), strict=True):
            span = v.upper - v.lower
            for side, bound in (("lower", v.lower), ("upper", v.upper)):
                if span > 0 and abs(float(val) - bound) <= tol * span:
                    hits.append({"name": v.name, "value": float(val), "bound": bound, "side": side})
        return hits

    def resolve(self, value: str | Path) -> Path:
        """A path from the scenario, relative to the scenario file's folder (absolute paths unchanged)."""
        p = Path(value)
        if p.is_absolute() or self.path is None:
            return p
        return (self.path.parent / p).resolve()

    def evaluation_hash(self) -> str:
        """sha256 of everything that changes what one evaluation returns (not the algorithm settings)."""
        doc = {
            "system": str(self.system) if self.system else None,
            "stop_time": self.stop_time,
            "step_size": self.step_size,
            "objective": self.objective,
            "penalty": self.penalty,
            "weights": self.weights,
            "options": self.options,
            "parameters": self.parameters,
            "variables": [[v.name, list(v.tied)] for v in self.variables],
            **(
                {"constraints": [dataclasses.asdict(c) for c in self.constraints]} if self.constraints else {}
            ),
        }
        blob = json.dumps(doc, sort_keys=True, default=str, allow_nan=True).encode()
        return hashlib.sha256(blob).hexdigest()

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields changed (dataclasses.replace)."""
        return dataclasses.replace(self, **changes)

    def with_algorithm(self, **changes: Any) -> Scenario:
        """A copy with algorithm settings changed; None values are ignored (CLI flags not given)."""
        changes = {k: v for k, v in changes.items() if v is not None}
        return dataclasses.replace(self, algorithm=dataclasses.replace(self.algorithm, **changes))


# ==================================================================================================
# parsing
# ==================================================================================================


class _Ctx:
    """Error helper: every message starts with the file name and the dotted key."""

    def __init__(self, path: Path | str) -> None:
        self.path = str(path)

    def fail(self, key: str, msg: str) -> UserError:
        return UserError(f"{self.path}: {key}: {msg}")

    def number(
        self, table: dict, key: str, where: str, default: Any = ..., positive: bool = False, label: str = ""
    ) -> Any:
        label = label or f"{where}{key}"
        if key not in table:
            if default is ...:
                raise self.fail(label, "missing (expected a number)")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(label, f"expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise self.fail(label, f"expected a number > 0, got {v!r}")
        return float(v)

    def integer(self, table: dict, key: str, where: str, default: int, minimum: int) -> int:
        if key not in table:
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise self.fail(f"{where}{key}", f"expected an integer >= {minimum}, got {v!r}")
        return int(v)

    def string(self, table: dict, key: str, where: str, default: Any = ...) -> Any:
        if key not in table:
            if default is ...:
                raise self.fail(f"{where}{key}", "missing (expected a string)")
            return default
        v = table[key]
        if not isinstance(v, str) or not v.strip():
            raise self.fail(f"{where}{key}", f"expected a non-empty string, got {v!r}")
        return v

    def table(self, doc: dict, key: str, where: str = "") -> dict:
        v = doc.get(key, {})
        if not isinstance(v, dict):
            raise self.fail(f"{where}{key}", f"expected a table, got {type(v).__name__}")
        return v

    def known(self, table: dict, allowed: set[str], where: str) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(f"{where}{k}", f"unknown key (expected one of: {', '.join(sorted(allowed))})")

    def param_name(self, name: Any, key: str) -> str:
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise self.fail(
                key, f"expected a parameter name 'unit.parameter' such as 'controller.K[1]', got {name!r}"
            )
        return name


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file (a shipped scenario's name, e.g. scenarios/sach.toml or sach,
    resolves to the shipped file when no such local file exists)."""
    from pyorchestrate.resources import find_scenario

    path = find_scenario(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{path}: scenario file not found") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read scenario file ({exc.strerror})") from None
    return parse_scenario(text, path)


def _parse_variables(
    ctx: _Ctx, vars_t: dict, parameters: dict[str, float]
) -> tuple[list[Variable], dict[str, str]]:
    """[variables]: each { lower, upper, start, tie }, and which key sets each parameter (no parameter set
    twice, none also fixed in [parameters])."""
    variables: list[Variable] = []
    claimed: dict[str, str] = {}  # parameter name -> key that sets it
    for k, spec in vars_t.items():
        key = f'variables."{k}"'
        ctx.param_name(k, key)
        if not isinstance(spec, dict):
            raise ctx.fail(key, "expected an inline table { lower = ..., upper = ..., start = ... }")
        ctx.known(spec, _VARIABLE_KEYS, f"{key}.")
        lower = ctx.number(spec, "lower", f"{key}.")
        upper = ctx.number(spec, "upper", f"{key}.")
        if not lower < upper:
            raise ctx.fail(f"{key}.upper", f"expected upper > lower ({lower}), got {upper}")
        start = ctx.number(spec, "start", f"{key}.", default=None)
        if start is not None and not lower <= start <= upper:
            raise ctx.fail(f"{key}.start", f"expected a value within [{lower}, {upper}], got {start}")
        tie = spec.get("tie", ())
        tied = (tie,) if isinstance(tie, str) else tie
        if not isinstance(tied, (list, tuple)):
            raise ctx.fail(f"{key}.tie", f"expected a parameter name or a list of names, got {tie!r}")
        for t in tied:
            ctx.param_name(t, f"{key}.tie")
            if t == k:
                raise ctx.fail(f"{key}.tie", "a variable cannot be tied to itself")
        for p in (k, *tied):
            if p in claimed:
                raise ctx.fail(key, f"parameter {p!r} is already set by {claimed[p]}")
            if p in parameters:
                raise ctx.fail(key, f"parameter {p!r} is also fixed in [parameters]; remove one")
            claimed[p] = key
        variables.append(Variable(k, lower, upper, start, tuple(tied)))
    return variables, claimed


def parse_scenario(text: str, path: str | Path = "<scenario>") -> Scenario:
    """Parse scenario TOML text; `path` names the file in errors and anchors relative paths."""
    ctx = _Ctx(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: not valid TOML ({exc})") from None
    real_path = Path(path).resolve() if str(path) != "<scenario>" else None
    ctx.known(doc, _TOP_KEYS, "")

    name = ctx.string(doc, "name", "", default=Path(path).stem)
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ctx.fail("description", "expected a string")
    stop_time = ctx.number(doc, "stop_time", "", default=1.0, positive=True)
    step_size = ctx.number(doc, "step_size", "", default=1e-3, positive=True)
    if step_size > stop_time:
        raise ctx.fail("step_size", f"expected a step <= stop_time ({stop_time}), got {step_size}")
    system_s = ctx.string(doc, "system", "", default=None)

    # [objective]
    obj = ctx.table(doc, "objective")
    if "objective" not in doc:
        raise ctx.fail("objective", "missing table [objective] with at least `name`")
    ctx.known(obj, _OBJECTIVE_KEYS, "objective.")
    objective = ctx.string(obj, "name", "objective.")
    penalty = ctx.number(obj, "penalty", "objective.", default=1.0e6, positive=True)
    weights_t = ctx.table(obj, "weights", "objective.")
    weights = {k: ctx.number(weights_t, k, "objective.weights.") for k in weights_t}
    module = ctx.string(obj, "module", "objective.", default=None)
    options = dict(ctx.table(obj, "options", "objective."))  # free-form; each objective checks its own
    also = _parse_also(ctx, obj)
    require_gait = obj.get("require_gait", False)
    if not isinstance(require_gait, bool):
        raise ctx.fail("objective.require_gait", f"expected true or false, got {require_gait!r}")

    # [parameters]
    params_t = ctx.table(doc, "parameters")
    parameters: dict[str, float] = {}
    for k in params_t:
        ctx.param_name(k, f'parameters."{k}"')
        parameters[k] = ctx.number(params_t, k, "parameters.", label=f'parameters."{k}"')

    variables, claimed = _parse_variables(ctx, ctx.table(doc, "variables"), parameters)

    algorithm = _parse_algorithm(ctx, ctx.table(doc, "algorithm"))
    sweep = _parse_sweep(ctx, doc, real_path)
    constraints = _parse_constraints(ctx, ctx.table(doc, "constraints"), set(parameters) | set(claimed))

    if not variables and sweep is None:
        raise ctx.fail("variables", "no optimised variables (expected a [variables] table or a [sweep])")
    if also and algorithm.method != MULTI_OBJECTIVE:
        raise ctx.fail(
            "algorithm.method",
            f"objective.also asks for {1 + len(also)} objectives: expected method {MULTI_OBJECTIVE!r} "
            f"(got {algorithm.method!r})",
        )
    if algorithm.method == MULTI_OBJECTIVE and not also:
        raise ctx.fail(
            "objective.also",
            f"method {MULTI_OBJECTIVE!r} needs two or more objectives: a list of summary keys to minimise "
            '(e.g. also = ["intact_grf_peak_bw"]; "-key" maximises)',
        )
    if algorithm.method in ("pattern",) and variables and any(v.start is None for v in variables):
        missing = next(v.name for v in variables if v.start is None)
        raise ctx.fail(
            f'variables."{missing}".start', "method 'pattern' alone needs a start for every variable"
        )

    scen = Scenario(
        name=name,
        objective=objective,
        stop_time=stop_time,
        step_size=step_size,
        variables=tuple(variables),
        path=real_path,
        description=description,
        penalty=penalty,
        weights=weights,
        options=options,
        objective_module=module,
        parameters=parameters,
        algorithm=algorithm,
        sweep=sweep,
        constraints=constraints,
        also=also,
        require_gait=require_gait,
    )
    if system_s is not None:
        scen = dataclasses.replace(scen, system=scen.resolve(system_s))
    return scen


def _parse_also(ctx: _Ctx, obj: dict) -> tuple[str, ...]:
    """`[objective] also`: a list of distinct summary keys (dotted; "-key" maximises)."""
    also = obj.get("also", [])
    if not isinstance(also, list):
        raise ctx.fail("objective.also", f"expected a list of summary keys, got {also!r}")
    for i, key in enumerate(also):
        if not isinstance(key, str) or not _ALSO_RE.match(key):
            raise ctx.fail(
                f"objective.also[{i}]",
                f'expected a summary key such as "intact_grf_peak_bw" or "-ankle_work.net_J_per_stride", '
                f"got {key!r}",
            )
    if len(set(also)) != len(also):
        raise ctx.fail("objective.also", f"lists an objective twice: {also}")
    return tuple(also)


def _parse_constraints(ctx: _Ctx, t: dict, known: set[str]) -> tuple[KaConstraint, ...]:
    """[constraints] table -> KaConstraints; every coefficient must be a variable or a fixed parameter."""
    out = []
    for k, spec in t.items():
        key = f'constraints."{k}"'
        unit, _, var = k.partition(".")
        if var != "Ka" or not unit.isidentifier():
            raise ctx.fail(
                key, "expected '<unit>.Ka' (the SACH secant stiffness; the only constraint so far)"
            )
        if not isinstance(spec, dict):
            raise ctx.fail(key, "expected an inline table { min = ..., lower = ..., upper = ... }")
        ctx.known(spec, _CONSTRAINT_KEYS, f"{key}.")
        c = KaConstraint(
            unit,
            ctx.number(spec, "min", f"{key}."),
            ctx.number(spec, "lower", f"{key}."),
            ctx.number(spec, "upper", f"{key}."),
        )
        if not c.lower < c.upper:
            raise ctx.fail(f"{key}.upper", f"expected upper > lower ({c.lower}), got {c.upper}")
        missing = [n for n in c.names if n not in known]
        if missing:
            raise ctx.fail(key, f"needs {', '.join(missing)} in [variables] or [parameters]")
        out.append(c)
    return tuple(out)


def _parse_algorithm(ctx: _Ctx, t: dict) -> AlgorithmSettings:
    """[algorithm] table -> AlgorithmSettings, with every value checked."""
    w = "algorithm."
    fields = {f.name for f in dataclasses.fields(AlgorithmSettings)}
    ctx.known(t, fields, w)
    d = AlgorithmSettings()
    method = ctx.string(t, "method", w, default=d.method)
    if method not in METHODS:
        raise ctx.fail(f"{w}method", f"expected one of {', '.join(METHODS)}, got {method!r}")
    cache = t.get("cache", d.cache)
    if not isinstance(cache, bool):
        raise ctx.fail(f"{w}cache", f"expected true or false, got {cache!r}")
    delta = ctx.number(t, "pattern_delta", w, default=d.pattern_delta, positive=True)
    if delta > 1:
        raise ctx.fail(f"{w}pattern_delta", f"expected a fraction of the range in (0, 1], got {delta}")
    return AlgorithmSettings(
        method=method,
        pop_size=ctx.integer(t, "pop_size", w, d.pop_size, 2),
        n_gen=ctx.integer(t, "n_gen", w, d.n_gen, 1),
        seed=ctx.integer(t, "seed", w, d.seed, 0),
        workers=ctx.integer(t, "workers", w, d.workers, 0),
        pattern_max_evals=ctx.integer(t, "pattern_max_evals", w, d.pattern_max_evals, 1),
        pattern_delta=delta,
        eval_timeout=ctx.number(t, "eval_timeout", w, default=d.eval_timeout, positive=True),
        recycle_after=ctx.integer(t, "recycle_after", w, d.recycle_after, 0),
        cache=cache,
    )


def _parse_sweep(ctx: _Ctx, doc: dict, real_path: Path | None) -> SweepSettings | None:
    """[sweep] table -> SweepSettings (None when absent)."""
    if "sweep" not in doc:
        return None
    t = ctx.table(doc, "sweep")
    w = "sweep."
    ctx.known(t, _SWEEP_KEYS, w)
    params = t.get("parameters", [])
    if not isinstance(params, list) or not params:
        raise ctx.fail(f"{w}parameters", "expected a non-empty list of parameter names")
    for p in params:
        ctx.param_name(p, f"{w}parameters")
    factors = t.get("factors", [0.8, 1.0, 1.2])
    if not isinstance(factors, list) or not factors:
        raise ctx.fail(f"{w}factors", "expected a non-empty list of numbers")
    for f in factors:
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f):
            raise ctx.fail(f"{w}factors", f"expected finite numbers, got {f!r}")
    mode = ctx.string(t, "mode", w, default="together")
    if mode not in SWEEP_MODES:
        raise ctx.fail(f"{w}mode", f"expected one of {', '.join(SWEEP_MODES)}, got {mode!r}")
    base_s = ctx.string(t, "base", w, default=None)
    base = None
    if base_s is not None:
        base = Path(base_s)
        if not base.is_absolute() and real_path is not None:
            base = (real_path.parent / base).resolve()
    return SweepSettings(tuple(params), tuple(float(f) for f in factors), mode, base)
