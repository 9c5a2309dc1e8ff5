"""The study's figures from a result directory: stick figures (Fig. 5), angles against the reference
(Figs. 6-7), prosthetic ankle (Fig. 8), GRF, residuals, joint torques, and the SACH sensitivity (Fig. 9).

Model curves are folded onto % of stride between successive foot strikes of the same foot (right leg on
body.contactR, left leg on body.contactL, so both start at their own foot strike like the reference) and
shown as mean ± 1 SD over the strides after the first (the first is the start-up transient). The reference
is the shipped Hamner & Delp (2013) mean ± 1 SD (between-subject) at the run's speed. A figure whose columns
were not recorded is skipped; `figures/index.json` lists every figure, written or skipped, and why.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pyorchestrate import outdir  # noqa: E402
from pyorchestrate.data.reference import toe_off_pct_at  # noqa: E402
from pyorchestrate.errors import UserError  # noqa: E402
from pyorchestrate.report.elements import Figure  # noqa: E402
from pyorchestrate.report.kinematics import joint_positions  # noqa: E402
from pyorchestrate.report.results import (  # noqa: E402
    N_POINTS,
    ReferenceCurves,
    RunData,
    fold_intervals,
    fold_strides,
    load_run,
    reference_curves,
    stance_intervals,
)
from pyorchestrate.running.balance import joint_work  # noqa: E402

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


@dataclass
class FigureInfo:
    """One entry of figures/index.json."""

    file: str
    title: str
    description: str
    columns: list[str]
    written: bool = False
    note: str = ""
    notes: list[str] = field(default_factory=list)


# ----------------------------------------------------------------------------------------------- helpers


def _save(fig: plt.Figure, path: Path) -> Path:
    """Write via a temporary file and rename, so an existing figure is never left half-written."""
    try:
        with outdir.replacing(path) as tmp:  # Ctrl-C or a full disk leaves no temporary file behind
            fig.savefig(tmp, dpi=DPI, format=path.suffix[1:])
    finally:
        plt.close(fig)
    return path


def _side_names(run: RunData) -> tuple[str, str]:
    """Legend names of the right and left leg (prosthetic / intact for an amputee)."""
    p = run.prosthetic_side
    if p is None:
        return "right", "left"
    return ("prosthetic (right)", "intact (left)") if p == 0 else ("intact (right)", "prosthetic (left)")


def _side_colours(run: RunData) -> tuple[str, str]:
    p = run.prosthetic_side
    return (C_PROSTH if p == 0 else C_RIGHT, C_PROSTH if p == 1 else C_LEFT)


def _require(run: RunData, names: list[str]) -> None:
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


def _band(
    ax: plt.Axes, pct: np.ndarray, rows: np.ndarray, colour: str, label: str, ls: str = "-", lw: float = 1.6
) -> None:
    """Mean line ± 1 SD band of folded rows; a single stride is drawn as a line without band."""
    if rows.shape[0] == 0:
        return
    mean = rows.mean(axis=0)
    if rows.shape[0] > 1:
        sd = rows.std(axis=0, ddof=1)
        ax.fill_between(pct, mean - sd, mean + sd, color=colour, alpha=0.18, lw=0)
    ax.plot(pct, mean, color=colour, ls=ls, lw=lw, label=f"{label} (n={rows.shape[0]})")


def _ref_band(ax: plt.Axes, pct: np.ndarray, mean: np.ndarray, sd: np.ndarray | None, label: str) -> None:
    """Reference mean (dashed) with its ± 1 SD band; without SD (rates) only the line, labelled as given."""
    if sd is not None:
        ax.fill_between(pct, mean - sd, mean + sd, color=C_REF_BAND, lw=0, label=f"{label} ± 1 SD")
        label = f"{label} mean"
    ax.plot(pct, mean, color=C_REF, ls="--" if sd is not None else "-.", lw=1.2, label=label)


def _rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def _stride_axes(ax: plt.Axes, ylabel: str, title: str) -> None:
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of stride (0 = foot strike)", fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.25, lw=0.5)


def _ref_label(ref: ReferenceCurves) -> str:
    return f"Hamner & Delp {ref.speed:g} m/s"


def _fig_legend(fig: plt.Figure, axes: list[plt.Axes], ncol: int = 6) -> None:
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


def _model_title(run: RunData, folder: Folder, ref: ReferenceCurves) -> str:
    st = folder.stride_time(0)
    st_txt = f"model stride {st:.3f} s" if st else "no complete stride"
    return f"{run.label}: {st_txt}, reference stride {ref.stride_time:.3f} s ({_ref_label(ref)})"


def _pct() -> np.ndarray:
    return np.linspace(0.0, 100.0, N_POINTS)


# ----------------------------------------------------------------------------------------------- stick figure


def _draw_stick(
    ax: plt.Axes, pos: Mapping[str, np.ndarray], colours: tuple[str, str], lw: float, alpha: float
):
    """One pose: HAT (hip→head with a head dot), each leg hip→knee→ankle and the foot triangle."""
    artists = []
    hip, head = pos["hip"], pos["head"]
    artists += ax.plot([hip[0], head[0]], [hip[1], head[1]], color=C_BODY, lw=lw * 1.4, alpha=alpha)
    artists += ax.plot([head[0]], [head[1]], "o", color=C_BODY, ms=2.5 * lw, alpha=alpha)
    for suffix, colour in (("L", colours[1]), ("R", colours[0])):  # right leg drawn on top
        pts = [hip, pos[f"knee{suffix}"], pos[f"ankle{suffix}"], pos[f"heel{suffix}"], pos[f"toe{suffix}"]]
        pts.append(pos[f"ankle{suffix}"])
        xs, ys = zip(*pts, strict=True)
        artists += ax.plot(xs, ys, color=colour, lw=lw, alpha=alpha, solid_joinstyle="round")
    return artists


def _stick_windows(run: RunData, stride: float) -> list[tuple[float, float, str]]:
    """Time windows shown as strips: the whole run if short, else 3 strides after start-up and the last 3."""
    t0, t1 = float(run.time[0]), float(run.time[-1])
    span = 3 * stride
    fell = run.summary.get("fall_time") if run.summary.get("fell") else None
    end = (
        f"fell at {float(fell):.2f} s: {run.summary.get('fall_reason') or ''}".rstrip(": ")
        if fell
        else "end of run"
    )
    if t1 - t0 <= span + 0.5 * stride:
        return [(t0, t1, "whole run" + (f", {end}" if fell else ""))]
    s = run.strikes(0)
    a0 = float(s[1]) if len(s) > 2 and s[1] + span <= t1 else t0
    b0 = max(t1 - span, a0)
    if b0 - a0 < span:  # the two windows would overlap: one longer strip
        return [(a0, t1, "")]
    return [(a0, a0 + span, "after start-up"), (b0, t1, end)]


def fig_stick(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Stick figures every 40 ms at their true x, in one or two strips of about three strides."""
    cols = [f"body.q[{i}]" for i in range(1, 10)]
    _require(run, cols)
    q = run.vector("body.q", range(1, 10))
    folder = Folder(run)
    stride = folder.stride_time(0) or ref.stride_time
    windows = _stick_windows(run, stride)
    colours = _side_colours(run)
    strips = []
    for a, b, label in windows:
        tt = np.arange(a, b + 1e-9, STICK_DT)
        qq = np.stack([np.interp(tt, run.time, q[:, j]) for j in range(9)], axis=-1)
        strips.append((tt, joint_positions(qq, run.geometry), label))
    xr = []  # x extent of every drawn point per strip
    for _, pos, _ in strips:
        xs = np.concatenate([v[:, 0] for v in pos.values()])
        xr.append((float(xs.min()) - 0.1, float(xs.max()) + 0.1))
    top = max(float(p["head"][:, 1].max()) for _, p, _ in strips) + 0.08
    width = max(4.0, max(hi - lo for lo, hi in xr))  # a short run is not blown up to the page width
    fig_w = 15.0
    row_h = max(2.2, fig_w * (top + 0.1) / width + 0.6)
    fig, axes = plt.subplots(
        len(strips), 1, figsize=(fig_w, row_h * len(strips) + 0.4), squeeze=False, layout="constrained"
    )
    for ax, (tt, pos, label), (lo, _) in zip(axes[:, 0], strips, xr, strict=True):
        for i in range(len(tt)):
            _draw_stick(ax, {k: v[i] for k, v in pos.items()}, colours, lw=0.9, alpha=0.75)
        ax.axhline(0.0, color="0.3", lw=1.0)
        ax.set_xlim(lo, lo + width)
        ax.set_ylim(-0.1, top)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)", fontsize=8)
        ax.set_xlabel("x, distance run (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(f"t = {tt[0]:.2f}-{tt[-1]:.2f} s {('(' + label + ')') if label else ''}", fontsize=9)
    names = _side_names(run)
    handles = [plt.Line2D([], [], color=c, lw=2) for c in (C_BODY, *colours)]
    fig.legend(
        handles,
        ["HAT", *(f"{n} leg" for n in names)],
        loc="outside upper right",
        fontsize=8,
        ncol=3,
        frameon=False,
    )
    fig.suptitle(f"Stick figures every {1000 * STICK_DT:.0f} ms: {run.label}", fontsize=10, x=0.02, ha="left")
    return _save(fig, out)


def _animation(run: RunData) -> tuple[plt.Figure, Callable[[int], list], int]:
    """The animation's figure, its per-frame draw function and the frame count (frames 40 ms apart,
    sped up ×k when the run would exceed GIF_MAX_FRAMES)."""
    _require(run, [f"body.q[{i}]" for i in range(1, 10)])
    q = run.vector("body.q", range(1, 10))
    t0, t1 = float(run.time[0]), float(run.time[-1])
    n_real = int((t1 - t0) / STICK_DT) + 1
    speedup = max(1, math.ceil(n_real / GIF_MAX_FRAMES))
    tt = np.arange(t0, t1 + 1e-9, STICK_DT * speedup)
    qq = np.stack([np.interp(tt, run.time, q[:, j]) for j in range(9)], axis=-1)
    pos = joint_positions(qq, run.geometry)
    grf = {}
    for side, suf in ((0, "R"), (1, "L")):
        names = [f"body.grf{suf}[1]", f"body.grf{suf}[2]", f"body.cop{suf}"]
        if run.has(*names):
            grf[side] = np.stack([np.interp(tt, run.time, run.col(n)) for n in names], axis=-1)
    colours = _side_colours(run)
    half = 1.5  # m of view either side of the hip
    top = max(1.95, float(pos["head"][:, 1].max()) + 0.1)
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * (top + 0.1) / (2 * half) * 0.93 + 0.5))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.1, top=0.93)
    x_all = pos["hip"][:, 0]
    ax.plot([x_all.min() - 2, x_all.max() + 2], [0, 0], color="0.3", lw=1.2)
    ticks = np.arange(math.floor(x_all.min() - 2), math.ceil(x_all.max() + 2), 0.5)
    ax.vlines(ticks, -0.07, 0.0, color="0.3", lw=1.2)
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, top)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    scale = 0.25 / run.body_weight  # m of arrow per N: 1 BW = 0.25 m
    dynamic: list = []
    title = ax.set_title("", fontsize=9)
    fast = f", ×{speedup} speed" if speedup > 1 else ""

    def draw(i: int) -> list:
        for a in dynamic:
            a.remove()
        dynamic.clear()
        x = float(pos["hip"][i, 0])
        ax.set_xlim(x - half, x + half)
        dynamic.extend(_draw_stick(ax, {k: v[i] for k, v in pos.items()}, colours, lw=2.2, alpha=1.0))
        for side, g in grf.items():
            fx, fy, cop = g[i]
            if fy > 1.0:
                arrow = ax.arrow(
                    cop,
                    0.0,
                    fx * scale,
                    fy * scale,
                    width=0.008,
                    head_width=0.04,
                    color=colours[side],
                    alpha=0.6,
                    length_includes_head=True,
                )
                dynamic.append(arrow)
        title.set_text(f"{run.label}   t = {tt[i]:5.2f} s{fast}   (arrows: GRF, 1 BW = 0.25 m)")
        return dynamic

    return fig, draw, len(tt)


def fig_animation(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Animated stick figure (GIF, 25 fps): the view follows the hip; GRF arrows at the centre of pressure.

    Frames are rendered with Agg and written by Pillow with one shared palette (the figure's few colours):
    half the time of matplotlib's PillowWriter, which re-renders every frame through savefig.
    """
    from PIL import Image

    fig, draw, n = _animation(run)
    fig.set_dpi(GIF_DPI)
    frames = []
    palette = None
    for i in range(n):
        draw(i)
        fig.canvas.draw()
        img = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        if palette is None:
            palette = img.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        frames.append(img.quantize(palette=palette, dither=Image.Dither.NONE))
    plt.close(fig)
    with outdir.replacing(out) as tmp:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / GIF_FPS), loop=0
        )
    return out


# ----------------------------------------------------------------------------------------------- angles


def fig_segments(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Segment angles (row 1) and angular velocities (row 2) of HAT, thigh, shank, foot vs the reference."""
    _require(run, [f"body.q[{i}]" for i in range(3, 10)])
    q = run.vector("body.q", range(3, 10)) * DEG
    qd = run.vector("body.qd", range(3, 10))
    notes = []
    if qd is None:
        qd = np.gradient(q, run.time, axis=0)
        notes.append("angular velocities differentiated from q (body.qd not recorded)")
    else:
        qd = qd * DEG
    folder = Folder(run)
    folder.require_strides()
    pct = _pct()
    names = _side_names(run)
    colours = _side_colours(run)
    panels = [
        ("trunk_lean", "HAT: trunk lean (+ forward)", [(-1.0, 0, None)]),
        ("thigh_angle", "thigh angle (+ knee ahead of hip)", [(1.0, 1, 0), (1.0, 4, 1)]),
        ("shank_angle", "shank angle (+ ankle ahead of knee)", [(1.0, 2, 0), (1.0, 5, 1)]),
        ("foot_angle", "foot angle (+ toes up)", [(1.0, 3, 0), (1.0, 6, 1)]),
    ]
    fig, axes = plt.subplots(2, 4, figsize=(15, 7.2), layout="constrained")
    for c, (key, title, traces) in enumerate(panels):
        for r, (sig, ref_mean, ref_sd, unit) in enumerate(
            ((q, ref.mean[key], ref.sd.get(key), "deg"), (qd, ref.rate[key], None, "deg/s"))
        ):
            ax = axes[r, c]
            _ref_band(
                ax,
                ref.pct,
                ref_mean,
                ref_sd,
                _ref_label(ref) if r == 0 else f"{_ref_label(ref)}: rate of the mean (no SD)",
            )
            for sign, j, side in traces:
                s = 0 if side is None else side
                rows = folder.fold(sign * sig[:, j], s)
                lab = "model HAT" if side is None else names[side]
                _band(
                    ax,
                    pct,
                    rows,
                    C_HAT if side is None else colours[side],
                    lab,
                    lw=1.8 if side is None else SIDE_LW[s],
                )
            _stride_axes(
                ax, unit, title if r == 0 else title.split(":")[0].split(" (")[0] + " angular velocity"
            )
    _fig_legend(fig, list(axes.flat))
    fig.suptitle(
        "Segment angles and angular velocities (model mean ± 1 SD over strides after the first)\n"
        + _model_title(run, folder, ref),
        fontsize=10,
    )
    return _save(fig, out), [*notes, *folder.notes]


def _joint_angles(run: RunData) -> tuple[np.ndarray, np.ndarray, list[str]]:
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


def _ref_joint(ref: ReferenceCurves, key: str) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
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


def fig_joints(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Anatomical hip, knee, ankle angles and velocities per leg vs the reference (and controller reference)."""
    ang, vel, notes = _joint_angles(run)
    thref = run.vector("controller.thetaRef", range(1, 4))
    folder = Folder(run)
    folder.require_strides()
    pct = _pct()
    names = _side_names(run)
    colours = _side_colours(run)
    titles = ("hip flexion (thigh rel. to HAT)", "knee flexion", "ankle dorsiflexion")
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.2), layout="constrained")
    for c, key in enumerate(("hip", "knee", "ankle")):
        mean, sd, rate = _ref_joint(ref, key)
        rms_txt = []
        for r, sig in enumerate((ang, vel)):
            ax = axes[r, c]
            _ref_band(
                ax,
                ref.pct,
                mean if r == 0 else rate,
                sd if r == 0 else None,
                _ref_label(ref) if r == 0 else f"{_ref_label(ref)}: rate of the mean (no SD)",
            )
            for side in (0, 1):
                rows = folder.fold(sig[:, 3 * side + c], side)
                _band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
                if r == 0 and rows.shape[0]:
                    rms = _rms(rows.mean(0), np.interp(pct, ref.pct, mean))
                    rms_txt.append(f"{names[side].split(' ')[0]} {rms:.1f}°")
            if r == 0 and thref is not None:
                sign = -1.0 if key == "knee" else 1.0
                rows = folder.fold(sign * thref[:, c] * DEG, 0)
                if rows.shape[0]:
                    ax.plot(
                        pct,
                        rows.mean(0),
                        color="#8a5a00",
                        ls=":",
                        lw=1.4,
                        label="controller reference (right leg)",
                    )
            title = (
                f"{titles[c]}\nRMS vs reference: {', '.join(rms_txt)}"
                if r == 0
                else f"{titles[c].split(' (')[0]} velocity"
            )
            _stride_axes(ax, "deg" if r == 0 else "deg/s", title)
    _fig_legend(fig, list(axes.flat), ncol=4)
    fig.suptitle(
        "Joint angles (anatomical: flexion / dorsiflexion +) and angular velocities "
        "(model mean ± 1 SD over strides after the first)\n" + _model_title(run, folder, ref),
        fontsize=10,
    )
    return _save(fig, out), [*notes, *folder.notes]


def fig_prosthetic_ankle(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Fig. 8: prosthetic-side ankle vs the intact side and the reference; moment-angle loop when recorded."""
    p = run.prosthetic_side
    if p is None:
        raise Skip("not an amputee run (summary.json amputation is not 'right'/'left')")
    ang, vel, notes = _joint_angles(run)
    tau = run.vector("body.tauApplied", (3, 6))
    folder = Folder(run)
    folder.require_strides()
    pct = _pct()
    names = _side_names(run)
    colours = _side_colours(run)
    mean, sd, rate = _ref_joint(ref, "ankle")
    ncol = 3 if tau is not None else 2
    fig, axes = plt.subplots(1, ncol, figsize=(5.0 * ncol, 4.6), layout="constrained")
    rms = {}
    for c, (sig, rm, rs, unit, what) in enumerate(
        (
            (ang, mean, sd, "deg", "ankle dorsiflexion (+) / plantarflexion (−)"),
            (vel, rate, None, "deg/s", "ankle angular velocity"),
        )
    ):
        ax = axes[c]
        _ref_band(ax, ref.pct, rm, rs, _ref_label(ref))
        for side in (p, 1 - p):
            rows = folder.fold(sig[:, 3 * side + 2], side)
            _band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
            if c == 0 and rows.shape[0]:
                rms[side] = _rms(rows.mean(0), np.interp(pct, ref.pct, rm))
        _stride_axes(ax, unit, what)
    if tau is not None:
        ax = axes[2]
        for side in (p, 1 - p):
            a = folder.fold(ang[:, 3 * side + 2], side)
            m = folder.fold(tau[:, side] / run.body_mass, side)
            if a.shape[0]:
                ax.plot(a.mean(0), m.mean(0), color=colours[side], lw=1.6, label=names[side])
                ax.plot(a.mean(0)[0], m.mean(0)[0], "o", color=colours[side], ms=4)
        work = _ankle_work(run, folder, p)
        ax.set_xlabel("ankle dorsiflexion (deg)", fontsize=8)
        ax.set_ylabel("ankle moment (N·m/kg, + dorsiflexing)", fontsize=8)
        ax.set_title(
            f"moment-angle loop (dot = foot strike)\nprosthesis net work {work:+.1f} J per stride"
            if work is not None
            else "moment-angle loop (dot = foot strike)",
            fontsize=9,
        )
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25, lw=0.5)
        ax.legend(fontsize=7)
    axes[0].legend(fontsize=7, loc="best")
    rms_txt = ", ".join(f"{names[s]} {v:.1f}°" for s, v in rms.items())
    given = run.summary.get("ankle_rms_deg")
    given_txt = f"; prosthetic ankle RMS (Eq. 7) {_fmt_value(given)}°" if given is not None else ""
    fig.suptitle(
        f"Prosthetic vs normal ankle: RMS of the stride mean vs reference: {rms_txt}{given_txt}\n"
        + _model_title(run, folder, ref),
        fontsize=9,
    )
    return _save(fig, out), [*notes, *folder.notes]


def _ankle_work(run: RunData, folder: Folder, side: int) -> float | None:
    """Mean net work (J) the ankle torque does on the foot per stride, ∫ τ dθ over the strides after the
    first (running.balance.joint_work: exact for a spring, unlike ∫ τ θ̇ dt at the recording rate)."""
    j = 3 * side + 3
    tau_name = f"body.tauApplied[{j}]"
    theta_name = next((n for n in (f"body.theta[{j}]", f"body.jointAngle[{j}]") if run.has(n)), None)
    if theta_name is None or not run.has(tau_name):  # ankle: anatomical angle = model angle
        return None
    tau, theta = run.col(tau_name), run.col(theta_name)
    s = folder.strikes[side]
    if len(s) < 2:
        return None
    works = []
    for a, b in zip(s[:-1], s[1:], strict=True):
        m = (run.time >= a) & (run.time <= b)
        works.append(joint_work(tau[m], theta[m])[0])
    return float(np.mean(works[1:] if len(works) > 1 else works))


# ----------------------------------------------------------------------------------------------- forces


def fig_grf(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Vertical and fore-aft GRF (BW) over % stance per foot vs the measured stance GRF ± 1 SD."""
    _require(run, ["body.grfR[1]", "body.grfR[2]", "body.grfL[1]", "body.grfL[2]"])
    names = _side_names(run)
    colours = _side_colours(run)
    bw = run.body_weight
    pct = _pct()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    stance_txt = []
    for side, suf in ((0, "R"), (1, "L")):
        fy = run.col(f"body.grf{suf}[2]")
        iv = stance_intervals(run.time, fy)
        if len(iv) > 1:
            iv = iv[1:]  # the first stance is part of the start-up
        if not iv:
            continue
        stance_txt.append(f"{names[side]} stance {np.mean([b - a for a, b in iv]):.3f} s")
        for ax, comp in zip(axes, (2, 1), strict=True):
            rows = fold_intervals(run.time, run.col(f"body.grf{suf}[{comp}]") / bw, iv)
            _band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
    if not stance_txt:
        plt.close(fig)
        raise Skip("no complete stance (vertical GRF above 20 N) in the record")
    ref_stance = toe_off_pct_at(min(max(ref.speed, 2.0), 5.0)) / 100.0 * ref.stride_time
    for ax, key, title in zip(
        axes, ("vgrf", "apgrf"), ("vertical GRF", "fore-aft GRF (+ propulsive, − braking)"), strict=True
    ):
        _ref_band(ax, ref.stance_pct, ref.stance_mean[key], ref.stance_sd[key], f"measured {ref.speed:g} m/s")
        ax.set_xlim(0, 100)
        ax.set_xlabel("% of stance (vertical GRF > 20 N)", fontsize=8)
        ax.set_ylabel("force / body weight (BW)", fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25, lw=0.5)
        if key == "apgrf":
            ax.axhline(0, color="0.4", lw=0.6)
    axes[0].legend(fontsize=7)
    peak = run.summary.get("grf_peak_bw")
    peak_txt = f", vertical GRF peak {_fmt_value(peak)} BW" if peak is not None else ""
    fig.suptitle(
        f"Ground reaction forces per stance (stances after the first, BW = {bw:.0f} N): "
        + ", ".join(stance_txt)
        + f"; measured stance {ref_stance:.3f} s{peak_txt}\n{run.label}",
        fontsize=9,
    )
    return _save(fig, out)


def fig_residuals(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Pelvis residual forces (% BW, ±5 % guides) and moment over time."""
    _require(run, ["body.resApplied[1]", "body.resApplied[2]"])
    bw = run.body_weight
    t = run.time
    fx, fy = run.col("body.resApplied[1]") / bw * 100, run.col("body.resApplied[2]") / bw * 100
    has_m = run.has("body.resApplied[3]")
    fig, axes = plt.subplots(
        2 if has_m else 1,
        1,
        figsize=(12, 6.0 if has_m else 3.6),
        sharex=True,
        squeeze=False,
        layout="constrained",
    )
    ax = axes[0, 0]
    ax.plot(
        t,
        fx,
        color=C_RIGHT,
        lw=1.0,
        label=f"fore-aft F_x (peak {np.max(np.abs(fx)):.1f} %, RMS {np.sqrt(np.mean(fx**2)):.1f} %)",
    )
    ax.plot(
        t,
        fy,
        color=C_PROSTH,
        lw=1.0,
        label=f"vertical F_y (peak {np.max(np.abs(fy)):.1f} %, RMS {np.sqrt(np.mean(fy**2)):.1f} %)",
    )
    for g in (RESIDUAL_GUIDE, -RESIDUAL_GUIDE):
        ax.axhline(100 * g, color="0.35", ls="--", lw=0.9)
    ax.text(t[0], 100 * RESIDUAL_GUIDE, " ±5 % BW guide", fontsize=7, va="bottom", color="0.35")
    ax.set_ylabel("residual force (% body weight)", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    if has_m:
        m = run.col("body.resApplied[3]")
        axes[1, 0].plot(t, m, color=C_BODY, lw=1.0, label=f"HAT moment (peak {np.max(np.abs(m)):.1f} N·m)")
        axes[1, 0].set_ylabel("residual moment (N·m)", fontsize=8)
        axes[1, 0].legend(fontsize=7, loc="upper right")
    fall = run.summary.get("fall_time") if run.summary.get("fell") else None
    for a in axes[:, 0]:
        a.grid(alpha=0.25, lw=0.5)
        a.tick_params(labelsize=7)
        if fall is not None:
            a.axvline(float(fall), color="k", lw=1.2)
    if fall is not None:
        axes[0, 0].text(
            float(fall), axes[0, 0].get_ylim()[1], f" fall at {float(fall):.2f} s", fontsize=7, va="top"
        )
    axes[-1, 0].set_xlabel("time (s)", fontsize=8)
    fig.suptitle(f"Pelvis residual actuators (BW = {bw:.0f} N): {run.label}", fontsize=10)
    return _save(fig, out)


def fig_torques(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Hip, knee, ankle moments over % stride per leg (anatomical signs, N·m/kg)."""
    _require(run, [f"body.tauApplied[{j}]" for j in range(1, 7)])
    tau = run.vector("body.tauApplied", range(1, 7))
    folder = Folder(run)
    folder.require_strides()
    pct = _pct()
    names = _side_names(run)
    colours = _side_colours(run)
    sign = (1.0, -1.0, 1.0)  # τ acts on the child CCW+: hip flexing, knee extending, ankle dorsiflexing
    titles = ("hip moment (+ flexing)", "knee moment (+ flexing)", "ankle moment (+ dorsiflexing)")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6), layout="constrained")
    peaks = []
    for c in range(3):
        ax = axes[c]
        for side in (0, 1):
            rows = folder.fold(sign[c] * tau[:, 3 * side + c] / run.body_mass, side)
            _band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
            if rows.shape[0]:
                peaks.append(
                    f"{titles[c].split(' ')[0]} {names[side].split(' ')[0]} {np.max(np.abs(rows.mean(0))) * run.body_mass:.0f}"
                )
        ax.axhline(0, color="0.4", lw=0.6)
        _stride_axes(ax, "N·m/kg", titles[c])
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"Applied joint torques (body mass {run.body_mass:.1f} kg; no measured moments are shipped for comparison)\n"
        f"peak |mean| N·m: {', '.join(peaks)}",
        fontsize=9,
    )
    return _save(fig, out), folder.notes


# ----------------------------------------------------------------------------------------------- registry

FigureFn = Callable[[RunData, ReferenceCurves, Path], "Path | tuple[Path, list[str]]"]
#: (file, title, description, columns it reads, function), in the order of the paper
FIGURES: list[tuple[str, str, str, list[str], FigureFn]] = [
    (
        "stick_figure.png",
        "Stick figures (the paper's Fig. 5)",
        "Stick figures every 40 ms at their true forward positions, one strip after the start-up and one at the "
        "end of the run; the prosthetic leg is drawn in red.",
        ["body.q[1..9]", "body.contactR"],
        fig_stick,
    ),
    (
        "segment_angles.png",
        "Segment angles and angular velocities (the paper's Figs. 6-7)",
        "Segment angles (top) and angular velocities (bottom) of the HAT, thigh, shank and foot per leg over % "
        "of stride from foot strike, model mean ± 1 SD over the strides after the first, against the measured "
        "running of Hamner & Delp (2013), mean ± 1 SD between subjects.",
        ["body.q[3..9]", "body.qd[3..9]", "body.contactR", "body.contactL"],
        fig_segments,
    ),
    (
        "prosthetic_ankle.png",
        "Prosthetic and normal ankle (the paper's Fig. 8)",
        "Prosthetic ankle angle and angular velocity over % of stride against the intact ankle and the normal "
        "ankle of Hamner & Delp (2013) ± 1 SD, and the ankle moment-angle loop with the net work per stride.",
        ["body.jointAngle[3,6]", "body.jointVel[3,6]", "body.tauApplied[3,6]", "body.contactR/L"],
        fig_prosthetic_ankle,
    ),
    (
        "grf.png",
        "Ground reaction forces",
        "Vertical and fore-aft ground reaction forces per foot, in body weights over % of stance, model mean "
        "± 1 SD over the stances after the first, against the measured stance forces ± 1 SD.",
        ["body.grfR[1..2]", "body.grfL[1..2]"],
        fig_grf,
    ),
    (
        "residuals.png",
        "Residual forces",
        "Residual actuators at the pelvis over time: forward and vertical residual force in % of body weight "
        "(dashed: ±5 % guide) and the residual moment on the HAT.",
        ["body.resApplied[1..3]"],
        fig_residuals,
    ),
    (
        "joint_torques.png",
        "Joint torques",
        "Applied hip, knee and ankle torques per leg over % of stride in N·m per kg body mass (+ flexing, "
        "dorsiflexing), mean ± 1 SD over the strides after the first.",
        ["body.tauApplied[1..6]", "body.contactR/L"],
        fig_torques,
    ),
    (
        "joint_angles.png",
        "Joint angles and angular velocities",
        "Hip, knee and ankle angles (flexion and dorsiflexion +) and angular velocities per leg over % of "
        "stride against Hamner & Delp (2013) ± 1 SD and the controller's reference angles.",
        ["body.jointAngle[1..6]", "body.jointVel[1..6]", "controller.thetaRef[1..3]", "body.contactR/L"],
        fig_joints,
    ),
    (
        "stick_animation.gif",
        "Animated stick figure",
        "The run animated at 25 frames per second; the view follows the hip and the arrows are the ground "
        "reaction forces at the centre of pressure (1 body weight = 0.25 m).",
        ["body.q[1..9]", "body.grfR/L[1..2]", "body.copR/L"],
        fig_animation,
    ),
]


def _fmt_value(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, Mapping):
        return ", ".join(f"{k} {_fmt_value(x)}" for k, x in v.items())
    return str(v)


def run_figures(
    result_dir: str | Path, *, gif: bool = True, reference: ReferenceCurves | None = None
) -> list[Path]:
    """Write every figure the run's columns allow into result_dir/figures/; return the files written.

    figures/index.json lists each figure (written or skipped, with the reason and notes). `gif=False`
    leaves out the animation (the slowest figure).
    """
    run = load_run(result_dir)
    ref = reference if reference is not None else reference_curves(run.speed)
    out_dir = run.path / "figures"
    out_dir.mkdir(exist_ok=True)
    written: list[Path] = []
    index: list[FigureInfo] = []
    for file, title, desc, cols, fn in FIGURES:
        info = FigureInfo(file, title, desc, cols)
        index.append(info)
        if file.endswith(".gif") and not gif:
            info.note = "skipped: animation not requested (gif=False)"
            continue
        try:
            res = fn(run, ref, out_dir / file)
        except Skip as exc:
            info.note = f"skipped: {exc}"
            (out_dir / file).unlink(missing_ok=True)  # no stale figure from an earlier run
            continue
        path, notes = res if isinstance(res, tuple) else (res, [])
        info.written, info.notes = True, list(notes)
        written.append(path)
    doc = {
        "run": run.label,
        "reference": {
            "source": ref.source,
            "speed": ref.speed,
            "stride_time": ref.stride_time,
            "notes": ref.notes,
        },
        "run_notes": run.notes,
        "figures": [vars(i) for i in index],
    }
    with outdir.replacing(out_dir / INDEX_NAME) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return written


def read_index(result_dir: str | Path) -> list[dict]:
    """figures/index.json's figure entries (empty when run_figures has not run)."""
    path = Path(result_dir) / "figures" / INDEX_NAME
    if not path.is_file():
        return []
    return list(json.loads(path.read_text(encoding="utf-8"))["figures"])


def captioned_figures(result_dir: str | Path, label: str | None = None) -> list[Figure]:
    """The run's written figures in the paper's order (FIGURES) with their captions, for a report; `label`
    (e.g. "Normal runner") starts each caption. Draws the figures first when the run has none yet."""
    d = Path(result_dir)
    index = read_index(d)
    if not index:
        run_figures(d, gif=False)
        index = read_index(d)
    entries = {e["file"]: e for e in index}
    out = []
    for file, title, desc, _cols, _fn in FIGURES:
        e = entries.get(file)
        path = d / "figures" / file
        if not e or not e.get("written") or not path.is_file():
            continue
        notes = "".join(f" Note: {n}." for n in e.get("notes", []))
        head = f"{label}: {title[0].lower()}{title[1:]}" if label else title
        out.append(Figure(path, f"{head}. {desc}{notes}", Path(file).stem))
    return out


def skipped_figures(result_dir: str | Path) -> list[str]:
    """One line per figure of the run that was not drawn, with the reason ("Ground reaction forces: ...")."""
    titles = {f: t for f, t, *_ in FIGURES}
    return [
        f"{titles.get(e['file'], e['file'])}: {(e.get('note') or 'not drawn').removeprefix('skipped: ')}"
        for e in read_index(result_dir)
        if not e.get("written")
    ]


# ----------------------------------------------------------------------------------------------- Fig. 9


def sensitivity_figure(
    runs: Mapping[str, str | Path], out_png: str | Path, *, reference: ReferenceCurves | None = None
) -> Path:
    """Fig. 9: prosthetic ankle angle over % of stride for several runs (e.g. SACH stiffness −20 %, 0, +20 %)
    against the normal reference ± 1 SD; the legend gives each run's RMS vs the reference mean."""
    if not runs:
        raise UserError("sensitivity_figure: no runs given (expected {label: result_dir})")
    loaded = {label: load_run(d) for label, d in runs.items()}
    first = next(iter(loaded.values()))
    ref = reference if reference is not None else reference_curves(first.speed)
    mean, sd, _ = _ref_joint(ref, "ankle")
    pct = _pct()
    fig, ax = plt.subplots(figsize=(7.5, 4.8), layout="constrained")
    _ref_band(ax, ref.pct, mean, sd, f"normal, {_ref_label(ref)}")
    cmap = plt.get_cmap("viridis")
    for i, (label, run) in enumerate(loaded.items()):
        side = run.prosthetic_side if run.prosthetic_side is not None else 0
        ang, _, _ = _joint_angles(run)
        rows = Folder(run).fold(ang[:, 3 * side + 2], side)
        if rows.shape[0] == 0:
            ax.plot([], [], color="0.5", label=f"{label}: no complete stride")
            continue
        colour = cmap(i / max(len(loaded) - 1, 1) * 0.75)  # stop before the pale yellow end
        m = rows.mean(0)
        rms = _rms(m, np.interp(pct, ref.pct, mean))
        ax.plot(
            pct,
            m,
            color=colour,
            lw=1.8,
            label=f"{label}: RMS {rms:.2f}° vs reference mean (n={rows.shape[0]})",
        )
    _stride_axes(
        ax, "ankle dorsiflexion (deg)", "Prosthetic ankle: SACH stiffness sensitivity (stride means)"
    )
    ax.legend(fontsize=7)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, out)


#: caption of sensitivity_figure's plot (Fig. 9) in a report
SENSITIVITY_CAPTION = (
    "Prosthetic ankle angle over % of stride, stride means, with the SACH foot's optimised stiffness "
    "scaled by each factor, against the normal ankle of Hamner & Delp (2013) ± 1 SD (the paper's Fig. 9); "
    "the legend gives each run's RMS difference from the reference mean."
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
    ga = [i for i, r in enumerate(rows) if r["stage"] == "ga"]
    pat = [i for i, r in enumerate(rows) if r["stage"] == "pattern"]
    fig, ax = plt.subplots(figsize=(8.0, 4.4), layout="constrained")
    ax.step(n, best, where="post", color=C_RIGHT, lw=2.0, label="best objective so far")
    shown = [best[np.isfinite(best)]]
    if ga:
        med = []
        for i in ga:
            fs = evals.get(("ga", int(_float(rows[i]["iteration"]))))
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
    _save(fig, out)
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
