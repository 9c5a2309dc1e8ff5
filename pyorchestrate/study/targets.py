"""The study's targets (labels and units in running.schema.TARGETS) against what it measured."""

from __future__ import annotations

from typing import Any

from pyorchestrate.running.schema import TARGETS, lookup


def targets(study: dict) -> dict[str, Any]:
    """The study's targets against what it measured: {key: {label, value, met}}."""
    from pyorchestrate.study.feet import FEET

    res = study["results"]
    n = res["normal"]
    rows = {r["foot"]: r for r in study["comparison"]["rows"] if r["mode"] == "ocp"}

    def chk(key: str, value, ok) -> tuple[str, dict]:
        return key, {
            "label": TARGETS[key][0],
            "value": value,
            "met": bool(ok) if value is not None else False,
        }

    feet = [rows[f.key] for f in FEET if f.key in rows]
    intact = [r["intact_grf_peak_bw"] for r in feet]
    sach, powered = rows.get("sach", {}), rows.get("powered", {})
    net = lookup(powered, "ankle_work.net_J_per_stride")
    n_track = lookup(n, "tracking_rms_deg.tracked")
    t = [
        chk("normal_strides_ge_20", n["strides"], n["strides"] is not None and n["strides"] >= 20 and not n["fell"]),
        chk("normal_tracking_rms_le_3deg", n_track, n_track is not None and n_track <= 3.0),
        chk("normal_residual_peak_le_10pct_bw", n["residual_peak_bw"], n["residual_peak_bw"] is not None and n["residual_peak_bw"] <= 0.10),
        chk("every_foot_gait_passed", ", ".join(f"{r['foot']}: {r['gait_verdict']}" for r in feet), all(not r["failed"] for r in feet)),
        chk("every_foot_intact_grf_le_3p2bw", max((v for v in intact if v is not None), default=None), all(v is not None and v <= 3.2 for v in intact)),
        chk("sach_ankle_rms_le_5deg", sach.get("ankle_rms_deg"), (sach.get("ankle_rms_deg") or 99) <= 5.0),
        chk("sach_stance_range_le_20deg", sach.get("ankle_stance_range_deg"), (sach.get("ankle_stance_range_deg") or 99) <= 20.0),
        chk("powered_ankle_rms_le_3deg", powered.get("ankle_rms_deg"), (powered.get("ankle_rms_deg") or 99) <= 3.0),
        chk("powered_net_work_positive", net, net is not None and net > 0),
        chk("reproduce_le_10min", study.get("wall_time_s"), (study.get("wall_time_s") or 1e9) <= 600),
    ]  # fmt: skip
    return dict(t)
