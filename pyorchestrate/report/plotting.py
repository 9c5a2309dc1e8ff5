"""What every report figure shares: colours and sizes, the stride folder (`Folder`), the reference band,
axes and titles, saving, and the joint angles of a run against the reference.

Model curves are folded onto % of stride between successive foot strikes of the same foot (each leg from
its own foot's strikes, so both start at their own foot strike like the reference) and shown as mean ± 1 SD
over the strides after the first (the first is the start-up transient). The reference is the shipped
Hamner & Delp (2013) mean ± 1 SD (between-subject) at the run's speed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pyorchestrate import outdir
from pyorchestrate.report import canvas
from pyorchestrate.report.results import (
    N_POINTS,
    ReferenceCurves,
    RunData,
    fold_strides,
)

DEG = 180.0 / math.pi
DPI = 110
#: colours: right leg, left leg, prosthetic leg, HAT / whole body, reference band and mean
C_RIGHT, C_LEFT, C_PROSTH, C_BODY, C_HAT = "#1f5fa8", "#2a9d3a", "#d62728", "#222222", "#7b3fa0"
C_REF_BAND, C_REF = "0.82", "0.15"
#: line widths of the right and left leg's mean: the right one wider, so a symmetric gait shows both
SIDE_LW = (2.6, 1.3)
STICK_DT = 0.04  # s between drawn stick figures (paper's Fig. 5: ~40 ms)
GIF_FPS = 25
GIF_MAX_FRAMES = 250
GIF_DPI = 80
RESIDUAL_GUIDE = 0.05  # ±5 % body weight
INDEX_NAME = "index.json"


class Skip(Exception):
    """A figure cannot be drawn from this run (missing columns, no prosthesis, too few strides)."""


# ----------------------------------------------------------------------------------------------- helpers


def save_figure(fig: canvas.Figure, path: Path) -> Path:
    """Write via a temporary file and rename, so an existing figure is never left half-written."""
    try:
        with outdir.replacing(path) as tmp:  # Ctrl-C or a full disk leaves no temporary file behind
            fig.savefig(tmp, dpi=DPI, format=path.suffix[1:])
    finally:
        canvas.close(fig)
    return path


def side_names(run: RunData) -> tuple[str, str]:
    """Legend names of the right and left leg (prosthetic / intact for an amputee)."""
    p = run.prosthetic_side
    if p is None:
        return "right", "left"
    return ("prosthetic (right)", "intact (left)") if p == 0 else ("intact (right)", "prosthetic (left)")


def side_colours(run: RunData) -> tuple[str, str]:
    p = run.prosthetic_side
    return (C_PROSTH if p == 0 else C_RIGHT, C_PROSTH if p == 1 else C_LEFT)


def require_columns(run: RunData, names: list[str]) -> None:
    missing = run.missing(*names)
    if missing:
        shown = ", ".join(missing[:3]) + (f" (+{len(missing) - 3} more)" if len(missing) > 3 else "")
        raise Skip(f"result.csv lacks {shown}")


class Folder:
    """Folds a run's signals per side, remembering how many strides were used (and any fallback)."""

    def __init__(self, run: RunData):
        self.run = run
        self.strikes = (run.strikes(0), run.strikes(1))
        self.notes: list[str] = []
        self.count = [0, 0]

    def require_strides(self) -> None:
        """Skip the figure when neither foot completed a stride (two strikes of the same foot)."""
        if all(len(s) < 2 for s in self.strikes):
            fall = self.run.summary.get("fall_time") if self.run.summary.get("fell") else None
            why = f" (fell at {float(fall):.2f} s)" if fall is not None else ""
            raise Skip(f"no complete stride: neither foot struck the ground twice{why}")

    def fold(self, y: np.ndarray, side: int) -> np.ndarray:
        """(n_strides, 101) of y over the side's strides after the first (all strides if only one)."""
        s = self.strikes[side]
        rows = fold_strides(self.run.time, y, s, skip_first=True)
        if rows.shape[0] == 0:
            rows = fold_strides(self.run.time, y, s, skip_first=False)
            if rows.shape[0]:
                msg = f"{'right' if side == 0 else 'left'} leg: only one complete stride, the start-up stride is shown"
                if msg not in self.notes:
                    self.notes.append(msg)
        self.count[side] = rows.shape[0]
        return rows

    def stride_time(self, side: int = 0) -> float | None:
        s = self.strikes[side]
        if len(s) < 2:
            return None
        d = np.diff(s)
        return float(np.mean(d[1:] if len(d) > 1 else d))


def draw_band(
    ax: canvas.Axes,
    pct: np.ndarray,
    rows: np.ndarray,
    colour: str,
    label: str,
    ls: str = "-",
    lw: float = 1.6,
) -> None:
    """Mean line ± 1 SD band of folded rows; a single stride is drawn as a line without band."""
    if rows.shape[0] == 0:
        return
    mean = rows.mean(axis=0)
    if rows.shape[0] > 1:
        sd = rows.std(axis=0, ddof=1)
        ax.fill_between(pct, mean - sd, mean + sd, color=colour, alpha=0.18, lw=0)
    ax.plot(pct, mean, color=colour, ls=ls, lw=lw, label=f"{label} (n={rows.shape[0]})")


def draw_reference_band(
    ax: canvas.Axes, pct: np.ndarray, mean: np.ndarray, sd: np.ndarray | None, label: str
) -> None:
    """Reference mean (dashed) with its ± 1 SD band; without SD (rates) only the line, labelled as given."""
    if sd is not None:
        ax.fill_between(pct, mean - sd, mean + sd, color=C_REF_BAND, lw=0, label=f"{label} ± 1 SD")
        label = f"{label} mean"
    ax.plot(pct, mean, color=C_REF, ls="--" if sd is not None else "-.", lw=1.2, label=label)


def rms_difference(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def stride_axes(ax: canvas.Axes, ylabel: str, title: str) -> None:
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of stride (0 = foot strike)", fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.25, lw=0.5)


def reference_label(ref: ReferenceCurves) -> str:
    return f"Hamner & Delp {ref.speed:g} m/s"


def figure_legend(fig: canvas.Figure, axes: list[canvas.Axes], ncol: int = 6) -> None:
    """One legend for the whole figure below the panels (union of the panels' labels, first seen wins)."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            key = lab.split(" (n=")[0]
            if key not in [x.split(" (n=")[0] for x in labels]:
                handles.append(h)
                labels.append(lab)
    fig.legend(
        handles, labels, loc="outside lower center", ncol=min(ncol, len(labels)), fontsize=8, frameon=False
    )


def model_title(run: RunData, folder: Folder, ref: ReferenceCurves) -> str:
    st = folder.stride_time(0)
    st_txt = f"model stride {st:.3f} s" if st else "no complete stride"
    return f"{run.label}: {st_txt}, reference stride {ref.stride_time:.3f} s ({reference_label(ref)})"


def stride_pct() -> np.ndarray:
    return np.linspace(0.0, 100.0, N_POINTS)


def joint_angles(run: RunData) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Anatomical joint angles and rates (deg, deg/s; hip/knee flexion +, dorsiflexion +), (N, 6)."""
    from pyorchestrate.data import conventions as cv

    notes: list[str] = []
    ang = run.vector("body.jointAngle", range(1, 7))
    vel = run.vector("body.jointVel", range(1, 7))
    if ang is None:
        q = run.vector("body.q", range(3, 10))
        if q is None:
            raise Skip("result.csv lacks body.jointAngle[1..6] and body.q[3..9]")
        cols = []
        for k in (1, 4):
            th = cv.joints_from_segments(q[:, 0], q[:, k], q[:, k + 1], q[:, k + 2])
            cols += list(cv.joints_model_to_anatomical(*th))
        ang = np.stack(cols, axis=-1)
        notes.append("joint angles computed from q (body.jointAngle not recorded)")
    if vel is None:
        vel = np.gradient(ang, run.time, axis=0)
        notes.append("joint angular velocities differentiated (body.jointVel not recorded)")
    return ang * DEG, vel * DEG, notes


def reference_joint(ref: ReferenceCurves, key: str) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Reference mean, SD and rate of a model-convention anatomical joint angle.

    The model's hip is the thigh relative to the HAT (trunk), so its reference is thigh angle + trunk lean
    (the data's hip_flex is pelvis-relative); its SD combines the two SDs as if independent.
    """
    if key == "hip":
        mean = ref.mean["thigh_angle"] + ref.mean["trunk_lean"]
        sd = np.hypot(ref.sd["thigh_angle"], ref.sd["trunk_lean"]) if "thigh_angle" in ref.sd else None
        return mean, sd, ref.rate["thigh_angle"] + ref.rate["trunk_lean"]
    name = {"knee": "knee_flex", "ankle": "ankle_dorsi"}[key]
    return ref.mean[name], ref.sd.get(name), ref.rate[name]


def fmt_value(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, Mapping):
        return ", ".join(f"{k} {fmt_value(x)}" for k, x in v.items())
    return str(v)
