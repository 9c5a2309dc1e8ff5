"""How the amputee's healthy joints are driven, and what they need beyond a normal runner's torques.

Two modes of the study:
  paper  the paper's: the healthy joints get the normal runner's feed-forward torques, references and PD
         gains (same subject, speed and clock); the body is the amputee's, the prosthesis passive. What the
         amputee needs beyond those torques shows up as the PD (feedback) torque, reported per joint, or as
         a fall: `extra_torque` measures it, nothing is learned away.
  ocp    beyond the paper: the gait synthesised by optimal control with the prosthesis in the dynamics
         (`pyorchestrate gait --amputation right`): the best gait this foot allows, healthy torques free.
         `feedforward_difference` says how far its healthy feed-forward is from the normal runner's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from pyorchestrate.data.conventions import JOINTS
from pyorchestrate.running.body import mass_from_weight

HARMONICS = 6
#: the controller's parameters that make a runner's gait (references, feed-forward, gains, trunk law, clock)
CONTROLLER = "controller."
#: the Body's start state (generalised positions and velocities of the stride's start)
START_STATE = ("body.q[", "body.qd[")


def paper_parameters(normal: Mapping[str, float], amputee: Mapping[str, float]) -> dict[str, float]:
    """The amputee system's parameters with the normal runner's controller (every joint but the prosthetic
    ankle, which stays disabled), residual-unit references and start state: the paper's mode."""
    p = dict(amputee)
    disabled = {k: v for k, v in amputee.items() if k.startswith("controller.enable[") and v == 0.0}
    for k, v in normal.items():
        if k.startswith((CONTROLLER, "residual.", *START_STATE)):
            p[k] = v
    p.update(disabled)
    return p


def feedforward(params: Mapping[str, float], joint: int, psi: np.ndarray) -> np.ndarray:
    """The controller's feed-forward torque (N·m) of `joint` (1-6) at gait phases psi (rad)."""
    c = CONTROLLER
    tau = np.full_like(psi, float(params.get(f"{c}ff0[{joint}]", 0.0)), dtype=float)
    for n in range(1, HARMONICS + 1):
        a = float(params.get(f"{c}ffa[{joint},{n}]", 0.0))
        b = float(params.get(f"{c}ffb[{joint},{n}]", 0.0))
        tau += a * np.cos(n * psi) + b * np.sin(n * psi)
    return tau


def healthy_joints(params: Mapping[str, float]) -> list[int]:
    """The controller's enabled joints (1-6)."""
    return [j for j in range(1, 7) if float(params.get(f"{CONTROLLER}enable[{j}]", 1.0)) != 0.0]


def feedforward_difference(
    normal: Mapping[str, float], other: Mapping[str, float], mass_kg: float
) -> dict[str, dict[str, float]]:
    """Per healthy joint of `other`: RMS of its feed-forward minus the normal runner's over one stride, both
    taken from their own right foot strike (psiStrikeR), in N·m and N·m/kg, and relative to the normal's RMS."""
    x = np.linspace(0.0, 2.0 * math.pi, 361)[:-1]
    s_n = float(normal.get(f"{CONTROLLER}psiStrikeR", 0.0))
    s_o = float(other.get(f"{CONTROLLER}psiStrikeR", 0.0))
    out = {}
    for j in healthy_joints(other):
        a, b = feedforward(normal, j, x + s_n), feedforward(other, j, x + s_o)
        rms = float(np.sqrt(np.mean((b - a) ** 2)))
        ref = float(np.sqrt(np.mean(a**2)))
        out[JOINTS[j - 1]] = {
            "rms_Nm": rms,
            "rms_Nm_per_kg": rms / mass_kg,
            "relative": rms / ref if ref > 0 else math.nan,
        }
    return out


def extra_torque(
    result, params: Mapping[str, float], mass_kg: float, t_start: float, t_end: float | None = None
) -> dict[str, dict]:
    """Per healthy joint: what the run applied beyond its controller's feed-forward (the feedback's part),
    RMS and peak over [t_start, t_end], in N·m and N·m/kg. In the paper's mode this is the torque the
    amputee needs beyond the normal runner's."""
    t = np.asarray(result.time, dtype=float)
    sel = (t >= t_start) & (t <= (t_end if t_end is not None else np.inf))
    if np.count_nonzero(sel) < 2:
        return {}
    c = CONTROLLER
    shift = np.asarray(result[f"{c}phaseShift"], dtype=float) if f"{c}phaseShift" in result.columns else 0.0
    psi = float(params.get(f"{c}omegaGait", 0.0)) * t + float(params.get(f"{c}phase", 0.0)) + shift
    out = {}
    for j in healthy_joints(params):
        d = (np.asarray(result[f"body.tauApplied[{j}]"], dtype=float) - feedforward(params, j, psi))[sel]
        rms, peak = float(np.sqrt(np.mean(d * d))), float(np.max(np.abs(d)))
        out[JOINTS[j - 1]] = {
            "rms_Nm": rms,
            "peak_Nm": peak,
            "rms_Nm_per_kg": rms / mass_kg,
            "peak_Nm_per_kg": peak / mass_kg,
        }
    return out


def mass_of(summary: Mapping) -> float:
    """Body mass (kg) from a run summary's body weight (1 when the summary has none: per-kg values then read
    as N·m)."""
    return mass_from_weight(summary.get("body_weight_N")) or 1.0


def feedback_torque(result, summary: Mapping, params: Mapping[str, float]) -> dict[str, dict]:
    """`extra_torque` of a run over its strides after the first, up to the last strike before a fall."""
    strikes = summary.get("right_foot_strikes_s") or []
    t0 = strikes[1] if len(strikes) > 1 else float(result.time[0])
    end = strikes[-1] if summary.get("fell") and len(strikes) > 2 else None
    return extra_torque(result, params, mass_of(summary), t0, end)
