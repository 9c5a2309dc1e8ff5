"""Gates: the limits a gait must meet to count as running on its own, each with value, limit and pass.

`verdict()` decides a run's gait verdict from the gates that always apply: no fall, no double contact,
the legs still on the gait, and no external help (the pelvis residual channels). A runner that is held up
by the residual unit or stutters is a failed gait wherever it is shown. `data_gates()` adds the gates
against a data set (tracking, ground-force band, timing), used where a reference with SDs is at hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pyorchestrate.running.schema import lookup

#: external-help limits (the pelvis residual channels, strides after the first)
HAT_MOMENT_PEAK_NM = 10.0
VERTICAL_PEAK_BW = 0.02
FORWARD_PEAK_BW = 0.05
FORWARD_MEAN_BW = 0.01
NET_WORK_J_PER_STRIDE = 2.0
#: an amputee's intact side: stance vGRF peak (amputee running literature about 2.5-3 BW)
INTACT_GRF_PEAK_BW = 3.2
#: what a gait needs besides
MIN_STRIDES = 20
TRACKING_RMS_DEG = 3.0
#: tracking RMS (Eq. 4, all segments) above which the legs have left the gait
GAIT_LOST_DEG = 10.0


@dataclass(frozen=True)
class Gate:
    name: str
    value: float | None
    limit: float | str
    passed: bool
    group: str  # "fall", "contacts", "external help", "tracking", "ground force", "timing"
    gating: bool = True  # False: compared and reported, not part of the verdict (a prosthetic side's timing)

    @property
    def ok(self) -> bool:
        """Passed, or not gating."""
        return self.passed or not self.gating

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": self.value,
            "limit": self.limit,
            "pass": self.passed,
            "group": self.group,
            "gating": self.gating,
        }


def _get(s: Mapping, *path: str) -> Any:
    return lookup(s, ".".join(path))


def gait_lost(s: Mapping) -> bool:
    """The legs have left the gait: the clock-aligned tracking RMS over all segments is above
    GAIT_LOST_DEG (a runner held up by the residuals only, whom the fall rule does not stop)."""
    overall = _get(s, "tracking_rms_deg", "overall")
    return bool(overall is not None and math.isfinite(overall) and overall > GAIT_LOST_DEG)


def count_failure_as_fall(s: Mapping, end_time: float) -> dict[str, Any]:
    """The summary updates for a run whose simulation failed (an FMU error) at `end_time` without a
    fall: it counts as a fall, and the gait fails."""
    if s.get("fell"):
        return {}
    return {
        "fell": True,
        "fall_time": float(end_time),
        "fall_reason": "the FMU failed",
        "gait_verdict": "failed",
        "gait_failures": [*(s.get("gait_failures") or []), "the FMU failed"],
    }


def time_lost_s(s: Mapping, stop_time: float) -> float:
    """Simulated time a fall cut off the run (s; 0 for a run without a fall)."""
    return max(0.0, stop_time - float(s.get("end_time") or 0.0)) if s.get("fell") else 0.0


def run_verdict(status: str, info: Mapping[str, Any]) -> tuple[str, str]:
    """("ok" | "failed", why) of one evaluated run: failed when the evaluation failed (`status` not "ok"),
    the runner fell or the summary's gait_verdict is not "passed" (a summary without a gait verdict is
    judged by its status)."""
    if status != "ok":
        return "failed", f"{status}: {info.get('error', 'objective not finite')}"
    if info.get("fell"):
        return "failed", f"fell: {info.get('fall_reason') or 'fall'} at t={info.get('end_time')} s"
    verdict = info.get("gait_verdict")
    if verdict is not None and verdict != "passed":
        return "failed", "gait " + str(verdict) + ": " + "; ".join(info.get("gait_failures") or [])
    return "ok", ""


def _tracked(s: Mapping, key: str) -> Any:
    """RMS over the segments the controller tracks (all but a prosthetic foot), else over all."""
    v = _get(s, key, "tracked")
    return v if v is not None else _get(s, key, "overall")


def _le(name: str, value, limit: float, group: str) -> Gate:
    ok = value is not None and abs(value) <= limit
    return Gate(name, None if value is None else float(value), limit, bool(ok), group)


def help_gates(s: Mapping) -> list[Gate]:
    """The residual channels: a runner needs none of them."""
    res = s.get("residual")
    if not res:
        return []
    return [
        _le("HAT residual moment peak [N.m]", _get(res, "mz", "peak"), HAT_MOMENT_PEAK_NM, "external help"),
        _le("vertical residual peak [BW]", _get(res, "fy", "peak_bw"), VERTICAL_PEAK_BW, "external help"),
        _le("forward residual peak [BW]", _get(res, "fx", "peak_bw"), FORWARD_PEAK_BW, "external help"),
        _le("forward residual |mean| [BW]", _get(res, "fx", "mean_bw"), FORWARD_MEAN_BW, "external help"),
        _le(
            "net residual work [J/stride]",
            res.get("net_work_J_per_stride"),
            NET_WORK_J_PER_STRIDE,
            "external help",
        ),
    ]


def basic_gates(s: Mapping) -> list[Gate]:
    """No fall, one contact per foot per stride (alternating), the legs on the gait."""
    gates = [Gate("no fall", s.get("fall_time"), "none", not s.get("fell"), "fall")]
    dc = s.get("double_contacts")
    if dc is not None:
        gates.append(Gate("double contacts", float(dc), 0, dc == 0, "contacts"))
    gates.append(
        Gate(
            f"legs on the gait (tracking <= {GAIT_LOST_DEG:g} deg)",
            _get(s, "tracking_rms_deg", "overall"),
            GAIT_LOST_DEG,
            not s.get("gait_lost"),
            "tracking",
        )
    )
    return gates


def intact_gates(s: Mapping) -> list[Gate]:
    """An amputee's intact foot must not carry what a runner's does not: its stance vGRF peak."""
    if not s.get("prosthetic_joint") or s.get("intact_grf_peak_bw") is None:
        return []
    return [_le("intact-side vGRF peak [BW]", s["intact_grf_peak_bw"], INTACT_GRF_PEAK_BW, "ground force")]


def verdict(s: Mapping) -> dict[str, Any]:
    """{"gait_verdict": "passed" | "failed", "gait_failures": [...]} from the gates that always apply."""
    failed = [g for g in basic_gates(s) + help_gates(s) + intact_gates(s) if not g.passed]
    return {
        "gait_verdict": "failed" if failed else "passed",
        "gait_failures": [
            f"{g.name}: {'n/a' if g.value is None else format(g.value, '.4g')} (limit {g.limit})"
            for g in failed
        ],
    }


def all_gates(
    s: Mapping,
    data: Mapping | None = None,
    min_strides: int = MIN_STRIDES,
    prosthetic_side: str | None = None,
) -> list[Gate]:
    """Every gate of a gait: basic, contacts and strides, tracking both ways, external help, and against
    `data` (keys as `data_gates`) when given. On a `prosthetic_side` the data's ground-force and timing
    gates are compared and reported but do not gate: a prosthetic foot is not expected to load like the
    data's (how far it is off is the study's result)."""
    gates = basic_gates(s)
    gates.append(_ge("strides", s.get("strides"), min_strides, "contacts"))
    for side in ("right", "left"):
        cps = _get(s, "contacts_per_stride", side)
        gates.append(
            Gate(
                f"contacts per stride, {side}",
                cps,
                1.0,
                cps is not None and abs(cps - 1.0) <= 0.1,
                "contacts",
            )
        )
    gates.append(
        _le(
            "tracking RMS, clock-aligned [deg]",
            _tracked(s, "tracking_rms_deg"),
            TRACKING_RMS_DEG,
            "tracking",
        )
    )
    gates.append(
        _le(
            "tracking RMS, strike-aligned [deg]",
            _tracked(s, "tracking_rms_strike_deg"),
            TRACKING_RMS_DEG,
            "tracking",
        )
    )
    gates += help_gates(s)
    gates += intact_gates(s)
    if data:
        gates += data_gates(s, data, prosthetic_side)
    return gates


def _ge(name: str, value, limit: float, group: str) -> Gate:
    ok = value is not None and value >= limit
    return Gate(name, None if value is None else float(value), limit, bool(ok), group)


def _within(name: str, value, mean: float, sd: float, k: float, group: str) -> Gate:
    ok = value is not None and abs(value - mean) <= k * sd
    return Gate(
        name, None if value is None else float(value), f"{mean:.3g} ± {k:g}×{sd:.3g}", bool(ok), group
    )


def data_gates(s: Mapping, data: Mapping, prosthetic_side: str | None = None) -> list[Gate]:
    """Against a data set: `data` may hold "vgrf_stance_mean"/"vgrf_stance_sd" (BW, 101 points over
    stance), "vgrf_peak_mean"/"vgrf_peak_sd", "toe_off_pct_mean"/"toe_off_pct_sd",
    "stride_time_mean"/"stride_time_sd", and "band_fraction" with "angles_within_1sd" (fractions)."""
    from pyorchestrate.running.grf import band_fraction

    gates: list[Gate] = []
    for side in ("right", "left"):
        st = s.get(f"stance_{side}") or {}
        if "vgrf_stance_mean" in data and st.get("stance_curve_bw") is not None:
            frac = band_fraction(st["stance_curve_bw"], data["vgrf_stance_mean"], data["vgrf_stance_sd"], 2.0)
            gates.append(_ge(f"vGRF inside ±2 SD, {side} [fraction of stance]", frac, 0.8, "ground force"))
        if "vgrf_peak_mean" in data:
            gates.append(
                _within(
                    f"vGRF peak, {side} [BW]",
                    st.get("stance_peak_bw"),
                    data["vgrf_peak_mean"],
                    data["vgrf_peak_sd"],
                    2.0,
                    "ground force",
                )
            )
        if "toe_off_pct_mean" in data:
            gates.append(
                _within(
                    f"toe-off, {side} [% of stride]",
                    st.get("toe_off_pct"),
                    data["toe_off_pct_mean"],
                    data["toe_off_pct_sd"],
                    2.0,
                    "timing",
                )
            )
        if "stride_time_mean" in data:
            gates.append(
                _within(
                    f"stride time, {side} [s]",
                    st.get("stride_time_s"),
                    data["stride_time_mean"],
                    data["stride_time_sd"],
                    1.0,
                    "timing",
                )
            )
    if "angles_within_1sd" in data:
        side = "left" if prosthetic_side == "right" else "right"
        name = f"angles inside ±1 SD, trunk and {side} leg [fraction of the cycle]"
        gates.append(_ge(name, data["angles_within_1sd"], 0.8, "tracking"))
    if prosthetic_side:
        import dataclasses

        tag, new = f", {prosthetic_side} [", f", {prosthetic_side} (prosthetic: compared, not gated) ["
        gates = [
            dataclasses.replace(g, name=g.name.replace(tag, new), gating=False) if tag in g.name else g
            for g in gates
        ]
    return gates
