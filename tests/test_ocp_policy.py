"""The stride NLP is built once and the solver policy re-solves it: every attempt (data guesses, then the
strike fallback with the strike rows freed) runs on the same IPOPT instance; a listener sees the iterations
and the progress lines name the attempt, stage and iteration."""

from __future__ import annotations

import casadi as ca
import pytest

from pyorchestrate.data.anthropometry import subject_parameters
from pyorchestrate.data.reference import interpolate_cycle
from pyorchestrate.ocp import DEFAULT_CONTACT, SolverPolicy, StrideProblem, default_settings
from pyorchestrate.ocp import policy as policy_module

BODY = dict(subject_parameters(70.0, 1.75, "male").parameters, **DEFAULT_CONTACT)


def test_every_attempt_re_solves_the_one_nlp(monkeypatch) -> None:
    built = []
    real = ca.nlpsol
    monkeypatch.setattr(ca, "nlpsol", lambda *a, **k: built.append(a[0]) or real(*a, **k))
    monkeypatch.setattr(policy_module, "PROGRESS_EVERY_S", 0.0)
    settings = default_settings(max_iter=2, w_residual=(1e2,))  # every attempt fails: all are tried
    problem = StrideProblem(BODY, interpolate_cycle(3.0), n=100, settings=settings)
    assert problem.strike_feet == ("right", "left")
    lines: list[str] = []
    sol = SolverPolicy(settings, say=lines.append).solve(problem)
    assert built == ["stride"]  # one NLP, six solves
    attempts = sol.diagnostics["attempts"]
    assert [a["guess_harmonics"] for a in attempts] == [12, 16, 8] * 2
    assert [a["strikes_at_data"] for a in attempts] == [True] * 3 + [False] * 3
    assert all(a["status"] == "Maximum_Iterations_Exceeded" for a in attempts)
    assert sol.diagnostics["iterations"] == sum(a["iterations"] for a in attempts) == 12
    assert sol.diagnostics["solve_s"] == pytest.approx(sum(a["solve_s"] for a in attempts))
    assert any("free strike timing" in n for n in sol.diagnostics["notes"])
    assert any(s.startswith("stride: attempt 6/6") and "IPOPT iteration 2" in s for s in lines)


def test_named_terms_and_indices() -> None:
    problem = StrideProblem(BODY, interpolate_cycle(3.0), n=40, amputation="right")
    assert [t.name for t in problem.terms] == [
        "angles",
        "grf",
        "effort",
        "torque_rate",
        "residual",
        "acceleration",
    ]
    assert problem.strike_feet == ()  # below STRIKE_MIN_NODES: no strike rows
    assert problem.free_joints == [0, 1, 3, 4, 5]  # the prosthetic right ankle follows its law
