"""The feet compared on one figure page: prosthetic ankle against the normal reference, the intact side's
vertical GRF against the measured band, ankle work per stride, and joint-torque peaks."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.report import canvas
from pyorchestrate.report.plotting import (
    Folder,
    draw_reference_band,
    joint_angles,
    reference_joint,
    rms_difference,
    save_figure,
    stride_pct,
)
from pyorchestrate.report.results import fold_intervals, load_run, reference_curves
from pyorchestrate.running.contacts import complete_stances

JOINT_ORDER = ("hipR", "kneeR", "ankleR", "hipL", "kneeL", "ankleL")


def feet_figure(runs: Mapping[str, str | Path], rows: Sequence[Mapping], out_png: str | Path) -> Path:
    """Four panels for the runs {label: result_dir} and their comparison rows (`study.comparison.row`, matched by
    label; the bar panels show the rows in their order)."""
    if not runs:
        raise UserError("feet_figure: no runs given (expected {label: result_dir})")
    loaded = {label: load_run(d) for label, d in runs.items()}
    ref = reference_curves(next(iter(loaded.values())).speed)
    pct = stride_pct()
    cmap = canvas.get_cmap("tab10")
    fig, axes = canvas.subplots(2, 2, figsize=(12, 8.5), layout="constrained")
    a_ank, a_grf, a_work, a_tq = axes.ravel()
    mean, sd, _ = reference_joint(ref, "ankle")
    draw_reference_band(a_ank, ref.pct, mean, sd, "normal reference")
    draw_reference_band(a_grf, ref.stance_pct, ref.stance_mean["vgrf"], ref.stance_sd["vgrf"], "measured")
    failed_of = {r["label"]: bool(r.get("failed")) for r in rows}
    for i, (label, run) in enumerate(loaded.items()):
        colour = cmap(i % 10)
        failed = failed_of.get(label, False)
        style = "--" if failed else "-"
        tag = f"{label}{' (gait FAILED)' if failed else ''}"
        side = run.prosthetic_side if run.prosthetic_side is not None else 0
        ang, _, _ = joint_angles(run)
        folded = Folder(run).fold(ang[:, 3 * side + 2], side)
        if folded.shape[0]:
            m = folded.mean(0)
            rms = rms_difference(m, np.interp(pct, ref.pct, mean))
            a_ank.plot(pct, m, style, color=colour, lw=1.6, label=f"{tag}: RMS {rms:.2f}° vs the data mean")
        intact = 1 - side if run.prosthetic_side is not None else 1
        suf = "RL"[intact]
        fy = run.col(f"body.grf{suf}[2]")
        iv = complete_stances(run.time, fy)[1:]
        if iv:
            curve = fold_intervals(run.time, fy / run.body_weight, iv).mean(0)
            a_grf.plot(pct, curve, style, color=colour, lw=1.6, label=f"{tag}: peak {curve.max():.2f} BW")
    a_ank.set(xlabel="% of stride (prosthetic-side strike to strike)", ylabel="ankle dorsiflexion (deg)")
    a_ank.set_title("(a) Prosthetic ankle (the normal runner: right ankle)", fontsize=9)
    a_grf.set(xlabel="% of stance", ylabel="vertical GRF (BW)")
    a_grf.set_title("(b) Intact-side vertical GRF (stances after the first)", fontsize=9)
    for ax in (a_ank, a_grf):
        ax.legend(fontsize=7)
        ax.grid(alpha=0.25, lw=0.5)
        ax.set_xlim(0, 100)
    labels = [r["label"] for r in rows]
    x = np.arange(len(rows))
    keys = (
        ("stored_J_per_stride", "stored"),
        ("returned_J_per_stride", "returned"),
        ("net_J_per_stride", "net"),
    )
    for k, (key, name) in enumerate(keys):
        vals = [np.nan if r["ankle_work"].get(key) is None else r["ankle_work"][key] for r in rows]
        a_work.bar(x + (k - 1) * 0.27, vals, 0.27, label=name)
    a_work.axhline(0, color="0.3", lw=0.6)
    a_work.set_xticks(x, labels, fontsize=7, rotation=15)
    a_work.set_ylabel("J per stride")
    a_work.set_title("(c) Prosthetic ankle work per stride (foot unit + lock)", fontsize=9)
    a_work.legend(fontsize=7)
    width = 0.8 / max(len(rows), 1)
    xj = np.arange(len(JOINT_ORDER))
    for i, r in enumerate(rows):
        tq = r.get("joint_torque_peak_Nm_per_kg") or {}
        a_tq.bar(xj + (i - (len(rows) - 1) / 2) * width, [tq.get(j, np.nan) for j in JOINT_ORDER], width,
                 color=cmap(i % 10), label=r["label"])  # fmt: skip
    a_tq.set_xticks(xj, JOINT_ORDER, fontsize=8)
    a_tq.set_ylabel("peak |torque| / body mass (N·m/kg)")
    a_tq.set_title("(d) Joint-torque peaks (whole strides; prosthetic ankle: foot unit + lock)", fontsize=9)
    a_tq.legend(fontsize=7)
    for ax in (a_work, a_tq):
        ax.grid(alpha=0.25, lw=0.5, axis="y")
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out)
