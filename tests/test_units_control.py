"""JointController and ResidualUnit FMUs against their laws, and monolithic FMUs against the unit FMUs.

The monolithic models instantiate the unit models (no copy of their equations); here the built unit FMUs,
fed the monolithic run's states at its own communication times, must give the torques and residuals the
monolithic Body applied (with the continuous latch of a monolithic model, tau = tau0).
"""

from __future__ import annotations

import numpy as np
import pytest
from make_reference_csvs import Fmu, expand, fmu_path, run_cs

NH = np.arange(1, 7)


def _load(name: str) -> Fmu:
    if not fmu_path(name).exists():
        pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    return Fmu(name)


def _started(f: Fmu, params: dict[str, float] | None = None):
    s = f.slave()
    s.setupExperiment(startTime=0.0)
    if params:
        s.setReal(f.refs(params), list(params.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


def _matrix(f: Fmu, name: str, p: dict[str, float], rows: int, cols: int) -> np.ndarray:
    return np.array(
        [
            [p.get(f"{name}[{i},{j}]", f.start(f"{name}[{i},{j}]")) for j in range(1, cols + 1)]
            for i in range(1, rows + 1)
        ]
    )


def _vector(f: Fmu, name: str, p: dict[str, float], n: int) -> np.ndarray:
    return np.array([p.get(f"{name}[{i}]", f.start(f"{name}[{i}]")) for i in range(1, n + 1)])


def test_joint_controller_law() -> None:
    """Eq. 3 with order-6 Fourier references, feed-forward and per-joint enable, at random times and inputs."""
    f = _load("JointController")
    rng = np.random.default_rng(11)
    p = {f"ffa[{i},{j}]": rng.normal(scale=5.0) for i in range(1, 7) for j in range(1, 7)}
    p.update({f"ff0[{i}]": rng.normal(scale=5.0) for i in range(1, 7)})
    p.update({"enable[3]": 0.0, "phase": 0.7, "omegaGait": 9.1})
    s = _started(f, p)
    K, C, en = (_vector(f, n, p, 6) for n in ("K", "C", "enable"))
    a0, ff0 = _vector(f, "a0", p, 6), _vector(f, "ff0", p, 6)
    a, bc = _matrix(f, "a", p, 6, 6), _matrix(f, "bcoef", p, 6, 6)
    fa, fb = _matrix(f, "ffa", p, 6, 6), _matrix(f, "ffb", p, 6, 6)
    t = 0.0
    for _ in range(30):
        dt = rng.uniform(0.001, 0.05)
        s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t += dt
        th, om = rng.normal(scale=0.5, size=6), rng.normal(scale=3.0, size=6)
        s.setReal(f.refs(expand("theta", 6) + expand("omega", 6)), list(th) + list(om))
        out = np.array(
            s.getReal(
                f.refs(
                    expand("tau0", 6)
                    + expand("k", 6)
                    + expand("b", 6)
                    + expand("thetaRef", 6)
                    + expand("omegaRef", 6)
                )
            )
        ).reshape(5, 6)
        psi = 9.1 * t + 0.7
        c, sn = np.cos(NH * psi), np.sin(NH * psi)
        ref = a0 + a @ c + bc @ sn
        dref = 9.1 * ((bc * NH) @ c - (a * NH) @ sn)
        ff = ff0 + fa @ c + fb @ sn
        assert out[3] == pytest.approx(ref, abs=1e-12)
        assert out[4] == pytest.approx(dref, abs=1e-10)
        assert out[0] == pytest.approx(en * (K * (ref - th) + C * (dref - om) + ff), rel=1e-12, abs=1e-9)
        assert out[1] == pytest.approx(en * K) and out[2] == pytest.approx(en * C)
        assert out[0][2] == 0.0
    f.cleanup()


def test_residual_unit_law_and_off_switch() -> None:
    """PD on hip forward velocity, height and HAT angle toward the Fourier reference; zero gains = zero output."""
    f = _load("ResidualUnit")
    rng = np.random.default_rng(5)
    gains = {"kx": 30.0, "bx": 900.0, "ky": 15000.0, "by": 700.0, "kphi": 1500.0, "bphi": 150.0}
    s = _started(f, gains)
    off = _started(f, {n: 0.0 for n in gains})
    pv = {n: f.start(n) for n in ("vRef", "y0", "phi0", "omega", "phase")}
    ya, yb = _vector(f, "ya", {}, 6), _vector(f, "yb", {}, 6)
    pa, pb = _vector(f, "phia", {}, 6), _vector(f, "phib", {}, 6)
    ins = expand("q", 9) + expand("qd", 9)
    outs = expand("res0", 3) + expand("kres", 3) + expand("bres", 3)
    t = 0.0
    for _ in range(20):
        dt = rng.uniform(0.001, 0.05)
        for x in (s, off):
            x.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t += dt
        q, qd = rng.normal(size=9), rng.normal(size=9)
        for x in (s, off):
            x.setReal(f.refs(ins), list(q) + list(qd))
        r = np.array(s.getReal(f.refs(outs))).reshape(3, 3)
        psi = pv["omega"] * t + pv["phase"]
        c, sn = np.cos(NH * psi), np.sin(NH * psi)
        y, dy = pv["y0"] + ya @ c + yb @ sn, pv["omega"] * ((yb * NH) @ c - (ya * NH) @ sn)
        ph, dph = pv["phi0"] + pa @ c + pb @ sn, pv["omega"] * ((pb * NH) @ c - (pa * NH) @ sn)
        exp0 = [
            gains["kx"] * (pv["vRef"] * t - q[0]) + gains["bx"] * (pv["vRef"] - qd[0]),
            gains["ky"] * (y - q[1]) + gains["by"] * (dy - qd[1]),
            gains["kphi"] * (ph - q[2]) + gains["bphi"] * (dph - qd[2]),
        ]
        assert r[0] == pytest.approx(exp0, rel=1e-12, abs=1e-9)
        assert list(r[1]) == [gains["kx"], gains["ky"], gains["kphi"]]
        assert list(r[2]) == [gains["bx"], gains["by"], gains["bphi"]]
        assert off.getReal(f.refs(outs)) == [0.0] * 9
    f.cleanup()


@pytest.mark.parametrize("mono_name", ["MonolithicNormal", "MonolithicAmputee"])
def test_monolithic_matches_units(mono_name: str) -> None:
    """Joint torques and residuals of the monolithic run equal the unit FMUs' outputs for the same states."""
    mono = _load(mono_name)
    amputee = mono_name == "MonolithicAmputee"
    outs = expand("q", 9) + expand("qd", 9) + expand("theta", 6) + expand("omega", 6)
    outs += expand("tauApplied", 6) + expand("resApplied", 3)
    t, rec = run_cs(mono, 0.6, 5e-3, None, None, outs)
    ctrl_f, res_f = _load("JointController"), _load("ResidualUnit")
    ctrl = _started(ctrl_f, {"enable[3]": 0.0} if amputee else None)
    res = _started(res_f)
    if amputee:
        sach_f, lock_f, sum_f = _load("SACHSpring"), _load("LockUnit"), _load("ChannelSum2")
        sach, lock, csum = _started(sach_f), _started(lock_f), _started(sum_f)
    worst_tau = worst_res = 0.0
    for i, ti in enumerate(t):
        if i > 0:
            for x in (ctrl, res):
                x.doStep(currentCommunicationPoint=t[i - 1], communicationStepSize=ti - t[i - 1])
        th = [rec[f"theta[{j}]"][i] for j in range(1, 7)]
        om = [rec[f"omega[{j}]"][i] for j in range(1, 7)]
        ctrl.setReal(ctrl_f.refs(expand("theta", 6) + expand("omega", 6)), th + om)
        tau = np.array(ctrl.getReal(ctrl_f.refs(expand("tau0", 6))))
        if amputee:
            for f, x in ((sach_f, sach), (lock_f, lock)):
                x.setReal(f.refs(["theta", "omega"]), [th[2], om[2]])
            ch = sach.getReal(sach_f.refs(["tau0", "k", "b"])) + lock.getReal(lock_f.refs(["tau0", "k", "b"]))
            csum.setReal(sum_f.refs(["tau0_1", "k_1", "b_1", "tau0_2", "k_2", "b_2"]), ch)
            tau[2] = csum.getReal(sum_f.refs(["tau0"]))[0]
        qq = [rec[f"q[{j}]"][i] for j in range(1, 10)] + [rec[f"qd[{j}]"][i] for j in range(1, 10)]
        res.setReal(res_f.refs(expand("q", 9) + expand("qd", 9)), qq)
        r = np.array(res.getReal(res_f.refs(expand("res0", 3))))
        applied = np.array([rec[f"tauApplied[{j}]"][i] for j in range(1, 7)])
        rapplied = np.array([rec[f"resApplied[{j}]"][i] for j in range(1, 4)])
        worst_tau = max(worst_tau, np.max(np.abs(applied - tau)) / max(1.0, np.max(np.abs(tau))))
        worst_res = max(worst_res, np.max(np.abs(rapplied - r)) / max(1.0, np.max(np.abs(r))))
    assert worst_tau < 1e-10, f"joint torques differ by {worst_tau:.2e} (relative)"
    assert worst_res < 1e-10, f"residuals differ by {worst_res:.2e} (relative)"
    if amputee:
        assert np.ptp(rec["tauApplied[3]"]) > 10.0, "the prosthetic ankle should be loaded"
