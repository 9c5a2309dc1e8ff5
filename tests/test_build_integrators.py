"""The wrapper's optional Rosenbrock integrators (parameter `integrator`: 0 RK4, 1 ROS2, 2 ROS3, 3 RODAS3):
RK4 stays the default; the Rosenbrock methods converge at their order, stay stable on a stiff damped mode
where RK4 blows up, honour input derivatives and FMU states; on the monolithic amputee ROS3 at 2e-4 s
reproduces RK4 at 2.5e-5 s (docs/build.md, "Stiff integrators")."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import CSRun, project_fmu
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from scipy.integrate import solve_ivp

PENDULUM = "BuildTests.Pendulum"
STIFF = "BuildTests.Features.StiffRelaxation"
ORDER = {1: 2, 2: 3, 3: 3}


def _pendulum_reference(stop: float) -> np.ndarray:
    """phi, w of the default pendulum (g 9.81, m 1, L 1, d 0.1, tau 0) from scipy at tight tolerance."""
    sol = solve_ivp(
        lambda t, y: [y[1], -9.81 * math.sin(y[0]) - 0.1 * y[1]],
        (0, stop),
        [0.5, 0.0],
        rtol=1e-12,
        atol=1e-12,
    )
    return sol.y[:, -1]


def _stiff_exact(t: float, w: float = 2.0) -> tuple[float, float]:
    """StiffRelaxation with u = 0: x = cos(w t), z' = x - z, z(0) = 0."""
    z = (math.cos(w * t) + w * math.sin(w * t) - math.exp(-t)) / (1 + w * w)
    return math.cos(w * t), z


def test_model_description_puts_integrator_after_internal_step_size(test_fmus):
    md = read_model_description(str(test_fmus(PENDULUM)))
    v = {x.name: x for x in md.modelVariables}
    integ = v["integrator"]
    assert integ.causality == "parameter" and integ.variability == "tunable" and float(integ.start) == 0.0
    assert integ.valueReference == v["internalStepSize"].valueReference + 1
    assert v["der(phi)"].valueReference == integ.valueReference + 1


def test_default_is_rk4_and_explicit_zero_is_identical(test_fmus):
    """integrator unset and integrator = 0 give bit-identical results, equal to a Python RK4 to 1e-12."""
    run = CSRun(test_fmus(PENDULUM))
    h = 1e-2
    _, y_default = run.simulate(1.0, 0.1, ["phi", "w"], params={"internalStepSize": h})
    _, y_zero = run.simulate(1.0, 0.1, ["phi", "w"], params={"internalStepSize": h, "integrator": 0.0})
    run.close()
    assert np.array_equal(y_default, y_zero)

    def f(y: np.ndarray) -> np.ndarray:
        return np.array([y[1], (-9.81 * math.sin(y[0]) - 0.1 * y[1])])

    y = np.array([0.5, 0.0])
    for _ in range(100):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(y_default[-1] - y).max() < 1e-12


@pytest.mark.parametrize("integ", [1, 2, 3])
def test_rosenbrock_converges_at_its_order_on_the_pendulum(test_fmus, integ):
    """Halving the step divides the error at t = 2 s by 2^order (observed order within 0.25)."""
    ref = _pendulum_reference(2.0)
    run = CSRun(test_fmus(PENDULUM))
    errs = []
    for h in (2e-2, 1e-2, 5e-3):
        _, y = run.simulate(
            2.0, 0.1, ["phi", "w"], params={"internalStepSize": h, "integrator": float(integ)}
        )
        errs.append(np.abs(y[-1] - ref).max())
    run.close()
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - ORDER[integ]) < 0.25), f"errors {errs}, observed orders {orders}"


def test_rk4_blows_up_on_a_stiff_mode_that_rosenbrock_integrates(test_fmus):
    """lambda = -1e5 at h = 1e-4 (|lambda h| = 10 > 2.78): RK4 fails with a non-finite state; ROS2, ROS3 and
    RODAS3 stay within 1e-6 (fast x) and 1e-8 (slow z) of the closed form after 2 s."""
    run = CSRun(test_fmus(STIFF))
    with pytest.raises(FMICallException):
        run.simulate(2.0, 1e-2, ["x", "z"], params={"internalStepSize": 1e-4})
    x_ex, z_ex = _stiff_exact(2.0)
    for integ in (1, 2, 3):
        _, y = run.simulate(
            2.0, 1e-2, ["x", "z"], params={"internalStepSize": 1e-4, "integrator": float(integ)}
        )
        assert abs(y[-1, 0] - x_ex) < 1e-6 and abs(y[-1, 1] - z_ex) < 1e-8, (integ, y[-1], x_ex, z_ex)
    run.close()


def test_rosenbrock_follows_interpolated_inputs(test_fmus):
    """u = a + b (t - t_k) given as input derivatives each 10 ms step: x matches the exact solution
    x = cos(w t) + p + q t (q = -b/lambda, p = (q - a)/lambda per step) up to the fast transients, 1e-8."""
    run = CSRun(test_fmus(STIFF))
    lam, a, b = -1e5, 3.0, 50.0
    q = -b / lam
    p = (q - a) / lam
    run.start({"internalStepSize": 1e-4, "integrator": 2.0, "x": 1.0 + p})
    vr_u = run.vr["u"]
    t, dt = 0.0, 1e-2
    for k in range(100):
        t = k * dt
        run.slave.setReal([vr_u], [a + b * t])
        run.slave.setRealInputDerivatives([vr_u], [1], [b])
        run.slave.doStep(t, dt)
    x = run.get(["x"])[0]
    t_end = 100 * dt
    run.close()
    assert abs(x - (math.cos(2.0 * t_end) + p + q * t_end)) < 1e-8


def test_integrator_value_is_checked_and_fmu_state_continues_bit_identically(test_fmus):
    """Only 0..3 are accepted; an FMU state taken mid-run under ROS3 (with the integrator choice in it)
    continues bit-identically; two instances with different integrators do not disturb each other."""
    fmu = test_fmus(PENDULUM)
    a, b = CSRun(fmu, "a"), CSRun(fmu, "b")
    a.start({"internalStepSize": 1e-3, "integrator": 2.0})
    b.start({"internalStepSize": 1e-3})
    with pytest.raises(FMICallException):
        a.set({"integrator": 1.5})
    assert a.get(["integrator"])[0] == 2.0
    for k in range(10):
        a.slave.doStep(k * 0.01, 0.01)
        b.slave.doStep(k * 0.01, 0.01)
    state = a.slave.getFMUstate()
    a.set({"integrator": 0.0})  # restored by the state below
    for k in range(10, 20):
        a.slave.doStep(k * 0.01, 0.01)
    first = a.get(["phi", "w"])
    a.slave.setFMUstate(state)
    assert a.get(["integrator"])[0] == 2.0
    for k in range(10, 20):
        a.slave.doStep(k * 0.01, 0.01)
        b.slave.doStep(k * 0.01, 0.01)
    again = a.get(["phi", "w"])
    b_final = b.get(["phi", "w"])
    a.slave.freeFMUstate(state)

    solo = CSRun(fmu, "solo")
    _, y_solo = solo.simulate(0.2, 0.01, ["phi", "w"], params={"internalStepSize": 1e-3, "integrator": 2.0})
    _, y_rk4 = solo.simulate(0.2, 0.01, ["phi", "w"], params={"internalStepSize": 1e-3})
    for r in (a, b, solo):
        r.close()
    assert not np.array_equal(first, again)  # the RK4 continuation differs ...
    assert np.array_equal(again, y_solo[-1])  # ... the restored one is ROS3, as if never interrupted
    assert np.array_equal(b_final, y_rk4[-1])  # the RK4 instance beside it was not disturbed


def _segment_rms_deg(q: np.ndarray, ref: np.ndarray) -> float:
    """Largest RMS over the 7 segment angles (q[3..9]) of the difference, degrees."""
    n = min(len(q), len(ref))
    return float(np.degrees(np.sqrt(np.mean((q[:n, 2:9] - ref[:n, 2:9]) ** 2, axis=0))).max())


@pytest.mark.slow
def test_ros3_on_the_monolithic_amputee_matches_rk4_at_25us_and_is_faster():
    """8 s of the amputee gait: ROS3 at 2e-4 s is within 0.5 deg segment RMS and 2 % impulse error of
    RK4 at 2.5e-5 s (the converged default) and takes less wall time."""
    import importlib

    from pyorchestrate.gait import shipped_parameters

    project_fmu("MonolithicAmputee")
    ev = importlib.import_module("pyorchestrate.gait.evaluate")
    params = shipped_parameters("right")
    stop = 8.0

    def run(integ: float, h: float) -> tuple[object, float]:
        t0 = time.perf_counter()
        tr = ev.simulate(params | {"integrator": integ}, stop, "right", h)
        return tr, time.perf_counter() - t0

    ref, wall_ref = run(0.0, 2.5e-5)
    ros, wall_ros = run(2.0, 2e-4)
    m = ev.metrics(ros, stop, "right")
    assert ref.completed and ros.completed
    assert _segment_rms_deg(ros.q(), ref.q()) < 0.5
    assert abs(m["impulse_error_bw"]) < 0.02
    assert wall_ros < wall_ref, (wall_ros, wall_ref)
