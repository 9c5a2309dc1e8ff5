"""Forward kinematics of the 7-segment body for drawing: joint, heel, toe and head positions from q.

Conventions are those of docs/interfaces.md and the Body model: q = (x_hip, y_hip, φ_HAT, φ_thighR,
φ_shankR, φ_footR, φ_thighL, φ_shankL, φ_footL); a leg segment's proximal→distal axis is l (sin φ, −cos φ);
the hip→head axis is (−sin φ_HAT, cos φ_HAT); a point (px, py) of the foot frame (origin at the ankle, x to
the toe) is at ankle + R(φ_foot) (px, py) in the world. The Body has no head parameter, so the head is drawn
at `l_hat` from the hip along the HAT axis (de Leva's hip→vertex length, see `BodyGeometry.l_hat`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pyorchestrate import resources
from pyorchestrate.errors import UserError
from pyorchestrate.running.body import BODY_MASSES

#: the project's built Body FMU (pyorchestrate.resources.fmu_dir(), read when this module is imported) (defaults come from its modelDescription when a run lacks parameters)
DEFAULT_BODY_FMU = resources.fmu("Body")
#: body parameters the drawing needs (FMI names, [1] = right, [2] = left)
GEOMETRY_PARAMETERS: tuple[str, ...] = (
    "cHAT",
    *(f"{n}[{i}]" for n in ("lThigh", "lShank", "heelX", "heelY", "toeX", "toeY") for i in (1, 2)),
)
MASS_PARAMETERS: tuple[str, ...] = BODY_MASSES
#: the positions `joint_positions` returns, in drawing order
POINTS: tuple[str, ...] = (
    "hip",
    "head",
    "kneeR",
    "ankleR",
    "heelR",
    "toeR",
    "kneeL",
    "ankleL",
    "heelL",
    "toeL",
)


@functools.cache
def head_to_com_ratio() -> float:
    """de Leva hip→vertex length over the HAT COM distance (male 1.75 m reference): draws the head from cHAT."""
    from pyorchestrate.data.anthropometry import subject_parameters

    s = subject_parameters(mass=70.0, height=1.75, sex="male")
    return s.geometry["lHAT"] / s.parameters["cHAT"]


@dataclass(frozen=True)
class BodyGeometry:
    """Segment lengths and foot points (m) per side [R, L], and the drawn hip→head distance."""

    l_thigh: tuple[float, float]
    l_shank: tuple[float, float]
    heel: tuple[tuple[float, float], tuple[float, float]]  # (x, y) in the foot frame, per side
    toe: tuple[tuple[float, float], tuple[float, float]]
    l_hat: float

    @property
    def ankle_height(self) -> tuple[float, float]:
        """Ankle height above a flat sole at neutral ankle (−heelY), per side."""
        return (-self.heel[0][1], -self.heel[1][1])

    @property
    def standing_hip_height(self) -> tuple[float, float]:
        """Hip height with the leg straight and the sole flat on the ground (lThigh + lShank + ankle height)."""
        return tuple(self.l_thigh[i] + self.l_shank[i] + self.ankle_height[i] for i in (0, 1))  # type: ignore[return-value]

    @classmethod
    def from_parameters(cls, p: Mapping[str, float], l_hat: float | None = None) -> BodyGeometry:
        """From Body parameters named as in the FMU (`lThigh[1]`, ...); missing names raise UserError."""
        missing = [n for n in GEOMETRY_PARAMETERS if n not in p]
        if missing:
            raise UserError(f"body parameters: missing {', '.join(missing)} (Body FMU names expected)")
        v = {n: float(p[n]) for n in GEOMETRY_PARAMETERS}
        bad = [n for n, x in v.items() if not math.isfinite(x)]
        if bad:
            raise UserError(f"body parameters: {bad[0]} = {v[bad[0]]} is not finite")
        for n in ("lThigh", "lShank"):
            for i in (1, 2):
                if v[f"{n}[{i}]"] <= 0:
                    raise UserError(
                        f"body parameters: {n}[{i}] = {v[f'{n}[{i}]']:g} m; a positive length expected"
                    )
        return cls(
            l_thigh=(v["lThigh[1]"], v["lThigh[2]"]),
            l_shank=(v["lShank[1]"], v["lShank[2]"]),
            heel=((v["heelX[1]"], v["heelY[1]"]), (v["heelX[2]"], v["heelY[2]"])),
            toe=((v["toeX[1]"], v["toeY[1]"]), (v["toeX[2]"], v["toeY[2]"])),
            l_hat=float(l_hat) if l_hat is not None else v["cHAT"] * head_to_com_ratio(),
        )


def fmu_parameter_defaults(fmu: str | Path = DEFAULT_BODY_FMU) -> dict[str, float]:
    """Start values of every Real parameter in an FMU's modelDescription (e.g. the Body's segment data)."""
    from fmpy import read_model_description

    path = Path(fmu)
    if not path.is_file():
        raise UserError(f"{path}: FMU not found (run `make fmus` to build the Body defaults)")
    md = read_model_description(str(path))
    out: dict[str, float] = {}
    for var in md.modelVariables:
        if var.causality == "parameter" and var.type == "Real" and var.start is not None:
            out[var.name] = float(var.start)
    return out


def _segment(phi: np.ndarray, length: float) -> np.ndarray:
    """Proximal→distal vector of a leg segment: l (sin φ, −cos φ), shape (..., 2)."""
    return length * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)


def _foot_point(phi: np.ndarray, point: tuple[float, float]) -> np.ndarray:
    """Ankle→point vector of a foot-frame point rotated by φ_foot, shape (..., 2)."""
    px, py = point
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * px - s * py, s * px + c * py], axis=-1)


def joint_positions(q: ArrayLike, geom: BodyGeometry) -> dict[str, np.ndarray]:
    """World (x, y) of hip, head, knees, ankles, heels and toes for q of shape (9,) or (N, 9); each (…, 2)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 9:
        raise ValueError(f"q must have 9 coordinates in its last axis, got shape {q.shape}")
    hip = q[..., 0:2]
    phi_hat = q[..., 2]
    out = {"hip": hip, "head": hip + geom.l_hat * np.stack([-np.sin(phi_hat), np.cos(phi_hat)], axis=-1)}
    for side, (k, suffix) in enumerate(((3, "R"), (6, "L"))):
        knee = hip + _segment(q[..., k], geom.l_thigh[side])
        ankle = knee + _segment(q[..., k + 1], geom.l_shank[side])
        out[f"knee{suffix}"] = knee
        out[f"ankle{suffix}"] = ankle
        out[f"heel{suffix}"] = ankle + _foot_point(q[..., k + 2], geom.heel[side])
        out[f"toe{suffix}"] = ankle + _foot_point(q[..., k + 2], geom.toe[side])
    return {name: out[name] for name in POINTS}


def standing_q(geom: BodyGeometry, x_hip: float = 0.0) -> np.ndarray:
    """The upright pose (all angles 0): the longer leg's sole flat on y = 0, the shorter leg's foot just above."""
    q = np.zeros(9)
    q[0] = x_hip
    q[1] = max(geom.standing_hip_height)
    return q
