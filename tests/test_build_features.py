"""One test per Modelica feature the converter supports, each against a closed-form solution.

This file is the list the README's "supported Modelica subset" points to."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CSRun
from scipy.linalg import expm

TOL = 1e-9  # RK4 at 1e-4 s on smooth problems of order-one rates


def _sim(test_fmus, model, stop, outputs, params=None, step=1e-2):
    run = CSRun(test_fmus(f"BuildTests.Features.{model}"))
    t, y = run.simulate(stop, step, outputs, params=params)
    run.close()
    return t, y


def test_arrays_for_loop_and_division(test_fmus):
    t, y = _sim(test_fmus, "Decay", 1.0, ["x[1]", "x[2]", "x[3]"])
    exact = np.array([1.0, 2.0, 3.0]) * np.exp(-t[:, None] / np.array([0.5, 1.0, 2.0]))
    assert np.max(np.abs(y - exact)) < TOL


def test_mass_matrix_assigned_row_by_row(test_fmus):
    t, y = _sim(test_fmus, "MassMatrix", 2.0, ["q[1]", "q[2]"])
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    K = np.array([[-4.0, 1.0], [1.0, -2.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [np.linalg.solve(M, K), np.zeros((2, 2))]])
    exact = np.array([expm(A * tt) @ [1.0, 0.0, 0.0, 0.0] for tt in t])[:, :2]
    assert np.max(np.abs(y - exact)) < 1e-8


def test_builtin_functions_and_patches(test_fmus):
    """atan2/asin/acos/atan (patched), smooth/noEvent (patched), sqrt/exp/tanh/abs/sign/min/max."""
    t, y = _sim(test_fmus, "Builtins", 2.0, ["yatan2", "yasin", "yacos", "yatan", "ysmooth", "ymisc"])
    assert np.allclose(y[:, 0], t, atol=1e-12)
    assert np.allclose(y[:, 1], t / 2, atol=1e-12)
    assert np.allclose(y[:, 2], t / 2, atol=1e-7)
    assert np.allclose(y[:, 3], t / 4, atol=1e-12)
    assert np.allclose(y[:, 4], np.maximum(t, 0.5), atol=1e-12)
    assert np.allclose(y[:, 5], 2 + 1 + 0 + 2 - 1 + 1 + 2)


def test_components_connectors_flow_and_modifiers(test_fmus):
    t, y = _sim(test_fmus, "Oscillator", 2.0, ["s", "mass.v"])
    assert np.max(np.abs(y[:, 0] - np.cos(2.0 * t))) < TOL
    assert np.max(np.abs(y[:, 1] + 2.0 * np.sin(2.0 * t))) < 1e-8


def test_extends_with_modifier(test_fmus):
    t, y = _sim(test_fmus, "ExtendsDecay", 1.0, ["x"])
    assert np.max(np.abs(y[:, 0] - np.exp(-3 * t))) < TOL


def test_bound_parameter_follows_the_free_one(test_fmus):
    """b = 2*a is substituted, so setting a changes b: x(t) = exp(-2 a t)."""
    t, y = _sim(test_fmus, "BoundParameter", 1.0, ["x"], params={"a": 0.25})
    assert np.max(np.abs(y[:, 0] - np.exp(-0.5 * t))) < TOL


def test_if_expression_and_function_with_if_statement(test_fmus):
    t, y = _sim(test_fmus, "Piecewise", 2.0, ["x", "y"], step=1e-3)
    assert np.max(np.abs(y[:, 0] - np.minimum(t, 1.0))) < 2e-4  # one substep straddles the switch
    assert np.allclose(y[:, 1], t)  # contactForce(-t, 0, k=1, c=0) = t


@pytest.mark.parametrize(
    "model",
    ["Decay", "MassMatrix", "Builtins", "Oscillator", "ExtendsDecay", "BoundParameter", "Piecewise"],
)
def test_feature_fmus_validate(test_fmus, model):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(test_fmus(f"BuildTests.Features.{model}"))) == []
