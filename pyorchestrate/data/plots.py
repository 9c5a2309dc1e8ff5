"""Fit plots: data mean ± SD against the Fourier fit for every curve of a reference (PNG, Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pyorchestrate.data.gaitdata import CURVES
from pyorchestrate.data.reference import Reference
from pyorchestrate.report import canvas

_LABELS = {
    "trunk_lean": "trunk lean (+ forward)",
    "pelvis_lean": "pelvis tilt (+ anterior)",
    "hip_flex": "hip flexion",
    "knee_flex": "knee flexion",
    "ankle_dorsi": "ankle dorsiflexion",
    "thigh_angle": "thigh angle (+ knee ahead)",
    "shank_angle": "shank angle (+ ankle ahead)",
    "foot_angle": "foot angle (+ toes up)",
    "vgrf": "vertical GRF (right foot)",
    "apgrf": "fore-aft GRF (+ propulsive)",
}


def _save(fig: canvas.Figure, path: Path) -> None:
    """Write via a temporary file and rename, so an existing plot is never left half-written."""
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110, format="png")
    canvas.close(fig)
    os.replace(tmp, path)


def _draw(ax: canvas.Axes, ref: Reference, name: str) -> None:
    cyc = ref.cycle
    fit = ref.fits[name]
    unit = CURVES[name].unit
    pct_fine = np.linspace(0.0, 100.0, 501)
    y = cyc.mean[name]
    if name in cyc.sd:
        ax.fill_between(cyc.pct, y - cyc.sd[name], y + cyc.sd[name], color="0.8", label="data ± SD")
    ax.plot(cyc.pct, y, "k.", ms=3, label="data mean")
    ax.plot(
        pct_fine,
        fit.series.value(pct_fine / 100.0 * cyc.stride_time),
        "C3-",
        lw=1.5,
        label=f"Fourier order {fit.series.order}",
    )
    ax.set_title(f"{_LABELS.get(name, name)}: RMS {fit.rms:.3g} {unit}", fontsize=9)
    ax.set_xlabel("% gait cycle (0 = right foot strike)", fontsize=8)
    ax.set_ylabel(unit, fontsize=8)
    ax.set_xlim(0, 100)
    ax.tick_params(labelsize=7)


def plot_fits(ref: Reference, out_dir: str | Path) -> list[Path]:
    """One PNG per curve (fit_<curve>.png) and an overview grid (fits.png); returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    names = list(ref.fits)
    for name in names:
        fig, ax = canvas.subplots(figsize=(5.0, 3.4), layout="constrained")
        _draw(ax, ref, name)
        ax.legend(fontsize=7)
        path = out_dir / f"fit_{name}.png"
        _save(fig, path)
        written.append(path)
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = canvas.subplots(
        rows, cols, figsize=(4.0 * cols, 2.8 * rows), layout="constrained", squeeze=False
    )
    for ax, name in zip(axes.flat, names, strict=False):
        _draw(ax, ref, name)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(
        f"{ref.speed:g} m/s, stride {ref.stride_time:.3f} s: data ± SD vs order-{ref.order} Fourier fit",
        fontsize=10,
    )
    path = out_dir / "fits.png"
    _save(fig, path)
    written.append(path)
    if ref.hip is not None:
        t = np.linspace(0.0, ref.stride_time, 401)
        fig, ax = canvas.subplots(figsize=(5.0, 3.4), layout="constrained")
        ax.plot(100 * t / ref.stride_time, ref.hip.height.value(t), "C0-")
        ax.set_title(
            f"hip height reference (from vGRF), peak-to-peak {1000 * ref.hip.peak_to_peak_m:.0f} mm",
            fontsize=9,
        )
        ax.set_xlabel("% gait cycle", fontsize=8)
        ax.set_ylabel("m", fontsize=8)
        path = out_dir / "hip_height.png"
        _save(fig, path)
        written.append(path)
    return written
