"""Prosthetic ankle units (SACH spring, lock, linear spring, Kelvin-Voigt heel) and ChannelSum2 on FMUs.

Over a sweep of angles (and velocities) each unit's torque must equal its formula, and the reported channel
stiffness k and damping b must equal -d(tau)/d(theta) and -d(tau)/d(omega), checked by central finite
differences of the FMU's own torque output.
"""

from __future__ import annotations

import numpy as np
import pytest
from make_reference_csvs import Fmu, fmu_path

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
        {"acoef": 800.0, "bcoef": -150.0, "ccoef": 250.0, "d": 4.0},
        {"acoef": 800.0, "bcoef": -150.0, "ccoef": 250.0, "d": 4.0, "theta0": -0.15},
    ],
    ids=["defaults", "cubic+damping", "cubic+damping+neutral"],
)
def test_sach_spring_matches_eq6(params: dict[str, float]) -> None:
    """u = th - theta0: tau = -(a u^2 + b u + c) u - d om; k = 3a u^2 + 2b u + c; b = d."""
    f, s = _unit("SACHSpring", params)
    p = {n: params.get(n, f.start(n)) for n in ("acoef", "bcoef", "ccoef", "d", "theta0")}
    assert f.start("theta0") == 0.0  # the default keeps the paper's law

    def formula(th: float, om: float) -> float:
        u = th - p["theta0"]
        return -(p["acoef"] * u**2 + p["bcoef"] * u + p["ccoef"]) * u - p["d"] * om

    _check_channel(f, s, formula)
    # the neutral angle is where the spring is unloaded
    assert _eval(f, s, p["theta0"], 0.0)[0] == pytest.approx(0.0, abs=1e-12)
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
