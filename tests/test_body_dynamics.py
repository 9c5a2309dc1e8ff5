"""Body FMU equations of motion against an independent sympy Lagrange derivation, and passive-flight invariants.

The reference builds the kinetic and potential energy from the geometry described in docs/interfaces.md
(no mass matrix assembly, no Jacobian code shared with the Modelica model), derives Lagrange's equations
symbolically, and adds the generalised forces of the joint channels, pelvis residuals and contact points by
virtual work. The Body's accelerations are read exactly through its Model Exchange interface.
"""

from __future__ import annotations

from ctypes import POINTER, c_double

import numpy as np
import pytest
import sympy as sp
from make_reference_csvs import Fmu, expand, fmu_path, run_cs

SIDE_PARAMS = (
    "mThigh",
    "lThigh",
    "cThigh",
    "IThigh",
    "mShank",
    "lShank",
    "cShank",
    "IShank",
    "mFoot",
    "IFoot",
)
FOOT_GEOM = ("footComX", "footComY", "heelX", "heelY", "toeX", "toeY")
SCALAR_PARAMS = ("mHAT", "IHAT", "cHAT", "g", "kContact", "dContact", "muFriction", "vFriction")


@pytest.fixture(scope="session")
def body() -> Fmu:
    """The built Body FMU (skips with the reason when fmus/Body.fmu has not been built)."""
    if not fmu_path("Body").exists():
        pytest.skip("fmus/Body.fmu is missing: run `make fmus`")
    f = Fmu("Body")
    yield f
    f.cleanup()


def _rot(a: sp.Expr, px: sp.Expr, py: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.cos(a) * px - sp.sin(a) * py, sp.sin(a) * px + sp.cos(a) * py])


class LagrangeBody:
    """Symbolic 9-DOF body: energies from the interface geometry, Lagrange's equations, lambdified."""

    def __init__(self) -> None:
        q = sp.symbols("q1:10")
        qd = sp.symbols("qd1:10")
        P = {n: sp.Symbol(n) for n in SCALAR_PARAMS[:4]}
        for n in SIDE_PARAMS + FOOT_GEOM:
            P[n] = sp.symbols(f"{n}_R {n}_L")
        self.psyms = P
        x, y, ph = q[0], q[1], q[2]
        hip = sp.Matrix([x, y])
        bodies = [(hip + P["cHAT"] * sp.Matrix([-sp.sin(ph), sp.cos(ph)]), P["mHAT"], P["IHAT"], ph)]
        points = []
        for s, (t, sh, f) in enumerate(((q[3], q[4], q[5]), (q[6], q[7], q[8]))):
            axis_t = sp.Matrix([sp.sin(t), -sp.cos(t)])
            axis_s = sp.Matrix([sp.sin(sh), -sp.cos(sh)])
            knee = hip + P["lThigh"][s] * axis_t
            ankle = knee + P["lShank"][s] * axis_s
            bodies.append((hip + P["cThigh"][s] * axis_t, P["mThigh"][s], P["IThigh"][s], t))
            bodies.append((knee + P["cShank"][s] * axis_s, P["mShank"][s], P["IShank"][s], sh))
            bodies.append(
                (ankle + _rot(f, P["footComX"][s], P["footComY"][s]), P["mFoot"][s], P["IFoot"][s], f)
            )
            points.append(ankle + _rot(f, P["heelX"][s], P["heelY"][s]))
            points.append(ankle + _rot(f, P["toeX"][s], P["toeY"][s]))
        qv, qdv = sp.Matrix(q), sp.Matrix(qd)
        T = sp.Integer(0)
        V = sp.Integer(0)
        for c, m, inertia, ang in bodies:
            v = c.jacobian(qv) * qdv
            w = qd[q.index(ang)]
            T += m * (v[0] ** 2 + v[1] ** 2) / 2 + inertia * w**2 / 2
            V += m * P["g"] * c[1]
        dTdqd = sp.Matrix([sp.diff(T, v) for v in qd])
        Mm = dTdqd.jacobian(qdv)
        # M qdd = Q - C, C = d/dt(dT/dqd) without the qdd term - dT/dq + dV/dq
        C = (
            dTdqd.jacobian(qv) * qdv
            - sp.Matrix([sp.diff(T, v) for v in q])
            + sp.Matrix([sp.diff(V, v) for v in q])
        )
        pos = sp.Matrix([[p[0], p[1]] for p in points])
        Jc = [p.jacobian(qv) for p in points]
        vel = sp.Matrix([[(J * qdv)[0], (J * qdv)[1]] for J in Jc])
        Jcs = sp.Matrix.vstack(*Jc)  # 8 x 9, rows (x, y) per point
        com = sum((c * m for c, m, _, _ in bodies), sp.zeros(2, 1))
        self.total_mass = sum(m for _, m, _, _ in bodies)
        args = [q, qd, self._flat_syms()]
        self.f_M = sp.lambdify(args, Mm, "numpy", cse=True)
        self.f_C = sp.lambdify(args, C, "numpy", cse=True)
        self.f_kin = sp.lambdify(args, [pos, vel, Jcs], "numpy", cse=True)
        self.f_E = sp.lambdify(args, [T + V, com], "numpy", cse=True)

    def _flat_syms(self) -> list[sp.Symbol]:
        out = [self.psyms[n] for n in SCALAR_PARAMS[:4]]
        for n in SIDE_PARAMS + FOOT_GEOM:
            out += list(self.psyms[n])
        return out

    @staticmethod
    def flat_values(p: dict[str, float]) -> list[float]:
        """Parameter values in the order of _flat_syms from FMI names."""
        out = [p[n] for n in SCALAR_PARAMS[:4]]
        for n in SIDE_PARAMS + FOOT_GEOM:
            out += [p[f"{n}[1]"], p[f"{n}[2]"]]
        return out

    def accelerations(self, q, qd, p: dict[str, float], u: dict[str, np.ndarray]) -> np.ndarray:
        """Generalised accelerations for parameters p (FMI names) and channel inputs u."""
        pv = self.flat_values(p)
        M = np.array(self.f_M(q, qd, pv), dtype=float)
        C = np.array(self.f_C(q, qd, pv), dtype=float).ravel()
        pos, vel, J = (np.array(a, dtype=float) for a in self.f_kin(q, qd, pv))
        # joint channels: theta_j = child - parent, torque on child +, parent -
        parent = [2, 3, 4, 2, 6, 7]
        child = [3, 4, 5, 6, 7, 8]
        theta = np.array([q[c] - q[pa] for c, pa in zip(child, parent, strict=True)])
        omega = np.array([qd[c] - qd[pa] for c, pa in zip(child, parent, strict=True)])
        theta0 = np.array([u["q0"][c] - u["q0"][pa] for c, pa in zip(child, parent, strict=True)])
        omega0 = np.array([u["qd0"][c] - u["qd0"][pa] for c, pa in zip(child, parent, strict=True)])
        tau = u["tau0"] - u["k"] * (theta - theta0) - u["b"] * (omega - omega0)
        Q = np.zeros(9)
        for j in range(6):
            Q[child[j]] += tau[j]
            Q[parent[j]] -= tau[j]
        res = u["res0"] - u["kres"] * (q[:3] - u["q0"][:3]) - u["bres"] * (qd[:3] - u["qd0"][:3])
        Q[:3] += res
        # contact: Hunt-Crossley normal force, tanh-regularised Coulomb friction, ground at y = 0
        for i in range(4):
            pen = max(-pos[i, 1], 0.0)
            fn = max(p["kContact"] * pen**1.5 * (1.0 - p["dContact"] * vel[i, 1]), 0.0)
            ft = -p["muFriction"] * fn * np.tanh(vel[i, 0] / p["vFriction"])
            Q += J[2 * i] * ft + J[2 * i + 1] * fn
        return np.linalg.solve(M, Q - C)


@pytest.fixture(scope="module")
def lagrange() -> LagrangeBody:
    """The symbolic reference (derived once per module, a few seconds)."""
    return LagrangeBody()


def _body_params(body: Fmu) -> dict[str, float]:
    names = list(SCALAR_PARAMS)
    for n in SIDE_PARAMS + FOOT_GEOM:
        names += expand(n, 2)
    return {n: body.start(n) for n in names}


INPUT_SIZES = {"tau0": 6, "k": 6, "b": 6, "res0": 3, "kres": 3, "bres": 3, "q0": 9, "qd0": 9}


def test_accelerations_match_sympy_lagrange(body: Fmu, lagrange: LagrangeBody) -> None:
    """At random states (many in ground contact), inputs and asymmetric parameters, der(qd) agrees to 1e-8."""
    rng = np.random.default_rng(7)
    worst = 0.0
    n_contact = 0
    for pset in range(3):
        p = _body_params(body)
        if pset > 0:  # asymmetric, perturbed segment parameters (a prosthetic side)
            for n in p:
                if n not in ("g", "muFriction", "vFriction"):
                    p[n] *= rng.uniform(0.7, 1.3)
        me = body.model(f"me{pset}")
        try:
            me.setupExperiment(startTime=0.0)
            me.setReal(body.refs(p), list(p.values()))
            me.enterInitializationMode()
            me.exitInitializationMode()
            me.enterContinuousTimeMode()
            for _ in range(40):
                q = np.concatenate([[rng.normal(), rng.uniform(0.75, 1.0)], rng.normal(scale=0.6, size=7)])
                qd = rng.normal(scale=2.0, size=9)
                u = {n: rng.normal(scale=50.0, size=sz) for n, sz in INPUT_SIZES.items()}
                u["q0"] = q + rng.normal(scale=0.05, size=9)
                u["qd0"] = qd + rng.normal(scale=0.5, size=9)
                names = [s for n, sz in INPUT_SIZES.items() for s in expand(n, sz)]
                me.setReal(body.refs(names), list(np.concatenate([u[n] for n in INPUT_SIZES])))
                me.setTime(0.0)
                x = np.ascontiguousarray(np.concatenate([q, qd]))
                der = np.zeros(18)
                me.setContinuousStates(x.ctypes.data_as(POINTER(c_double)), 18)
                me.getDerivatives(der.ctypes.data_as(POINTER(c_double)), 18)
                qdd = lagrange.accelerations(q, qd, p, u)
                assert np.allclose(der[:9], qd, rtol=0, atol=0)
                n_contact += int(any(v > 0 for v in me.getReal(body.refs(["contactR", "contactL"]))))
                worst = max(worst, np.max(np.abs(der[9:] - qdd)) / np.max(np.abs(qdd)))
        finally:
            me.terminate()
            me.freeInstance()
    assert n_contact >= 20, f"only {n_contact} of 120 random states touched the ground"
    assert worst < 1e-8, f"relative acceleration error {worst:.2e}"


def test_passive_flight_conserves_energy_and_momentum(body: Fmu) -> None:
    """Spinning in flight with no channels: energy drift < 1e-6 relative over 1 s; momentum follows gravity."""
    rng = np.random.default_rng(3)
    start = {f"q[{i + 1}]": v for i, v in enumerate([0.0, 3.0, *rng.normal(scale=0.5, size=7)])}
    start.update({f"qd[{i + 1}]": v for i, v in enumerate([1.0, 4.905, *rng.normal(scale=4.0, size=7)])})
    outs = ["energy", "momentum[1]", "momentum[2]", "contactR", "contactL"]
    t, rec = run_cs(body, 1.0, 1e-3, start, None, outs)
    e = rec["energy"]
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    assert np.all(rec["contactR"] == 0) and np.all(rec["contactL"] == 0)
    assert drift < 1e-6, f"energy drift {drift:.2e} of {e[0]:.1f} J"
    mass = body.start("mHAT") + sum(
        body.start(f"{n}[{s}]") for n in ("mThigh", "mShank", "mFoot") for s in (1, 2)
    )
    assert np.max(np.abs(rec["momentum[1]"] - rec["momentum[1]"][0])) < 1e-9 * mass
    expected_py = rec["momentum[2]"][0] - mass * body.start("g") * t
    assert np.max(np.abs(rec["momentum[2]"] - expected_py)) < 1e-9 * mass


def test_anatomical_angles_follow_the_convention(body: Fmu) -> None:
    """jointAngle = (hip, -knee, ankle) of the model-convention theta = child - parent, per side."""
    q = [0.0, 2.0, -0.2, 0.5, 0.1, 0.3, -0.4, -1.0, -0.9]
    start = {f"q[{i + 1}]": v for i, v in enumerate(q)}
    _, rec = run_cs(body, 0.0, 1e-3, start, None, expand("theta", 6) + expand("jointAngle", 6))
    theta = [q[3] - q[2], q[4] - q[3], q[5] - q[4], q[6] - q[2], q[7] - q[6], q[8] - q[7]]
    sign = [1, -1, 1, 1, -1, 1]
    for j in range(6):
        assert rec[f"theta[{j + 1}]"][0] == pytest.approx(theta[j], abs=1e-12)
        assert rec[f"jointAngle[{j + 1}]"][0] == pytest.approx(sign[j] * theta[j], abs=1e-12)
