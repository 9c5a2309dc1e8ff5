"""Tuning of the running gait on the monolithic FMU: iterative learning of feed-forward torques.

`learn()` starts from the data reference (Hamner & Delp joint angles, a hip height consistent with the leg
kinematics and ballistic flight, `consistent.py`) and repeats short runs (5 strides). After each run the
mean-cycle (order-6 Fourier fit over strides 2-5) of
  * the PD part of every applied joint torque is added to the feed-forward series (ILC, gain `beta`),
  * the HAT residual moment is moved onto the hips (split by the feet's vertical load),
  * the forward-velocity reference takes the run's velocity oscillation (mean kept at the speed),
so the controller feeds forward what the feedback had to supply and the residual unit stops fighting the
natural speed oscillation. `soften_vertical()` then steps the vertical residual gain down to 0 with more ILC
runs at each step (the body carries its own weight, flight is ballistic), and for the normal runner
`free_vertical()` weakens the forward residual and refits the velocity oscillation.
The result is a plain parameter dict (FMU names).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pyorchestrate.gait.evaluate import metrics, simulate

ORDER = 6
#: design choices of the tuned gait (docs/gait.md): a softer "shoe" contact, weaker vertical residual during
#: learning (switched off afterwards for the normal runner, `free_vertical`); contact damping 1 s/m (2 s/m
#: made the stance GRF of the free-vertical gait step-dependent: 3.77 vs 3.41 BW peak at 1e-4 vs 5e-5 s)
DESIGN: dict[str, float] = {
    "body.kContact": 3e5,
    "body.dContact": 1.0,
    "residual.ky": 5000.0,
    "residual.by": 500.0,
}
#: the amputee keeps the earlier contact damping: with 1 s/m its vertical residual peak rose 442 -> 517 N
AMPUTEE_DESIGN: dict[str, float] = {"body.dContact": 2.0}
#: amputee: the intact (left) foot's toe contact point moves from the toe tip to the metatarsal heads, this
#: fraction of the subject's toeX (0.195 -> 0.165 m): the data's stance kinematics then need less vertical
#: assistance (residual peak 439 -> 261 N, docs/gait.md "Stage 4"); the prosthetic foot keeps its toe tip
#: (0.165 there raised the peak to 446 N)
AMPUTEE_INTACT_TOE_FRACTION = 0.85
#: amputee: after `learn()` the vertical residual gains ky (N/m) are lowered step by step, by = ky / 10 s,
#: with 5 ILC runs at each (`soften_vertical`); a jump straight to a low gain loses the trunk (ky 1000 from
#: the learned gait: tracking 12.8 deg, HAT moment 654 N m)
AMPUTEE_KY_STEPS: tuple[float, ...] = (2500.0, 1500.0, 1000.0, 500.0, 0.0)
#: hip-height reference lowered by the softer contact's extra compression (m)
CONTACT_SINK = 0.015
#: normal runner: both toe contact points at this fraction of the subject's toe tip (0.195 -> 0.146 m, near
#: the metatarsal heads) and the hip reference used while learning lowered by NORMAL_EXTRA_SINK (m) more; with
#: the vertical residual then stepped down (`soften_vertical`) the feet land 3.5 % of the cycle after the
#: data's strike instead of 10-13 % (docs/gait.md, "Stage 5")
NORMAL_TOE_FRACTION = 0.75
NORMAL_EXTRA_SINK = 0.03
#: normal runner: the vertical residual steps of `soften_vertical` before `free_vertical`
NORMAL_KY_STEPS: tuple[float, ...] = (2500.0, 1500.0, 1000.0, 500.0, 0.0)


def _basis(t: np.ndarray, omega: float) -> np.ndarray:
    n = np.arange(1, ORDER + 1)
    psi = np.multiply.outer(omega * t, n)
    return np.hstack([np.ones((len(t), 1)), np.cos(psi), np.sin(psi)])


def fit_cycle(t: np.ndarray, y: np.ndarray, omega: float) -> np.ndarray:
    """Least-squares order-6 Fourier coefficients [c0, a1..a6, b1..b6] of y(t), ψ = ω t."""
    c, *_ = np.linalg.lstsq(_basis(t, omega), y, rcond=None)
    return c


def _set_series(p: dict[str, float], c: np.ndarray, mean: str | None, cos: str, sin: str) -> None:
    if mean is not None:
        p[mean] = float(c[0])
    for n in range(1, ORDER + 1):
        p[cos.format(n=n)] = float(c[n])
        p[sin.format(n=n)] = float(c[ORDER + n])


def _get_series(p: dict[str, float], mean: str | None, cos: str, sin: str) -> np.ndarray:
    c0 = p.get(mean, 0.0) if mean is not None else 0.0
    a = [p.get(cos.format(n=n), 0.0) for n in range(1, ORDER + 1)]
    b = [p.get(sin.format(n=n), 0.0) for n in range(1, ORDER + 1)]
    return np.r_[c0, a, b]


def learn(
    start: dict[str, float],
    amputation: str | None = None,
    iterations: int = 13,
    beta: float = 0.5,
    alpha: float = 0.5,
    strides: int = 5,
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """ILC from `start` (controller phase must be 0); returns the learned parameters and per-iteration metrics."""
    p = dict(start)
    omega = float(p["controller.omegaGait"])
    period = 2 * math.pi / omega
    horizon = strides * period
    joints = [j for j in range(1, 7) if p.get(f"controller.enable[{j}]", 1.0) != 0.0]
    ff = {
        j: _get_series(p, f"controller.ff0[{j}]", f"controller.ffa[{j},{{n}}]", f"controller.ffb[{j},{{n}}]")
        for j in range(1, 7)
    }
    history: list[dict[str, Any]] = []
    for it in range(iterations):
        tr = simulate(p, horizon, amputation)
        m = metrics(tr, horizon, amputation)
        history.append(m)
        if log:
            log(
                f"iteration {it}: fell={m['fell']} tracking {m['tracking_rms_deg']['overall']:.2f} deg, residual peak "
                f"{m['residual']['fx']['peak']:.0f}/{m['residual']['fy']['peak']:.0f} N, vGRF {m['grf_peak_bw']:.2f} BW"
            )
        if m["fell"]:
            break
        w = tr.t >= period
        tw = tr.t[w]
        basis = _basis(tw, omega)
        for j in joints:
            pd = tr[f"tauApplied[{j}]"][w] - basis @ ff[j]
            ff[j] = ff[j] + beta * fit_cycle(tw, pd, omega)
        moment = tr["resApplied[3]"][w]
        fr, fl = tr["grfR[2]"][w], tr["grfL[2]"][w]
        share_r = np.where(fr + fl > 1.0, fr / np.maximum(fr + fl, 1.0), 0.5)
        if 1 in joints:
            ff[1] = ff[1] + beta * fit_cycle(tw, -moment * share_r, omega)
        if 4 in joints:
            ff[4] = ff[4] + beta * fit_cycle(tw, -moment * (1 - share_r), omega)
        v = fit_cycle(tw, tr["qd[1]"][w], omega)
        old_v = _get_series(p, None, "residual.va[{n}]", "residual.vb[{n}]")
        _set_series(p, (1 - alpha) * old_v + alpha * v, None, "residual.va[{n}]", "residual.vb[{n}]")
        for j in joints:
            _set_series(
                p, ff[j], f"controller.ff0[{j}]", f"controller.ffa[{j},{{n}}]", f"controller.ffb[{j},{{n}}]"
            )
    return p, history


#: forward-velocity residual gain after `free_vertical` (N s/m): the peak forward residual stays under 10 % BW
FREE_BX = 400.0


def free_vertical(
    p: dict[str, float],
    amputation: str | None = None,
    bx: float = FREE_BX,
    iterations: int = 3,
    strides: int = 5,
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """Vertical residual off (ky = by = 0), forward gain `bx`, velocity oscillation refitted to the free run.

    No feed-forward is changed: the learned joint torques carry the body; the residual that remains is the
    forward speed regulation (the mean speed the runner would drift to is in the history, `mean_speed`).
    """
    p = dict(p)
    p["residual.ky"] = 0.0
    p["residual.by"] = 0.0
    p["residual.bx"] = float(bx)
    omega = float(p["controller.omegaGait"])
    period = 2 * math.pi / omega
    history: list[dict[str, Any]] = []
    for it in range(iterations):
        tr = simulate(p, (strides + 1) * period, amputation)
        m = metrics(tr, (strides + 1) * period, amputation)
        w = tr.t >= period
        v = fit_cycle(tr.t[w], tr["qd[1]"][w], omega)
        m["mean_speed"] = float(v[0])
        history.append(m)
        if log:
            log(
                f"free vertical {it}: fell={m['fell']} tracking {m['tracking_rms_deg']['overall']:.2f} deg, "
                f"residual peak {m['residual']['fx']['peak']:.0f}/{m['residual']['fy']['peak']:.0f} N, mean speed {v[0]:.3f}"
            )
        if m["fell"]:
            break
        _set_series(p, v, None, "residual.va[{n}]", "residual.vb[{n}]")
    return p, history


def soften_vertical(
    p: dict[str, float],
    amputation: str | None = None,
    steps: tuple[float, ...] = AMPUTEE_KY_STEPS,
    iterations: int = 5,
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """Lower the vertical residual gain through `steps` (by = ky / 10), continuing the ILC at each step.

    The feed-forward learns what the weaker residual no longer supplies, so the joint torques carry more of
    the body; the residual that remains is the applied force at the last gain (not hidden: it is measured).
    """
    p = dict(p)
    history: list[dict[str, Any]] = []
    for ky in steps:
        p["residual.ky"] = float(ky)
        p["residual.by"] = float(ky) / 10.0
        p, more = learn(p, amputation, iterations=iterations, log=log)
        history += more
    return p, history


def tune(
    start: dict[str, float], amputation: str | None = None, log: Callable[[str], None] | None = None
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """The whole tuning: `learn()` (feed-forward ILC), then for the normal runner `soften_vertical()` down to
    ky = 0 and `free_vertical()` (forward gain 400 N s/m, velocity oscillation refitted). `start` comes from
    `params.start_parameters`; for the normal runner, where that recipe's CHECK_TIME run is not acceptable
    (ACCEPT_*), the Stage-2 recipe (toe tip, `learn`, `free_vertical`) is run too and the better one kept.

    The amputee keeps a vertical residual, weakened step by step (`soften_vertical`): without it the learned
    healthy-joint torques do not carry the prosthetic gait (measured: tracking 7.8 deg, HAT moment 709 N m).
    """
    if amputation is not None:
        p, history = learn(start, amputation, log=log)
        p, more = soften_vertical(p, amputation, log=log)
        return p, history + more
    p, history = learn(start, amputation, log=log)
    p, more = soften_vertical(p, amputation, steps=NORMAL_KY_STEPS, log=log)
    p, free = free_vertical(p, amputation, log=log)
    history += more + free
    check = _check_run(p, amputation)
    if _acceptable(check):
        return p, history
    # the Stage-5 recipe (toe near the metatarsal heads, lower hip, stepped residual) is tuned on the preset
    # subject; where it does not hold (e.g. 3.5 m/s: 4.5 deg) the Stage-2 recipe (toe tip, learn, free) is
    # tried
    old_start = dict(start)
    old_start["body.toeX[1]"] = start["body.toeX[1]"] / NORMAL_TOE_FRACTION
    old_start["body.toeX[2]"] = start["body.toeX[2]"] / NORMAL_TOE_FRACTION
    old_start["residual.y0"] = start["residual.y0"] + NORMAL_EXTRA_SINK
    q, old_history = learn(old_start, amputation, log=log)
    q, old_free = free_vertical(q, amputation, log=log)
    if _score(_check_run(q, amputation)) < _score(check):
        return q, old_history + old_free
    return p, history


#: length of the run (s) that decides between the recipes: a gait can hold 6 strides and degrade later
#: (3.5 m/s, Stage-5 recipe: 6 strides fine, 4.5 deg over 16 s)
CHECK_TIME = 16.0
#: a tuned normal gait is acceptable when its check run did not fall, tracks within this (deg) ...
ACCEPT_TRACKING_DEG = 2.0
#: ... and its residual force peak is within this fraction of BW
ACCEPT_RESIDUAL_BW = 0.10


def _check_run(p: dict[str, float], amputation: str | None) -> dict[str, Any]:
    """Metrics of a CHECK_TIME run of the tuned parameters."""
    return metrics(simulate(p, CHECK_TIME, amputation), CHECK_TIME, amputation)


def _acceptable(m: dict[str, Any]) -> bool:
    """Whether a check run meets the normal runner's targets: no fall, tracking, residual within ACCEPT_*."""
    return (
        not m["fell"]
        and m["tracking_rms_deg"]["overall"] <= ACCEPT_TRACKING_DEG
        and m["residual_peak_steady_bw"] <= ACCEPT_RESIDUAL_BW
    )


def _score(m: dict[str, Any]) -> float:
    """Lower is better: tracking RMS (deg), a fall counts as infinitely bad."""
    return math.inf if m["fell"] else float(m["tracking_rms_deg"]["overall"])
