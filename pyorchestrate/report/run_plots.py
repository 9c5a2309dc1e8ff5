"""The figures of one run: stick figures (Fig. 5) and the animation, segment angles (Figs. 6-7), joint
angles, the prosthetic ankle (Fig. 8), ground reaction forces, residuals and joint torques. Each takes
the run, the reference and the output file, and raises `Skip` when the run lacks what it needs."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from pyorchestrate import outdir
from pyorchestrate.data.reference import toe_off_pct_at
from pyorchestrate.report import canvas
from pyorchestrate.report.kinematics import joint_positions
from pyorchestrate.report.plotting import (
    C_BODY,
    C_HAT,
    C_PROSTH,
    C_RIGHT,
    DEG,
    GIF_DPI,
    GIF_FPS,
    GIF_MAX_FRAMES,
    RESIDUAL_GUIDE,
    SIDE_LW,
    STICK_DT,
    Folder,
    Skip,
    draw_band,
    draw_reference_band,
    figure_legend,
    fmt_value,
    joint_angles,
    model_title,
    reference_joint,
    reference_label,
    require_columns,
    rms_difference,
    save_figure,
    side_colours,
    side_names,
    stride_axes,
    stride_pct,
)
from pyorchestrate.report.results import (
    ReferenceCurves,
    RunData,
    fold_intervals,
)
from pyorchestrate.running.balance import ankle_work
from pyorchestrate.running.contacts import complete_stances

# ----------------------------------------------------------------------------------------------- stick figure


def _draw_stick(
    ax: canvas.Axes, pos: Mapping[str, np.ndarray], colours: tuple[str, str], lw: float, alpha: float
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
    require_columns(run, cols)
    q = run.vector("body.q", range(1, 10))
    folder = Folder(run)
    stride = folder.stride_time(0) or ref.stride_time
    windows = _stick_windows(run, stride)
    colours = side_colours(run)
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
    fig, axes = canvas.subplots(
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
    names = side_names(run)
    handles = [canvas.Line2D([], [], color=c, lw=2) for c in (C_BODY, *colours)]
    fig.legend(
        handles,
        ["HAT", *(f"{n} leg" for n in names)],
        loc="outside upper right",
        fontsize=8,
        ncol=3,
        frameon=False,
    )
    fig.suptitle(f"Stick figures every {1000 * STICK_DT:.0f} ms: {run.label}", fontsize=10, x=0.02, ha="left")
    return save_figure(fig, out)


def _animation(run: RunData) -> tuple[canvas.Figure, Callable[[int], list], int]:
    """The animation's figure, its per-frame draw function and the frame count (frames 40 ms apart,
    sped up ×k when the run would exceed GIF_MAX_FRAMES)."""
    require_columns(run, [f"body.q[{i}]" for i in range(1, 10)])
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
    colours = side_colours(run)
    half = 1.5  # m of view either side of the hip
    top = max(1.95, float(pos["head"][:, 1].max()) + 0.1)
    fig, ax = canvas.subplots(figsize=(6.4, 6.4 * (top + 0.1) / (2 * half) * 0.93 + 0.5))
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
    canvas.close(fig)
    with outdir.replacing(out) as tmp:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / GIF_FPS), loop=0
        )
    return out


# ----------------------------------------------------------------------------------------------- angles


def fig_segments(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Segment angles (row 1) and angular velocities (row 2) of HAT, thigh, shank, foot vs the reference."""
    require_columns(run, [f"body.q[{i}]" for i in range(3, 10)])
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
    pct = stride_pct()
    names = side_names(run)
    colours = side_colours(run)
    panels = [
        ("trunk_lean", "HAT: trunk lean (+ forward)", [(-1.0, 0, None)]),
        ("thigh_angle", "thigh angle (+ knee ahead of hip)", [(1.0, 1, 0), (1.0, 4, 1)]),
        ("shank_angle", "shank angle (+ ankle ahead of knee)", [(1.0, 2, 0), (1.0, 5, 1)]),
        ("foot_angle", "foot angle (+ toes up)", [(1.0, 3, 0), (1.0, 6, 1)]),
    ]
    fig, axes = canvas.subplots(2, 4, figsize=(15, 7.2), layout="constrained")
    for c, (key, title, traces) in enumerate(panels):
        for r, (sig, ref_mean, ref_sd, unit) in enumerate(
            ((q, ref.mean[key], ref.sd.get(key), "deg"), (qd, ref.rate[key], None, "deg/s"))
        ):
            ax = axes[r, c]
            draw_reference_band(
                ax,
                ref.pct,
                ref_mean,
                ref_sd,
                reference_label(ref) if r == 0 else f"{reference_label(ref)}: rate of the mean (no SD)",
            )
            for sign, j, side in traces:
                s = 0 if side is None else side
                rows = folder.fold(sign * sig[:, j], s)
                lab = "model HAT" if side is None else names[side]
                draw_band(
                    ax,
                    pct,
                    rows,
                    C_HAT if side is None else colours[side],
                    lab,
                    lw=1.8 if side is None else SIDE_LW[s],
                )
            stride_axes(
                ax, unit, title if r == 0 else title.split(":")[0].split(" (")[0] + " angular velocity"
            )
    figure_legend(fig, list(axes.flat))
    fig.suptitle(
        "Segment angles and angular velocities (model mean ± 1 SD over strides after the first)\n"
        + model_title(run, folder, ref),
        fontsize=10,
    )
    return save_figure(fig, out), [*notes, *folder.notes]


def fig_joints(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Anatomical hip, knee, ankle angles and velocities per leg vs the reference (and controller reference)."""
    ang, vel, notes = joint_angles(run)
    thref = run.vector("controller.thetaRef", range(1, 4))
    folder = Folder(run)
    folder.require_strides()
    pct = stride_pct()
    names = side_names(run)
    colours = side_colours(run)
    titles = ("hip flexion (thigh rel. to HAT)", "knee flexion", "ankle dorsiflexion")
    fig, axes = canvas.subplots(2, 3, figsize=(13, 7.2), layout="constrained")
    for c, key in enumerate(("hip", "knee", "ankle")):
        mean, sd, rate = reference_joint(ref, key)
        rms_txt = []
        for r, sig in enumerate((ang, vel)):
            ax = axes[r, c]
            draw_reference_band(
                ax,
                ref.pct,
                mean if r == 0 else rate,
                sd if r == 0 else None,
                reference_label(ref) if r == 0 else f"{reference_label(ref)}: rate of the mean (no SD)",
            )
            for side in (0, 1):
                rows = folder.fold(sig[:, 3 * side + c], side)
                draw_band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
                if r == 0 and rows.shape[0]:
                    rms = rms_difference(rows.mean(0), np.interp(pct, ref.pct, mean))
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
            stride_axes(ax, "deg" if r == 0 else "deg/s", title)
    figure_legend(fig, list(axes.flat), ncol=4)
    fig.suptitle(
        "Joint angles (anatomical: flexion / dorsiflexion +) and angular velocities "
        "(model mean ± 1 SD over strides after the first)\n" + model_title(run, folder, ref),
        fontsize=10,
    )
    return save_figure(fig, out), [*notes, *folder.notes]


def fig_prosthetic_ankle(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Fig. 8: prosthetic-side ankle vs the intact side and the reference; moment-angle loop when recorded."""
    p = run.prosthetic_side
    if p is None:
        raise Skip("not an amputee run (summary.json amputation is not 'right'/'left')")
    ang, vel, notes = joint_angles(run)
    tau = run.vector("body.tauApplied", (3, 6))
    folder = Folder(run)
    folder.require_strides()
    pct = stride_pct()
    names = side_names(run)
    colours = side_colours(run)
    mean, sd, rate = reference_joint(ref, "ankle")
    ncol = 3 if tau is not None else 2
    fig, axes = canvas.subplots(1, ncol, figsize=(5.0 * ncol, 4.6), layout="constrained")
    rms = {}
    for c, (sig, rm, rs, unit, what) in enumerate(
        (
            (ang, mean, sd, "deg", "ankle dorsiflexion (+) / plantarflexion (−)"),
            (vel, rate, None, "deg/s", "ankle angular velocity"),
        )
    ):
        ax = axes[c]
        draw_reference_band(ax, ref.pct, rm, rs, reference_label(ref))
        for side in (p, 1 - p):
            rows = folder.fold(sig[:, 3 * side + 2], side)
            draw_band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
            if c == 0 and rows.shape[0]:
                rms[side] = rms_difference(rows.mean(0), np.interp(pct, ref.pct, rm))
        stride_axes(ax, unit, what)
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
    given_txt = f"; prosthetic ankle RMS (Eq. 7) {fmt_value(given)}°" if given is not None else ""
    fig.suptitle(
        f"Prosthetic vs normal ankle: RMS of the stride mean vs reference: {rms_txt}{given_txt}\n"
        + model_title(run, folder, ref),
        fontsize=9,
    )
    return save_figure(fig, out), [*notes, *folder.notes]


def _ankle_work(run: RunData, folder: Folder, side: int) -> float | None:
    """Net work (J) per stride of the prosthetic ankle: the run summary's `ankle_work` when it has one,
    else `running.balance.ankle_work` over this side's strides after the first."""
    given = (run.summary.get("ankle_work") or {}).get("net_J_per_stride")
    if given is not None:
        return float(given)
    j = 3 * side + 3
    tau_name = f"body.tauApplied[{j}]"
    theta_name = next((n for n in (f"body.theta[{j}]", f"body.jointAngle[{j}]") if run.has(n)), None)
    s = folder.strikes[side]
    if theta_name is None or not run.has(tau_name) or len(s) < 2:  # ankle: anatomical angle = model angle
        return None
    window = (s[1], s[-1], len(s) - 2) if len(s) > 2 else (s[0], s[-1], 1)
    return ankle_work(run.time, run.col(tau_name), run.col(theta_name), window)["net_J_per_stride"]


# ----------------------------------------------------------------------------------------------- forces


def fig_grf(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Vertical and fore-aft GRF (BW) over % stance per foot vs the measured stance GRF ± 1 SD."""
    require_columns(run, ["body.grfR[1]", "body.grfR[2]", "body.grfL[1]", "body.grfL[2]"])
    names = side_names(run)
    colours = side_colours(run)
    bw = run.body_weight
    pct = stride_pct()
    fig, axes = canvas.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    stance_txt = []
    for side, suf in ((0, "R"), (1, "L")):
        fy = run.col(f"body.grf{suf}[2]")
        iv = complete_stances(run.time, fy)
        if len(iv) > 1:
            iv = iv[1:]  # the first stance is part of the start-up
        if not iv:
            continue
        stance_txt.append(f"{names[side]} stance {np.mean([b - a for a, b in iv]):.3f} s")
        for ax, comp in zip(axes, (2, 1), strict=True):
            rows = fold_intervals(run.time, run.col(f"body.grf{suf}[{comp}]") / bw, iv)
            draw_band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
    if not stance_txt:
        canvas.close(fig)
        raise Skip("no complete stance (vertical GRF above 20 N) in the record")
    ref_stance = toe_off_pct_at(min(max(ref.speed, 2.0), 5.0)) / 100.0 * ref.stride_time
    for ax, key, title in zip(
        axes, ("vgrf", "apgrf"), ("vertical GRF", "fore-aft GRF (+ propulsive, − braking)"), strict=True
    ):
        draw_reference_band(
            ax, ref.stance_pct, ref.stance_mean[key], ref.stance_sd[key], f"measured {ref.speed:g} m/s"
        )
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
    peak_txt = f", vertical GRF peak {fmt_value(peak)} BW" if peak is not None else ""
    fig.suptitle(
        f"Ground reaction forces per stance (stances after the first, BW = {bw:.0f} N): "
        + ", ".join(stance_txt)
        + f"; measured stance {ref_stance:.3f} s{peak_txt}\n{run.label}",
        fontsize=9,
    )
    return save_figure(fig, out)


def fig_residuals(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Pelvis residual forces (% BW, ±5 % guides) and moment over time."""
    require_columns(run, ["body.resApplied[1]", "body.resApplied[2]"])
    bw = run.body_weight
    t = run.time
    fx, fy = run.col("body.resApplied[1]") / bw * 100, run.col("body.resApplied[2]") / bw * 100
    has_m = run.has("body.resApplied[3]")
    fig, axes = canvas.subplots(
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
    return save_figure(fig, out)


def fig_torques(run: RunData, ref: ReferenceCurves, out: Path) -> Path:
    """Hip, knee, ankle moments over % stride per leg (anatomical signs, N·m/kg)."""
    require_columns(run, [f"body.tauApplied[{j}]" for j in range(1, 7)])
    tau = run.vector("body.tauApplied", range(1, 7))
    folder = Folder(run)
    folder.require_strides()
    pct = stride_pct()
    names = side_names(run)
    colours = side_colours(run)
    sign = (1.0, -1.0, 1.0)  # τ acts on the child CCW+: hip flexing, knee extending, ankle dorsiflexing
    titles = ("hip moment (+ flexing)", "knee moment (+ flexing)", "ankle moment (+ dorsiflexing)")
    fig, axes = canvas.subplots(1, 3, figsize=(14, 4.6), layout="constrained")
    peaks = []
    for c in range(3):
        ax = axes[c]
        for side in (0, 1):
            rows = folder.fold(sign[c] * tau[:, 3 * side + c] / run.body_mass, side)
            draw_band(ax, pct, rows, colours[side], names[side], lw=SIDE_LW[side])
            if rows.shape[0]:
                peaks.append(
                    f"{titles[c].split(' ')[0]} {names[side].split(' ')[0]} {np.max(np.abs(rows.mean(0))) * run.body_mass:.0f}"
                )
        ax.axhline(0, color="0.4", lw=0.6)
        stride_axes(ax, "N·m/kg", titles[c])
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"Applied joint torques (body mass {run.body_mass:.1f} kg; no measured moments are shipped for comparison)\n"
        f"peak |mean| N·m: {', '.join(peaks)}",
        fontsize=9,
    )
    return save_figure(fig, out), folder.notes
