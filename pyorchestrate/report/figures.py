"""The index of a run's figures: the figures in the paper's order (`FIGURES`), drawing them all into the
run's figures/ (`run_figures`), and reading back what was drawn or skipped and why (figures/index.json).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pyorchestrate import outdir
from pyorchestrate.report.elements import Figure
from pyorchestrate.report.plotting import (
    INDEX_NAME,
    Skip,
)
from pyorchestrate.report.results import (
    ReferenceCurves,
    RunData,
    load_run,
    reference_curves,
)
from pyorchestrate.report.run_plots import (
    fig_animation,
    fig_grf,
    fig_joints,
    fig_prosthetic_ankle,
    fig_residuals,
    fig_segments,
    fig_stick,
    fig_torques,
)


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


# ----------------------------------------------------------------------------------------------- registry

#: what a description's "{prosthesis}" says for a run with a prosthetic leg (a normal run's says nothing)
PROSTHESIS_TEXT = "; the prosthetic leg is drawn in red"


def describe(description: str, amputee: bool) -> str:
    """A figure's description for this run: the prosthetic leg's colour only where there is one."""
    return description.replace("{prosthesis}", PROSTHESIS_TEXT if amputee else "")


FigureFn = Callable[[RunData, ReferenceCurves, Path], "Path | tuple[Path, list[str]]"]
#: (file, title, description, columns it reads, function), in the order of the paper
FIGURES: list[tuple[str, str, str, list[str], FigureFn]] = [
    (
        "stick_figure.png",
        "Stick figures (the paper's Fig. 5)",
        "Stick figures every 40 ms at their true forward positions, one strip after the start-up and one at the "
        "end of the run{prosthesis}.",
        ["body.q[1..9]", "body.grfR[2]"],
        fig_stick,
    ),
    (
        "segment_angles.png",
        "Segment angles and angular velocities (the paper's Figs. 6-7)",
        "Segment angles (top) and angular velocities (bottom) of the HAT, thigh, shank and foot per leg over % "
        "of stride from foot strike, model mean ± 1 SD over the strides after the first, against the measured "
        "running of Hamner & Delp (2013), mean ± 1 SD between subjects.",
        ["body.q[3..9]", "body.qd[3..9]", "body.grfR[2]", "body.grfL[2]"],
        fig_segments,
    ),
    (
        "prosthetic_ankle.png",
        "Prosthetic and normal ankle (the paper's Fig. 8)",
        "Prosthetic ankle angle and angular velocity over % of stride against the intact ankle and the normal "
        "ankle of Hamner & Delp (2013) ± 1 SD, and the ankle moment-angle loop with the net work per stride.",
        ["body.jointAngle[3,6]", "body.jointVel[3,6]", "body.tauApplied[3,6]", "body.grfR/L[2]"],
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
        ["body.tauApplied[1..6]", "body.grfR/L[2]"],
        fig_torques,
    ),
    (
        "joint_angles.png",
        "Joint angles and angular velocities",
        "Hip, knee and ankle angles (flexion and dorsiflexion +) and angular velocities per leg over % of "
        "stride against Hamner & Delp (2013) ± 1 SD and the controller's reference angles.",
        ["body.jointAngle[1..6]", "body.jointVel[1..6]", "controller.thetaRef[1..3]", "body.grfR/L[2]"],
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
        info = FigureInfo(file, title, describe(desc, run.amputation is not None), cols)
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
        text = e.get("description") or describe(desc, False)  # this run's own description
        head = f"{label}: {title[0].lower()}{title[1:]}" if label else title
        out.append(Figure(path, f"{head}. {text}{notes}", Path(file).stem))
    return out


def skipped_figures(result_dir: str | Path) -> list[str]:
    """One line per figure of the run that was not drawn, with the reason ("Ground reaction forces: ...")."""
    titles = {f: t for f, t, *_ in FIGURES}
    return [
        f"{titles.get(e['file'], e['file'])}: {(e.get('note') or 'not drawn').removeprefix('skipped: ')}"
        for e in read_index(result_dir)
        if not e.get("written")
    ]
