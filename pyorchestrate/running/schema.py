"""The summary schema: every key a run's summary holds, with its label, unit and meaning. The CLI and the
report print from here, so a number has one name everywhere; the study's tables hold run-summary keys
under these names and add only the keys in `STUDY` (its settings, checks and targets)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Key:
    label: str
    unit: str  # display unit; "%BW" values are stored in BW and shown ×100
    description: str
    table: bool = True  # False: registered, not in a run's summary table (a list, a detail, a note)


SEGMENTS = ("HAT", "thighR", "shankR", "footR", "thighL", "shankL", "footL")
JOINTS = ("hipR", "kneeR", "ankleR", "hipL", "kneeL", "ankleL")
_STANCE = {
    "stances": ("complete stances", "", "complete stances of the foot in the metrics window"),
    "stance_time_s": ("stance time", "s", "mean duration of complete stances"),
    "toe_off_pct": ("toe-off", "% stride", "stance time over stride time"),
    "stride_time_s": ("stride time", "s", "mean time from one strike of the foot to its next"),
    "stance_peak_bw": ("stance vGRF peak", "BW", "mean per-stance vertical force peak"),
    "humps": ("vGRF humps per stance", "", "maxima of the stance's vertical force (a runner: 1)"),
    "stance_curve_bw": ("stance vGRF curve", "BW", "mean vertical force over 0-100 % of stance"),
    "stance_peak_max_bw": (
        "largest stance vGRF peak",
        "BW",
        "largest vertical force peak of every complete stance",
    ),
    "peaks_min": (
        "fewest vGRF peaks in a stance",
        "",
        "fewest active peaks of one stance, every complete stance",
    ),
    "peaks_max": (
        "most vGRF peaks in a stance",
        "",
        "most active peaks of one stance, every complete stance",
    ),
    "peaks_data": ("the data's vGRF peaks", "", "active peaks of the stance-normalised data's mean curve"),
    "stances_off_shape": (
        "stances off the data's shape",
        "",
        "complete stances whose active peaks differ from the data's",
    ),
    "band_fraction_stance": (
        "vGRF inside the stance data's ±2 SD",
        "fraction",
        "share of the mean stance curve inside the stance-normalised data's ±2 SD (running_grf_stance.csv)",
    ),
    "impulse_propulsive_bw_s": (
        "propulsive impulse",
        "BW·s",
        "integral of the fore-aft force's forward part over a stance, mean over stances",
    ),
    "impulse_braking_bw_s": (
        "braking impulse",
        "BW·s",
        "integral of the fore-aft force's backward part (as a positive number) over a stance, mean over stances",
    ),
    "landing": ("landing", "", "complete stances landing heel first, flat (both within 2 ms) or toe first"),
    "heel_first_fraction": (
        "heel-first landings",
        "fraction",
        "share of complete stances landing heel first",
    ),
    "loading_rate_bw_s.mean": (
        "loading rate, mean",
        "BW/s",
        "average vertical loading rate (20-80 % of the impact peak), mean over stances",
    ),
    "loading_rate_bw_s.max": (
        "loading rate, largest",
        "BW/s",
        "average vertical loading rate (20-80 % of the impact peak), largest stance",
    ),
    **{
        f"{kind}_mm_{p}.{stat}": (
            f"{p} {kind}, {word}",
            "mm",
            f"{p} contact point: {what}, {word} over stances",
        )
        for p in ("heel", "toe")
        for kind, what in (
            ("penetration", "deepest below the ground while loaded"),
            ("slip", "horizontal travel while loaded"),
        )
        for stat, word in (("mean", "mean"), ("max", "largest"))
    },
}


def _stance_keys(side: str, shown: tuple[str, ...]) -> dict[str, Key]:
    return {
        f"stance_{side}.{k}": Key(f"{lab}, {side}", unit, f"{side} foot: {what}", k in shown)
        for k, (lab, unit, what) in _STANCE.items()
    }


def _per(prefix: str, names: tuple[str, ...], label: str, unit: str, what: str) -> dict[str, Key]:
    return {f"{prefix}.{n}": Key(f"{label}, {n}", unit, f"{what}: {n}", False) for n in names}


SUMMARY: dict[str, Key] = {
    "status": Key(
        "run", "", "how the run ended: completed, fell (stopped by the fall rule), failed (FMI error)"
    ),
    "gait_verdict": Key(
        "gait", "", "passed, or failed when it fell, stuttered, left the gait or needed external help"
    ),
    "end_time": Key("end time", "s", "simulated time when the run stopped", False),
    "fell": Key("fell", "", "stopped by the fall rule (hip height or trunk angle)", False),
    "fall_time": Key("fall time", "s", "time the fall rule stopped the run", False),
    "fall_reason": Key("fall reason", "", "which fall rule stopped the run", False),
    "gait_failures": Key("gait failures", "", "the gait checks the run failed", False),
    "perturbations": Key(
        "pushes",
        "",
        "each push at the hip (run --push): start, end, impulse x / y [N·s], peak force, stride phase",
        False,
    ),
    "gait_lost": Key("legs left the gait", "", "clock-aligned tracking RMS above the gait-lost limit", False),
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
    "tracking_rms_deg.tracked": Key(
        "tracking RMS of the tracked segments, clock-aligned",
        "deg",
        "as the clock-aligned RMS, over the segments the controller tracks (all but a prosthetic foot)",
        False,
    ),
    "tracking_rms_strike_deg.tracked": Key(
        "tracking RMS of the tracked segments, strike-aligned",
        "deg",
        "as the strike-aligned RMS, over the segments the controller tracks (all but a prosthetic foot)",
        False,
    ),
    **_per("tracking_rms_deg", SEGMENTS, "tracking RMS, clock-aligned", "deg", "one segment angle (Eq. 4)"),
    **_per("tracking_rms_strike_deg", SEGMENTS, "tracking RMS, strike-aligned", "deg", "one segment angle"),
    "eq4_integral_rad2s": Key(
        "Eq. 4 integral", "rad²·s", "∫ Σ (segment angle − reference)² dt over the metrics window", False
    ),
    "eq7_integral_rad2s": Key(
        "Eq. 7 integral", "rad²·s", "∫ (prosthetic ankle − normal ankle reference)² dt, metrics window", False
    ),
    "metrics_from_s": Key(
        "metrics from", "s", "start of the metrics window (strides after the first)", False
    ),
    "tracking_note": Key("tracking note", "", "what the tracking metrics left out", False),
    "prosthetic_joint": Key("prosthetic joint", "", "the joint of the prosthetic ankle", False),
    "right_foot_strikes_s": Key("right foot strikes", "s", "times of the right foot's strikes", False),
    "foot_strikes_s_left": Key("left foot strikes", "s", "times of the left foot's strikes", False),
    "contacts_per_stride.right": Key(
        "contacts per stride, right", "", "right strikes per gait-clock cycle (a runner: 1)", False
    ),
    "contacts_per_stride.left": Key(
        "contacts per stride, left", "", "left strikes per gait-clock cycle (a runner: 1)", False
    ),
    "time_lost_s": Key(
        "time lost to a fall", "s", "simulated time a fall cut off the run (the optimiser's penalty)", False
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
    "grf_peak_N": Key("vGRF peak", "N", "largest vertical ground force of either foot", False),
    "grf_peak_bw_right": Key(
        "vGRF peak, right", "BW", "largest vertical ground force of the right foot", False
    ),
    "grf_peak_bw_left": Key("vGRF peak, left", "BW", "largest vertical ground force of the left foot", False),
    **_stance_keys("right", ("stance_time_s", "toe_off_pct", "humps")),
    **_stance_keys("left", ("toe_off_pct",)),
    "impulse_error_bw": Key(
        "impulse error", "BW·T", "(vertical impulse − momentum change) / (BW × time) over whole strides"
    ),
    "mean_vertical_force_bw": Key(
        "mean vertical force",
        "BW",
        "mean vertical external force over whole strides (1 for a periodic gait)",
        False,
    ),
    "mean_speed_ms": Key("mean speed", "m/s", "mean forward hip velocity over whole strides after the first"),
    "speed": Key("gait speed", "m/s", "the gait's own speed (running.pace.gait_speed)"),
    "stride_speed_ms.mean": Key(
        "mean speed over whole strides", "m/s", "hip travel over time, first strike to last"
    ),
    "stride_speed_ms.min": Key("slowest stride", "m/s", "hip travel over time of the slowest stride", False),
    "stride_speed_ms.max": Key("fastest stride", "m/s", "hip travel over time of the fastest stride", False),
    "stride_length_m.mean": Key("stride length", "m", "hip travel per right stride, whole strides, mean"),
    "stride_length_m.min": Key("shortest stride", "m", "hip travel of the shortest right stride", False),
    "stride_length_m.max": Key("longest stride", "m", "hip travel of the longest right stride", False),
    "stride_length_data_m.mean": Key(
        "data stride length",
        "m",
        "the stride the gait was made for (its annotation), else the spatiotemporal table at its speed",
        False,
    ),
    "stride_length_data_m.sd": Key(
        "data stride length SD", "m", "its SD (the annotation, else the table at the gait speed)", False
    ),
    "strides_expected": Key(
        "strides the clock asks for", "", "whole gait-clock cycles of the run less one", False
    ),
    "foot_checks": Key("foot checks", "", "the foot's gates, reported and not in the verdict", False),
    "foot_checks_not_met": Key("foot checks not met", "", "the foot checks the run does not meet", False),
    "realtime_factor": Key("speed", "× real time", "simulated time over wall time"),
    "intact_grf_peak_bw": Key(
        "intact-side vGRF peak", "BW", "largest stance vertical force peak of the foot without a prosthesis"
    ),
    "ankle_stance_range_deg": Key(
        "prosthetic ankle stance range",
        "deg",
        "max − min of the prosthetic ankle while its foot is in stance (vertical force > 20 N)",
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
        for j in JOINTS
    },
    **_per("joint_torque_rms_Nm_per_kg", JOINTS, "torque RMS", "N.m/kg", "RMS torque / body mass"),
    "residual.fx.peak": Key("forward residual peak", "N", "pelvis residual force x, peak |F|"),
    "residual.fx.mean": Key("forward residual mean", "N", "pelvis residual force x, time mean"),
    "residual.fx.rms": Key("forward residual RMS", "N", "pelvis residual force x, RMS"),
    "residual.fy.peak": Key("vertical residual peak", "N", "pelvis residual force y, peak |F|"),
    "residual.fy.mean": Key("vertical residual mean", "N", "pelvis residual force y, time mean"),
    "residual.fy.rms": Key("vertical residual RMS", "N", "pelvis residual force y, RMS"),
    "residual.mz.rms": Key("HAT residual moment RMS", "N.m", "residual moment on the HAT, RMS"),
    **{
        f"residual.{c}.unit": Key(f"{name} unit", "", f"unit of the {name} channel", False)
        for c, name in (
            ("fx", "forward residual"),
            ("fy", "vertical residual"),
            ("mz", "HAT residual moment"),
        )
    },
    "body_weight_N": Key("body weight", "N", "the body's segment masses × g", False),
    "residual_torque_peak_Nm": Key("residual moment peak (whole run)", "N.m", "HAT residual |M| peak", False),
    "residual_torque_rms_Nm": Key("residual moment RMS (whole run)", "N.m", "HAT residual moment RMS", False),
    "residual_peak_steady_N": Key(
        "residual force peak (strides after the first)",
        "N",
        "resultant |(Fx, Fy)| peak after start-up",
        False,
    ),
    "residual_peak_N": Key("residual force peak (whole run)", "N", "resultant |(Fx, Fy)| peak"),
    "residual_rms_N": Key("residual force RMS (whole run)", "N", "resultant |(Fx, Fy)| RMS"),
    "residual_peak_steady_bw": Key(
        "residual force peak (strides after the first)", "%BW", "resultant |(Fx, Fy)| peak after start-up"
    ),
    "ankle_work.stored_J_per_stride": Key(
        "prosthetic ankle energy stored", "J/stride", "work the foot does on the ankle spring per stride"
    ),
    "ankle_work.returned_J_per_stride": Key(
        "prosthetic ankle energy returned", "J/stride", "work the ankle spring does on the foot per stride"
    ),
    "ankle_work.net_J_per_stride": Key(
        "prosthetic ankle net work", "J/stride", "returned − stored: + the ankle adds energy"
    ),
    "ankle_work.strides_used": Key(
        "strides in the ankle work", "", "whole strides the work is averaged over"
    ),
    "wall_time_s": Key("wall time", "s", "seconds the run took"),
}

#: the study's targets (pyorchestrate reproduce): key -> (label, unit of the measured value)
TARGETS: dict[str, tuple[str, str]] = {
    "normal_strides_ge_20": ("normal runner: at least 20 strides, no fall", ""),
    "normal_tracking_rms_le_3deg": (
        "normal runner: tracking RMS ≤ 3° (clock-aligned, tracked segments)",
        "deg",
    ),
    "normal_residual_peak_le_10pct_bw": ("normal runner: residual force peak ≤ 10 % BW", "%BW"),
    "every_foot_gait_passed": (
        "every foot: gait passed (no fall, no double contact, no external help, intact vGRF ≤ 3.2 BW)",
        "",
    ),
    "every_foot_intact_grf_le_3p2bw": ("every foot: intact-side vGRF peak ≤ 3.2 BW", "BW"),
    "sach_ankle_rms_le_5deg": ("SACH: prosthetic ankle RMS ≤ 5° (Eq. 7)", "deg"),
    "sach_stance_range_le_20deg": ("SACH: prosthetic ankle stance range ≤ 20°", "deg"),
    "powered_ankle_rms_le_3deg": ("powered ankle: prosthetic ankle RMS ≤ 3° (Eq. 7)", "deg"),
    "powered_net_work_positive": ("powered ankle: positive net ankle work per stride", "J/stride"),
    "reproduce_le_10min": ("the whole study within 10 minutes", "s"),
}

#: keys of the study's tables (pyorchestrate reproduce) that a run summary does not hold
STUDY: dict[str, Key] = {
    "prosthetic_grf_peak_bw": Key(
        "vGRF peak, prosthetic foot", "BW", "largest vertical ground force of the prosthetic foot"
    ),
    "torque_peak_Nm_per_kg": Key(
        "joint torque peak", "N.m/kg", "peak |applied torque| over body mass, per joint"
    ),
    "extra_torque_rms_Nm": Key(
        "torque beyond the normal runner's feed-forward",
        "N.m",
        "RMS of the applied torque minus the normal runner's feed-forward torque, per joint",
    ),
    "prosthetic_ankle_work": Key(
        "prosthetic ankle work", "J/stride", "energy the prosthetic ankle stores and returns"
    ),
    "at_bound": Key(
        "parameters at a bound", "", "optimised parameters that ended on their lower or upper bound"
    ),
    "mode": Key("mode", "", "paper: the paper's controller; ocp: gait from the optimal-control solve"),
    "foot": Key("prosthetic foot", "", "the prosthetic foot model"),
    "quick": Key("quick run", "", "small population and short horizons (a check, not the study)"),
    "seed": Key("random seed", "", "seed of the genetic algorithms"),
    "factor": Key("stiffness factor", "×", "scale applied to the optimised SACH coefficients"),
    "passed": Key("passed", "", "the check found nothing to flag"),
    "flags": Key("flags", "", "what the check flagged"),
    "horizon_s": Key("horizon", "s", "simulated time of the check's runs"),
    "internal_steps_s": Key("internal steps", "s", "the Body's internal step sizes compared"),
    "worst_difference_deg": Key(
        "worst segment RMS difference", "deg", "largest segment-angle RMS difference between the two steps"
    ),
    "segment_rms_difference_deg": Key(
        "segment RMS difference", "deg", "segment-angle RMS difference between the two steps"
    ),
    "joints_open_loop": Key("joints driven open loop", "", "joints that replay the recorded torques"),
    "verdict": Key("outcome", "", "what the run did"),
    "note": Key("setup", "", "how the run was driven"),
    "skipped": Key("skipped", "", "why the stage did not run"),
    "value": Key("value", "", "the measured value"),
    "met": Key("met", "", "whether the value meets the goal"),
    "bound": Key("bound", "", "the bound the parameter sits on"),
    "side": Key("side", "", "lower or upper bound"),
    "name": Key("parameter", "", "unit.parameter"),
    "variables": Key("optimised values", "", "the optimiser's best values"),
    "start": Key("start values", "", "the values the optimiser started from"),
    "pop": Key("population", "", "individuals per generation"),
    "gens": Key("generations", "", "GA generations"),
    "pattern_evals": Key("pattern-search evaluations", "", "at most this many pattern-search evaluations"),
    "opt_stop": Key("optimisation horizon", "s", "simulated time of each evaluation"),
    "gate_stop": Key("check horizon", "s", "simulated time of the step-size check"),
    "final_stop": Key("final runs' horizon", "s", "simulated time of the final runs"),
    "workers": Key("workers", "", "parallel simulation processes"),
    **{k: Key(label, unit, "the study's target") for k, (label, unit) in TARGETS.items()},
    "stored_J_per_stride": Key(
        "ankle energy stored", "J/stride", "work the foot does on the ankle per stride"
    ),
    "returned_J_per_stride": Key(
        "ankle energy returned", "J/stride", "work the ankle does on the foot per stride"
    ),
    "net_J_per_stride": Key("ankle net work", "J/stride", "returned − stored: + the ankle adds energy"),
    "strides_used": Key("strides used", "", "whole strides the value is averaged over"),
    "gif": Key("animation", "", "whether the animated stick figure was drawn"),
}


def key_info(key: str) -> Key | None:
    """The registry entry of a run-summary or study key, or None."""
    return SUMMARY.get(key) or STUDY.get(key)


def lookup(summary: Mapping, key: str, default: Any = None) -> Any:
    """A summary value by dotted key ("residual.mz.peak"; a top-level key containing dots wins), or
    `default` when a part of the path is absent."""
    if key in summary:
        return summary[key]
    v: Any = summary
    for part in key.split("."):
        if not isinstance(v, Mapping) or part not in v:
            return default
        v = v[part]
    return v


def format_value(key: str, value: Any) -> str:
    """The value in its display unit, e.g. 0.051 with "%BW" → "5.1 % BW"."""
    if value is None:
        return "n/a"
    info = key_info(key)
    unit = info.unit if info else ""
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
    for k in keys if keys is not None else [k for k, info in SUMMARY.items() if info.table]:
        v = lookup(summary, k)
        if v is not None or k in (keys or ()):
            out.append((SUMMARY[k].label, format_value(k, v)))
    return out


#: a run's headline metrics, in the order `run` prints them and batch.csv tabulates them, under the
#: definitions the gates and the README use: tracking over the segments the controller tracks (all but a
#: prosthetic foot), the vGRF as each foot's stance peak (not the largest sample of the run)
HEADLINE_KEYS = [
    "strides",
    "double_contacts",
    "tracking_rms_deg.tracked",
    "tracking_rms_strike_deg.tracked",
    "ankle_rms_deg",
    "residual.fx.peak_bw",
    "residual.fx.mean_bw",
    "residual.fy.peak_bw",
    "residual.mz.peak",
    "residual.net_work_J_per_stride",
    "stance_right.stance_peak_bw",
    "stance_left.stance_peak_bw",
    "stance_right.toe_off_pct",
    "stance_right.humps",
]
