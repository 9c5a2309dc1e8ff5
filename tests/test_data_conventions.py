"""Anatomical ↔ model-convention angles: round trips and the signs a user can check by eye."""

from __future__ import annotations

import numpy as np

from pyorchestrate.data import conventions as cv

RNG = np.random.default_rng(4)


def test_anatomical_segment_round_trip() -> None:
    lean, hip, knee, ankle = (RNG.uniform(-40, 60, 200) for _ in range(4))
    seg = cv.anatomical_to_segments(lean, hip, knee, ankle)
    back = cv.segments_to_anatomical(*seg)
    for a, b in zip((lean, hip, knee, ankle), back, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_joint_segment_round_trip() -> None:
    phi_hat, th_h, th_k, th_a = (RNG.uniform(-1, 1, 50) for _ in range(4))
    segs = cv.segments_from_joints(phi_hat, th_h, th_k, th_a)
    for a, b in zip((th_h, th_k, th_a), cv.joints_from_segments(phi_hat, *segs), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    for a, b in zip(
        (th_h, th_k, th_a),
        cv.joints_anatomical_to_model(*cv.joints_model_to_anatomical(th_h, th_k, th_a)),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, atol=0)


def test_forward_trunk_lean_is_clockwise() -> None:
    phi = cv.trunk_lean_to_phi_hat(12.0)
    assert phi < 0
    head_dir = np.array([-np.sin(np.deg2rad(phi)), np.cos(np.deg2rad(phi))])  # hip→head axis (interfaces.md)
    assert head_dir[0] > 0  # the head is ahead of the hip: forward lean
    assert cv.phi_hat_to_trunk_lean(phi) == 12.0


def test_signs_of_flexion_and_dorsiflexion() -> None:
    # upright trunk, 30 deg hip flexion, 40 deg knee flexion, 10 deg dorsiflexion
    phi_hat, th, sh, ft = (np.deg2rad(v) for v in cv.anatomical_to_segments(0.0, 30.0, 40.0, 10.0))
    assert th > 0  # thigh swings forward: knee ahead of the hip, axis (sin φ, −cos φ)
    assert np.sin(th) > 0
    assert sh < th  # knee flexion brings the shank back relative to the thigh
    assert ft - sh > 0  # dorsiflexion = toes up relative to the shank
    # hip flexion is thigh relative to the trunk: leaning forward with the thigh vertical flexes the hip
    _, hip, _, _ = cv.segments_to_anatomical(cv.trunk_lean_to_phi_hat(20.0), 0.0, 0.0, 0.0)
    assert hip == 20.0
    # model knee angle is minus flexion
    assert cv.joints_anatomical_to_model(0, 40.0, 0)[1] == -40.0
