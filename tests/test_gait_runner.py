"""The tuned gaits (pyorchestrate.gait): the monolithic runners run, track and stay step-converged.

Tolerances are the measured values (docs/gait.md) plus a margin; a short horizon (5 strides) keeps CI fast.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.gait import evaluate, gait_parameters, simulate, start_parameters
from pyorchestrate.gait.evaluate import default_step, metrics

HORIZON = 5 * 0.716  # 5 strides at 3 m/s


@pytest.fixture(scope="module")
def normal() -> dict[str, float]:
    return gait_parameters(3.0)


def test_normal_runs_tracks_and_residuals(normal: dict[str, float]) -> None:
    m = evaluate(normal, HORIZON)
    assert not m["fell"]
    # 4 strikes after the start (the run starts in right stance at t = 0, which is not a strike)
    assert len(m["right_foot_strikes_s"]) >= 4 and m["double_contacts"] == 0
    # measured over these 5 strides (Stage 5 preset): 1.01 deg overall, every segment <= 1.24 deg
    # (Stage 2: 1.67 / 2.5 deg)
    assert m["tracking_rms_deg"]["overall"] < 1.5
    assert max(m["tracking_rms_deg"].values()) < 2.0
    # vertical residual off (the body carries itself); forward 58 N = 8.5 % BW; HAT 64 N m (was 94);
    # vGRF 2.94 BW (was 3.27; data 2.4)
    assert m["residual"]["fy"]["peak"] == 0.0
    assert m["residual_peak_steady_bw"] < 0.10
    assert m["residual"]["mz"]["peak"] < 80
    assert 2.0 < m["grf_peak_bw"] < 3.2


def test_normal_feet_land_near_the_data_strike(normal: dict[str, float]) -> None:
    # where each foot lands in the reference cycle against the data's strike (right 0 %, left 50 %): measured
    # +3.5 / +3.6 % over 16 s (the Stage-2 preset: +10.1 / +13.2 %, the flight was too high)
    m = evaluate(normal, 16.0)
    assert not m["fell"] and m["strides"] >= 20
    right, left = m["foot_strike_phase_pct"], m["foot_strike_phase_pct_left"]
    assert abs(right) < 5.0 and abs(left) < 5.0


def test_normal_carries_its_weight_at_half_step(normal: dict[str, float]) -> None:
    # mean vertical force over whole strides: measured 0.986 BW over these 5 strides (the start transient's
    # momentum change; impulse error < 1e-6), 0.998 over 16 s at 5e-5 and at 1e-4 s (Stage 5 preset; the
    # Stage-2 one gave 1.045 at 1e-4 s: its toe-tip contact mode was outside RK4's stability bound)
    m = evaluate(normal, HORIZON, step=5e-5)
    assert abs(m["mean_vertical_force_bw"] - 1.0) < 0.02
    assert m["residual_peak_steady_bw"] < 0.11


def test_learning_improves_on_the_start(normal: dict[str, float]) -> None:
    start = evaluate(start_parameters(3.0), HORIZON)
    learned = evaluate(normal, HORIZON)
    assert learned["tracking_rms_deg"]["overall"] < start["tracking_rms_deg"]["overall"] - 1.0
    assert learned["residual"]["fx"]["peak"] < 0.5 * start["residual"]["fx"]["peak"]


def test_same_gait_at_half_the_internal_step(normal: dict[str, float]) -> None:
    a = simulate(normal, HORIZON, step=1e-4)
    b = simulate(normal, HORIZON, step=5e-5)
    assert a.completed and b.completed and len(a.t) == len(b.t)
    rms = np.degrees(np.sqrt(np.mean((a.q()[:, 2:] - b.q()[:, 2:]) ** 2, axis=0)))
    assert rms.max() < 0.01  # measured 3e-8 deg over 15 s (Stage 5 preset; 0.10 deg with the toe-tip contact)
    mb = metrics(b, HORIZON)
    assert not mb["fell"]


@pytest.fixture(scope="module")
def amputee() -> dict[str, float]:
    return gait_parameters(3.0, amputation="right")


def test_amputee_runs(amputee: dict[str, float]) -> None:
    m = evaluate(amputee, HORIZON, amputation="right")
    assert not m["fell"]
    assert m["strides"] >= 4
    # measured: prosthetic ankle 6.9 deg RMS against the normal ankle over 15 s (was 8.3 with the neutral at 0;
    # target 5 deg, not met by a passive spring: docs/gait.md)
    assert m["ankle_rms_deg"] < 7.8
    # vertical residual off since Stage 4 (docs/gait.md); forward 75 N = 11.2 % BW over 15 s
    assert m["residual"]["fy"]["peak"] == 0.0
    assert m["residual_peak_steady_bw"] < 0.15


def test_amputee_default_step_is_honest(amputee: dict[str, float]) -> None:
    """At the default internal step the sampled external impulse equals the momentum change.

    At 1e-4 s the light prosthetic foot's contact-damping mode is outside RK4's stability bound and the
    sampled forces miss 25 % of the stride impulse (measured -0.25 BW; 2.5e-5 s: < 1e-5, docs/gait.md).
    """
    assert default_step("right") <= 2.5e-5
    m = evaluate(amputee, HORIZON, amputation="right")
    assert abs(m["impulse_error_bw"]) < 0.005
    assert abs(m["mean_vertical_force_bw"] - 1.0) < 0.01
    coarse = evaluate(amputee, HORIZON, amputation="right", step=1e-4)
    assert coarse["impulse_error_bw"] < -0.1  # the metric sees the artefact it is there to catch


def test_bad_input_is_a_user_error() -> None:
    with pytest.raises(UserError, match="amputation"):
        gait_parameters(3.0, amputation="left")
    with pytest.raises(UserError, match="speed"):
        gait_parameters(7.0)
    with pytest.raises(UserError, match="unknown FMU variable"):
        evaluate({"controller.nonsense": 1.0}, 0.01)


def test_a_fall_is_detected(normal: dict[str, float]) -> None:
    limp = dict(normal)
    for j in range(1, 7):
        limp[f"controller.enable[{j}]"] = 0.0
    for g in ("bx", "ky", "by", "kphi", "bphi"):
        limp[f"residual.{g}"] = 0.0
    m = evaluate(limp, 2.0)
    assert m["fell"] and m["fall_time"] is not None and m["fall_time"] < 2.0
