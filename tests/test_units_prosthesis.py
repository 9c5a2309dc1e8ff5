"""Prosthetic ankle units (SACH spring, lock, linear spring, Kelvin-Voigt heel, ESR foot, powered ankle) and
ChannelSum2 on FMUs.

Over a sweep of angles (and velocities) each unit's torque must equal its formula, and the reported channel
stiffness k and damping b must equal -d(tau)/d(theta) and -d(tau)/d(omega), checked by central finite
differences of the FMU's own torque output.
"""

from __future__ import annotations

import numpy as np
import pytest
from make_reference_csvs import Fmu, fmu_path, gait_inputs

from pyorchestrate.gait.system import DEFAULT_PROSTHESIS

THETA = np.linspace(-0.6, 0.6, 121) + 1.234e-3  # offset: no grid point within 1e-6 of a kink


def _unit(name: str, params: dict[str, float] | None = None):
    """A co-simulation instance of unit `name`, initialised with `params`; returns (fmu, slave)."""
    if not fmu_path(name).exists():
        pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    f = Fmu(name)
    s = f.slave()
    s.setupExperiment(startTime=0.0)
    if params:
        s.setReal(f.refs(params), list(params.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    return f, s


def _eval(f: Fmu, s, theta: float, omega: float) -> tuple[float, float, float]:
    s.setReal(f.refs(["theta", "omega"]), [theta, omega])
    tau0, k, b = s.getReal(f.refs(["tau0", "k", "b"]))
    return tau0, k, b


def _check_channel(f: Fmu, s, formula, omegas=(0.0, -2.0, 3.0)) -> None:
    """Torque = formula(theta, omega); k, b = finite differences of the FMU torque (both sides of kinks)."""
    eps = 1e-6
    for om in omegas:
        for th in THETA:
            tau0, k, b = _eval(f, s, th, om)
            assert tau0 == pytest.approx(formula(th, om), rel=1e-12, abs=1e-9)
            tp = _eval(f, s, th + eps, om)[0]
            tm = _eval(f, s, th - eps, om)[0]
            assert k == pytest.approx(-(tp - tm) / (2 * eps), rel=1e-6, abs=1e-3)
            bp = _eval(f, s, th, om + eps)[0]
            bm = _eval(f, s, th, om - eps)[0]
            assert b == pytest.approx(-(bp - bm) / (2 * eps), rel=1e-6, abs=1e-3)


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"acoef": 800.0, "bcoef": -150.0, "ccoef": 250.0, "d": 4.0, "hyst": 0.0},
        {"acoef": 800.0, "bcoef": -150.0, "ccoef": 250.0, "d": 4.0, "theta0": -0.15, "hyst": 0.0},
        {"acoef": 800.0, "bcoef": -150.0, "ccoef": 250.0, "d": 4.0, "theta0": -0.15, "hyst": 0.4},
    ],
    ids=["defaults", "cubic+damping", "cubic+damping+neutral", "cubic+damping+neutral+hysteresis"],
)
def test_sach_spring_matches_eq6(params: dict[str, float]) -> None:
    """u = th - theta0: tau = -(a u^2 + b u + c) u (1 + hyst tanh(u om/uwRef)) - d om; k, b its derivatives."""
    f, s = _unit("SACHSpring", params)
    names = ("acoef", "bcoef", "ccoef", "d", "theta0", "hyst", "uwRef")
    p = {n: params.get(n, f.start(n)) for n in names}
    assert f.start("theta0") == 0.0 and f.start("hyst") == 0.0  # the defaults keep the paper's law

    def formula(th: float, om: float) -> float:
        u = th - p["theta0"]
        el = -(p["acoef"] * u**2 + p["bcoef"] * u + p["ccoef"]) * u
        return el * (1 + p["hyst"] * np.tanh(u * om / p["uwRef"])) - p["d"] * om

    _check_channel(f, s, formula)
    # the neutral angle is where the spring is unloaded
    assert _eval(f, s, p["theta0"], 0.0)[0] == pytest.approx(0.0, abs=1e-12)
    f.cleanup()


def _cycle_work(name: str, params: dict[str, float], theta, omega, load=None) -> tuple[float, float, float]:
    """Drive unit `name` through the sampled theta(t) (1 ms co-simulation steps); returns (stored, returned,
    net) work in J: stored = work the foot does on the unit, returned = work the unit gives back, net = the
    unit's work on the foot (int tau dtheta, trapezoidal)."""
    f, s = _unit(name, params)
    taus = []
    for i, (th, om) in enumerate(zip(theta, omega, strict=True)):
        names, vals = ["theta", "omega"], [th, om]
        if load is not None:
            names, vals = [*names, "load"], [*vals, load[i]]
        s.setReal(f.refs(names), vals)
        taus.append(s.getReal(f.refs(["tau0"]))[0])
        s.doStep(currentCommunicationPoint=i * 1e-3, communicationStepSize=1e-3)
    f.cleanup()
    tau = np.array(taus)
    dw = 0.5 * (tau[1:] + tau[:-1]) * np.diff(theta)  # work of the unit on the foot
    return float(-dw[dw < 0].sum()), float(dw[dw > 0].sum()), float(dw.sum())


def _loading_cycle(theta0: float, amplitude: float, period: float = 0.25):
    """theta = theta0 + amplitude sin^2(pi t/period): one smooth load-unload cycle of the spring, 1 ms samples."""
    t = np.arange(0.0, period + 1e-9, 1e-3)
    th = theta0 + amplitude * np.sin(np.pi * t / period) ** 2
    om = amplitude * np.pi / period * np.sin(2 * np.pi * t / period)
    return th, om


#: the shipped SACH coefficients with foam hysteresis (FMU default hyst = 0 keeps the plain Eq. 6 spring; 0.35 is
#: the value of scenarios/sach.toml and docs/models.md)
SACH = {k.split(".", 1)[1]: v for k, v in DEFAULT_PROSTHESIS.items() if k.startswith("sach.")} | {
    "hyst": 0.35
}
LOCK = {k.split(".", 1)[1]: v for k, v in DEFAULT_PROSTHESIS.items() if k.startswith("lock.")}


@pytest.mark.parametrize("amplitude", [-0.2, 0.2, 0.3], ids=["heel", "forefoot", "forefoot-deep"])
@pytest.mark.parametrize("period", [0.2, 0.3, 1.0])
def test_sach_energy_return_in_foam_band(amplitude: float, period: float) -> None:
    """The shipped SACH coefficients with hyst = 0.35 return 30-60 % of the work stored per
    loading cycle, heel and forefoot, at running (0.2-0.3 s) and slow (1 s) rates."""
    th, om = _loading_cycle(SACH["theta0"], amplitude, period)
    stored, returned, _ = _cycle_work("SACHSpring", SACH, th, om)
    assert stored > 1.0
    assert 0.30 <= returned / stored <= 0.60, returned / stored


def test_sach_stiffness_positive_over_lock_range() -> None:
    """Ka(theta) > 0 (secant, -tau/u at omega = 0, through the FMU) over the whole range the shipped lock
    allows, for the shipped coefficients."""
    f, s = _unit("SACHSpring", SACH)
    grid = np.linspace(LOCK["thetaPlantar"], LOCK["thetaDorsi"], 200) + 1.234e-3
    ka = []
    for th in grid:
        ka.append(-_eval(f, s, th, 0.0)[0] / (th - SACH["theta0"]))
    f.cleanup()
    assert min(ka) > 0.0
    a, b, c = SACH["acoef"], SACH["bcoef"], SACH["ccoef"]
    assert a >= 0 and b * b < 4 * a * c  # Ka > 0 at every angle, not only inside the lock


def test_esr_foot_channel_and_energy_return() -> None:
    """ESRFoot: k, b are the torque's derivatives; a keel (forefoot) cycle returns > 75 %, the heel less."""
    f, s = _unit("ESRFoot", {})
    p = {
        n: f.start(n)
        for n in ("kHeel", "kKeel", "theta0", "uBlend", "hHeel", "hKeel", "dHeel", "dKeel", "uwRef")
    }

    def formula(th: float, om: float) -> float:
        u = th - p["theta0"]
        w = 0.5 * (1 + np.tanh(u / p["uBlend"]))
        el = -((1 - w) * p["kHeel"] + w * p["kKeel"]) * u
        h = (1 - w) * p["hHeel"] + w * p["hKeel"]
        return el * (1 + h * np.tanh(u * om / p["uwRef"])) - ((1 - w) * p["dHeel"] + w * p["dKeel"]) * om

    _check_channel(f, s, formula)
    f.cleanup()
    keel = _cycle_work("ESRFoot", {}, *_loading_cycle(p["theta0"], 0.3))
    heel = _cycle_work("ESRFoot", {}, *_loading_cycle(p["theta0"], -0.15))
    assert keel[1] / keel[0] > 0.75 and keel[1] / keel[0] > heel[1] / heel[0] > 0.5


def _powered_run(params: dict[str, float] | None = None, strides: int = 3):
    t = np.arange(0.0, 0.7 * strides, 1e-3)
    th, om, load = (np.array(v) for v in zip(*(gait_inputs(x) for x in t), strict=True))
    f, s = _unit("PoweredAnkle", params)
    rows = []
    for i, x in enumerate(t):
        s.setReal(f.refs(["theta", "omega", "load"]), [th[i], om[i], load[i]])
        rows.append(s.getReal(f.refs(["tau0", "k", "b", "wES", "wLS", "wSW"])))
        s.doStep(currentCommunicationPoint=x, communicationStepSize=1e-3)
    f.cleanup()
    return t, th, om, load, np.array(rows)


#: a push-off setting for the scripted stride (the FMU's defaults are the milder push-off the shipped gait
#: runs with: docs/models.md)
PUSH_OFF = {"kES": 300.0, "thetaES": -0.05, "thetaLSE": -0.2, "thetaLS": 0.1}


def test_powered_ankle_phase_switching_and_push_off() -> None:
    """Scripted stride (load + angle): weights go early stance -> late stance -> swing, sum to 1, and the
    unit does positive net work on the foot every stride (push-off)."""
    t, th, om, load, r = _powered_run(PUSH_OFF)
    tau, wes, wls, wsw = r[:, 0], r[:, 3], r[:, 4], r[:, 5]
    np.testing.assert_allclose(wes + wls + wsw, 1.0, atol=1e-12)
    for n in range(3):
        m = (t >= 0.7 * n) & (t < 0.7 * (n + 1))
        ph = (t[m] - 0.7 * n) / 0.7
        dom = np.argmax(np.column_stack([wes[m], wls[m], wsw[m]]), axis=1)
        seq = [int(dom[0])] + [int(x) for i, x in enumerate(dom[1:]) if x != dom[i]]
        assert seq in ([0, 1, 2], [2, 0, 1, 2]), seq  # ES -> LS -> SW (the stride starts unloaded)
        assert wes[m][(ph > 0.015) & (ph < 0.035)].min() > 0.9  # loading response: early stance
        assert wls[m][(ph > 0.2) & (ph < 0.38)].min() > 0.9  # after max dorsiflexion: latched late stance
        assert wsw[m][ph > 0.45].min() > 0.999  # swing
        net = float(np.sum(0.5 * (tau[m][1:] + tau[m][:-1]) * np.diff(th[m])))
        assert net > 5.0, net  # J: push-off energy delivered to the foot
    # the latch holds late stance while the ankle plantarflexes back below the switch angle
    assert np.all(wls[(th < 0.05) & (om < 0) & (load > 300)] > 0.9)


def test_powered_ankle_channel_derivatives() -> None:
    """k, b = sums of the weighted phase stiffnesses/dampings = the torque's derivatives at the instant."""
    t, th, om, load, r = _powered_run(strides=1)
    f, s = _unit("PoweredAnkle", {})
    eps = 1e-6

    def torque(a: float, w: float, ld: float) -> float:
        s.setReal(f.refs(["theta", "omega", "load"]), [a, w, ld])
        return s.getReal(f.refs(["tau0"]))[0]

    for i in range(0, len(t), 37):
        k = -(torque(th[i] + eps, om[i], load[i]) - torque(th[i] - eps, om[i], load[i])) / (2 * eps)
        b = -(torque(th[i], om[i] + eps, load[i]) - torque(th[i], om[i] - eps, load[i])) / (2 * eps)
        s.setReal(f.refs(["theta", "omega", "load"]), [th[i], om[i], load[i]])
        _, k0, b0 = s.getReal(f.refs(["tau0", "k", "b"]))
        assert k0 == pytest.approx(k, rel=1e-6, abs=1e-3) and b0 == pytest.approx(b, rel=1e-6, abs=1e-3)
    f.cleanup()


def test_lock_matches_eq5_and_is_zero_inside() -> None:
    """Zero inside [thetaPlantar, thetaDorsi]; -E(th-thd)^2 beyond dorsi, +E(th-thp)^2 beyond plantar."""
    params = {"E": 3e4, "thetaDorsi": 0.25, "thetaPlantar": -0.3}
    f, s = _unit("LockUnit", params)
    E, thd, thp = params["E"], params["thetaDorsi"], params["thetaPlantar"]

    def formula(th: float, om: float) -> float:
        if th > thd:
            return -E * (th - thd) ** 2
        if th < thp:
            return E * (th - thp) ** 2
        return 0.0

    _check_channel(f, s, formula)
    inside = THETA[(THETA >= thp) & (THETA <= thd)]
    for th in inside:
        assert _eval(f, s, th, 5.0) == (0.0, 0.0, 0.0)
    # continuity at both limits and opposition to further rotation beyond them
    for lim in (thd, thp):
        for d in (1e-9, 1e-6):
            assert abs(_eval(f, s, lim + d, 0.0)[0]) < E * 2e-12 + 1e-6 * E * d
            assert abs(_eval(f, s, lim - d, 0.0)[0]) < E * 2e-12 + 1e-6 * E * d
    assert _eval(f, s, thd + 0.1, 0.0)[0] < 0 < _eval(f, s, thp - 0.1, 0.0)[0]
    f.cleanup()


def test_linear_spring() -> None:
    """tau = -stiffness (th - thetaRest), k = stiffness, b = 0."""
    params = {"stiffness": 520.0, "thetaRest": 0.05}
    f, s = _unit("LinearSpring", params)
    _check_channel(f, s, lambda th, om: -520.0 * (th - 0.05))
    f.cleanup()


@pytest.mark.parametrize("heel_only", [1.0, 0.0])
def test_kelvin_voigt_heel(heel_only: float) -> None:
    """Heel spring + damper below thetaHeel (or always when heelOnly = 0) plus the keel spring."""
    params = {"kHeel": 700.0, "dHeel": 6.0, "kKeel": 250.0, "thetaHeel": 0.02, "heelOnly": heel_only}
    f, s = _unit("KelvinVoigtHeel", params)

    def formula(th: float, om: float) -> float:
        engaged = 1.0 if (heel_only < 0.5 or th < 0.02) else 0.0
        return -engaged * (700.0 * (th - 0.02) + 6.0 * om) - 250.0 * (th - 0.02)

    _check_channel(f, s, formula)
    f.cleanup()


def test_channel_sum2_adds_channels() -> None:
    """tau0, k, b are the sums of the two input channels."""
    if not fmu_path("ChannelSum2").exists():
        pytest.skip("fmus/ChannelSum2.fmu is missing: run `make fmus`")
    f = Fmu("ChannelSum2")
    s = f.slave()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    rng = np.random.default_rng(1)
    ins = ["tau0_1", "k_1", "b_1", "tau0_2", "k_2", "b_2"]
    for _ in range(20):
        u = rng.normal(scale=100.0, size=6)
        s.setReal(f.refs(ins), list(u))
        out = s.getReal(f.refs(["tau0", "k", "b"]))
        assert out == pytest.approx([u[0] + u[3], u[1] + u[4], u[2] + u[5]], rel=1e-15)
    f.cleanup()
