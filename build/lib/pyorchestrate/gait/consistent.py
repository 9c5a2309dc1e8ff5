"""A hip-height reference consistent with the data's leg kinematics and ballistic flight.

During a leg's stance (vGRF > 0.05 BW in the data) the hip sits at that leg's kinematic height above its
lowest foot point (heel or toe on the ground); in flight the whole-body COM follows the parabola under
gravity that joins take-off and touch-down. The curve is fitted to the FMU's Fourier order.
"""

from __future__ import annotations

import math

import numpy as np

from pyorchestrate.data.fourier import FourierSeries, fit_fourier
from pyorchestrate.gait.reference import data_reference

G = 9.81
STANCE_BW = 0.05


def _segment_angles(speed: float, t: np.ndarray) -> np.ndarray:
    ref = data_reference(speed)
    return np.stack([s.value(t) for s in ref.segment_series().values()], axis=1)


def leg_height(phi: np.ndarray, p: dict[str, float], side: int) -> np.ndarray:
    """Hip height above the leg's lowest foot point (the hip height with that foot on the ground)."""
    th, sh, ft = (phi[:, 1], phi[:, 2], phi[:, 3]) if side == 1 else (phi[:, 4], phi[:, 5], phi[:, 6])
    heel = p[f"heelX[{side}]"] * np.sin(ft) + p[f"heelY[{side}]"] * np.cos(ft)
    toe = p[f"toeX[{side}]"] * np.sin(ft) + p[f"toeY[{side}]"] * np.cos(ft)
    return p[f"lThigh[{side}]"] * np.cos(th) + p[f"lShank[{side}]"] * np.cos(sh) - np.minimum(heel, toe)


def com_offset_y(phi: np.ndarray, p: dict[str, float]) -> np.ndarray:
    """Whole-body COM height minus hip height for segment angles phi (n, 7)."""
    hat, th_r, sh_r, ft_r, th_l, sh_l, ft_l = phi.T
    total = p["mHAT"]
    acc = p["mHAT"] * p["cHAT"] * np.cos(hat)
    for side, (th, sh, ft) in ((1, (th_r, sh_r, ft_r)), (2, (th_l, sh_l, ft_l))):
        lt, ls = p[f"lThigh[{side}]"], p[f"lShank[{side}]"]
        mt, ms, mf = p[f"mThigh[{side}]"], p[f"mShank[{side}]"], p[f"mFoot[{side}]"]
        knee = -lt * np.cos(th)
        ankle = knee - ls * np.cos(sh)
        foot = ankle + p[f"footComX[{side}]"] * np.sin(ft) + p[f"footComY[{side}]"] * np.cos(ft)
        acc = (
            acc + mt * (-p[f"cThigh[{side}]"] * np.cos(th)) + ms * (knee - p[f"cShank[{side}]"] * np.cos(sh))
        )
        acc = acc + mf * foot
        total += mt + ms + mf
    return acc / total


def consistent_hip_height(
    speed: float, body: dict[str, float], order: int = 6, n: int = 720
) -> FourierSeries:
    """Hip height (m) over one cycle: stance-leg kinematics in stance, ballistic COM in flight (Fourier fit)."""
    ref = data_reference(speed)
    period = ref.stride_time
    t = np.arange(n) * period / n
    phi = _segment_angles(speed, t)
    pct = np.arange(n) * 100.0 / n
    vgrf = np.interp(pct, ref.cycle.pct, ref.cycle.mean["vgrf"], period=100.0)
    stance_r = vgrf > STANCE_BW
    stance_l = np.roll(stance_r, n // 2)
    y_r, y_l = leg_height(phi, body, 1), leg_height(phi, body, 2)
    off = com_offset_y(phi, body)
    y = np.where(stance_r, y_r, np.where(stance_l, y_l, np.nan))
    ycom = y + off
    # ballistic COM in each flight interval (periodic wrap)
    flight = ~(stance_r | stance_l)
    idx = np.arange(n)
    start = [i for i in idx if flight[i] and not flight[i - 1]]
    for i0 in start:
        i1 = i0
        while flight[i1 % n]:
            i1 += 1
        a, b = (i0 - 1) % n, i1 % n
        dt = (i1 - (i0 - 1)) * period / n
        y1, y2 = ycom[a], ycom[b]
        v1 = (y2 - y1 + 0.5 * G * dt**2) / dt
        for k in range(i0, i1):
            s = (k - (i0 - 1)) * period / n
            ycom[k % n] = y1 + v1 * s - 0.5 * G * s * s
    y_hip = ycom - off
    fit = fit_fourier(t, y_hip, 2 * math.pi / period, order)
    return fit.series
