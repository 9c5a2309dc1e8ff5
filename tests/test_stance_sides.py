"""The prosthetic side as amputee runners are compared: each stance's propulsive and braking impulse and
how it lands (heel, flat, toe first), in every run's summary and side by side in the study's comparison."""

from __future__ import annotations

import numpy as np
import pytest

from pyorchestrate.running.stance import FLAT_LANDING_S, fore_aft_impulses, landing
from pyorchestrate.study import comparison


def test_impulses_are_the_fore_aft_force_parts_integrals() -> None:
    t = np.linspace(0.0, 0.2, 2001)
    fx = 100.0 * np.sin(2 * np.pi * t / 0.2 + np.pi)  # braking first half, propulsive second half
    prop, brake = fore_aft_impulses(t, fx, 0.0, 0.2, bw=700.0)
    expected = 100.0 * 0.2 / np.pi / 700.0  # ∫ of one sine half-wave: A·T/π
    assert prop == pytest.approx(expected, rel=1e-4) and brake == pytest.approx(expected, rel=1e-4)
    assert fore_aft_impulses(t, fx, 0.0, 0.1, bw=700.0)[0] == pytest.approx(0.0, abs=1e-9)


def _points(t: np.ndarray, heel_down: float | None, toe_down: float | None) -> dict[str, np.ndarray]:
    def point(down):
        y = np.full_like(t, 0.01)
        if down is not None:
            y[t >= down] = -0.005
        return np.stack([np.zeros_like(t), y], axis=1)

    return {"heel": point(heel_down), "toe": point(toe_down)}


@pytest.mark.parametrize(
    ("heel", "toe", "lands"),
    [
        (0.100, 0.100 + 2 * FLAT_LANDING_S, "heel"),
        (0.100 + 2 * FLAT_LANDING_S, 0.100, "toe"),
        (0.100, 0.100 + 0.5 * FLAT_LANDING_S, "flat"),  # within the window: both at once
        (0.100, None, "heel"),
        (None, None, None),
    ],
)
def test_a_stance_lands_on_the_point_that_touches_first(heel, toe, lands) -> None:
    t = np.arange(0.0, 0.4, 1e-4)
    assert landing(t, _points(t, heel, toe), 0.102, 0.3) == lands


def test_the_comparison_puts_the_prosthetic_side_beside_the_intact_one() -> None:
    def stance(peak, time, prop, brake, heel):
        return {"stance_peak_bw": peak, "stance_time_s": time, "impulse_propulsive_bw_s": prop,
                "impulse_braking_bw_s": brake, "heel_first_fraction": heel}  # fmt: skip

    amputee = {"prosthetic_joint": "ankleR", "gait_verdict": "passed", "status": "completed",
               "stance_right": stance(2.26, 0.228, 0.0166, 0.0143, 0.0),
               "stance_left": stance(2.49, 0.257, 0.0185, 0.0209, 1.0)}  # fmt: skip
    left = {**amputee, "prosthetic_joint": "ankleL"}
    fell = {**amputee, "fell": True, "status": "fell", "gait_verdict": "failed", "gait_failures": ["fell"]}
    rows = [
        comparison.row(n, "ocp", "sach", s) for n, s in (("right", amputee), ("left", left), ("fell", fell))
    ]
    assert rows[0]["sides"]["prosthetic"]["stance_time_s"] == 0.228
    assert rows[1]["sides"]["prosthetic"]["stance_time_s"] == 0.257  # a left amputee: the left side
    md = comparison.sides_markdown(rows)
    assert (
        "| right | 2.26 / 2.49 BW | 0.228 / 0.257 s | 0.0166 / 0.0185 BW·s | 0.0143 / 0.0209 BW·s | 0 / 100 % |"
        in md
    )
    assert "| fell | — / — BW | — / — s |" in md  # a run that fell shows no measurement
