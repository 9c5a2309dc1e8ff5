"""The OCP's implicit Body dynamics and passive-ankle law are the Modelica models' own equations.

- qdd from M(q) qdd = Q - h (pyorchestrate.ocp.model) equals the Body's explicit xdot at random states
  (some contact points in the ground) to 1e-9 relative;
- the guarded sqrt gives finite derivatives for contact points off the ground (the raw pen*sqrt(pen) has NaN);
- the SACH spring + lock law built from their .mo files equals the formulas, and the FMUs' output when built;
- unknown parameter names are UserErrors.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from make_reference_csvs import Fmu, fmu_path

from pyorchestrate.data.anthropometry import subject_parameters
from pyorchestrate.errors import UserError
from pyorchestrate.gait.system import DEFAULT_PROSTHESIS as PROSTHESIS
from pyorchestrate.ocp.model import DEFAULT_CONTACT, body_mass, check_implicit, load_body, passive_ankle_law

BODY = dict(subject_parameters(70.0, 1.75, "male").parameters, **DEFAULT_CONTACT)


def test_implicit_dynamics_match_model_xdot():
    assert check_implicit(BODY, n=50) <= 1e-9


def test_derivatives_finite_off_the_ground():
    m = load_body()
    f = m.node_function(BODY)
    z = ca.vertcat(m.q, m.qd, m.qdd, m.tau, m.res)
    jac = ca.Function("j", [z], [ca.jacobian(f(m.q, m.qd, m.qdd, m.tau, m.res)[0], z)])
    z0 = np.zeros(z.numel())
    z0[1] = 1.5  # hip 1.5 m high: every contact point off the ground (pen = 0)
    assert np.all(np.isfinite(np.array(jac(z0))))


def test_body_mass_and_unknown_parameter():
    assert body_mass(BODY) == pytest.approx(70.0, rel=1e-9)
    with pytest.raises(UserError, match="unknown name"):
        load_body().node_function({"mHat": 40.0})


def _formula(theta: np.ndarray, omega: np.ndarray, p: dict[str, float]) -> np.ndarray:
    u = theta - p["sach.theta0"]
    hyst = p.get("sach.hyst", 0.0)  # the SACHSpring.mo defaults where the prosthesis does not set them
    uw = p.get("sach.uwRef", 0.05)
    el = -(p["sach.acoef"] * u**2 + p["sach.bcoef"] * u + p["sach.ccoef"]) * u
    sach = el * (1 + hyst * np.tanh(u * omega / uw)) - p["sach.d"] * omega
    over = np.maximum(theta - p["lock.thetaDorsi"], 0.0)
    under = np.maximum(p["lock.thetaPlantar"] - theta, 0.0)
    return sach - p["lock.E"] * over**2 + p["lock.E"] * under**2


THETA = np.linspace(-0.7, 0.7, 57) + 1.234e-3
OMEGA = np.linspace(-5, 5, 57)


def test_ankle_law_equals_modelica_formula():
    law = passive_ankle_law(PROSTHESIS)
    got = np.array(law(THETA, OMEGA)).ravel()
    np.testing.assert_allclose(got, _formula(THETA, OMEGA, PROSTHESIS), rtol=1e-12, atol=1e-9)
    with pytest.raises(UserError, match="unknown name"):
        passive_ankle_law({"sach.k": 1.0})


def test_ankle_law_equals_fmus():
    for name in ("SACHSpring", "LockUnit"):
        if not fmu_path(name).exists():
            pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    law = passive_ankle_law(PROSTHESIS)
    total = np.zeros_like(THETA)
    for name, unit in (("SACHSpring", "sach"), ("LockUnit", "lock")):
        f = Fmu(name)
        s = f.slave()
        s.setupExperiment(startTime=0.0)
        p = {k.split(".", 1)[1]: v for k, v in PROSTHESIS.items() if k.startswith(unit + ".")}
        s.setReal(f.refs(p), list(p.values()))
        s.enterInitializationMode()
        s.exitInitializationMode()
        for i, (th, om) in enumerate(zip(THETA, OMEGA, strict=True)):
            s.setReal(f.refs(["theta", "omega"]), [th, om])
            total[i] += s.getReal(f.refs(["tau0"]))[0]
        s.terminate()
        s.freeInstance()
    np.testing.assert_allclose(np.array(law(THETA, OMEGA)).ravel(), total, rtol=1e-10, atol=1e-9)
