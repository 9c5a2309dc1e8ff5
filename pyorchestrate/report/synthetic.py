"""A synthetic result directory built from the reference (no simulation): for trying and testing the report.

The body follows the reference's Fourier segment angles (left leg half a cycle later) with a small seeded
stride-to-stride variation, the hip moves at the reference speed and height, and the GRF, contact flags and
centre of pressure follow the measured vertical/fore-aft GRF of each foot. Torques and residuals are smooth
stand-ins of plausible size. `amputation="right"` stiffens the right ankle (a SACH-like reduced range). It
writes the same files as `pyorchestrate run`: result.csv and summary.json.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pyorchestrate.data import conventions as cv
from pyorchestrate.report.kinematics import (
    DEFAULT_BODY_FMU,
    GEOMETRY_PARAMETERS,
    MASS_PARAMETERS,
    BodyGeometry,
    fmu_parameter_defaults,
    joint_positions,
)
from pyorchestrate.running.body import G, body_mass
from pyorchestrate.running.contacts import foot_strikes, in_stance


def _default_body() -> dict[str, float]:
    if DEFAULT_BODY_FMU.is_file():
        d = fmu_parameter_defaults(DEFAULT_BODY_FMU)
    else:
        from pyorchestrate.data.anthropometry import subject_parameters

        d = {**subject_parameters(mass=70.0, height=1.75, sex="male").parameters, "g": G}
    return {k: d[k] for k in (*GEOMETRY_PARAMETERS, *MASS_PARAMETERS, "g")}


def _kinematics(ref, t: np.ndarray, duration: float, amputation: str | None, seed: int):
    """(q, qd, φ_HAT, legs) of a synthetic run: the reference's segment angles with a per-stride amplitude
    variation, a stiff SACH-like ankle on an amputated side."""
    T = ref.stride_time
    rng = np.random.default_rng(seed)
    n_str = int(duration / T) + 2
    amp = 1.0 + 0.04 * rng.standard_normal((n_str, 4))  # per-stride amplitude variation per segment
    k = np.minimum((t / T).astype(int), n_str - 1)

    def seg(name: str, shift: float, j: int) -> np.ndarray:
        s = ref.model_series(name)
        tt = t + shift * T
        m = s.a0
        return m + amp[k, j] * (s.value(tt) - m)

    phi_hat = seg("phi_HAT", 0.0, 0)
    legs = {}
    for side, shift in ((0, 0.0), (1, -0.5)):
        th = seg("phi_thigh", shift, 1)
        sh = seg("phi_shank", shift, 2)
        ft = seg("phi_foot", shift, 3)
        if amputation == ("right", "left")[side]:
            ft = sh + 0.45 * (ft - sh) + math.radians(3.0)  # stiff SACH-like ankle: reduced range
        legs[side] = (th, sh, ft)
    q = np.zeros((t.size, 9))
    q[:, 0] = ref.hip.v_ref * t
    q[:, 1] = ref.hip.height.value(t)
    q[:, 2] = phi_hat
    q[:, 3:6] = np.stack(legs[0], axis=-1)
    q[:, 6:9] = np.stack(legs[1], axis=-1)
    qd = np.gradient(q, t, axis=0)
    return q, qd, phi_hat, legs


def _write_summary(out: Path, t, cols, bw: float, params, amputation, speed: float, seed: int) -> None:
    """summary.json of a synthetic run: strides from its vertical GRF, made-up tracking and residuals."""
    strikes = foot_strikes(t, cols.get("body.grfR[2]", np.zeros_like(t)))
    summary = {
        "system": f"systems/{'amputee_' + amputation if amputation else 'normal'}.ssd (synthetic)",
        "synthetic": True,
        "strides": max(len(strikes) - 1, 0),
        "fell": False,
        "fall_time": None,
        "fall_reason": None,
        "tracking_rms_deg": {"overall": 2.0},
        "residual_peak_bw": 0.03,
        "grf_peak_bw": float(np.max(cols.get("body.grfR[2]", np.zeros(1))) / bw),
        "speed": speed,
        "amputation": amputation,
        "seed": seed,
        "parameters": {f"body.{k}": v for k, v in params.items()},
        "fmus": {"body": {"source": "synthetic", "sha256": "0" * 64}},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def synthetic_result(
    out_dir: str | Path,
    *,
    duration: float = 3.0,
    dt: float = 1e-3,
    amputation: str | None = None,
    speed: float = 3.0,
    seed: int = 0,
    drop: tuple[str, ...] = (),
) -> Path:
    """Write result.csv and summary.json of a synthetic run into out_dir; `drop` leaves columns out."""
    from pyorchestrate.data.reference import reference_for_speed

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ref = reference_for_speed(speed)
    T = ref.stride_time
    t = np.arange(0.0, duration + 1e-12, dt)
    q, qd, phi_hat, legs = _kinematics(ref, t, duration, amputation, seed)

    params = _default_body()
    geom = BodyGeometry.from_parameters(params)
    pos = joint_positions(q, geom)
    mass = body_mass(params.get, body="")
    bw = mass * params["g"]
    cyc = ref.cycle
    cols: dict[str, np.ndarray] = {}
    for i in range(9):
        cols[f"body.q[{i + 1}]"] = q[:, i]
        cols[f"body.qd[{i + 1}]"] = qd[:, i]
    theta = []
    for side in (0, 1):
        theta += list(cv.joints_from_segments(phi_hat, *legs[side]))
    theta = np.stack(theta, axis=-1)
    anat = np.array([1, -1, 1, 1, -1, 1.0])
    omega = np.gradient(theta, t, axis=0)
    for j in range(6):
        cols[f"body.jointAngle[{j + 1}]"] = anat[j] * theta[:, j]
        cols[f"body.jointVel[{j + 1}]"] = anat[j] * omega[:, j]
    for suf, shift in (("R", 0.0), ("L", 0.5)):
        pct = 100.0 * ((t / T - shift) % 1.0)
        vg = np.interp(pct, cyc.pct, cyc.mean["vgrf"]) * bw
        ap = np.interp(pct, cyc.pct, cyc.mean["apgrf"]) * bw
        loaded = in_stance(vg)
        vg, ap = np.where(loaded, vg, 0.0), np.where(loaded, ap, 0.0)
        heel, toe = pos[f"heel{suf}"][:, 0], pos[f"toe{suf}"][:, 0]
        frac = np.clip(pct / 40.0, 0, 1)  # centre of pressure rolls from heel to toe over stance
        cols[f"body.grf{suf}[1]"] = ap
        cols[f"body.grf{suf}[2]"] = vg
        cols[f"body.cop{suf}"] = np.where(loaded, heel + frac * (toe - heel), pos[f"ankle{suf}"][:, 0])
        cols[f"body.contact{suf}"] = loaded.astype(float)
    w = 2 * math.pi / T
    cols["body.resApplied[1]"] = 0.02 * bw * np.sin(w * t)
    cols["body.resApplied[2]"] = 0.03 * bw * np.sin(2 * w * t + 0.4)
    cols["body.resApplied[3]"] = 5.0 * np.sin(w * t + 1.0)
    tau_amp = np.array([80.0, 120.0, 150.0, 80.0, 120.0, 150.0])
    for j in range(6):
        ph = 0.0 if j < 3 else math.pi
        cols[f"body.tauApplied[{j + 1}]"] = tau_amp[j] * np.sin(w * t + ph + 0.7 * j) + 0.2 * tau_amp[
            j
        ] * np.sin(2 * w * t + ph)
        cols[f"body.omega[{j + 1}]"] = omega[:, j]
    for j, name in enumerate(("theta_hip", "theta_knee", "theta_ankle")):
        cols[f"controller.thetaRef[{j + 1}]"] = ref.model_series(name).value(t)
        cols[f"controller.thetaRef[{j + 4}]"] = ref.model_series(name).value(t - 0.5 * T)
    cols["body.energy"] = 0.5 * mass * qd[:, 0] ** 2 + mass * params["g"] * q[:, 1]
    for name in drop:
        cols.pop(name, None)

    names = list(cols)
    data = np.stack([t, *(cols[n] for n in names)], axis=-1)
    np.savetxt(
        out / "result.csv",
        data,
        delimiter=",",
        header=",".join(["time", *names]),
        comments="",
        fmt="%.9g",
        newline="\r\n",  # CRLF rows, as every CSV the project writes (csv module's RFC 4180 default)
    )
    _write_summary(out, t, cols, bw, params, amputation, speed, seed)
    return out
