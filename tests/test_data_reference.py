"""Speed interpolation of the reference and the hip trajectory derived from the GRF."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pyorchestrate.data.gaitdata import hamner_cycle, spatiotemporal_table
from pyorchestrate.data.reference import (
    ExtrapolationWarning,
    G,
    interpolate_cycle,
    reference_for_speed,
    stride_length_at,
    stride_time_at,
)
from pyorchestrate.errors import UserError


@pytest.mark.parametrize("speed", [3.0, 4.0])
def test_interpolation_is_exact_at_measured_speeds(speed: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        blended = interpolate_cycle(speed)
    measured = hamner_cycle(speed)
    assert set(blended.mean) == set(measured.mean)
    for k in measured.mean:
        np.testing.assert_array_equal(blended.mean[k], measured.mean[k], err_msg=k)
        np.testing.assert_array_equal(blended.sd[k], measured.sd[k], err_msg=k)
    assert blended.stride_time == measured.stride_time


def test_table_values_exact_and_interpolated() -> None:
    st = spatiotemporal_table()
    for v, T, L in zip(st["speed_ms"], st["stride_time_s"], st["stride_length_m"], strict=True):
        assert stride_time_at(v) == pytest.approx(T, abs=1e-12)
        assert stride_length_at(v) == pytest.approx(L, abs=2e-4)  # table length = speed x time, rounded
    assert stride_time_at(3.5) == pytest.approx(0.5 * (0.7155 + 0.6749))
    with pytest.raises(UserError, match="2-5 m/s"):
        stride_time_at(5.5)


def test_between_speeds_lies_between_the_measured_curves() -> None:
    mid = interpolate_cycle(3.5)
    c3, c4 = hamner_cycle(3.0), hamner_cycle(4.0)
    peak = [c.mean["knee_flex"].max() for c in (c3, mid, c4)]
    assert peak[0] < peak[1] < peak[2]


@pytest.mark.parametrize("speed", [2.0, 2.5, 4.5, 5.0])
def test_extrapolation_warns(speed: float) -> None:
    with pytest.warns(ExtrapolationWarning, match="EXTRAPOLATED"):
        ref = reference_for_speed(speed)
    assert any("EXTRAPOLATED" in w for w in ref.warnings)


def test_no_warning_inside_measured_range() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = reference_for_speed(3.6)
    assert ref.warnings == []


@pytest.mark.parametrize("speed", [2.0, 3.0, 3.5, 4.0, 5.0])
def test_hip_reference_consistent_with_speed_and_grf(speed: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        ref = reference_for_speed(speed)
    res = ref.residual_parameters()
    assert res["vRef"] == speed
    assert res["omega"] == pytest.approx(2 * math.pi / ref.stride_time)
    y = ref.hip.height
    t = np.linspace(0, ref.stride_time, 400, endpoint=False)
    # vertical oscillation of running: several cm peak to peak, mean hip height below standing leg length
    assert 0.04 < ref.hip.peak_to_peak_m < 0.12
    leg = ref.subject.geometry["legLength"]
    assert 0.9 * leg < y.a0 < leg
    # the height series' acceleration is g (F/BW - 1) from the data's GRF, within the order-6 truncation
    cyc = ref.cycle
    u = np.arange(400) / 4.0
    vr = np.interp(u, cyc.pct, cyc.mean["vgrf"], period=100.0)
    a_grf = G * (ref.hip.vgrf_scale * (vr + np.roll(vr, -200)) - 1.0)
    a_fit = y.acceleration(t)
    assert np.corrcoef(a_fit, a_grf)[0, 1] > 0.95
    # vertical momentum over a stride balances: mean vertical acceleration zero
    assert abs(np.mean(a_fit)) < 1e-9
    # at measured speeds the data's stride impulse is within 1 % of body weight x stride time
    if speed in (3.0, 4.0):
        assert abs(ref.hip.vgrf_scale - 1.0) < 0.01


def test_segment_references_follow_q_order_and_left_leg_lag() -> None:
    ref = reference_for_speed(3.0)
    seg = ref.segment_series()
    assert list(seg) == ["HAT", "thighR", "shankR", "footR", "thighL", "shankL", "footL"]
    t = np.linspace(0, ref.stride_time, 60)
    half = ref.stride_time / 2
    np.testing.assert_allclose(seg["shankL"].value(t), seg["shankR"].value(t - half), atol=1e-12)
    # forward-leaning trunk through the whole cycle: φ_HAT < 0 (clockwise)
    assert np.all(seg["HAT"].value(t) < 0)
    # the order-6 knee reference is the shank minus thigh series
    knee = ref.model_series("theta_knee")
    np.testing.assert_allclose(knee.value(t), seg["shankR"].value(t) - seg["thighR"].value(t), atol=1e-12)
