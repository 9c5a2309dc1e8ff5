"""Tracking errors of the 7 segment angles (Eq. 4) and of a prosthetic ankle (Eq. 7), two ways.

*Clock-aligned*: the model against the controller's reference at the same time (what the controller
tracks; the paper's Eq. 4 / Eq. 7), trapezoidal ∫ over the communication points after the first stride.
*Strike-aligned*: each stride of a foot (strike to strike) is normalised to 0-100 % and compared with the
reference at the same % of its cycle, so a runner that lands late is charged for it (the reference's 0 %
is the right foot strike, the left foot's strike is at 50 %). The HAT and the right leg are aligned on
right strikes, the left leg on left strikes.

Reference segment angles are built down the chain from the HAT reference and the joint references:
φ_thigh = φ_HAT + θ_hip, φ_shank = φ_thigh + θ_knee, φ_foot = φ_shank + θ_ankle.
"""

from __future__ import annotations

import math

import numpy as np

from pyorchestrate.compat import trapezoid
from pyorchestrate.data.conventions import JOINTS, SEGMENTS

#: segment columns (of the 7) aligned on each foot's strikes
RIGHT_ALIGNED = (0, 1, 2, 3)
LEFT_ALIGNED = (4, 5, 6)


def reference_segments(hat: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
    """Reference segment angles (rows × 7) down the chain from the HAT and joint references (rad)."""
    r = np.empty((hat.shape[0], 7))
    r[:, 0] = hat
    r[:, 1] = hat + theta_ref[:, 0]
    r[:, 2] = r[:, 1] + theta_ref[:, 1]
    r[:, 3] = r[:, 2] + theta_ref[:, 2]
    r[:, 4] = hat + theta_ref[:, 3]
    r[:, 5] = r[:, 4] + theta_ref[:, 4]
    r[:, 6] = r[:, 5] + theta_ref[:, 5]
    return r


def _trapz_mean_sq(t: np.ndarray, e2: np.ndarray) -> tuple[np.ndarray, float]:
    """(∫ e² dt per column, duration) by the trapezoidal rule."""
    if t.size < 2:
        return np.zeros(e2.shape[1:]), 0.0
    return trapezoid(e2, t, axis=0), float(t[-1] - t[0])


def clock_aligned(
    t: np.ndarray, seg: np.ndarray, ref: np.ndarray, t_start: float, use_hat: bool = True
) -> dict:
    """Eq. 4 from `t_start` (whole run if it ends before): RMS per segment and overall (deg)."""
    sel = t >= t_start - 1e-12
    note = None
    if sel.sum() < 2:
        sel, note = np.ones_like(t, dtype=bool), "run shorter than the skipped first stride: whole run"
        t_from = None
    else:
        t_from = t_start
    integ, dur = _trapz_mean_sq(t[sel], (ref[sel] - seg[sel]) ** 2)
    if dur <= 0:
        return {"tracking_rms_deg": None, "eq4_integral_rad2s": None, "metrics_from_s": None, "note": note}
    segs = [k for k, s in enumerate(SEGMENTS) if use_hat or s != "HAT"]
    rms = np.degrees(np.sqrt(np.maximum(integ, 0.0) / dur))
    per = {SEGMENTS[k]: float(rms[k]) for k in segs}
    per["overall"] = float(math.sqrt(np.mean([rms[k] ** 2 for k in segs])))
    return {
        "tracking_rms_deg": per,
        "eq4_integral_rad2s": float(integ[segs].sum()),
        "metrics_from_s": t_from,
        "note": note,
    }


def _periodic_lookup(cycle_phase: np.ndarray, values: np.ndarray):
    """A function phase (cycles) → values, from samples of a periodic reference at known clock phases."""
    ph = np.mod(cycle_phase, 1.0)
    order = np.argsort(ph, kind="stable")
    ph, v = ph[order], values[order]
    ph = np.r_[ph[-1] - 1.0, ph, ph[0] + 1.0]
    v = np.concatenate([v[-1:], v, v[:1]], axis=0)

    def at(p: np.ndarray) -> np.ndarray:
        p = np.mod(p, 1.0)
        return np.stack([np.interp(p, ph, v[:, j]) for j in range(v.shape[1])], axis=1)

    return at


def strike_aligned(
    t: np.ndarray,
    seg: np.ndarray,
    ref: np.ndarray,
    clock_phase: np.ndarray,
    strikes_right: np.ndarray,
    strikes_left: np.ndarray,
    t_start: float,
    use_hat: bool = True,
    strike_phase: tuple[float, float] = (0.0, 0.5),
) -> dict | None:
    """RMS per segment and overall (deg) with each stride normalised strike to strike (module doc).
    `clock_phase` is the controller's gait phase of each sample in cycles (0 = the data's right strike).
    `strike_phase` is where the reference puts each foot's strike (cycles; the data's: right 0, left 0.5).
    Only whole strides that start at or after `t_start` count; None if a foot has none."""
    ref_at = _periodic_lookup(clock_phase, ref)
    sq = np.zeros(7)
    dur = np.zeros(7)
    for cols, strikes, offset in (
        (RIGHT_ALIGNED, strikes_right, strike_phase[0]),
        (LEFT_ALIGNED, strikes_left, strike_phase[1]),
    ):
        s = np.asarray(strikes, dtype=float)
        s = s[s >= t_start - 1e-12]
        if len(s) < 2:
            return None
        for a, b in zip(s[:-1], s[1:], strict=True):
            sel = (t >= a) & (t <= b)
            tt = t[sel]
            if tt.size < 2:
                continue
            r = ref_at((tt - a) / (b - a) + offset)
            e2 = (r[:, list(cols)] - seg[sel][:, list(cols)]) ** 2
            integ, d = _trapz_mean_sq(tt, e2)
            sq[list(cols)] += integ
            dur[list(cols)] += d
    if not (dur > 0).all():
        return None
    segs = [k for k, s in enumerate(SEGMENTS) if use_hat or s != "HAT"]
    rms = np.degrees(np.sqrt(sq / dur))
    per = {SEGMENTS[k]: float(rms[k]) for k in segs}
    per["overall"] = float(math.sqrt(np.mean([rms[k] ** 2 for k in segs])))
    return per


def ankle_clock_aligned(t: np.ndarray, theta: np.ndarray, theta_ref: np.ndarray, t_start: float) -> dict:
    """Eq. 7: RMS (deg) of the prosthetic ankle against the normal ankle reference, clock-aligned."""
    sel = t >= t_start - 1e-12
    if sel.sum() < 2:
        sel = np.ones_like(t, dtype=bool)
    integ, dur = _trapz_mean_sq(t[sel], ((theta_ref - theta)[sel]) ** 2)
    if dur <= 0:
        return {"ankle_rms_deg": None, "eq7_integral_rad2s": None}
    v = float(integ)
    return {"ankle_rms_deg": math.degrees(math.sqrt(max(v, 0.0) / dur)), "eq7_integral_rad2s": v}


def joint_name(joint: int) -> str:
    return JOINTS[joint - 1]
