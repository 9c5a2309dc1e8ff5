"""The shipped gaits on the monolithic FMUs (the quick evaluator): they run on their own, track, and stay
step-converged; the evaluator's metrics are the running layer's.

Tolerances are the measured values (docs/gait.md) plus a margin; a short horizon (5 strides) keeps CI fast.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.gait import evaluate, shipped_parameters, simulate
from pyorchestrate.gait.evaluate import default_step, metrics

HORIZON = 5 * 0.716  # 5 strides at 3 m/s


@pytest.fixture(scope="module")
def normal() -> dict[str, float]:
    return shipped_parameters()


def test_normal_runs_on_its_own_and_tracks(normal: dict[str, float]) -> None:
    m = evaluate(normal, HORIZON)
    assert not m["fell"] and m["gait_verdict"] == "passed"
    # 4 strikes after the start (the run starts at right foot strike at t = 0, which is not a strike)
    assert len(m["right_foot_strikes_s"]) >= 4 and m["double_contacts"] == 0
    # measured over 16 s: 0.36 deg clock-aligned, 2.98 deg strike-aligned with strikes at 20 N (2.57 deg
    # with the contact flag's 0 N; 3.00 deg over these 5 strides), the feet landing 1.3 % of the cycle after
    # the references' strikes; vGRF 2.64 BW (data 2.36 +- 0.19); the gates: 3 deg
    assert m["tracking_rms_deg"]["overall"] < 1.0
    assert m["tracking_rms_strike_deg"]["overall"] < 3.1
    for ch in ("fx", "fy", "mz"):  # the residual unit only measures
        assert m["residual"][ch]["peak"] == 0.0
    assert 2.0 < m["grf_peak_bw"] < 3.0


def test_normal_feet_land_near_the_reference_strike(normal: dict[str, float]) -> None:
    m = evaluate(normal, 16.0)
    assert not m["fell"] and m["strides"] >= 20
    assert abs(m["foot_strike_phase_pct"]) < 3.0 and abs(m["foot_strike_phase_pct_left"]) < 3.0


def test_normal_carries_its_weight(normal: dict[str, float]) -> None:
    # mean vertical GRF over whole strides = 1 BW without any residual; impulse = momentum change
    m = evaluate(normal, HORIZON, step=5e-5)
    assert abs(m["mean_vertical_force_bw"] - 1.0) < 0.02
    assert abs(m["impulse_error_bw"]) < 0.005


def test_same_gait_at_half_the_internal_step(normal: dict[str, float]) -> None:
    a = simulate(normal, HORIZON, step=1e-4)
    b = simulate(normal, HORIZON, step=5e-5)
    assert a.completed and b.completed and len(a.t) == len(b.t)
    rms = np.degrees(np.sqrt(np.mean((a.q()[:, 2:] - b.q()[:, 2:]) ** 2, axis=0)))
    assert rms.max() < 0.05
    mb = metrics(b, HORIZON)
    assert not mb["fell"]


@pytest.fixture(scope="module")
def amputee() -> dict[str, float]:
    return shipped_parameters("right")


def test_amputee_runs(amputee: dict[str, float]) -> None:
    m = evaluate(amputee, HORIZON, amputation="right")
    assert not m["fell"] and m["gait_verdict"] == "passed"
    assert m["strides"] >= 4
    # the passive foot against the same body's normal ankle (Eq. 7): measured 7.0 deg over 16 s
    assert 3.0 < m["ankle_rms_deg"] < 9.0
    assert m["tracking_rms_deg"]["tracked"] < 1.5
    for ch in ("fx", "fy", "mz"):
        assert m["residual"][ch]["peak"] == 0.0


def test_amputee_default_step_is_honest(amputee: dict[str, float]) -> None:
    """At the default internal step the sampled external impulse equals the momentum change."""
    assert default_step("right") <= 2.5e-5
    m = evaluate(amputee, HORIZON, amputation="right")
    assert abs(m["impulse_error_bw"]) < 0.005
    assert abs(m["mean_vertical_force_bw"] - 1.0) < 0.02


def test_bad_input_is_a_user_error() -> None:
    with pytest.raises(UserError, match="amputation"):
        shipped_parameters("left")
    with pytest.raises(UserError, match="unknown FMU variable"):
        evaluate({"controller.nonsense": 1.0}, 0.01)


def test_a_fall_is_detected(normal: dict[str, float]) -> None:
    limp = dict(normal)
    for j in range(1, 7):
        limp[f"controller.enable[{j}]"] = 0.0
    m = evaluate(limp, 2.0)
    assert m["fell"] and m["fall_time"] is not None and m["fall_time"] < 2.0 and m["gait_verdict"] == "failed"
