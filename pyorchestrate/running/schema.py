"""The summary schema: every key a run's summary holds, with its label, unit and meaning. The CLI and the
report print from here, so a number has one name everywhere."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Key:
    label: str
    unit: str  # display unit; "%BW" values are stored in BW and shown ×100
    description: str


SUMMARY: dict[str, Key] = {
    "status": Key(
        "run", "", "how the run ended: completed, fell (stopped by the fall rule), failed (FMI error)"
    ),
    "gait_verdict": Key(
        "gait", "", "passed, or failed when it fell, stuttered, left the gait or needed external help"
    ),
    "strides": Key("strides", "", "completed right strides (right strikes − 1)"),
    "strides_left": Key("strides, left", "", "completed left strides"),
    "double_contacts": Key(
        "double contacts", "", "strides shorter than 3/4 of the gait cycle plus non-alternating strikes"
    ),
    "tracking_rms_deg.overall": Key(
        "tracking RMS, clock-aligned",
        "deg",
        "7 segment angles against the controller's reference at the same time (Eq. 4), strides after the first",
    ),
    "tracking_rms_strike_deg.overall": Key(
        "tracking RMS, strike-aligned",
        "deg",
        "each stride normalised strike to strike against the reference at the same % of the cycle",
    ),
    "ankle_rms_deg": Key(
        "prosthetic ankle RMS", "deg", "prosthetic ankle against the normal ankle reference (Eq. 7)"
    ),
    "foot_strike_phase_pct": Key(
        "right strike vs data", "% cycle", "mean phase of right strikes against the data's (+ late)"
    ),
    "foot_strike_phase_pct_left": Key(
        "left strike vs data", "% cycle", "mean phase of left strikes against the data's 50 % (+ late)"
    ),
    "residual.fx.peak_bw": Key(
        "forward residual peak", "%BW", "pelvis residual force x, peak |F|, strides after the first"
    ),
    "residual.fx.mean_bw": Key("forward residual mean", "%BW", "pelvis residual force x, time mean"),
    "residual.fx.work_J_per_stride": Key("forward residual work", "J/stride", "∫ Fx·ẋ_hip dt per stride"),
    "residual.fy.peak_bw": Key("vertical residual peak", "%BW", "pelvis residual force y, peak |F|"),
    "residual.fy.mean_bw": Key("vertical residual mean", "%BW", "pelvis residual force y, time mean"),
    "residual.fy.work_J_per_stride": Key("vertical residual work", "J/stride", "∫ Fy·ẏ_hip dt per stride"),
    "residual.mz.peak": Key("HAT residual moment peak", "N.m", "residual moment on the HAT, peak |M|"),
    "residual.mz.mean": Key("HAT residual moment mean", "N.m", "residual moment on the HAT, time mean"),
    "residual.mz.work_J_per_stride": Key("HAT residual moment work", "J/stride", "∫ M·φ̇_HAT dt per stride"),
    "residual.net_work_J_per_stride": Key(
        "net residual work", "J/stride", "sum of the three channels' work per stride"
    ),
    "residual_peak_bw": Key(
        "residual force peak (whole run)", "%BW", "resultant |(Fx, Fy)| peak including start-up"
    ),
    "grf_peak_bw": Key("vGRF peak", "BW", "largest vertical ground force of either foot"),
    "stance_right.stance_time_s": Key("stance time, right", "s", "mean duration of complete right stances"),
    "stance_right.toe_off_pct": Key("toe-off, right", "% stride", "right stance time over stride time"),
    "stance_right.humps": Key(
        "vGRF humps per stance, right", "", "maxima of the stance's vertical force (a runner: 1)"
    ),
    "stance_left.toe_off_pct": Key("toe-off, left", "% stride", "left stance time over stride time"),
    "impulse_error_bw": Key(
        "impulse error", "BW·T", "(vertical impulse − momentum change) / (BW × time) over whole strides"
    ),
    "mean_speed_ms": Key("mean speed", "m/s", "mean forward hip velocity over whole strides"),
    "realtime_factor": Key("speed", "× real time", "simulated time over wall time"),
    "intact_grf_peak_bw": Key(
        "intact-side vGRF peak", "BW", "mean per-stance vertical force peak of the foot without a prosthesis"
    ),
    "ankle_stance_range_deg": Key(
        "prosthetic ankle stance range",
        "deg",
        "max − min of the prosthetic ankle while its foot carries > 50 N",
    ),
    "torque_effort": Key(
        "joint-torque effort",
        "(N.m/kg)²",
        "mean over the healthy joints of (torque / body mass)², whole strides",
    ),
    **{
        f"joint_torque_peak_Nm_per_kg.{j}": Key(
            f"{j} torque peak", "N.m/kg", f"peak |{j} torque| / body mass"
        )
        for j in ("hipR", "kneeR", "ankleR", "hipL", "kneeL", "ankleL")
    },
    "ankle_work.stored_J_per_stride": Key(
        "ankle work stored", "J/stride", "energy the prosthetic ankle absorbs per stride (∫ τ dθ < 0)"
    ),
    "ankle_work.returned_J_per_stride": Key(
        "ankle work returned", "J/stride", "energy the prosthetic ankle returns per stride (∫ τ dθ > 0)"
    ),
    "ankle_work.net_J_per_stride": Key(
        "ankle net work", "J/stride", "net work of the prosthetic ankle per stride (+ = it adds energy)"
    ),
}


def lookup(summary: Mapping, key: str) -> Any:
    """A summary value by dotted key ("residual.mz.peak"), or None."""
    v: Any = summary
    for part in key.split("."):
        if not isinstance(v, Mapping):
            return None
        v = v.get(part)
    return v


def format_value(key: str, value: Any) -> str:
    """The value in its display unit, e.g. 0.051 with "%BW" → "5.1 % BW"."""
    if value is None:
        return "n/a"
    unit = SUMMARY[key].unit if key in SUMMARY else ""
    if isinstance(value, bool) or isinstance(value, str):
        return str(value)
    if isinstance(value, int):
        return f"{value}{' ' + unit if unit else ''}"
    if unit == "%BW":
        return f"{100 * value:.3g} % BW"
    return f"{value:.3g}{' ' + unit if unit else ''}"


def rows(summary: Mapping, keys: list[str] | None = None) -> list[tuple[str, str]]:
    """(label, formatted value) for the keys present in summary (all schema keys by default)."""
    out = []
    for k in keys if keys is not None else list(SUMMARY):
        v = lookup(summary, k)
        if v is not None or k in (keys or ()):
            out.append((SUMMARY[k].label, format_value(k, v)))
    return out
