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
TRUNK_INPUTS = ["phiHAT", "phidHAT", "loadR", "loadL"]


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
        # trunk angle/rate and foot loads change nothing while trunkEnable = kPhase = 0 (the defaults)
        extra = [rng.normal(scale=0.3), rng.normal(scale=2.0), rng.uniform(0, 2000), rng.uniform(0, 2000)]
        s.setReal(f.refs(TRUNK_INPUTS), extra)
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
        assert s.getReal(f.refs(["phaseShift"])) == [0.0]
    f.cleanup()


def _smoothstep(x: float) -> float:
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


def test_trunk_law_acts_only_through_the_loaded_hips() -> None:
    """trunkEnable = 1: a loaded foot's hip swaps its PD for the trunk PD minus the swing hip's PD part (its k, b
    drop with the stance weight); knees, ankles and unloaded hips keep the plain law; scripted loads and trunk
    angles at random times."""
    f = _load("JointController")
    rng = np.random.default_rng(23)
    p = {f"ffa[{i},{j}]": rng.normal(scale=5.0) for i in range(1, 7) for j in range(1, 7)}
    p.update({f"phia[{j}]": rng.normal(scale=0.02) for j in range(1, 7)})
    p.update({f"phib[{j}]": rng.normal(scale=0.02) for j in range(1, 7)})
    p.update({"trunkEnable": 1.0, "kTrunk": 450.0, "dTrunk": 40.0, "phi0": -0.18, "loadFull": 120.0})
    s = _started(f, p)
    K, C = _vector(f, "K", p, 6), _vector(f, "C", p, 6)
    a0, ff0 = _vector(f, "a0", p, 6), _vector(f, "ff0", p, 6)
    a, bc = _matrix(f, "a", p, 6, 6), _matrix(f, "bcoef", p, 6, 6)
    fa, fb = _matrix(f, "ffa", p, 6, 6), _matrix(f, "ffb", p, 6, 6)
    pa, pb = _vector(f, "phia", p, 6), _vector(f, "phib", p, 6)
    om_g, ph0 = f.start("omegaGait"), f.start("phase")
    outs = expand("tau0", 6) + expand("k", 6) + expand("b", 6) + ["phiRef", "phidRef", "stanceR", "stanceL"]
    # (loadR, loadL): right stance, left stance, double stance, flight, partial loads
    loads = [
        (900.0, 0.0),
        (0.0, 900.0),
        (700.0, 500.0),
        (0.0, 0.0),
        (30.0, 0.0),
        (60.0, 300.0),
        (-5.0, 119.0),
    ]
    t = 0.0
    for i in range(35):
        dt = rng.uniform(0.001, 0.05)
        s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t += dt
        th, om = rng.normal(scale=0.5, size=6), rng.normal(scale=3.0, size=6)
        phi, phid = rng.normal(-0.2, 0.1), rng.normal(scale=1.0)
        lr, ll = loads[i % len(loads)]
        s.setReal(
            f.refs(expand("theta", 6) + expand("omega", 6) + TRUNK_INPUTS), [*th, *om, phi, phid, lr, ll]
        )
        o = np.array(s.getReal(f.refs(outs)))
        tau0, k, b, (phi_ref, phid_ref, w_r, w_l) = o[0:6], o[6:12], o[12:18], o[18:22]
        psi = om_g * t + ph0
        c, sn = np.cos(NH * psi), np.sin(NH * psi)
        ref, dref = a0 + a @ c + bc @ sn, om_g * ((bc * NH) @ c - (a * NH) @ sn)
        pd = K * (ref - th) + C * (dref - om)
        ff = ff0 + fa @ c + fb @ sn
        assert phi_ref == pytest.approx(-0.18 + pa @ c + pb @ sn, abs=1e-12)
        assert phid_ref == pytest.approx(om_g * ((pb * NH) @ c - (pa * NH) @ sn), abs=1e-10)
        w = np.zeros(6)
        w[0], w[3] = _smoothstep(lr / 120.0), _smoothstep(ll / 120.0)
        assert (w_r, w_l) == pytest.approx((w[0], w[3]), abs=1e-14)
        trunk = 450.0 * (phi - phi_ref) + 40.0 * (phid - phid_ref)
        swing = (1 - w[0]) * pd[0] + (1 - w[3]) * pd[3]
        expect = (1 - w) * pd + ff + w / max(1.0, w[0] + w[3]) * (trunk - swing)
        assert tau0 == pytest.approx(expect, rel=1e-12, abs=1e-9)
        assert k == pytest.approx((1 - w) * K, abs=1e-12) and b == pytest.approx((1 - w) * C, abs=1e-12)
        # knees and ankles never see the trunk; a foot off the ground leaves its hip on the plain law
        for j in (1, 2, 4, 5):
            assert tau0[j] == pytest.approx(pd[j] + ff[j], rel=1e-12, abs=1e-9)
        if (lr, ll) == (900.0, 0.0):  # right single stance: the whole trunk torque on the right hip
            assert (
                tau0[0] == pytest.approx(ff[0] + trunk - pd[3], rel=1e-12, abs=1e-9) and k[0] == b[0] == 0.0
            )
            assert tau0[3] == pytest.approx(pd[3] + ff[3], rel=1e-12, abs=1e-9) and k[3] == K[3]
        if lr <= 0.0 and ll <= 0.0:
            assert tau0 == pytest.approx(pd + ff, rel=1e-12, abs=1e-9) and list(k) == list(K)
    f.cleanup()


def test_gait_clock_locks_to_the_stance_centres() -> None:
    """Periodic foot loads whose stance centres lie +-0.8 rad away from psiStanceR/L: the phase correction
    converges to minus that offset (the clock locks onto the contacts) with kPhase = 0.2 1/s, within the
    within-stride ripple's small bias; with kPhase = 0 it stays exactly 0."""
    f = _load("JointController")
    om_g = f.start("omegaGait")
    psi_r = f.start("psiStanceR")
    assert f.start("psiStanceL") == pytest.approx(psi_r + np.pi, abs=1e-3)
    half = 0.35 * np.pi  # stance 35 % of the cycle per foot
    cases = [(0.8, 0.2), (-0.8, 0.2), (0.8, 0.0)]  # (offset of the true stance centres, kPhase)
    runs = [_started(f, {"kPhase": kp}) for _, kp in cases]
    h, n_cycle = 1e-3, int(round(2 * np.pi / om_g / 1e-3))
    n = 14 * n_cycle
    shift = np.zeros((n, len(cases)))
    for i in range(n):
        t = i * h
        for c, ((offset, _), s) in enumerate(zip(cases, runs, strict=True)):
            u = om_g * t - (psi_r + offset)
            d_r, d_l = np.angle(np.exp(1j * u)), np.angle(np.exp(1j * (u - np.pi)))
            s.setReal(f.refs(["loadR", "loadL"]), [900.0 * (abs(d_r) < half), 900.0 * (abs(d_l) < half)])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            shift[i, c] = s.getReal(f.refs(["phaseShift"]))[0]
    last, before = shift[-n_cycle:].mean(0), shift[-2 * n_cycle : -n_cycle].mean(0)
    for c, (offset, _kp) in enumerate(cases[:2]):
        # psi = omegaGait t + phase + phaseShift meets psiStanceR at the true stance centre: phaseShift -> -offset
        assert last[c] == pytest.approx(-offset, abs=0.03), f"offset {offset}: cycle mean {last[c]:.4f}"
        assert abs(last[c] - before[c]) < 3e-3, "not settled"
        assert np.ptp(shift[-n_cycle:, c]) < 0.1, "ripple within a stride"
    assert np.all(shift[:, 2] == 0.0)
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


@pytest.mark.parametrize("trunk", [False, True], ids=["pd", "trunk"])
@pytest.mark.parametrize("mono_name", ["MonolithicNormal", "MonolithicAmputee"])
def test_monolithic_matches_units(mono_name: str, trunk: bool) -> None:
    """Joint torques and residuals of the monolithic run equal the unit FMUs' outputs for the same states
    (plain PD, and with the stance-hip trunk law on: kPhase = 0, so both gait clocks are omegaGait*time)."""
    mono = _load(mono_name)
    amputee = mono_name == "MonolithicAmputee"
    outs = expand("q", 9) + expand("qd", 9) + expand("theta", 6) + expand("omega", 6)
    outs += expand("tauApplied", 6) + expand("resApplied", 3) + ["grfR[2]", "grfL[2]"]
    law = {"trunkEnable": 1.0, "kTrunk": 450.0, "dTrunk": 40.0, "phi0": -0.18} if trunk else {}
    t, rec = run_cs(mono, 0.6, 5e-3, {f"controller.{n}": v for n, v in law.items()} or None, None, outs)
    ctrl_f, res_f = _load("JointController"), _load("ResidualUnit")
    ctrl = _started(ctrl_f, {**law, **({"enable[3]": 0.0} if amputee else {})} or None)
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
        trunk_in = [rec["q[3]"][i], rec["qd[3]"][i], rec["grfR[2]"][i], rec["grfL[2]"][i]]
        ctrl.setReal(ctrl_f.refs(expand("theta", 6) + expand("omega", 6) + TRUNK_INPUTS), th + om + trunk_in)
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
    assert rec["grfR[2]"].max() > 500.0, "the stance hip's trunk law should be exercised"
