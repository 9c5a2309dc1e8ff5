"""The feet side by side: one row per run (normal, each prosthetic foot, the paper's mode) with the numbers a
prosthesis comparison needs — Eq. 7, strides, intact load, every residual channel, ankle work, torque peaks,
the prosthetic side against the intact one (stance peak and time, propulsive and braking impulse, landing) —
and the same rows as Markdown tables (README, notes)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pyorchestrate.running.schema import lookup

CHANNELS = ("fx", "fy", "mz")
#: what each side's stances are compared by (summary `stance_<side>` keys)
SIDE_KEYS = ("stance_peak_bw", "stance_time_s", "impulse_propulsive_bw_s", "impulse_braking_bw_s",
             "heel_first_fraction")  # fmt: skip


def sides(summary: Mapping) -> dict[str, dict[str, Any]]:
    """The prosthetic and the intact side's stance measures (for a runner without a prosthesis: right as
    'prosthetic', left as 'intact', so the normal runner's symmetry reads in the same columns)."""
    pros = "left" if summary.get("prosthetic_joint") == "ankleL" else "right"
    other = "right" if pros == "left" else "left"
    return {
        role: {k: lookup(summary, f"stance_{side}.{k}") for k in SIDE_KEYS}
        for role, side in (("prosthetic", pros), ("intact", other))
    }


def row(label: str, mode: str, foot: str, summary: Mapping, run_dir: str | None = None, **extra: Any) -> dict:
    """One comparison row from a run summary (`pyorchestrate.running.summarize`)."""
    res = summary.get("residual") or {}
    failed = summary.get("gait_verdict") != "passed"
    return {
        "label": label,
        "mode": mode,
        "foot": foot,
        "status": summary.get("status"),
        "gait_verdict": summary.get("gait_verdict"),
        "gait_failures": list(summary.get("gait_failures") or []),
        "failed": failed,
        "strides": summary.get("strides"),
        "fell": bool(summary.get("fell")),
        "fall_time": summary.get("fall_time"),
        "ankle_rms_deg": summary.get("ankle_rms_deg"),
        "tracking_rms_deg": {"tracked": lookup(summary, "tracking_rms_deg.tracked")},
        "tracking_rms_strike_deg": {"tracked": lookup(summary, "tracking_rms_strike_deg.tracked")},
        "intact_grf_peak_bw": summary.get("intact_grf_peak_bw"),
        "prosthetic_grf_peak_bw": lookup(summary, "stance_right.stance_peak_bw")
        if summary.get("prosthetic_joint")
        else None,
        "ankle_stance_range_deg": summary.get("ankle_stance_range_deg"),
        "sides": sides(summary),
        "residual": {
            c: {
                "peak": lookup(res, f"{c}.peak"),
                "mean": lookup(res, f"{c}.mean"),
                "work_J_per_stride": lookup(res, f"{c}.work_J_per_stride"),
                "unit": lookup(res, f"{c}.unit"),
            }
            for c in CHANNELS
        },
        "ankle_work": {
            k: lookup(summary, f"ankle_work.{k}")
            for k in ("stored_J_per_stride", "returned_J_per_stride", "net_J_per_stride")
        },
        "joint_torque_peak_Nm_per_kg": summary.get("joint_torque_peak_Nm_per_kg"),
        "torque_effort": summary.get("torque_effort"),
        "run_dir": run_dir,
        **extra,
    }


#: the row's identity and verdict, shown for every run; the rest are measurements
_IDENTITY = {"label", "mode", "foot", "status", "gait_verdict", "gait_failures", "failed", "strides", "fell",
             "fall_time", "run_dir", "factor"}  # fmt: skip


def not_a_result(r: Mapping) -> bool:
    """A run that fell or whose simulation failed: its measurements (a blown-up body's 2e4° ankle RMS)
    are not results and are not tabulated."""
    return bool(r.get("fell")) or r.get("status") in ("failed", "fell")


def _blank(v: Any) -> Any:
    return {k: _blank(x) for k, x in v.items()} if isinstance(v, Mapping) else None


def for_display(r: Mapping) -> Mapping:
    """The row as a table shows it: a run that fell or failed keeps its label, strides and verdict, and
    every measurement blank (shown as a dash), so no number of it reads as a result."""
    if not not_a_result(r):
        return r
    return {k: (v if k in _IDENTITY else _blank(v)) for k, v in r.items()}


def _f(v: Any, spec: str = ".2f") -> str:
    return "—" if v is None else format(v, spec)


def markdown(rows: Sequence[Mapping]) -> str:
    """The rows as one Markdown table (a failed gait says so and why; a run that fell shows no measurement)."""
    head = (
        "| run | strides | gait | ankle RMS (Eq. 7) | intact vGRF peak | ankle stance range | "
        "residual fx / fy / mz peak | residual fx / fy / mz mean | residual work fx / fy / mz | "
        "ankle work stored / returned / net | torque peak hip / knee / ankle (intact) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in map(for_display, rows):
        res = r["residual"]
        aw = r["ankle_work"]
        tq = r.get("joint_torque_peak_Nm_per_kg") or {}
        gait = "passed" if not r["failed"] else "FAILED: " + "; ".join(r["gait_failures"])
        strides = f"{_f(r['strides'], 'd')}" + (f", fell at {r['fall_time']:.2f} s" if r["fell"] else "")
        lines.append(
            f"| {r['label']} | {strides} | {gait} | {_f(r['ankle_rms_deg'])}° | "
            f"{_f(r['intact_grf_peak_bw'])} BW | {_f(r['ankle_stance_range_deg'], '.1f')}° | "
            f"{_f(res['fx']['peak'], '.0f')} N / {_f(res['fy']['peak'], '.0f')} N / {_f(res['mz']['peak'], '.1f')} N·m | "
            f"{_f(res['fx']['mean'], '.1f')} / {_f(res['fy']['mean'], '.1f')} / {_f(res['mz']['mean'], '.1f')} | "
            f"{_f(res['fx']['work_J_per_stride'], '.1f')} / {_f(res['fy']['work_J_per_stride'], '.1f')} / "
            f"{_f(res['mz']['work_J_per_stride'], '.1f')} J | "
            f"{_f(aw['stored_J_per_stride'], '.1f')} / {_f(aw['returned_J_per_stride'], '.1f')} / "
            f"{_f(aw['net_J_per_stride'], '+.1f')} J | "
            f"{_f(tq.get('hipL'))} / {_f(tq.get('kneeL'))} / {_f(tq.get('ankleL'))} N·m/kg |"
        )
    return head + "\n".join(lines) + "\n\n" + sides_markdown(rows)


def sides_markdown(rows: Sequence[Mapping]) -> str:
    """The prosthetic side against the intact one, per run (the normal runner: right against left):
    stance vGRF peak, stance time, propulsive and braking impulse, heel-first landings."""
    head = (
        "| run | stance vGRF peak, prosthetic / intact | stance time | propulsive impulse | braking impulse | "
        "heel-first landings |\n|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in map(for_display, rows):
        p, i = (r.get("sides") or {}).get("prosthetic") or {}, (r.get("sides") or {}).get("intact") or {}

        def pair(k: str, spec: str, unit: str, p=p, i=i) -> str:
            return f"{_f(p.get(k), spec)} / {_f(i.get(k), spec)}{unit}"

        heel = [
            None if d.get("heel_first_fraction") is None else 100 * d["heel_first_fraction"] for d in (p, i)
        ]
        lines.append(
            f"| {r['label']} | {pair('stance_peak_bw', '.2f', ' BW')} | {pair('stance_time_s', '.3f', ' s')} | "
            f"{pair('impulse_propulsive_bw_s', '.4f', ' BW·s')} | {pair('impulse_braking_bw_s', '.4f', ' BW·s')} | "
            f"{_f(heel[0], '.0f')} / {_f(heel[1], '.0f')} % |"
        )
    return head + "\n".join(lines) + "\n"
