"""One summary of a running trajectory: every gait metric computed by its one definition.

The co-simulation master, the quick evaluator of the monolithic FMUs, the optimiser's objectives, the
study and the report all read these keys (their labels and units are in `pyorchestrate.running.schema`).
"""

from __future__ import annotations

import math

import numpy as np

from pyorchestrate.compat import trapezoid
from pyorchestrate.running import (
    balance,
    contacts,
    footpoints,
    grf,
    pace,
    perturbation,
    residuals,
    stance,
    tracking,
)
from pyorchestrate.running.body import mass_from_weight
from pyorchestrate.running.gates import gait_lost, verdict
from pyorchestrate.running.trajectory import RunInfo, Trajectory


def fall(tr: Trajectory, info: RunInfo) -> dict:
    """fell / fall_time / fall_reason by the run's fall rule."""
    y, phi = tr.q[:, 1], tr.q[:, 2]
    thr = info.fall_rule.threshold(float(y[0]))
    i = info.fall_rule.first(y, phi, thr)
    if i is None:
        return {"fell": False, "fall_time": None, "fall_reason": None}
    return {
        "fell": True,
        "fall_time": float(tr.t[i]),
        "fall_reason": info.fall_rule.reason(float(y[i]), float(phi[i]), thr),
    }


def _strike_phase(tr: Trajectory, strikes: np.ndarray, info: RunInfo, offset: float) -> float | None:
    """Mean phase (% of the cycle, + late) of the strikes after the first against the reference's strike of
    that foot (`offset`, cycles; the data's: right 0 %, left 50 %) on the controller's clock, wrapped to
    [-50, 50)."""
    ts = np.asarray(strikes[1:], dtype=float)
    shift = None if tr.phase_shift is None else np.interp(ts, tr.t, tr.phase_shift)
    ph = info.clock_phase(ts, shift)
    if ph is None or len(ph) == 0:
        return None
    return 100.0 * float(np.mean((ph - offset + 0.5) % 1.0 - 0.5))


def stance_range(t: np.ndarray, theta: np.ndarray, vgrf_N: np.ndarray, window) -> float | None:
    """Range (deg, max − min) of an ankle angle while its foot is in stance (`contacts.in_stance`), whole
    strides: a SACH foot's is about 15-20°."""
    a, b, _ = window
    sel = (t >= a) & (t <= b) & contacts.in_stance(vgrf_N)
    if not np.any(sel):
        return None
    return float(np.degrees(np.max(theta[sel]) - np.min(theta[sel])))


def intact_grf_peak(out: dict, prosthetic_joints: tuple[int, ...]) -> float | None:
    """Largest stance vertical GRF peak (BW) of the foot, or feet, without a prosthesis, over every
    complete stance of the run: the load an amputee's intact side carries (literature: about 2.5-3 BW)."""
    sides = [side for side, j in (("right", 3), ("left", 6)) if j not in prosthetic_joints]
    vals = [(out.get(f"stance_{s}") or {}).get("stance_peak_max_bw") for s in sides]
    vals = [v for v in vals if v is not None]
    return max(vals) if vals else None


def prosthetic_ankle(tr: Trajectory, info: RunInfo, t_start: float, window) -> dict:
    """The prosthetic ankle's metrics: Eq. 7 against the normal ankle reference, its work per stride and
    its stance range (the first prosthetic ankle of `info`; Eq. 7's keys None without one)."""
    t, out = tr.t, {}
    for j in info.prosthetic_joints:
        if j in (3, 6) and tr.theta is not None and tr.theta_ref is not None:
            out.update(tracking.ankle_clock_aligned(t, tr.theta[:, j - 1], tr.theta_ref[:, j - 1], t_start))
            out["prosthetic_joint"] = tracking.joint_name(j)
            if tr.tau is not None:
                out["ankle_work"] = balance.ankle_work(t, tr.tau[:, j - 1], tr.theta[:, j - 1], window)
            grf_side = tr.grf_r if j == 3 else tr.grf_l
            if grf_side is not None and window is not None:
                out["ankle_stance_range_deg"] = stance_range(t, tr.theta[:, j - 1], grf_side[:, 1], window)
            return out
    return {"ankle_rms_deg": None, "eq7_integral_rad2s": None}


def _clock_tracking(tr: Trajectory, info: RunInfo, t_start: float, out: dict):
    """Clock-aligned tracking (Eq. 4) into `out`; returns the reference segment angles (or None) and
    whether the HAT is tracked."""
    t, seg = tr.t, tr.q[:, 2:9]
    use_hat = info.reference is not None or tr.hat_ref is not None
    ref = None
    if info.reference is not None:
        ref = np.asarray(info.reference(t), dtype=float).reshape(len(t), 7)
    elif tr.theta_ref is not None:
        ref = tracking.reference_segments(tr.hat_ref if tr.hat_ref is not None else seg[:, 0], tr.theta_ref)
    note = None if use_hat else "no HAT reference: HAT left out of Eq. 4"
    if ref is not None and t.size > 1:
        tk = tracking.clock_aligned(t, seg, ref, t_start, use_hat)
        out["tracking_rms_deg"] = tk["tracking_rms_deg"]
        out["eq4_integral_rad2s"] = tk["eq4_integral_rad2s"]
        out["metrics_from_s"] = tk["metrics_from_s"]
        note = "; ".join(n for n in (note, tk["note"]) if n) or None
    else:
        out.update(tracking_rms_deg=None, eq4_integral_rad2s=None, metrics_from_s=None)
        note = note or "no reference angles recorded"
    out["tracking_note"] = note
    return ref, use_hat


def _contacts(tr: Trajectory, info: RunInfo, out: dict):
    """Strikes, strides, double contacts and contacts per stride into `out`; returns the Strides (or None)."""
    t = tr.t
    vgrf_l = tr.grf_l[:, 1] if tr.grf_l is not None else None
    if tr.grf_r is None:
        out.update(strides=None, right_foot_strikes_s=None, double_contacts=None)
        return None
    st = contacts.strides(t, tr.grf_r[:, 1], vgrf_l, info.clock_period_s, float(t[0]))
    out["strides"] = st.count
    out["right_foot_strikes_s"] = st.right.tolist()
    out["foot_strike_phase_pct"] = _strike_phase(tr, st.right, info, info.strike_phase[0])
    if vgrf_l is not None:
        out["strides_left"] = st.count_left
        out["foot_strikes_s_left"] = st.left.tolist()
        out["foot_strike_phase_pct_left"] = _strike_phase(tr, st.left, info, info.strike_phase[1])
    out["double_contacts"] = st.double_contacts
    out["contacts_per_stride"] = st.contacts_per_stride or None
    return st


def _ground_forces(tr: Trajectory, info: RunInfo, st, t_start: float, full, out: dict) -> None:
    """GRF peaks, stance timing, the impulse balance and the per-stance measures into `out`."""
    t, bw = tr.t, info.body_weight_N
    if tr.grf_r is None or tr.grf_l is None:
        out.update(grf_peak_N=None, grf_peak_bw=None)
        return
    vgrf_l = tr.grf_l[:, 1]
    out.update(grf.peaks(tr.grf_r, tr.grf_l, bw))
    if st is not None:
        out["stance_right"] = grf.stance_timing(t, tr.grf_r[:, 1], st.stances_right, st.right, bw, t_start)
        out["stance_left"] = grf.stance_timing(t, vgrf_l, st.stances_left, st.left, bw, t_start)
    fy = tr.grf_r[:, 1] + vgrf_l + (tr.res[:, 1] if tr.res is not None else 0.0)
    fy = fy + (tr.push[:, 1] if tr.push is not None else 0.0)
    out.update(balance.impulse(t, fy, tr.momentum[:, 1] if tr.momentum is not None else None, bw, full))
    if st is not None and bw:
        feet = (("right", tr.grf_r, st.stances_right), ("left", tr.grf_l, st.stances_left))
        for k, (side, vg, iv) in enumerate(feet):
            whole = [(a, b) for a, b in iv if a > t[0] and b < t[-1]]  # every complete stance
            pts = footpoints.contact_points(tr.q, info.foot, k) if info.foot is not None else None
            got = stance.per_stance(t, vg[:, 1], whole, bw, pts, info.speed_ms, vg[:, 0])
            if got:
                out.setdefault(f"stance_{side}", {}).update(got)


def _pace(tr: Trajectory, info: RunInfo, st, window, out: dict) -> None:
    """Mean speed over the metrics window, speed and stride length over whole strides, the data's stride
    length at the gait's speed, into `out`."""
    t = tr.t
    if tr.qd is not None and window is not None:
        a, b, _ = window
        sel = (t >= a) & (t <= b)
        out["mean_speed_ms"] = float(trapezoid(tr.qd[sel, 0], t[sel]) / (b - a))
    out["speed"] = info.speed_ms
    out.update(pace.strides_pace(t, tr.q[:, 0], st.right if st is not None else np.zeros(0)))
    if info.speed_ms is not None:
        m, sd = info.stride_length_m or pace.stride_length_data(info.speed_ms)
        out["stride_length_data_m"] = {"mean": m, "sd": sd}


def _tracked_segments(out: dict, prosthetic_joints: tuple[int, ...]) -> None:
    """The tracking RMS over the segments the controller tracks: all but a prosthetic foot (Eq. 7's)."""
    skip = {{3: "footR", 6: "footL"}[j] for j in prosthetic_joints if j in (3, 6)}
    for key in ("tracking_rms_deg", "tracking_rms_strike_deg"):
        per = out.get(key)
        if isinstance(per, dict):
            vals = [v for k, v in per.items() if k not in skip and k != "overall"]
            per["tracked"] = float(math.sqrt(np.mean(np.square(vals)))) if vals else None


def summarize(tr: Trajectory, info: RunInfo) -> dict:
    """Every metric of the running layer for one trajectory (keys: `schema.SUMMARY`)."""
    t = tr.t
    out: dict = {}
    t_start = info.window_start(float(t[0]))
    out.update(fall(tr, info))
    ref, use_hat = _clock_tracking(tr, info, t_start, out)
    st = _contacts(tr, info, out)
    window = st.whole_strides(t_start) if st is not None else None
    # every whole stride of the run, the first included: what the help, impulse and pace gates read
    full = st.whole_strides(float(t[0])) if st is not None else None
    if info.clock_period_s and t.size > 1:
        out["strides_expected"] = max(int((float(t[-1]) - float(t[0])) / info.clock_period_s) - 1, 0)
    # tracking, strike-aligned
    phase = info.clock_phase(t, tr.phase_shift)
    out["tracking_rms_strike_deg"] = None
    if ref is not None and st is not None and phase is not None and tr.grf_l is not None:
        out["tracking_rms_strike_deg"] = tracking.strike_aligned(
            t, tr.q[:, 2:9], ref, phase, st.right, st.left, t_start, use_hat, info.strike_phase
        )
    out.update(prosthetic_ankle(tr, info, t_start, window))
    bw = info.body_weight_N
    if tr.res is not None and t.size > 1:  # residual channels
        out.update(residuals.legacy_sizes(t, tr.res, bw, t_start))
        out["residual"] = residuals.channels(t, tr.res, tr.qd, bw, full, float(t[0]))
    else:
        out.update(body_weight_N=bw, residual_peak_N=None, residual_rms_N=None, residual_peak_bw=None)
        out["residual"] = None
    _ground_forces(tr, info, st, t_start, full, out)
    out["intact_grf_peak_bw"] = intact_grf_peak(out, info.prosthetic_joints)
    if tr.tau is not None:
        out.update(balance.joint_torques(t, tr.tau, mass_from_weight(bw), window, info.prosthetic_joints))
    _pace(tr, info, st, window, out)
    out["perturbations"] = perturbation.pushes(t, tr.push, out.get("right_foot_strikes_s") or ())
    _tracked_segments(out, info.prosthetic_joints)
    out["gait_lost"] = gait_lost(out)
    out.update(verdict(out))
    return out
