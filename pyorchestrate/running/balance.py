"""Impulse balance and joint work: the physics checks of a run.

Over whole strides the vertical impulse of all external forces (both GRFs, the pelvis residual, gravity;
trapezoid over the samples) must equal the change of the body's vertical momentum; the mismatch per
body weight × time is 0 for consistent physics sampled finely enough.
"""

from __future__ import annotations

import numpy as np

from pyorchestrate.compat import trapezoid

IMPULSE_LIMIT = 0.02  # impulse-momentum mismatch allowed, as a fraction of body weight x time


def impulse(
    t: np.ndarray, fy: np.ndarray, momentum_y: np.ndarray | None, bw: float | None, window
) -> dict[str, float | None]:
    """`fy`: the summed vertical external forces except gravity; `window` = (start, end, n) of whole
    strides. Returns impulse_error_bw and mean_vertical_force_bw (1 for a periodic gait)."""
    none = {"impulse_error_bw": None, "mean_vertical_force_bw": None}
    if window is None or not bw:
        return none
    a, b, _ = window
    sel = (t >= a) & (t <= b)
    tt = t[sel]
    if tt.size < 2:
        return none
    duration = float(tt[-1] - tt[0])
    f_int = float(trapezoid(fy[sel], tt))
    out: dict[str, float | None] = {
        "mean_vertical_force_bw": f_int / (bw * duration),
        "impulse_error_bw": None,
    }
    if momentum_y is not None:
        p = momentum_y[sel]
        out["impulse_error_bw"] = (f_int - bw * duration - float(p[-1] - p[0])) / (bw * duration)
    return out


def joint_work(tau: np.ndarray, theta: np.ndarray) -> tuple[float, float, float]:
    """(net, absorbed, returned) work (J) of a joint torque over consecutive samples, as ∫ τ dθ with the
    trapezoid rule in θ. Integrating τ·θ̇ in time instead aliases the fast ankle rattle at a range stop
    (1 ms samples): a conservative spring then seems to absorb energy; ∫ τ dθ closes to round-off."""
    tau, theta = np.asarray(tau, dtype=float), np.asarray(theta, dtype=float)
    if tau.size < 2:
        return 0.0, 0.0, 0.0
    dw = 0.5 * (tau[1:] + tau[:-1]) * np.diff(theta)
    return float(dw.sum()), float(-dw[dw < 0].sum()), float(dw[dw > 0].sum())


def ankle_work(t: np.ndarray, tau: np.ndarray, theta: np.ndarray, window) -> dict[str, float | None]:
    """Energy a (prosthetic) ankle absorbs and returns per stride (J) over the whole strides in `window`."""
    none = {"net_J_per_stride": None, "stored_J_per_stride": None, "returned_J_per_stride": None}
    if window is None:
        return none
    a, b, n = window
    sel = (t >= a) & (t <= b)
    net, absorbed, returned = joint_work(tau[sel], theta[sel])
    return {
        "net_J_per_stride": net / n,
        "stored_J_per_stride": absorbed / n,
        "returned_J_per_stride": returned / n,
        "strides_used": n,
    }


def joint_torques(
    t: np.ndarray, tau: np.ndarray, mass_kg: float | None, window, prosthetic_joints: tuple[int, ...] = ()
) -> dict:
    """Joint-torque sizes over the whole strides in `window`, per body mass: peak |τ| and RMS per joint
    (N·m/kg), and the effort, the mean over the healthy joints of (τ/m)² ((N·m/kg)²) — the term that keeps
    an optimiser from buying tracking with a stiff servo."""
    from pyorchestrate.data.conventions import JOINTS

    none = {"joint_torque_peak_Nm_per_kg": None, "joint_torque_rms_Nm_per_kg": None, "torque_effort": None}
    if window is None or not mass_kg:
        return none
    a, b, _ = window
    sel = (t >= a) & (t <= b)
    if np.count_nonzero(sel) < 2:
        return none
    tt, x = t[sel], np.asarray(tau, dtype=float)[sel] / mass_kg
    ms = trapezoid(x * x, tt, axis=0) / float(tt[-1] - tt[0])
    healthy = [j - 1 for j in range(1, len(JOINTS) + 1) if j not in prosthetic_joints]
    return {
        "joint_torque_peak_Nm_per_kg": {n: float(np.max(np.abs(x[:, k]))) for k, n in enumerate(JOINTS)},
        "joint_torque_rms_Nm_per_kg": {n: float(np.sqrt(ms[k])) for k, n in enumerate(JOINTS)},
        "torque_effort": float(np.mean(ms[healthy])),
    }
