"""The pelvis residual channels (force x, force y, HAT moment) as the body applied them (`resApplied`):
peak, mean and RMS of each, and the work each does per stride. A runner that stands on its own needs none.

Work of a channel is ∫ F·v dt with the velocity of the coordinate it acts on (x_hip, y_hip, φ_HAT).
"""

from __future__ import annotations

import math

import numpy as np

from pyorchestrate.compat import trapezoid

CHANNELS = (("fx", "N", 0), ("fy", "N", 1), ("mz", "N.m", 2))


def channels(
    t: np.ndarray,
    res: np.ndarray,
    qd: np.ndarray | None,
    bw: float | None,
    window: tuple[float, float, int] | None,
    t_start: float,
) -> dict:
    """Per channel over the strides after the first (from `t_start`, the whole run if it ends before):
    peak |value|, mean, RMS (and in body weights for forces); work per stride over the whole strides in
    `window` = (start, end, n)."""
    sel = t >= t_start - 1e-12
    if sel.sum() < 2:
        sel = np.ones_like(t, dtype=bool)
    out: dict = {}
    net = 0.0
    have_work = window is not None and qd is not None
    for name, unit, j in CHANNELS:
        x, tt = res[sel, j], t[sel]
        dur = float(tt[-1] - tt[0]) if tt.size > 1 else 0.0
        ch: dict = {"unit": unit, "peak": float(np.max(np.abs(x))) if x.size else None}
        ch["mean"] = float(trapezoid(x, tt) / dur) if dur > 0 else None
        ch["rms"] = float(math.sqrt(trapezoid(x * x, tt) / dur)) if dur > 0 else None
        if unit == "N" and bw:
            ch["peak_bw"] = ch["peak"] / bw if ch["peak"] is not None else None
            ch["mean_bw"] = ch["mean"] / bw if ch["mean"] is not None else None
        ch["work_J_per_stride"] = None
        if have_work:
            a, b, n = window
            w = (t >= a) & (t <= b)
            ch["work_J_per_stride"] = float(trapezoid(res[w, j] * qd[w, j], t[w])) / n
            net += ch["work_J_per_stride"]
        out[name] = ch
    out["net_work_J_per_stride"] = net if have_work else None
    return out


def legacy_sizes(t: np.ndarray, res: np.ndarray, bw: float | None, t_start: float) -> dict:
    """Resultant force |(Fx, Fy)| peak and RMS over the whole run, its peak over the strides after the
    first, and the moment's peak and RMS (the sizes the GA objectives use)."""
    f2 = res[:, 0] ** 2 + res[:, 1] ** 2
    dur = float(t[-1] - t[0]) if t.size > 1 else 0.0
    out: dict = {"body_weight_N": bw}
    if dur <= 0:
        out.update(residual_peak_N=None, residual_rms_N=None, residual_peak_bw=None)
        return out
    peak = float(math.sqrt(f2.max()))
    out.update(
        residual_peak_N=peak,
        residual_rms_N=math.sqrt(max(float(trapezoid(f2, t)) / dur, 0.0)),
        residual_peak_bw=peak / bw if bw else None,
        residual_torque_peak_Nm=float(np.abs(res[:, 2]).max()),
        residual_torque_rms_Nm=math.sqrt(max(float(trapezoid(res[:, 2] ** 2, t)) / dur, 0.0)),
    )
    steady = f2[t >= t_start - 1e-12]
    if steady.size:
        s = math.sqrt(float(steady.max()))
        out.update(residual_peak_steady_N=s, residual_peak_steady_bw=s / bw if bw else None)
    return out
