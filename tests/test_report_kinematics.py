"""Forward kinematics for the stick figure: standing height, sign conventions (docs/interfaces.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.report.kinematics import (
    DEFAULT_BODY_FMU,
    GEOMETRY_PARAMETERS,
    BodyGeometry,
    fmu_parameter_defaults,
    joint_positions,
    standing_q,
)

PARAMS = {
    "cHAT": 0.33,
    "lThigh[1]": 0.43,
    "lThigh[2]": 0.41,
    "lShank[1]": 0.44,
    "lShank[2]": 0.45,
    "heelX[1]": -0.05,
    "heelX[2]": -0.06,
    "heelY[1]": -0.07,
    "heelY[2]": -0.068,
    "toeX[1]": 0.21,
    "toeX[2]": 0.2,
    "toeY[1]": -0.07,
    "toeY[2]": -0.068,
}
GEOM = BodyGeometry.from_parameters(PARAMS)


def test_standing_pose_puts_hip_at_leg_length_plus_ankle_height():
    """All angles 0, hip at thigh + shank + ankle height: the sole is flat on y = 0 (within 1e-12 m)."""
    q = np.zeros(9)
    q[1] = PARAMS["lThigh[1]"] + PARAMS["lShank[1]"] - PARAMS["heelY[1]"]
    p = joint_positions(q, GEOM)
    assert p["heelR"][1] == pytest.approx(0.0, abs=1e-12)
    assert p["toeR"][1] == pytest.approx(0.0, abs=1e-12)
    assert p["kneeR"] == pytest.approx([0.0, q[1] - 0.43], abs=1e-12)
    assert p["ankleR"] == pytest.approx([0.0, 0.07], abs=1e-12)
    assert p["toeR"][0] == pytest.approx(0.21) and p["heelR"][0] == pytest.approx(-0.05)
    assert p["head"] == pytest.approx([0.0, q[1] + GEOM.l_hat])
    # standing_q stands on the longer leg so neither foot is below ground
    qs = standing_q(GEOM)
    ps = joint_positions(qs, GEOM)
    assert qs[1] == pytest.approx(max(GEOM.standing_hip_height))
    assert min(ps["heelR"][1], ps["heelL"][1]) == pytest.approx(0.0, abs=1e-12)
    assert ps["heelL"][1] >= -1e-12 and ps["heelR"][1] >= -1e-12


def test_positive_thigh_angle_puts_knee_in_front_of_hip():
    """φ_thigh > 0: thigh swings forward, knee ahead of the hip by l sin φ; forward lean φ_HAT < 0: head ahead."""
    q = standing_q(GEOM)
    q[3] = math.radians(30.0)  # thighR
    q[2] = math.radians(-10.0)  # HAT leaning forward
    p = joint_positions(q, GEOM)
    assert p["kneeR"][0] - p["hip"][0] == pytest.approx(0.43 * math.sin(math.radians(30)), rel=1e-12)
    assert p["kneeR"][1] == pytest.approx(q[1] - 0.43 * math.cos(math.radians(30)), rel=1e-12)
    assert p["head"][0] > p["hip"][0]
    assert p["kneeL"][0] == pytest.approx(p["hip"][0])  # left leg untouched


def test_foot_angle_positive_lifts_the_toe():
    """φ_foot > φ_shank (dorsiflexion) raises the toe and lowers the heel."""
    q = standing_q(GEOM)
    q[5] = math.radians(20.0)  # footR
    p = joint_positions(q, GEOM)
    assert p["toeR"][1] > 0.05 and p["heelR"][1] < 0.0


def test_vectorised_positions_match_single_poses():
    """(N, 9) input gives (N, 2) per point, equal to the pose-by-pose result."""
    rng = np.random.default_rng(1)
    qs = rng.normal(0.0, 0.5, (5, 9))
    batch = joint_positions(qs, GEOM)
    for i in range(5):
        single = joint_positions(qs[i], GEOM)
        for k, v in single.items():
            assert batch[k][i] == pytest.approx(v, abs=1e-14)
    assert batch["toeL"].shape == (5, 2)


def test_missing_or_bad_parameters_are_user_errors():
    bad = dict(PARAMS)
    del bad["lShank[2]"]
    with pytest.raises(UserError, match=r"lShank\[2\]"):
        BodyGeometry.from_parameters(bad)
    with pytest.raises(UserError, match="positive length"):
        BodyGeometry.from_parameters({**PARAMS, "lThigh[1]": -0.4})


@pytest.mark.skipif(not DEFAULT_BODY_FMU.is_file(), reason="fmus/Body.fmu not built (make fmus)")
def test_body_fmu_defaults_give_a_plausible_standing_height():
    """The Body FMU's defaults (70 kg, 1.75 m) stand with the hip 0.85-1.0 m up and the head 1.6-1.9 m up."""
    d = fmu_parameter_defaults(DEFAULT_BODY_FMU)
    assert all(n in d for n in GEOMETRY_PARAMETERS)
    g = BodyGeometry.from_parameters(d)
    p = joint_positions(standing_q(g), g)
    assert 0.85 < p["hip"][1] < 1.0
    assert 1.6 < p["head"][1] < 1.9
