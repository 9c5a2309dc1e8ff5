"""More than one objective: `[objective] also` with method "nsga2" (pymoo's NSGA-II) finds a Pareto front
of points none of which dominates another, writes it (result.json, pareto.csv, the report's figure and
table), resumes bit for bit, refuses what it cannot do in one line, and the same problem runs under a
pymoo user's own `minimize`."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.cli import main
from pyorchestrate.errors import UserError
from pyorchestrate.optimize import optimize, parse_scenario

SCEN = """
name = "pendulum_pareto"
stop_time = 2.0
step_size = 0.002
[objective]
name = "pendulum"
also = [{also}]
[variables]
"controller.K" = {{ lower = 1.0, upper = 200.0 }}
"controller.C" = {{ lower = 0.0, upper = 20.0 }}
[algorithm]
method = "{method}"
pop_size = 12
n_gen = {gen}
seed = 3
workers = {workers}
"""


def write(tmp_path: Path, also: str = '"effort_rms_Nm"', method: str = "nsga2", gen: int = 6,
          workers: int = 0) -> Path:  # fmt: skip
    path = tmp_path / "pareto.toml"
    path.write_text(SCEN.format(also=also, method=method, gen=gen, workers=workers))
    return path


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a <= b) and np.any(a < b))


def test_the_front_is_non_dominated_and_written_everywhere(tmp_path: Path) -> None:
    out = tmp_path / "o"
    res = optimize(write(tmp_path), out, progress=False, echo=None)
    front = np.array(
        [[p["objectives"]["pendulum"], p["objectives"]["effort_rms_Nm"]] for p in res.pareto_front]
    )
    assert len(front) >= 5  # a trade-off, not one point
    assert not any(dominates(a, b) for a in front for b in front)
    # ... nor dominated by any evaluation it saw: each point is non-dominated among all of them
    recs = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    seen = np.array([r["objectives"] for r in recs if r["status"] == "ok"])
    assert len(recs) == 12 * 6 and seen.shape[1] == 2
    assert not any(dominates(s, p) for s in seen for p in front)
    # the two objectives are a real trade-off: tracking better <=> effort larger, along the front
    assert np.all(np.diff(front[:, 0]) > 0) and np.all(np.diff(front[:, 1]) < 0)
    # each front point is the evaluation at its x (the objective the task returned and its summary value)
    by_x = {tuple(r["x"]): r for r in recs}
    for p in res.pareto_front:
        r = by_x[tuple(p["x"])]
        assert p["objectives"] == {"pendulum": r["f"], "effort_rms_Nm": r["info"]["effort_rms_Nm"]}
    doc = json.loads((out / "result.json").read_text())
    assert doc["objectives"] == [{"name": "pendulum", "sense": "minimise"},
                                 {"name": "effort_rms_Nm", "sense": "minimise"}]  # fmt: skip
    assert [p["objectives"] for p in doc["pareto_front"]] == [p["objectives"] for p in res.pareto_front]
    assert doc["best"]["f"] == front[0, 0]  # the best values are the front's lowest first objective
    rows = list(csv.DictReader((out / "pareto.csv").open()))
    assert [float(r["effort_rms_Nm"]) for r in rows] == list(front[:, 1])
    assert list(rows[0]) == ["pendulum", "effort_rms_Nm", "controller.K", "controller.C", "run"]
    assert all(r["run"] == "ok" for r in rows) and all(p["verdict"] == "ok" for p in doc["pareto_front"])


def test_a_maximised_objective_is_reported_with_its_own_sign(tmp_path: Path) -> None:
    res = optimize(write(tmp_path, also='"-effort_rms_Nm"', gen=3), tmp_path / "o", progress=False, echo=None)
    recs = {
        tuple(json.loads(line)["x"]): json.loads(line)
        for line in (tmp_path / "o" / "evaluations.jsonl").open()
    }
    for p in res.pareto_front:
        r = recs[tuple(p["x"])]
        assert p["objectives"]["effort_rms_Nm"] == r["info"]["effort_rms_Nm"] > 0  # as the summary has it
        assert p["f"][1] == -r["info"]["effort_rms_Nm"]  # what NSGA-II minimised
    doc = json.loads((tmp_path / "o" / "result.json").read_text())
    assert doc["objectives"][1] == {"name": "effort_rms_Nm", "sense": "maximise"}


class Interrupt(KeyboardInterrupt):
    """Raised from the per-generation hook, as a Ctrl-C after a checkpoint."""


def test_an_interrupted_nsga2_resumes_to_the_same_front(tmp_path: Path) -> None:
    path = write(tmp_path, gen=6)
    whole = optimize(path, tmp_path / "whole", progress=False, echo=None)

    def stop(row: dict) -> None:
        if row["iteration"] == 3:
            raise Interrupt

    with pytest.raises(Interrupt):
        optimize(path, tmp_path / "cut", progress=False, echo=None, on_generation=stop)
    resumed = optimize(path, tmp_path / "cut", resume=True, progress=False, echo=None)
    assert [p["f"] for p in resumed.pareto_front] == [p["f"] for p in whole.pareto_front]
    assert [p["x"] for p in resumed.pareto_front] == [p["x"] for p in whole.pareto_front]


@pytest.mark.parametrize(
    ("also", "method", "says"),
    [
        ('"effort_rms_Nm"', "ga", "objective.also asks for 2 objectives: expected method 'nsga2'"),
        ("", "nsga2", "objective.also: method 'nsga2' needs two or more objectives"),
        ("3", "nsga2", "objective.also[0]: expected a summary key"),
        ('"effort_rms_Nm", "effort_rms_Nm"', "nsga2", "objective.also: lists an objective twice"),
    ],
)
def test_what_cannot_be_run_is_refused_in_one_line(tmp_path: Path, also: str, method: str, says: str) -> None:
    path = write(tmp_path, also=also, method=method)
    with pytest.raises(UserError, match="pareto.toml: "):
        parse_scenario(path.read_text(), path)
    rc = main(["optimize", str(path), "--out", str(tmp_path / "o"), "-q"])
    assert rc == 2 and not (tmp_path / "o").exists()


def test_a_key_the_summary_lacks_is_named_with_what_it_has(tmp_path: Path, capsys) -> None:
    rc = main(["optimize", str(write(tmp_path, also='"efort_rms_Nm"')), "--out", str(tmp_path / "o"), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert (
        "objective.also: 'efort_rms_Nm' is not in the evaluation's summary" in err and "effort_rms_Nm" in err
    )


def test_the_report_shows_the_front(tmp_path: Path) -> None:
    out = tmp_path / "o"
    optimize(write(tmp_path, gen=3), out, progress=False, echo=None)
    assert main(["report", str(out)]) == 0
    html = (out / "report.html").read_text()
    assert "Pareto front" in html and "effort_rms_Nm" in html
    assert (out / "figures" / "pareto.png").stat().st_size > 10_000


@pytest.mark.parametrize("workers", [0, 1])
def test_a_pymoo_users_own_minimize_runs_the_scenario(tmp_path: Path, workers: int) -> None:
    """The documented snippet: the scenario as a pymoo Problem (its runner: in-process or worker processes)
    under pymoo's own NSGA-II and `minimize`; the same seed gives the driver's front."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    from pyorchestrate.optimize import scenario_problem

    path = write(tmp_path, gen=4)
    with scenario_problem(path, workers=workers) as problem:
        res = minimize(problem, NSGA2(pop_size=12), ("n_gen", 4), seed=3)
    assert res.F.shape[1] == 2 and len(res.F) >= 3
    assert not any(dominates(a, b) for a in res.F for b in res.F)
    assert problem.counts["evaluations"] == 48 and problem.counts["failed"] == 0


def test_a_run_that_fell_gets_the_penalty_in_every_further_objective(tmp_path: Path) -> None:
    """A fall's low load (or effort) is no merit: it cannot reach the front on it."""
    from pyorchestrate.optimize.problem import OptimizationProblem
    from pyorchestrate.optimize.runners import EvalResult

    path = write(tmp_path)
    problem = OptimizationProblem(parse_scenario(path.read_text(), path))
    fell = EvalResult(f=0.5, info={"fell": True, "effort_rms_Nm": 0.1}, status="ok")
    ran = EvalResult(f=0.5, info={"fell": False, "effort_rms_Nm": 0.1}, status="ok")
    assert problem.objective_vector(fell) == [0.5, problem.penalty]
    assert problem.objective_vector(ran) == [0.5, 0.1]


def test_require_gait_gives_a_failed_gait_the_penalty(tmp_path: Path) -> None:
    """`require_gait = true`: a run that slowed (or stuttered, or needed help) is no candidate, in every
    objective; without it the gait's verdict does not enter F."""
    from pyorchestrate.optimize.problem import OptimizationProblem
    from pyorchestrate.optimize.runners import EvalResult

    path = write(tmp_path)
    strict = path.read_text().replace(
        'also = ["effort_rms_Nm"]', 'also = ["effort_rms_Nm"]\nrequire_gait = true'
    )
    slowed = EvalResult(f=0.5, info={"gait_verdict": "failed", "gait_failures": ["mean speed"],
                                     "effort_rms_Nm": 0.1}, status="ok")  # fmt: skip
    passed = EvalResult(f=0.5, info={"gait_verdict": "passed", "effort_rms_Nm": 0.1}, status="ok")
    p = OptimizationProblem(parse_scenario(strict, path))
    assert p.objective_vector(slowed) == [p.penalty, p.penalty]
    assert p.objective_vector(passed) == [0.5, 0.1]
    lax = OptimizationProblem(parse_scenario(path.read_text(), path))
    assert lax.objective_vector(slowed) == [0.5, 0.1]
    with pytest.raises(UserError, match="objective.require_gait: expected true or false"):
        parse_scenario(path.read_text().replace('also = ["effort_rms_Nm"]', 'require_gait = "yes"'), path)
