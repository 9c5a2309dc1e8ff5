"""The study's validity gate: an optimised result re-run at half the internal step over a longer horizon,
flagged when the gait changes, a run does not complete, or the external impulse does not match the
momentum change (a GA exploits integration error)."""

from __future__ import annotations

import math

import numpy as np

from pyorchestrate.data.conventions import SEGMENTS
from pyorchestrate.running.balance import IMPULSE_LIMIT
from pyorchestrate.study.runs import brief, simulate, system_path

GATE_LIMIT_DEG = 1.0  # a gait that changes more than this at half the step is flagged


def segment_rms_difference(a, b) -> dict[str, float]:
    """RMS difference (deg) of each segment angle between two runs over their common time span."""
    n = min(len(a.time), len(b.time))
    out = {}
    for k, seg in enumerate(SEGMENTS):
        col = f"body.q[{k + 3}]"
        d = np.asarray(a[col][:n]) - np.asarray(b[col][:n])
        out[seg] = float(np.degrees(np.sqrt(np.mean(d * d)))) if n else math.nan
    return out


def impulse_balance(result) -> dict[str, float | None]:
    """The run's impulse check (pyorchestrate.running.balance), as its summary has it."""
    s = result.summary
    return {k: s.get(k) for k in ("impulse_error_bw", "mean_vertical_force_bw")}


def validity_gate(
    system: str, params: dict[str, float], stop: float, base_step: float | None = None, replace=None
) -> dict:
    """Re-run at half the internal step over a longer horizon; flag a changed gait, a fall, or
    external impulses that do not match the momentum change (physics the 1 ms samples do not carry)."""
    if base_step is None:  # the system's own step: what the optimiser used
        from pyorchestrate.cosim.system import System

        sys_params = System.load(system_path(system)).parameters_by_unit().get("body", {})
        base_step = float(params.get("body.internalStepSize", sys_params.get("internalStepSize", 1e-4)))
    record = [f"body.q[{i}]" for i in range(3, 10)] + [
        "body.grfR[2]", "body.grfL[2]", "body.resApplied[2]", "body.momentum[2]", "body.contactR",
    ]  # fmt: skip
    runs = {}
    for label, h in (("default_step", base_step), ("half_step", base_step / 2)):
        p = dict(params)
        p["body.internalStepSize"] = h
        runs[label] = simulate(system, p, stop, record=record, replace=replace)
    diff = segment_rms_difference(runs["default_step"], runs["half_step"])
    worst = max(diff.values())
    balance = {k: impulse_balance(r) for k, r in runs.items()}
    flags = []
    if worst > GATE_LIMIT_DEG:
        flags.append(f"gait changes at half the internal step: {worst:.2f} deg RMS > {GATE_LIMIT_DEG} deg")
    for k, r in runs.items():
        s = r.summary
        if s["status"] != "completed":
            flags.append(
                f"{k} run {s['status']} at t={s['end_time']:.2f} s ({s.get('fall_reason') or s.get('error')})"
            )
        e = balance[k]["impulse_error_bw"]
        if e is not None and abs(e) > IMPULSE_LIMIT:
            flags.append(
                f"{k}: external impulse differs from the momentum change by {100 * e:.1f} % of body weight x time "
                f"(mean vertical force {balance[k]['mean_vertical_force_bw']:.3f} BW)"
            )
    return {
        "horizon_s": stop,
        "internal_steps_s": [base_step, base_step / 2],
        "segment_rms_difference_deg": diff,
        "worst_difference_deg": worst,
        "impulse_balance": balance,
        "passed": not flags,
        "flags": flags,
        "summaries": {k: brief(r.summary) for k, r in runs.items()},
    }
