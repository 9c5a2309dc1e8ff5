"""The running layer's one definition of strides and contacts, and one summary for every consumer: the
quick evaluator and the co-simulation give the same metrics on the same trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.running import Simulation
from pyorchestrate.running.contacts import strides
from pyorchestrate.running.gates import verdict

PERIOD = 0.716


def _alternating(t: np.ndarray, period: float = PERIOD, stance: float = 0.25, force: float = 1500.0):
    """Vertical forces (N) of two feet in stance for `stance` s of every `period`, half a period apart."""
    right = force * ((t % period) < stance).astype(float)
    left = force * (((t - period / 2) % period) < stance).astype(float)
    return right, left


def test_one_contact_per_foot_per_stride_is_a_runner():
    t = np.arange(0, 8.0, 1e-3)
    r, l = _alternating(t)
    st = strides(t, r, l, clock_period=PERIOD, window_start=PERIOD)
    assert st.count == 10 and st.double_contacts == 0  # 11 strikes after the start
    assert st.contacts_per_stride["right"] == pytest.approx(1.0, abs=0.1)


def test_a_second_touch_within_a_step_is_a_double_contact():
    t = np.arange(0, 8.0, 1e-3)
    r, l = _alternating(t)
    # the right foot lands, lifts for 100 ms (longer than a bounce) and lands again, in every stride
    for k in range(11):
        a = k * PERIOD + 0.35
        r[(t >= a) & (t < a + 0.06)] = 1500.0
    st = strides(t, r, l, clock_period=PERIOD, window_start=PERIOD)
    assert st.double_contacts >= 10
    assert st.contacts_per_stride["right"] == pytest.approx(2.0, abs=0.15)
    assert verdict({"double_contacts": st.double_contacts})["gait_verdict"] == "failed"


def test_double_contact_on_a_recorded_run_is_flagged():
    """A real co-simulated stride record; one landing is split into two by a 120 ms lift-off."""
    project_fmu("Body")
    with Simulation(ROOT / "systems" / "normal.ssd") as sim:
        res = sim.run(4.0, 1e-3)
    t, r, l = res.time, res["body.grfR[2]"].copy(), res["body.grfL[2]"]
    period = 2 * np.pi / res.summary["parameters"]["controller.omegaGait"]
    clean = strides(t, r, l, clock_period=period, window_start=period)
    assert clean.double_contacts == 0 and clean.count == res.summary["strides"]
    s2 = clean.right[2]  # a strike after the first stride: make the foot come down 160 ms later again
    stance_end = next(b for a, b in clean.stances_right if a == s2)
    r[(t > stance_end + 0.12) & (t < stance_end + 0.16)] = 500.0
    broken = strides(t, r, l, clock_period=period, window_start=period)
    assert broken.double_contacts >= 1


def test_evaluator_and_cosimulation_give_one_summary_on_one_trajectory():
    """The co-simulation's recorded trajectory, read back the way the quick evaluator reads the
    monolithic FMU, gives the same metric values."""
    project_fmu("Body")
    project_fmu("MonolithicNormal")
    from pyorchestrate.gait.evaluate import MonolithicRun, metrics

    with Simulation(ROOT / "systems" / "normal.ssd") as sim:
        res = sim.run(3.0, 1e-3)
    s = res.summary
    cols = {c.split(".", 1)[1]: res[c] for c in res.columns if c.startswith("body.")}
    cols |= {c.split(".", 1)[1]: res[c] for c in res.columns if c.startswith("controller.thetaRef")}
    cols["phiRef"] = res[s["hat_reference"]]  # the controller's trunk reference (its trunk law is on)
    cols["phaseShift"] = res["controller.phaseShift"]
    run = MonolithicRun(res.time, cols, dict(s["parameters"]), completed=True)
    m = metrics(run, 3.0)
    for key in ("strides", "double_contacts", "fell", "grf_peak_bw", "residual_peak_N", "impulse_error_bw"):
        assert m[key] == pytest.approx(s[key], rel=1e-12), key
    for seg, v in s["tracking_rms_deg"].items():
        assert m["tracking_rms_deg"][seg] == pytest.approx(v, rel=1e-12), seg
    assert m["tracking_rms_strike_deg"]["overall"] == pytest.approx(
        s["tracking_rms_strike_deg"]["overall"], rel=1e-12
    )
    for ch in ("fx", "fy", "mz"):
        assert m["residual"][ch]["peak"] == pytest.approx(s["residual"][ch]["peak"], rel=1e-12)
    assert m["right_foot_strikes_s"] == pytest.approx(s["right_foot_strikes_s"])
    assert m["gait_verdict"] == s["gait_verdict"]
