"""The Body's internal step in the shipped systems: what the half-step comparison supports.

Each shipped system re-run by the study's validity gate (pyorchestrate.study.validity_gate: the gait at a
step and at half of it, the impulse-momentum balance of both) with ROS3 at 1 ms against 0.5 ms: the gate
passes and every gait metric of the summary agrees (strides, verdict, tracking, ground reaction, timing)."""

from __future__ import annotations

import pytest

from pyorchestrate.study.gates import validity_gate

STOP = 8.0
STEP = 1e-3
#: metrics of the summary and how far they may move between the step and half of it
METRICS = {
    "tracking_rms_deg": 0.01,
    "tracking_rms_strike_deg": 0.01,
    "ankle_rms_deg": 0.01,
    "grf_peak_bw": 0.005,
    "foot_strike_phase_pct": 0.05,
    "foot_strike_phase_pct_left": 0.05,
}


@pytest.mark.parametrize("system", ["normal", "amputee_right"])
def test_one_millisecond_holds_the_gait_and_the_impulse_gate(system):
    gate = validity_gate(system, {"body.integrator": 2.0}, STOP, base_step=STEP)
    assert gate["passed"], gate["flags"]
    assert gate["worst_difference_deg"] < 0.01
    a, b = gate["summaries"]["default_step"], gate["summaries"]["half_step"]
    for key in ("status", "strides", "fell", "gait_verdict", "gait_failures", "double_contacts"):
        assert a[key] == b[key], key
    for key, tol in METRICS.items():
        assert a[key] == pytest.approx(b[key], abs=tol), key
