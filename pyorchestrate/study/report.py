"""The study's report.html: sections in the paper's order, every table with readable labels and units, every
failed gait shown as failed, every optimum on a bound flagged."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pyorchestrate.running.schema import lookup
from pyorchestrate.study.comparison import for_display

QUICK_BANNER = (
    "Quick run (--quick): small populations, two generations and 2-3 s horizons. These numbers check that "
    "the pipeline works; they are not the study's results."
)  # the study's own wording of report.html.QUICK_BANNER


#: the GA stages as the report names them
STAGES = {"normal_gains": "normal runner's PD gains", "sach": "SACH foot", "esr": "ESR foot",
          "powered": "powered ankle", "esr_own": "ESR foot, its own gait"}  # fmt: skip


def _stage(key: str) -> str:
    return STAGES.get(key, key.replace("_", " "))


def _n(v: Any, spec: str = ".3g") -> Any:
    return None if v is None else (format(v, spec) if isinstance(v, float) else v)


def _join(*values: Any) -> str:
    """Values of one cell, 'a / b / c', a missing one as a dash."""
    return " / ".join("—" if v is None else str(_n(v)) for v in values)


def _gait(r: Mapping) -> str:
    if not r.get("failed"):
        return "passed"
    return "FAILED: " + "; ".join(r.get("gait_failures") or ["gait not judged"])


def comparison_rows(rows: list[Mapping]) -> list[dict[str, Any]]:
    """The comparison rows as table rows with labelled columns (units in the names)."""
    out = []
    for r in map(for_display, rows):  # a run that fell: its verdict, no measurement
        res, aw = r["residual"], r["ankle_work"]
        tq = r.get("joint_torque_peak_Nm_per_kg") or {}
        out.append(
            {
                "run": r["label"],
                "strides": r["strides"],
                "gait": _gait(r),
                "prosthetic ankle RMS, Eq. 7 (deg)": _n(r["ankle_rms_deg"]),
                "tracking RMS of the tracked segments, clock / strike (deg)": _join(
                    lookup(r, "tracking_rms_deg.tracked"), lookup(r, "tracking_rms_strike_deg.tracked")
                ),
                "intact vGRF peak (BW)": _n(r["intact_grf_peak_bw"]),
                "ankle stance range (deg)": _n(r["ankle_stance_range_deg"]),
                "residual peak Fx / Fy (N) / Mz (N·m)": _join(*(res[c]["peak"] for c in ("fx", "fy", "mz"))),
                "residual mean Fx / Fy (N) / Mz (N·m)": _join(*(res[c]["mean"] for c in ("fx", "fy", "mz"))),
                "residual work Fx / Fy / Mz (J/stride)": _join(
                    *(res[c]["work_J_per_stride"] for c in ("fx", "fy", "mz"))
                ),
                "ankle work stored / returned / net (J/stride)": _join(
                    *(aw[k] for k in ("stored_J_per_stride", "returned_J_per_stride", "net_J_per_stride"))
                ),
                "torque peak hip / knee / ankle, intact (N·m/kg)": _join(
                    *(tq.get(j) for j in ("hipL", "kneeL", "ankleL"))
                ),
            }
        )
    return out


def _targets(t: Mapping) -> list[dict[str, Any]]:
    return [
        {
            "target": v["label"],
            "measured": _n(v["value"], ".4g") if not isinstance(v["value"], str) else v["value"],
            "met": "met" if v["met"] else "NOT met",
        }  # fmt: skip
        for v in t.values()
    ]


def _parameters(study: Mapping) -> list[dict[str, Any]]:
    rows = []
    for stage, st in study["stages"].items():
        if "variables" not in st:
            continue
        hits = {h["name"]: h for h in st.get("at_bound") or []}
        for name, value in st["variables"].items():
            lo, hi = (st.get("bounds") or {}).get(name, (None, None))
            h = hits.get(name)
            rows.append(
                {
                    "GA stage": _stage(stage),
                    "parameter": name,
                    "optimum": _n(value, ".5g"),
                    "start": _n((st.get("start") or {}).get(name), ".5g"),
                    "bounds": f"{_n(lo, '.5g')} … {_n(hi, '.5g')}",
                    "on a bound": f"ON THE {h['side'].upper()} BOUND: the bounds, not the objective, set it"
                    if h
                    else "no",
                }
            )
    return rows


def _gate(name: str, g: Mapping) -> dict[str, Any]:
    return {
        "result": name,
        "passed": "passed" if g["passed"] else "FAILED",
        "worst segment RMS change at half the step (deg)": _n(g["worst_difference_deg"]),
        "horizon (s)": g["horizon_s"],
        "flags": "; ".join(g["flags"]) or "none",
    }


def _per_joint(d: Mapping, cols: Mapping[str, str]) -> list[dict[str, Any]]:
    return [{"joint": j, **{label: _n(v.get(k)) for k, label in cols.items()}} for j, v in d.items()]


def _paper_mode_section(pm: Mapping, st: Mapping) -> Any:
    """The paper's mode: the torque the feedback applied beyond the normal runner's feed-forward, and how far
    the synthesised amputee feed-forward is from the normal runner's."""
    from pyorchestrate.report.html import Section, Table

    return Section(
        "The paper's mode: normal torques on the healthy joints",
        f"The amputee with the normal runner's feed-forward, references, PD gains, trunk law and clock on "
        f"every healthy joint: {pm['verdict']}. The first table is the torque the feedback applied beyond "
        "that feed-forward (what the amputee needs beyond the normal runner's torques); the second how "
        "far the feed-forward of the gait synthesised for the amputee is from the normal runner's.",
        tables=[
            Table(
                "extra torque, paper's mode",
                [
                    {
                        **row,
                        "normal runner's own feedback, RMS (N·m)": _n(
                            lookup(pm, f"normal_extra_torque.{row['joint']}.rms_Nm")
                        ),
                    }
                    for row in _per_joint(
                        pm["extra_torque"],
                        {"rms_Nm": "RMS (N·m)", "peak_Nm": "peak (N·m)", "rms_Nm_per_kg": "RMS (N·m/kg)"},
                    )
                ],  # fmt: skip
            ),
            Table(
                "synthesised amputee feed-forward minus the normal runner's",
                _per_joint(
                    st["ocp_feedforward_vs_normal"],
                    {
                        "rms_Nm": "RMS (N·m)",
                        "rms_Nm_per_kg": "RMS (N·m/kg)",
                        "relative": "relative to the normal's RMS",
                    },
                ),
            ),
        ],  # fmt: skip
    )


def _feet_section(out: Path, comp: Mapping, failed: list[str]) -> Any:
    """The feet compared: the four-panel figure and the comparison table."""
    from pyorchestrate.report.html import Figure, Section, Table

    return Section(
        "Prosthetic feet compared",
        "The normal runner, the three feet each after its own GA (healthy joints under the gait "
        "synthesised with the SACH in the dynamics and the optimised gains), the ESR foot on the gait "
        "synthesised with it in the dynamics (its own controller) after its GA, the paper's mode and the "
        "open loops.",
        figures=[
            Figure(
                out / comp["figure"],
                "The feet compared: (a) prosthetic ankle against the measured normal "
                "ankle (Hamner & Delp 2013; the table's Eq. 7 compares with the same body's normal ankle instead), "
                "(b) intact-side vertical GRF against the measured band, (c) prosthetic "
                "ankle work per stride, (d) joint-torque peaks per body mass. Dashed: gait failed.",
                "feet",
            )
        ],  # fmt: skip
        tables=[Table("comparison", comparison_rows(comp["rows"]))],
        alerts=[f"gait FAILED: {lbl}" for lbl in failed],
    )


def write(out: Path, study: Mapping) -> Path:
    """out/report.html from study.json's content."""
    from pyorchestrate.report.html import Figure, Section, Table, figures_section, write_report
    from pyorchestrate.report.opt_plots import SENSITIVITY_CAPTION, convergence_figure

    st = study["stages"]
    comp = study["comparison"]
    pm = st["paper_mode"]
    failed = [r["label"] for r in comp["rows"] if r["failed"]]
    sens_failed = [r["label"] for r in st["sensitivity"]["runs"] if r["failed"]]
    ga_stages = [k for k, v in st.items() if "variables" in v]
    convergence = []
    for k in ga_stages:
        try:
            convergence.append(
                convergence_figure(out / k, out / k / "convergence.png", label=f"GA stage: {_stage(k)}")
            )
        except Exception as exc:  # noqa: BLE001 - a missing log is reported, not fatal
            convergence.append(None)
            st[k]["convergence_note"] = f"no convergence plot: {exc}"
    sections = [
        Section(
            "Targets",
            "What this study set out to show, against its final runs.",
            tables=[Table("targets", _targets(study["targets"]))],
            alerts=[f"NOT met: {v['label']}" for v in study["targets"].values() if not v["met"]],
        ),
        figures_section(
            out / "runs" / "normal",
            "Normal running (Figs. 5-7)",
            "Normal runner",
            "The normal runner with the optimised PD gains.",
        ),  # fmt: skip
        figures_section(
            out / "runs" / "sach",
            "Amputee running with the SACH foot (Figs. 5-8)",
            "Amputee, SACH foot",
            "The SACH foot after its GA.",
        ),  # fmt: skip
        Section(
            "SACH stiffness sensitivity (Fig. 9)",
            "The optimised SACH coefficients scaled together. The prosthetic ankle angle is the paper's Fig. 9; "
            "the table shows what the rest of the body does.",
            figures=[Figure(out / st["sensitivity"]["figure"], SENSITIVITY_CAPTION, "fig9")],
            tables=[Table("sensitivity runs", comparison_rows(st["sensitivity"]["runs"]))],
            alerts=[f"gait FAILED: {lbl}" for lbl in sens_failed],
        ),
        _feet_section(out, comp, failed),
        _paper_mode_section(pm, st),
        Section(
            "Open loop",
            f"The amputee's healthy joints replay the normal run's recorded torques without feedback: "
            f"{st['open_loop'].get('verdict', st['open_loop'].get('skipped'))}. With the amputee stride's own "
            f"torques (dynamically consistent for its body) and no feedback: {st['open_loop_own']['verdict']}.",
        ),
        Section(
            "Optimised parameters and GA convergence",
            "Each GA stage's optimum, its start and its bounds; an optimum on a bound is flagged.",
            tables=[Table("optimised parameters", _parameters(study))],
            figures=[f for f in convergence if f is not None],
            alerts=[
                f"{h['name']} = {h['value']:.5g} ON ITS {h['side'].upper()} BOUND ({_stage(k)})"
                for k in ga_stages
                for h in st[k].get("at_bound") or []
            ],  # fmt: skip
            notes=[st[k]["convergence_note"] for k in ga_stages if "convergence_note" in st[k]],
        ),
        Section(
            "Validity gates",
            "Each optimised result re-run at half the internal step over a longer horizon (a GA exploits "
            "integration error): flagged when the gait changes by more than 1° RMS or a run falls.",
            tables=[
                Table(
                    "validity gates",
                    [_gate(_stage(k.removesuffix("_gate")), v) for k, v in st.items() if k.endswith("_gate")],
                )
            ],  # fmt: skip
        ),
    ]
    title = "Running with a below-knee prosthesis: study" + (" (quick run)" if study.get("quick") else "")
    return write_report(
        out / "report.html", title, sections, study.get("provenance"),
        banner=QUICK_BANNER if study.get("quick") else None,
    )  # fmt: skip
