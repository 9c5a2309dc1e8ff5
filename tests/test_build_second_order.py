"""The wrapper's mass-matrix path for second-order models (build.second_order): the Rosenbrock steps from
M, b and the residual's Jacobians, reduced to the velocities, give the same motion as the dense Jacobian of
the solved ODE (the path every other model takes), and the structure is found only where it holds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import TEST_MODELS, CSRun

from pyorchestrate.build import causalize, frontend, second_order
from pyorchestrate.build.fmu import build_fmu

CHAIN = "BuildTests.Chain"  # 3 links, 3 x 3 mass matrix, joint damping, tip-ground contact with friction
DRIVEN = "BuildTests.ChainDriven"  # the chain and an actuator state fed back from a joint velocity
SKEW = "BuildTests.SkewMass"  # a regular, non-symmetric linear block in der(v): LU instead of Cholesky
OUTS = {
    CHAIN: ["phi[1]", "phi[2]", "phi[3]", "w[1]", "w[2]", "w[3]", "tip[1]", "tip[2]", "Fc[1]", "Fc[2]"],
    DRIVEN: [
        "chain.phi[1]",
        "chain.phi[2]",
        "chain.phi[3]",
        "chain.w[1]",
        "act",
        "tip[1]",
        "tip[2]",
        "Fc[1]",
        "Fc[2]",
    ],
    SKEW: ["q[1]", "q[2]", "v[1]", "v[2]", "y"],
}
INPUTS = {
    CHAIN: lambda t: {f"tau[{i}]": 2.0 * math.sin(3.0 * t + i) for i in (1, 2, 3)},
    DRIVEN: lambda t: {"cmd": 3.0 * math.sin(4.0 * t)},
    SKEW: lambda t: {"f": math.sin(3.0 * t)},
}
START = {CHAIN: {"h0": 0.9}, DRIVEN: {"chain.h0": 0.9}, SKEW: {}}  # the chains fall onto the ground


def _ode(model: str) -> causalize.Ode:
    src = frontend.find_sources(TEST_MODELS)
    return causalize.to_ode(frontend.load_model(frontend.dependencies(src, model), model))


def test_structure_is_found_only_in_a_second_order_model():
    so = second_order.detect(_ode(CHAIN))
    assert so is not None and len(so.v_idx) == 3 and sorted(so.q_idx + so.v_idx) == list(range(6))
    driven = second_order.detect(_ode(DRIVEN))
    assert driven is not None and len(driven.v_idx) == 3 and len(driven.r_idx) == 1  # the actuator state
    assert so.symmetric and driven.symmetric
    skew = second_order.detect(_ode(SKEW))
    assert skew is not None and not skew.symmetric
    assert second_order.detect(_ode("BuildTests.Pendulum")) is None  # a scalar der(w): nothing to reduce
    assert second_order.detect(_ode("BuildTests.Gain")) is None  # no states


def test_mass_matrix_jacobian_is_the_solved_odes_jacobian():
    """At random states and inputs: M \\ b = f, -M \\ Rq and -M \\ Rv are the blocks of df/dx, -M \\ rt the
    velocity rows of df/dt + df/du du."""
    ode = _ode(CHAIN)
    so = second_order.detect(ode)
    mb, jacs = second_order.functions(ode, so, "Chain")
    f, *_, jac = ode.functions("Chain")
    rng = np.random.default_rng(0)
    p = np.array([v.start for v in ode.parameters])
    for _ in range(10):
        x = rng.normal(size=6)
        u, du = rng.normal(size=3), rng.normal(size=3)
        xd = np.array(f(0.1, x, u, p)).ravel()
        J, ft = (np.array(v) for v in jac(0.1, x, u, p, du))
        M, b, _ = (np.array(v) for v in mb(0.1, x, u, p))
        a = np.linalg.solve(M, b.ravel())
        rq, rv, _, rt, _, _ = (np.array(v) for v in jacs(0.1, x, u, p, du, a))
        np.testing.assert_allclose(a, xd[so.v_idx], rtol=1e-10, atol=1e-10)
        scale = 1.0 + np.abs(J).max()
        np.testing.assert_allclose(-np.linalg.solve(M, rq), J[np.ix_(so.v_idx, so.q_idx)], atol=1e-10 * scale)
        np.testing.assert_allclose(-np.linalg.solve(M, rv), J[np.ix_(so.v_idx, so.v_idx)], atol=1e-10 * scale)
        np.testing.assert_allclose(-np.linalg.solve(M, rt.ravel()), ft.ravel()[so.v_idx], atol=1e-10 * scale)


@pytest.fixture(scope="module", params=[CHAIN, DRIVEN, SKEW])
def chain_fmus(request, tmp_path_factory):
    """The model built twice: the mass-matrix path (default) and the dense Jacobian."""
    out = tmp_path_factory.mktemp("second_order")
    deps = frontend.dependencies(frontend.find_sources(TEST_MODELS), request.param)
    ident = request.param.split(".")[-1]
    paths = {}
    for label, dense in (("mass matrix", False), ("dense", True)):
        paths[label] = out / f"{ident}_{int(dense)}.fmu"
        build_fmu(deps, request.param, paths[label], ident=ident, step=1e-3, dense_jacobian=dense)
    return request.param, paths


@pytest.mark.parametrize("integ", [1, 2, 3])
def test_rosenbrock_steps_agree_with_the_dense_jacobian(chain_fmus, integ):
    """2 s of the chain falling onto the ground under joint torques (contact, friction, damping), alone and
    driven by an actuator state: each Rosenbrock method gives the same motion and contact force on both
    paths, to rounding."""
    model, paths = chain_fmus
    outs = OUTS[model]
    runs = {}
    for label, path in paths.items():
        fmu = CSRun(path, label)
        fmu.start({"integrator": float(integ), "internalStepSize": 5e-4, **START[model]})
        _, runs[label] = fmu.simulate(2.0, 1e-3, outs, inputs=INPUTS[model])
        fmu.close()
    a, b = runs["mass matrix"], runs["dense"]
    if model != SKEW:
        assert np.abs(b[:, -2:]).max() > 1.0  # the tip did touch the ground
    err = np.abs(a - b) / (1.0 + np.abs(b).max(axis=0))
    assert err.max() < 1e-9, (
        f"largest scaled difference {err.max():.3g} in {outs[int(err.max(axis=0).argmax())]}"
    )


def _run_reading(path, model: str, read: bool, stale: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """States after each of 800 steps, and the output derivatives read before each step (when read; with
    stale, read at inputs that are then replaced by the step's)."""
    fmu = CSRun(path, "reads")
    outs = [fmu.vr[v.name] for v in fmu.md.modelVariables if v.causality == "output"]
    ins = INPUTS[model]
    in_vr = [fmu.vr[k] for k in ins(0.0)]
    states = [fmu.vr[n] for n in OUTS[model][:4]]
    fmu.start({"integrator": 2.0, "internalStepSize": 5e-4, **START[model]})
    rows, derivs = [], []
    for k in range(800):
        t = k * 1e-3
        if stale:
            fmu.set({name: 0.0 for name in ins(t)})
            fmu.slave.getRealOutputDerivatives(outs, [1] * len(outs))
        fmu.set(ins(t))  # then the input derivatives, as an interpolating master does
        rate = [(a - b) / 1e-6 for a, b in zip(ins(t + 1e-6).values(), ins(t).values(), strict=True)]
        fmu.slave.setRealInputDerivatives(in_vr, [1] * len(in_vr), rate)
        if read:
            derivs.append(fmu.slave.getRealOutputDerivatives(outs, [1] * len(outs)))
        fmu.slave.doStep(t, 1e-3)
        rows.append(fmu.slave.getReal(states))
    fmu.close()
    return np.array(rows), np.array(derivs)


def test_reading_output_derivatives_leaves_the_motion_bit_identical(chain_fmus):
    """The step's first f reuses what an output-derivative read evaluated: a master that reads them before
        every step gets the same states, bit for bit, as one that never reads them (also when it sets other inputs
    after a read); the derivatives (from der(x)
        of the mass matrix) are the dense build's."""
    model, paths = chain_fmus
    plain, _ = _run_reading(paths["mass matrix"], model, read=False)
    states, derivs = _run_reading(paths["mass matrix"], model, read=True)
    assert np.array_equal(plain, states)
    assert np.array_equal(plain, _run_reading(paths["mass matrix"], model, read=False, stale=True)[0])
    _, dense = _run_reading(paths["dense"], model, read=True)
    err = np.abs(derivs - dense) / (1.0 + np.abs(dense).max(axis=0))
    assert err.max() < 1e-8
