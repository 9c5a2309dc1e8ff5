"""The optimisation's figures: the SACH stiffness sensitivity (the paper's Fig. 9) over several runs and
an optimiser's convergence from its log.csv."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.limits import clip
from pyorchestrate.report import canvas
from pyorchestrate.report.elements import Figure
from pyorchestrate.report.labels import run_status
from pyorchestrate.report.plotting import (
    C_LEFT,
    C_PROSTH,
    C_RIGHT,
    Folder,
    draw_reference_band,
    joint_angles,
    reference_joint,
    reference_label,
    rms_difference,
    save_figure,
    stride_axes,
    stride_pct,
)
from pyorchestrate.report.results import (
    ReferenceCurves,
    load_run,
    reference_curves,
)

# ----------------------------------------------------------------------------------------------- Fig. 9


def sensitivity_figure(
    runs: Mapping[str, str | Path], out_png: str | Path, *, reference: ReferenceCurves | None = None
) -> Path:
    """Fig. 9: prosthetic ankle angle over % of stride for several runs (e.g. SACH stiffness −20 %, 0, +20 %)
    against the normal reference ± 1 SD; the legend gives each run's RMS vs the reference mean, or, for a
    run that fell or failed its gait (`labels.run_status`), FAILED and why (dashed grey, no RMS)."""
    if not runs:
        raise UserError("sensitivity_figure: no runs given (expected {label: result_dir})")
    loaded = {label: load_run(d) for label, d in runs.items()}
    first = next(iter(loaded.values()))
    ref = reference if reference is not None else reference_curves(first.speed)
    mean, sd, _ = reference_joint(ref, "ankle")
    pct = stride_pct()
    fig, ax = canvas.subplots(figsize=(7.5, 4.8), layout="constrained")
    draw_reference_band(ax, ref.pct, mean, sd, f"normal, {reference_label(ref)}")
    cmap = canvas.get_cmap("viridis")
    for i, (label, run) in enumerate(loaded.items()):
        side = run.prosthetic_side if run.prosthetic_side is not None else 0
        ang, _, _ = joint_angles(run)
        rows = Folder(run).fold(ang[:, 3 * side + 2], side)
        if rows.shape[0] == 0:
            ax.plot([], [], color="0.5", label=f"{label}: no complete stride")
            continue
        colour = cmap(i / max(len(loaded) - 1, 1) * 0.75)  # stop before the pale yellow end
        m = rows.mean(0)
        status = run_status(run.summary)
        if status is not None and status.failed:  # drawn, but never as a result: no RMS, marked FAILED
            ax.plot(pct, m, color="0.55", lw=1.2, ls="--", label=f"{label}: {clip(status.text, 70)}")
            continue
        rms = rms_difference(m, np.interp(pct, ref.pct, mean))
        ax.plot(
            pct,
            m,
            color=colour,
            lw=1.8,
            label=f"{label}: RMS {rms:.2f}° vs reference mean (n={rows.shape[0]})",
        )
    stride_axes(ax, "ankle dorsiflexion (deg)", "Prosthetic ankle: SACH stiffness sensitivity (stride means)")
    ax.legend(fontsize=7)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out)


#: caption of sensitivity_figure's plot (Fig. 9) in a report
SENSITIVITY_CAPTION = (
    "Prosthetic ankle angle over % of stride, stride means, with the SACH foot's optimised stiffness "
    "scaled by each factor, against the normal ankle of Hamner & Delp (2013) ± 1 SD (the paper's Fig. 9); "
    "the legend gives each run's RMS difference from the reference mean; a run that fell or failed its gait "
    "is dashed grey and marked FAILED with the reason, without an RMS."
)


# ----------------------------------------------------------------------------------------------- optimisation


def _read_log(opt_dir: Path) -> list[dict[str, str]]:
    import csv

    path = opt_dir / "log.csv"
    if not path.is_file():
        raise UserError(
            f"{path}: not found (expected an optimisation folder written by `pyorchestrate optimize`)"
        )
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or not {"stage", "iteration", "n_eval", "best"} <= set(rows[0]):
        raise UserError(
            f"{path}: expected the columns stage, iteration, n_eval, best (an optimiser's log.csv)"
        )
    return rows


def _evaluations(opt_dir: Path) -> dict[tuple[str, int], list[float]]:
    """Finite objective values per (stage, iteration) from evaluations.jsonl (empty when absent)."""
    path = opt_dir / "evaluations.jsonl"
    out: dict[tuple[str, int], list[float]] = {}
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
            f = float(rec["f"])
        except (ValueError, KeyError, TypeError):
            continue
        if math.isfinite(f):
            out.setdefault((str(rec.get("stage")), int(rec.get("iteration", 0))), []).append(f)
    return out


def _float(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def convergence_figure(opt_dir: str | Path, out_png: str | Path, label: str | None = None) -> Figure:
    """The optimiser's convergence from its folder's log.csv (and evaluations.jsonl): best objective so far
    and each GA generation's median against the evaluations used, pattern-search evaluations as dots;
    logarithmic when the values span more than a factor of 30."""
    d = Path(opt_dir)
    rows = _read_log(d)
    evals = _evaluations(d)
    n = np.array([_float(r["n_eval"]) for r in rows])
    best = np.array([_float(r["best"]) for r in rows])
    ga = [i for i, r in enumerate(rows) if r["stage"] in ("ga", "nsga2")]
    pat = [i for i, r in enumerate(rows) if r["stage"] == "pattern"]
    fig, ax = canvas.subplots(figsize=(8.0, 4.4), layout="constrained")
    ax.step(n, best, where="post", color=C_RIGHT, lw=2.0, label="best objective so far")
    shown = [best[np.isfinite(best)]]
    if ga:
        med = []
        for i in ga:
            fs = evals.get((rows[i]["stage"], int(_float(rows[i]["iteration"]))))
            med.append(float(np.median(fs)) if fs else _float(rows[i].get("mean")))
        what = "median" if evals else "mean"
        ax.plot(n[ga], med, "o-", color=C_LEFT, ms=4, lw=1.0, label=f"GA generation {what}")
        shown.append(np.array(med)[np.isfinite(med)])
    if pat:
        fs = [f for i in pat for f in evals.get(("pattern", int(_float(rows[i]["iteration"]))), [])]
        xs = [n[i] for i in pat for _ in evals.get(("pattern", int(_float(rows[i]["iteration"]))), [])]
        if fs:
            ax.plot(xs, fs, ".", color=C_PROSTH, ms=4, alpha=0.7, label="pattern-search evaluations")
            shown.append(np.array(fs))
        if ga:
            ax.axvline(n[ga[-1]], color="0.5", ls=":", lw=1.0)
            ax.text(
                n[ga[-1]], 1.0, " pattern search", transform=ax.get_xaxis_transform(), fontsize=7, va="top"
            )
    values = np.concatenate(shown) if shown else np.array([])
    if values.size and values.min() > 0 and values.max() / values.min() > 30:
        ax.set_yscale("log")
    ax.set_xlabel("objective evaluations", fontsize=8)
    ax.set_ylabel("objective F", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.25, lw=0.5, which="both")
    ax.legend(fontsize=7)
    final = best[np.isfinite(best)]
    title = f"{label}: " if label else ""
    ax.set_title(
        f"{title}optimiser convergence" + (f", best F = {final[-1]:.4g}" if final.size else ""), fontsize=9
    )
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, out)
    parts = [f"{len(ga)} GA generations"] if ga else []
    if pat:
        parts.append(f"{len(pat)} pattern-search evaluations")
    head = f"{label}: optimiser" if label else "Optimiser"
    caption = (
        f"{head} convergence ({', '.join(parts) or 'no iteration logged'}): the best objective value found so "
        "far against the number of objective evaluations"
        + (", with each GA generation's median" if ga else "")
        + (" and every pattern-search evaluation (dots)" if pat else "")
        + "."
    )
    return Figure(out, caption, f"convergence-{d.name}")


def pareto_figure(opt_dir: str | Path, out_png: str | Path) -> Figure:
    """A multi-objective optimisation's Pareto front (result.json) over every evaluation that did not get the
    penalty (evaluations.jsonl, grey: failed, fell, or failed a gait gate under `require_gait`): objective 1 against each other objective (up to three panels), each in its
    own sign (a maximised objective is shown as the value, larger is better)."""
    d = Path(opt_dir)
    doc = json.loads((d / "result.json").read_text(encoding="utf-8"))
    objectives = doc["objectives"]
    names = [o["name"] for o in objectives]
    signs = [-1.0 if o["sense"] == "maximise" else 1.0 for o in objectives]
    front = np.array([[p["objectives"][n] for n in names] for p in doc["pareto_front"]], dtype=float)
    penalty = float(doc.get("penalty", math.inf))
    seen = []
    path = d / "evaluations.jsonl"
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            f = rec.get("objectives")
            good = isinstance(f, list) and len(f) == len(names) and all(float(v) < penalty for v in f)
            if rec.get("status") == "ok" and good:
                seen.append([s * float(v) for s, v in zip(signs, f, strict=True)])
    seen_a = np.array(seen, dtype=float).reshape(-1, len(names))
    pairs = [(0, j) for j in range(1, min(len(names), 4))]
    fig, axes = canvas.subplots(1, len(pairs), figsize=(4.2 * len(pairs) + 0.6, 4.0), layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, (i, j) in zip(axes, pairs, strict=True):
        if seen_a.size:
            ax.plot(seen_a[:, j], seen_a[:, i], ".", color="0.7", ms=4, label="evaluations")
        if front.size:
            o = np.argsort(front[:, j])
            ax.plot(front[o, j], front[o, i], "o-", color=C_RIGHT, ms=5, lw=1.2, label="Pareto front")
        for k, axis in ((j, ax.set_xlabel), (i, ax.set_ylabel)):
            axis(f"{names[k]} ({'maximised' if signs[k] < 0 else 'minimised'})", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25, lw=0.5)
        ax.legend(fontsize=7)
    axes[0].set_title(
        f"Pareto front: {len(front)} points; {len(seen_a)} evaluations without the penalty", fontsize=9
    )
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, out)
    caption = (
        f"The Pareto front of {', '.join(names)} (NSGA-II, final population's non-dominated points, "
        "failed evaluations left out) over every evaluation that did not get the penalty (grey): no point of the front "
        "can improve one objective without worsening another."
    )
    return Figure(out, caption, f"pareto-{d.name}")
