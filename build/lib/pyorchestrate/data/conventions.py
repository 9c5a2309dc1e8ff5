"""The one place that maps anatomical angles to the models' convention and back (docs/interfaces.md).

Model convention (every Modelica model, every FMU): world x forward, y up; angles counter-clockwise positive
seen from the subject's right side. Leg segment angles φ (thigh, shank, foot) are measured from the downward
vertical (φ > 0: distal end ahead of the proximal joint; foot: toes up from the neutral foot). φ_HAT is
measured from the upward vertical, so forward trunk lean is CLOCKWISE: φ_HAT = −lean. Relative joint angles
θ = φ_child − φ_parent (hip: thigh − HAT, knee: shank − thigh, ankle: foot − shank).

Anatomical angles (degrees in data files): hip flexion = +θ_hip, knee flexion = −θ_knee, ankle
dorsiflexion = +θ_ankle, trunk forward lean = −φ_HAT. The hip angle here is the thigh relative to the
HAT (trunk), because the model has one rigid HAT; a lab's pelvis-relative hip flexion differs from it by
(trunk lean − pelvic tilt).

All functions are linear, work elementwise on floats or numpy arrays (samples or Fourier coefficient
vectors alike) and keep the unit of their inputs (degrees in, degrees out; radians in, radians out).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: Joint order of every 6-vector (theta[6], tau0[6], a0[6], ...): docs/interfaces.md.
JOINTS: tuple[str, ...] = ("hipR", "kneeR", "ankleR", "hipL", "kneeL", "ankleL")
#: Segment-angle order of q[3..9] (q[1..2] are x_hip, y_hip).
SEGMENTS: tuple[str, ...] = ("HAT", "thighR", "shankR", "footR", "thighL", "shankL", "footL")


def _arr(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=float)


def trunk_lean_to_phi_hat(trunk_lean: ArrayLike) -> np.ndarray:
    """Anatomical forward trunk lean (+ forward) → model φ_HAT (CCW from upward vertical): φ_HAT = −lean."""
    return -_arr(trunk_lean)


def phi_hat_to_trunk_lean(phi_hat: ArrayLike) -> np.ndarray:
    """Model φ_HAT → anatomical forward trunk lean (+ forward): lean = −φ_HAT."""
    return -_arr(phi_hat)


def joints_anatomical_to_model(
    hip_flexion: ArrayLike, knee_flexion: ArrayLike, ankle_dorsiflexion: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Anatomical (hip flexion +, knee flexion +, ankle dorsiflexion +) → model θ_hip, θ_knee, θ_ankle."""
    return _arr(hip_flexion), -_arr(knee_flexion), _arr(ankle_dorsiflexion)


def joints_model_to_anatomical(
    theta_hip: ArrayLike, theta_knee: ArrayLike, theta_ankle: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model θ_hip, θ_knee, θ_ankle → anatomical hip flexion, knee flexion, ankle dorsiflexion."""
    return _arr(theta_hip), -_arr(theta_knee), _arr(theta_ankle)


def segments_from_joints(
    phi_hat: ArrayLike, theta_hip: ArrayLike, theta_knee: ArrayLike, theta_ankle: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model joint angles → absolute leg segment angles (φ_thigh, φ_shank, φ_foot) down the chain."""
    phi_thigh = _arr(phi_hat) + _arr(theta_hip)
    phi_shank = phi_thigh + _arr(theta_knee)
    phi_foot = phi_shank + _arr(theta_ankle)
    return phi_thigh, phi_shank, phi_foot


def joints_from_segments(
    phi_hat: ArrayLike, phi_thigh: ArrayLike, phi_shank: ArrayLike, phi_foot: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Absolute segment angles → model joint angles θ = φ_child − φ_parent (hip, knee, ankle)."""
    return (
        _arr(phi_thigh) - _arr(phi_hat),
        _arr(phi_shank) - _arr(phi_thigh),
        _arr(phi_foot) - _arr(phi_shank),
    )


def anatomical_to_segments(
    trunk_lean: ArrayLike, hip_flexion: ArrayLike, knee_flexion: ArrayLike, ankle_dorsiflexion: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Anatomical trunk lean and joint angles → model (φ_HAT, φ_thigh, φ_shank, φ_foot)."""
    phi_hat = trunk_lean_to_phi_hat(trunk_lean)
    th = joints_anatomical_to_model(hip_flexion, knee_flexion, ankle_dorsiflexion)
    return (phi_hat, *segments_from_joints(phi_hat, *th))


def segments_to_anatomical(
    phi_hat: ArrayLike, phi_thigh: ArrayLike, phi_shank: ArrayLike, phi_foot: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Model (φ_HAT, φ_thigh, φ_shank, φ_foot) → anatomical (trunk lean, hip, knee flexion, dorsiflexion)."""
    th = joints_from_segments(phi_hat, phi_thigh, phi_shank, phi_foot)
    return (phi_hat_to_trunk_lean(phi_hat), *joints_model_to_anatomical(*th))


def file_segment_to_model(angle: ArrayLike) -> np.ndarray:
    """A data file's thigh/shank/foot angle (+ = distal end ahead / toes up) → model φ: same sign, same zero.

    Kept as a named identity so that every sign decision is visible in this module.
    """
    return _arr(angle)
