"""The converter's FMUs: physics against independent scipy solutions, FMI behaviour (validate, state,
instances, reset, GUID, non-finite detection, uneven last substep)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CSRun
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

G = 9.81


def pendulum_rhs(t, s, m=1.0, L=1.0, d=0.1, tau=lambda t: 0.0):
    phi, w = s
    return [w, (-m * G * L * np.sin(phi) - d * w + tau(t)) / (m * L**2)]


def chain_rhs(
    t, s, tau, m=(1.0, 0.8, 0.5), l=(0.5, 0.4, 0.3), h0=1.0, d=0.05, kc=1e4, cc=50.0, mu=0.5, vs=0.05
):
    """Independent formulation: point-mass Jacobians (vector Newton-Euler), not the Modelica closed form."""
    n = 3
    phi, w = s[:n], s[n:]
    m, l = np.asarray(m), np.asarray(l)
    # Jacobian of mass k w.r.t. angle i (i <= k): l_i (cos phi_i, sin phi_i)
    Jx = np.array([[l[i] * np.cos(phi[i]) if i <= k else 0.0 for i in range(n)] for k in range(n)])
    Jy = np.array([[l[i] * np.sin(phi[i]) if i <= k else 0.0 for i in range(n)] for k in range(n)])
    # velocity-product accelerations dJ/dt w: l_i (-sin phi_i, cos phi_i) w_i^2
    ax = np.array([sum(-l[i] * np.sin(phi[i]) * w[i] ** 2 for i in range(k + 1)) for k in range(n)])
    ay = np.array([sum(l[i] * np.cos(phi[i]) * w[i] ** 2 for i in range(k + 1)) for k in range(n)])
    M = Jx.T @ (m[:, None] * Jx) + Jy.T @ (m[:, None] * Jy)
    tipy = h0 - np.sum(l * np.cos(phi))
    vtx, vty = Jx[-1] @ w, Jy[-1] @ w
    fy = max(0.0, -kc * tipy - cc * vty) if tipy < 0 else 0.0
    fx = -mu * fy * np.tanh(vtx / vs)
    rel = np.concatenate([[w[0]], np.diff(w)])
    tj = np.asarray(tau(t)) - d * rel
    Q = tj - np.concatenate([tj[1:], [0.0]])
    f = Q + Jx.T @ (-m * ax) + Jy.T @ (-m * (ay + G)) + Jx[-1] * fx + Jy[-1] * fy
    return np.concatenate([w, np.linalg.solve(M, f)])


def test_pendulum_matches_scipy(test_fmus):
    """A torque-driven pendulum: RK4 at 1e-4 s vs scipy at rtol 1e-10, within 1e-7 rad over 2 s."""
    run = CSRun(test_fmus("BuildTests.Pendulum"))
    tau = lambda t: 0.5 * np.sin(3 * t)  # noqa: E731
    t, y = run.simulate(2.0, 1e-2, ["phi", "xtip"], inputs=lambda t: {"tau": tau(t + 0.005)})
    # the FMU holds the input over each 10 ms step (zero-order hold): give scipy the same held input
    held = lambda tt: tau(np.floor(tt / 1e-2 + 1e-9) * 1e-2 + 0.005)  # noqa: E731
    ref = solve_ivp(
        lambda tt, s: pendulum_rhs(tt, s, tau=held),
        (0, 2),
        [0.5, 0.0],
        t_eval=t,
        rtol=1e-11,
        atol=1e-12,
        max_step=1e-3,
    )
    assert np.max(np.abs(y[:, 0] - ref.y[0])) < 1e-7
    assert np.max(np.abs(y[:, 1] - np.sin(ref.y[0]))) < 1e-7
    run.close()


@pytest.mark.slow
def test_chain_with_contact_matches_scipy(test_fmus):
    """A 3-link chain with a mass matrix that swings into penalty ground contact and friction: every
    angle within 2e-3 rad of a scipy solution over 2 s (the contact force has kinks, so RK4 is not 4th order)."""
    fmu = test_fmus("BuildTests.Chain")
    run = CSRun(fmu)
    tau = lambda t: [0.0, 0.0, 0.0]  # noqa: E731
    names = ["phi[1]", "phi[2]", "phi[3]", "tip[2]", "Fc[2]"]
    t, y = run.simulate(2.0, 1e-3, names)
    assert y[:, 4].max() > 10.0, "the test must exercise the contact"
    ref = solve_ivp(
        lambda tt, s: chain_rhs(tt, s, tau),
        (0, 2),
        [0.8, 0.6, 0.4, 0, 0, 0],
        t_eval=t,
        rtol=1e-10,
        atol=1e-10,
        max_step=1e-4,
        method="DOP853",
    )
    err = np.max(np.abs(y[:, :3] - ref.y[:3].T))
    assert err < 2e-3, f"max angle error {err:.3g} rad"
    run.close()


def test_every_test_fmu_validates(test_fmus):
    for model in [
        "BuildTests.Pendulum",
        "BuildTests.Chain",
        "BuildTests.Features.Oscillator",
        "BuildTests.Gain",
    ]:
        problems = validate_fmu(str(test_fmus(model)))
        assert problems == [], f"{model}: {problems}"


def test_model_description_carries_units_descriptions_and_dependencies(test_fmus):
    md = read_model_description(str(test_fmus("BuildTests.Pendulum")))
    v = {x.name: x for x in md.modelVariables}
    assert v["tau"].causality == "input" and v["tau"].start == "0.0" and v["tau"].unit == "N.m"
    assert v["tau"].description == "torque about the pivot"
    assert v["m"].causality == "parameter" and v["m"].unit == "kg" and v["m"].description == "bob mass"
    assert v["phi"].causality == "output" and v["phi"].initial == "exact"  # a state declared output
    assert v["internalStepSize"].causality == "parameter"
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps["xtip"] == ["phi"]  # no direct feedthrough from tau


def _slave(fmu, name):
    md = read_model_description(str(fmu))
    d = extract(str(fmu))
    s = FMU2Slave(
        guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
    )
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr, md


def _init(s):
    s.instantiate()
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    s.exitInitializationMode()


def test_state_save_restore_serialize_and_two_instances(test_fmus):
    fmu = test_fmus("BuildTests.Chain")
    a, vr, _ = _slave(fmu, "a")
    b, _, _ = _slave(fmu, "b")
    _init(a)
    _init(b)
    out = [vr["phi[1]"], vr["phi[2]"], vr["phi[3]"], vr["Fc[2]"]]
    t = 0.0
    for _ in range(300):
        a.doStep(t, 1e-3)
        t += 1e-3
    saved = a.getFMUstate()
    blob = a.serializeFMUstate(saved)
    for k in range(500):
        a.doStep(t + k * 1e-3, 1e-3)
    later = a.getReal(out)
    a.setFMUstate(saved)
    for k in range(500):
        a.doStep(t + k * 1e-3, 1e-3)
    assert a.getReal(out) == later  # bit-identical continuation
    restored = a.deSerializeFMUstate(blob)
    a.setFMUstate(restored)
    for k in range(500):
        a.doStep(t + k * 1e-3, 1e-3)
    assert a.getReal(out) == later
    # b was instantiated beside a and never stepped: untouched by a
    assert b.getReal([vr["phi[1]"]]) == [0.8]
    for k in range(800):
        b.doStep(k * 1e-3, 1e-3)
    assert b.getReal(out) == later
    a.freeFMUstate(saved)
    a.freeFMUstate(restored)
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_reset_equals_fresh_instance_and_parameters_apply(test_fmus):
    fmu = test_fmus("BuildTests.Chain")
    run = CSRun(fmu)
    _, y1 = run.simulate(0.5, 1e-3, ["phi[3]"], params={"l[1]": 0.6})
    _, y2 = run.simulate(0.5, 1e-3, ["phi[3]"], params={"l[1]": 0.6})  # after reset()
    _, y3 = run.simulate(0.5, 1e-3, ["phi[3]"])
    fresh = CSRun(fmu, "fresh")
    _, y4 = fresh.simulate(0.5, 1e-3, ["phi[3]"], params={"l[1]": 0.6})
    assert np.array_equal(y1, y2) and np.array_equal(y1, y4)
    assert not np.allclose(y1, y3)  # the parameter really changed the motion
    run.close()
    fresh.close()


def test_wrong_guid_is_refused(test_fmus):
    fmu = test_fmus("BuildTests.Pendulum")
    md = read_model_description(str(fmu))
    s = FMU2Slave(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=extract(str(fmu)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="bad",
    )
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate()


def test_macro_step_not_a_multiple_of_internal_step(test_fmus):
    """internalStepSize 0.3 ms with 1 ms macro steps: 3 full substeps + one of 0.1 ms; the result agrees
    with 0.25 ms substeps (an exact divisor) to RK4 accuracy and the FMU time is exact."""
    fmu = test_fmus("BuildTests.Pendulum")
    run = CSRun(fmu)
    _, y_odd = run.simulate(1.0, 1e-3, ["phi"], params={"internalStepSize": 3e-4})
    _, y_div = run.simulate(1.0, 1e-3, ["phi"], params={"internalStepSize": 2.5e-4})
    assert np.max(np.abs(y_odd - y_div)) < 1e-10
    run.close()


def _capturing_slave(fmu, name):
    """A slave whose FMI log messages are collected in a list (to check what the FMU says)."""
    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    s, vr, md = _slave(fmu, name)
    messages: list[str] = []

    def logger(env, inst, status, category, message):
        messages.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    s.instantiate(callbacks=cb, loggingOn=True)
    return s, vr, messages


def test_non_finite_state_is_an_error_naming_the_variable(test_fmus):
    """A divergent model fails in doStep with a log message naming the state and the time."""
    s, vr, messages = _capturing_slave(test_fmus("BuildTests.Features.Decay"), "nan")
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    s.setReal([vr["tauc[2]"]], [-1e-4])  # x[2] grows like exp(1e4 t): overflows after ~70 ms
    s.exitInitializationMode()
    t = 0.0
    with pytest.raises(Exception, match="fmi2DoStep"):
        for _ in range(1000):
            s.doStep(t, 1e-3)
            t += 1e-3
    assert any("x[2] became non-finite at t=" in m for m in messages), messages
    assert 0.05 < t < 0.2


def test_non_finite_input_is_refused(test_fmus):
    s, vr, messages = _capturing_slave(test_fmus("BuildTests.Pendulum"), "nan_in")
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(Exception, match="fmi2SetReal"):
        s.setReal([vr["tau"]], [float("nan")])
    assert any("non-finite value for tau" in m for m in messages), messages


def test_input_interpolation_follows_a_ramp(test_fmus):
    """With fmi2SetRealInputDerivatives the FMU integrates u + du (t - tc) inside the step: a torque ramp
    at 20 ms macro steps matches the continuous ramp to 1e-9 rad; held inputs are off by far more."""
    fmu = test_fmus("BuildTests.Pendulum")
    run = CSRun(fmu)
    a, h, stop = 2.0, 0.02, 1.0
    ref = solve_ivp(
        lambda tt, s: pendulum_rhs(tt, s, tau=lambda t: a * t),
        (0, stop),
        [0.5, 0.0],
        rtol=1e-12,
        atol=1e-12,
        max_step=1e-3,
    )
    errs = {}
    for interpolate in (True, False):
        run.start()
        vr_tau = [run.vr["tau"]]
        for i in range(int(round(stop / h))):
            run.slave.setReal(vr_tau, [a * i * h])
            if interpolate:
                run.slave.setRealInputDerivatives(vr_tau, [1], [a])
            run.slave.doStep(i * h, h)
        errs[interpolate] = abs(run.get(["phi"])[0] - ref.y[0, -1])
    assert errs[True] < 1e-9
    assert errs[False] > 1e-4
    run.close()


def test_output_derivatives_match_finite_differences(test_fmus):
    """maxOutputDerivativeOrder=1: d/dt of an algebraic output (tip[1]) and of a state output."""
    run = CSRun(test_fmus("BuildTests.Chain"))
    run.start()
    t = 0.0
    for _ in range(100):
        run.slave.doStep(t, 1e-3)
        t += 1e-3
    vr = [run.vr["tip[1]"], run.vr["tip[2]"]]
    d = np.array(run.slave.getRealOutputDerivatives(vr, [1, 1]))
    y0 = run.get(["tip[1]", "tip[2]"])
    eps = 1e-6
    saved = run.slave.getFMUstate()
    run.slave.doStep(t, eps)
    y1 = run.get(["tip[1]", "tip[2]"])
    run.slave.setFMUstate(saved)
    run.slave.freeFMUstate(saved)
    assert np.allclose(d, (y1 - y0) / eps, rtol=1e-4, atol=1e-8)
    run.close()
    pend = CSRun(test_fmus("BuildTests.Pendulum"))
    pend.start()
    pend.slave.doStep(0.0, 0.1)
    dphi = pend.slave.getRealOutputDerivatives([pend.vr["phi"]], [1])[0]
    assert dphi == pytest.approx(pend.get(["w"])[0], rel=1e-12)
    pend.close()


def test_output_derivatives_of_a_contact_force_are_finite_off_the_ground(test_fmus):
    """d/dt of F = k pen^1.5 (1 - d vy) with pen = max(0, -y): 0 in flight (not 0 * inf = NaN from d sqrt(pen)),
    equal to a finite difference in contact."""
    run = CSRun(test_fmus("BuildTests.HuntCrossley"))
    run.start()
    t, seen = 0.0, {"flight": 0, "contact": 0}
    for _ in range(200):
        run.slave.doStep(t, 1e-3)
        t += 1e-3
        d = run.slave.getRealOutputDerivatives([run.vr["F"]], [1])[0]
        assert np.isfinite(d), f"non-finite dF/dt at t={t:.3f}"
        f0 = run.get(["F"])[0]
        if f0 == 0.0:
            assert d == 0.0
            seen["flight"] += 1
        elif f0 > 1.0:
            saved = run.slave.getFMUstate()
            run.slave.doStep(t, 1e-7)
            fd = (run.get(["F"])[0] - f0) / 1e-7
            run.slave.setFMUstate(saved)
            run.slave.freeFMUstate(saved)
            assert d == pytest.approx(fd, rel=1e-3, abs=1e-3)
            seen["contact"] += 1
    assert seen["flight"] > 10 and seen["contact"] > 10, seen
    run.close()


def test_model_exchange_interface(test_fmus):
    """The same binary as Model Exchange, integrated by FMPy's own CVode, agrees with the CS result."""
    from fmpy import simulate_fmu

    fmu = test_fmus("BuildTests.Pendulum")
    me = simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        stop_time=1.0,
        output_interval=0.01,
        relative_tolerance=1e-10,
        output=["phi"],
    )
    run = CSRun(fmu)
    t, y = run.simulate(1.0, 0.01, ["phi"])
    assert np.max(np.abs(np.interp(t, me["time"], me["phi"]) - y[:, 0])) < 1e-6
    run.close()


def test_same_sources_give_the_same_fmu_file_and_an_edit_changes_the_guid(tmp_path):
    """Reproducible builds: the GUID is derived from the sources and settings, the zip has sorted members
    with fixed timestamps and the binary does not carry the temporary build folder's name, so two builds
    are byte-identical (same sha256, hence the same evaluation-cache key)."""
    import hashlib
    import shutil
    import time

    from conftest import TEST_MODELS

    from pyorchestrate.build import build_fmu
    from pyorchestrate.build.frontend import dependencies, find_sources

    def build(src_dir, name):
        path = tmp_path / name
        build_fmu(dependencies(find_sources(src_dir), "BuildTests.Pendulum"), "BuildTests.Pendulum", path)
        return hashlib.sha256(path.read_bytes()).hexdigest(), read_model_description(str(path)).guid

    first = build(TEST_MODELS, "a.fmu")
    time.sleep(1.1)  # a build time in the file would show now
    second = build(TEST_MODELS, "b.fmu")
    assert first == second
    edited = tmp_path / "models"
    shutil.copytree(TEST_MODELS, edited)
    mo = edited / "BuildTests" / "Pendulum.mo"
    mo.write_text(mo.read_text().replace('"viscous damping"', '"viscous damping (edited)"', 1))
    third = build(edited, "c.fmu")
    assert third[1] != first[1] and third[0] != first[0]
