"""The page of `pyorchestrate gait`: the optimal-control stride against the data, the gates, and the check
run's figures, in one self-contained DIR/gait.html."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate.report.html import Section, Table, write_report


def stride_figure(path: Path, sol, cycle, data: Mapping[str, Any]) -> Path:
    """Segment angles (right leg and trunk), vertical GRF of both feet and joint torques of the stride,
    against the data's mean ± 1 SD."""
    from pyorchestrate.data import conventions as cv
    from pyorchestrate.report import canvas

    pct = 100 * sol.t / sol.stride_time
    fig, axes = canvas.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    seg = cycle.model_segments_deg()
    panels = [
        ("trunk lean [deg]", -np.degrees(sol.q[:, 2]), -seg["phi_HAT"], "trunk_lean", -1),
        ("right thigh [deg]", np.degrees(sol.q[:, 3]), seg["phi_thigh"], "thigh_angle", 1),
        ("right shank [deg]", np.degrees(sol.q[:, 4]), seg["phi_shank"], "shank_angle", 1),
        ("right foot [deg]", np.degrees(sol.q[:, 5]), seg["phi_foot"], "foot_angle", 1),
    ]
    for ax, (title, y, ref, key, _sign) in zip(axes.flat[:4], panels, strict=True):
        sd = cycle.sd.get(key)
        if sd is not None:
            ax.fill_between(cycle.pct, ref - sd, ref + sd, color="0.85", label="data ± 1 SD")
        ax.plot(cycle.pct, ref, color="0.3", lw=1, label="data mean")
        ax.plot(pct, y, color="#1f5fa8", lw=1.6, label="optimal-control stride")
        ax.set_title(title)
        ax.set_xlabel("% of stride (0 = right strike)")
    axes.flat[0].legend(fontsize=8)
    ax = axes.flat[4]
    bw = sol.body_weight
    if "vgrf" in cycle.mean:
        m, s = cycle.mean["vgrf"], cycle.sd.get("vgrf")
        if s is not None:
            ax.fill_between(cycle.pct, m - 2 * s, m + 2 * s, color="0.9", label="data ± 2 SD")
        ax.plot(cycle.pct, m, color="0.3", lw=1, label="data mean (right)")
    ax.plot(pct, sol.grfR[:, 1] / bw, color="#1f5fa8", lw=1.6, label="right")
    ax.plot(pct, sol.grfL[:, 1] / bw, color="#2a9d3a", lw=1.2, label="left")
    ax.set_title("vertical GRF [BW]")
    ax.set_xlabel("% of stride")
    ax.legend(fontsize=8)
    ax = axes.flat[5]
    for j, name in enumerate(cv.JOINTS[:3]):
        ax.plot(pct, sol.tau[:, j] / sol.mass, lw=1.4, label=name)
    ax.set_title("joint torques, right leg [N·m/kg]")
    ax.set_xlabel("% of stride")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=100)
    canvas.close(fig)
    return path


def gait_page(out: Path, sol, cycle, data: Mapping[str, Any], report: Mapping[str, Any]) -> Path:
    """DIR/gait.html: what was solved, the gates, the stride against the data and the check run."""
    fig = stride_figure(out / "stride.png", sol, cycle, data)
    gates = [
        {
            "gate": g["name"],
            "value": g["value"],
            "limit": g.get("limit_text", g["limit"]),
            "result": "pass" if g["pass"] else ("FAIL" if g.get("gating", True) else "off (not gated)"),
        }
        for g in report["gates"]
    ]
    oc = report["optimal_control"]
    passed = report["passed"]
    verdict = (
        "every gate passed"
        if passed
        else "FAILED: " + "; ".join(g["gate"] for g in gates if g["result"] == "FAIL")
    )
    text = (
        f"Subject {report['subject']['mass_kg']:g} kg, {report['subject']['height_m']:g} m "
        f"{report['subject']['sex']}{', right below-knee amputee' if report['subject']['amputation'] else ''}; "
        f"{report['speed_ms']:g} m/s, stride {report['stride_time_s']:.3f} s; data: {report['data']['source']}. "
        f"Optimal control: IPOPT {oc['status']} in {oc['solve_s']:.1f} s ({oc['iterations']} iterations). "
        f"Check: {report['check_run'].get('strides')} strides in closed loop. Result: {verdict}."
    )
    sections = [
        Section("Gait", text, tables=[Table("Gates", gates)], notes=list(report["data"]["notes"])),
        Section(
            "The optimal-control stride",
            "One periodic stride solved by trapezoidal collocation on the Body's equations against the data.",
            figures=[(fig, "segment angles, vertical GRF and joint torques of the stride against the data")],
        ),
    ]
    if (out / "check" / "figures").is_dir():
        from pyorchestrate.report.figures import captioned_figures

        figs = captioned_figures(out / "check", label="Check run")  # the run report's own captions
        if figs:
            sections.append(Section("The check run", "The system co-simulated in closed loop.", figures=figs))
    return write_report(out / "gait.html", f"Gait: {report['system']}", sections)
