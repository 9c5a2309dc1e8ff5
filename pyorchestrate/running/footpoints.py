"""The Body's ground-contact points (heel and toe of each foot) from its coordinates: where each point is,
how deep it sinks below the ground (y = 0) and how far it slides while it is loaded.

The Body FMU does not output its contact points; their positions follow from q and the Body's segment
lengths and foot points (the same kinematics as the Body's `pcx`, `pcy`): point = hip + thigh + shank +
R(φ_foot)·(x, y)_foot. A point is loaded while it is below the ground (the Body's Hunt-Crossley force acts
only on penetration).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

#: the Body's contact points per foot, in its order (heel, toe)
POINTS = ("heel", "toe")
#: the Body parameters the contact points need ([1] right, [2] left)
GEOMETRY = tuple(f"{n}[{i}]" for n in ("lThigh", "lShank", "heelX", "heelY", "toeX", "toeY") for i in (1, 2))


@dataclass(frozen=True)
class FootGeometry:
    """Per side (0 right, 1 left): thigh and shank length (m), heel and toe point (x, y) in the foot frame."""

    l_thigh: tuple[float, float]
    l_shank: tuple[float, float]
    heel: tuple[tuple[float, float], tuple[float, float]]
    toe: tuple[tuple[float, float], tuple[float, float]]

    @classmethod
    def from_getter(cls, get: Callable[[str], float | None], body: str = "body") -> FootGeometry | None:
        """From a getter of "body.lThigh[1]", ... (`body` "" for bare names); None if one is missing."""
        v = {n: get(f"{body}.{n}" if body else n) for n in GEOMETRY}
        if any(x is None for x in v.values()):
            return None
        f: Mapping[str, float] = {k: float(x) for k, x in v.items()}  # type: ignore[arg-type]
        return cls(
            (f["lThigh[1]"], f["lThigh[2]"]),
            (f["lShank[1]"], f["lShank[2]"]),
            ((f["heelX[1]"], f["heelY[1]"]), (f["heelX[2]"], f["heelY[2]"])),
            ((f["toeX[1]"], f["toeY[1]"]), (f["toeX[2]"], f["toeY[2]"])),
        )


def contact_points(q: np.ndarray, geom: FootGeometry, side: int) -> dict[str, np.ndarray]:
    """World (x, y) of the heel and toe point of foot `side` (0 right, 1 left) for q (N, 9): each (N, 2)."""
    q = np.asarray(q, dtype=float)
    k = 3 + 3 * side
    thigh, shank, foot = q[:, k], q[:, k + 1], q[:, k + 2]
    ax = q[:, 0] + geom.l_thigh[side] * np.sin(thigh) + geom.l_shank[side] * np.sin(shank)
    ay = q[:, 1] - geom.l_thigh[side] * np.cos(thigh) - geom.l_shank[side] * np.cos(shank)
    c, s = np.cos(foot), np.sin(foot)
    out = {}
    for name, (px, py) in (("heel", geom.heel[side]), ("toe", geom.toe[side])):
        out[name] = np.stack([ax + c * px - s * py, ay + s * px + c * py], axis=1)
    return out


def stance_contact(t: np.ndarray, point: np.ndarray, a: float, b: float) -> tuple[float, float]:
    """(penetration, slip) in mm of one contact point over the stance [a, b]: its largest depth below the
    ground while loaded, and the horizontal distance it travels while loaded (Σ |Δx| over consecutive
    loaded samples)."""
    sel = (t >= a) & (t <= b)
    x, y = point[sel, 0], point[sel, 1]
    loaded = y < 0.0
    if not loaded.any():
        return 0.0, 0.0
    pen = float(-y[loaded].min())
    both = loaded[1:] & loaded[:-1]
    slip = float(np.abs(np.diff(x))[both].sum())
    return 1000.0 * pen, 1000.0 * slip
