"""Quick evaluator of a running gait on the monolithic FMUs (MonolithicNormal / MonolithicAmputee).

One FMU2Slave per (FMU, process) is instantiated once and reset between runs; `simulate()` returns the
sampled trajectory (1 ms communication steps, the FMU integrates with RK4 at `internalStepSize` inside)
and `evaluate()` turns it into the study's metrics: strides, fall, tracking RMS of the 7 segment angles
against the data reference, prosthetic-ankle RMS, residual and GRF sizes. This is the researcher's quick
loop for experiments and tests; the co-simulation master is the production path.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate import resources
from pyorchestrate.compat import trapezoid
from pyorchestrate.errors import UserError

G = 9.81
#: communication step of the evaluator (the FMU's internal RK4 step is the parameter `internalStepSize`)
COMM_STEP = 1e-3
#: a run counts as a fall when the hip drops below this height (m) ...
FALL_HIP_HEIGHT = 0.6
#: ... or the HAT leaves the reference by more than this (rad)
FALL_HAT_DEV = math.radians(45.0)
#: a right-foot strike is a rise of the right vertical GRF through this force (N) after swing
STRIKE_FORCE = 50.0
#: default internal RK4 step (s) per model (None = normal, "right" = amputee). The prosthetic foot
#: (0.48-0.6 kg, I_eff about the ankle 0.0037 kg m^2) loaded on its toe point has a fast damping mode,
#: lambda ~ -(dContact F x_toe^2 + mu F y_toe^2 / vFriction) / I_eff ~ -7e4 1/s at 2300 N: RK4 at 1e-4 s is
#: outside its stability bound (|lambda h| < 2.78); the foot then "hovers" over the ground between RK4 stages
#: and the sampled GRF misses 25 % of the stride impulse (docs/gait.md, "Stage 3"). 2.5e-5 s is converged.
# normal: 5e-5 s (at 1e-4 s the sampled stride impulse is off by +4.4 %, docs/gait.md); amputee: 2.5e-5 s
DEFAULT_STEP: dict[str | None, float] = {None: 5e-5, "right": 2.5e-5}

OUTPUTS = (
    [f"q[{i}]" for i in range(1, 10)]
    + [f"qd[{i}]" for i in range(1, 10)]
    + [f"theta[{i}]" for i in range(1, 7)]
    + ["grfR[1]", "grfR[2]", "grfL[1]", "grfL[2]", "copR", "copL"]
    + [f"tauApplied[{i}]" for i in range(1, 7)]
    + [f"resApplied[{i}]" for i in range(1, 4)]
    + [f"thetaRef[{i}]" for i in range(1, 7)]
    + ["momentum[1]", "momentum[2]"]
)


def fmu_path(amputation: str | None) -> Path:
    """The monolithic FMU for the normal runner (None) or the right below-knee amputee ("right")."""
    if amputation is None:
        return resources.fmu("MonolithicNormal")
    if amputation == "right":
        return resources.fmu("MonolithicAmputee")
    raise UserError(
        f"gait: amputation: expected None or 'right' (the monolithic amputee), got {amputation!r}"
    )


@dataclass
class _Loaded:
    slave: Any
    vrs: dict[str, int]
    out_vrs: list[int]
    unzipdir: str


_CACHE: dict[str, _Loaded] = {}


def _load(path: Path) -> _Loaded:
    """Extract and instantiate an FMU once per process (reset() between runs)."""
    key = str(path)
    if key not in _CACHE:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        if not path.exists():
            raise UserError(f"{path}: FMU not found (build it: python -m pyorchestrate build)")
        md = read_model_description(str(path))
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        unzipdir = extract(str(path))
        slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="gait",
        )
        slave.instantiate()
        _CACHE[key] = _Loaded(slave, vrs, [vrs[n] for n in OUTPUTS], unzipdir)
    return _CACHE[key]


def release() -> None:
    """Free every cached FMU instance (tests, long sessions)."""
    for loaded in _CACHE.values():
        try:
            loaded.slave.terminate()
        except Exception:  # noqa: BLE001 - a slave that failed mid-run may refuse terminate()
            pass
        loaded.slave.freeInstance()
        shutil.rmtree(loaded.unzipdir, ignore_errors=True)
    _CACHE.clear()


@dataclass
class Trajectory:
    """Sampled outputs of one run: t (n,), and the OUTPUTS columns by name (n,) each."""

    t: np.ndarray
    data: dict[str, np.ndarray]
    params: dict[str, float]
    completed: bool  # False: the FMU failed (blew up) before stop_time

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def q(self) -> np.ndarray:
        """(n, 9) generalised coordinates."""
        return np.stack([self.data[f"q[{i}]"] for i in range(1, 10)], axis=1)

    def qd(self) -> np.ndarray:
        """(n, 9) generalised velocities."""
        return np.stack([self.data[f"qd[{i}]"] for i in range(1, 10)], axis=1)


def default_step(amputation: str | None) -> float:
    """The internal RK4 step (s) at which the model's forces are converged (DEFAULT_STEP)."""
    fmu_path(amputation)  # validates amputation
    return DEFAULT_STEP[amputation]


def simulate(
    params: dict[str, float], stop_time: float, amputation: str | None = None, step: float | None = None
) -> Trajectory:
    """Run the monolithic FMU from t = 0 with `params` (FMU names) at internal step `step` (None: the
    model's `default_step`); 1 ms samples."""
    loaded = _load(fmu_path(amputation))
    if step is None:
        step = default_step(amputation)
    s, vrs = loaded.slave, loaded.vrs
    unknown = [k for k in params if k not in vrs]
    if unknown:
        raise UserError(
            f"gait: params: unknown FMU variable(s) {', '.join(unknown[:5])} in {fmu_path(amputation).name}"
        )
    s.reset()
    names = list(params) + ["internalStepSize"]
    values = [float(params[k]) for k in params] + [float(step)]
    s.setupExperiment(startTime=0.0, stopTime=stop_time)
    s.enterInitializationMode()
    s.setReal([vrs[n] for n in names], values)
    s.exitInitializationMode()
    n = int(round(stop_time / COMM_STEP))
    out = np.full((n + 1, len(OUTPUTS)), np.nan)
    out[0] = s.getReal(loaded.out_vrs)
    completed = True
    t = 0.0
    for i in range(1, n + 1):
        try:
            s.doStep(currentCommunicationPoint=t, communicationStepSize=COMM_STEP)
        except Exception:  # noqa: BLE001 - an FMI error here means the body blew up: the run ends
            completed = False
            out = out[:i]
            break
        t = i * COMM_STEP
        row = s.getReal(loaded.out_vrs)
        out[i] = row
        if not (row[1] > FALL_HIP_HEIGHT * 0.5 and math.isfinite(row[1])):
            out = out[: i + 1]
            break
    tt = np.arange(out.shape[0]) * COMM_STEP
    return Trajectory(tt, {name: out[:, j] for j, name in enumerate(OUTPUTS)}, dict(params), completed)


def reference_segments(speed: float, phase: float, t: np.ndarray) -> np.ndarray:
    """(n, 7) data-reference segment angles (rad, q[3..9] order) at times t for ψ = ω t + phase."""
    from pyorchestrate.gait.reference import data_reference

    ref = data_reference(speed)
    cols = []
    for s in ref.segment_series().values():
        cols.append(s.value(t + phase / s.omega))
    return np.stack(cols, axis=1)


def reference_ankle(speed: float, phase: float, t: np.ndarray) -> np.ndarray:
    """Data-reference right ankle angle θ_ankle = φ_foot − φ_shank (rad) at times t."""
    seg = reference_segments(speed, phase, t)
    return seg[:, 3] - seg[:, 2]


def strikes(grf_y: np.ndarray, t: np.ndarray, min_swing: float = 0.15) -> np.ndarray:
    """Times of foot strikes: vGRF rises through STRIKE_FORCE after at least min_swing s below it."""
    up = grf_y > STRIKE_FORCE
    out: list[float] = []
    last_down = -math.inf if not up[0] else None
    for i in range(1, len(t)):
        if up[i - 1] and not up[i]:
            last_down = t[i]
        if up[i] and not up[i - 1] and last_down is not None and t[i] - last_down >= min_swing:
            out.append(float(t[i]))
    return np.asarray(out)


def metrics(tr: Trajectory, stop_time: float, amputation: str | None = None) -> dict[str, Any]:
    """The study's metrics of a run (strides after the first are the tracking window; see module doc)."""
    p = tr.params
    omega = float(p.get("controller.omegaGait", 8.7754))
    phase = float(p.get("controller.phase", 0.0))
    speed = float(p.get("residual.vRef", 3.0))
    mass = body_mass(p, amputation)
    bw = mass * G
    t = tr.t
    q = tr.q()
    seg_ref = reference_segments(speed, phase, t)
    dev_hat = np.abs(q[:, 2] - seg_ref[:, 0])
    bad = (q[:, 1] < FALL_HIP_HEIGHT) | (dev_hat > FALL_HAT_DEV) | ~np.isfinite(q).all(axis=1)
    fell = bool(bad.any() or not tr.completed or t[-1] < stop_time - 1e-9)
    fall_time = float(t[np.argmax(bad)]) if bad.any() else (float(t[-1]) if fell else None)
    end = fall_time if fell else stop_time
    stride_time = 2 * math.pi / omega
    win = (t >= stride_time) & (t <= end)
    if not win.any():
        win = t <= end
    err = np.degrees(q[win, 2:9] - seg_ref[win])
    seg_rms = np.sqrt(np.mean(err**2, axis=0))
    from pyorchestrate.data.conventions import SEGMENTS

    ankle_ref = seg_ref[win, 3] - seg_ref[win, 2]
    ankle = tr["theta[3]"][win]
    res = np.stack([tr[f"resApplied[{i}]"] for i in range(1, 4)], axis=1)[win]
    fres = np.hypot(res[:, 0], res[:, 1])
    grf_y = tr["grfR[2]"]
    st = strikes(grf_y[t <= end], t[t <= end])
    vgrf = np.maximum(tr["grfR[2]"], tr["grfL[2]"])[win]
    peak_grf = float(np.max(np.hypot(tr["grfR[2]"], tr["grfR[1]"])[win])) if win.any() else float("nan")
    # impulse check (DESIGN §5): over whole strides the sampled vertical external forces must average to BW
    whole = (t >= st[1]) & (t < st[-1]) if len(st) >= 3 else np.zeros_like(t, dtype=bool)
    fy = tr["grfR[2]"] + tr["grfL[2]"] + tr["resApplied[2]"]
    balance = float(np.mean(fy[whole]) / bw) if whole.any() else float("nan")
    impulse_error = float("nan")
    if whole.any():
        # trapezoid of the sampled forces minus the weight, against the momentum change, per BW x duration
        tw, dur = t[whole], float(t[whole][-1] - t[whole][0])
        dp = float(tr["momentum[2]"][whole][-1] - tr["momentum[2]"][whole][0])
        impulse_error = (float(trapezoid(fy[whole], tw)) - bw * dur - dp) / (bw * dur)
    # where in the reference cycle each foot lands, against the data's strike of that foot (right 0 %, left
    # 50 %), strikes after the first, wrapped to [-50, 50) % (as the co-simulation's StrideCounter reports)
    strike_phase = []
    for key, offset in (("grfR[2]", 0.0), ("grfL[2]", 0.5)):
        times = strikes(tr[key][t <= end], t[t <= end])[1:]
        ph = ((omega * times + phase) / (2 * math.pi) - offset + 0.5) % 1.0 - 0.5
        strike_phase.append(float(100 * np.mean(ph)) if len(ph) else float("nan"))
    out: dict[str, Any] = {
        "stop_time": stop_time,
        "fell": fell,
        "fall_time": fall_time,
        "strides": int(max(len(st) - 1, 0)) if len(st) else 0,
        "strikes_right": [round(float(x), 4) for x in st],
        "tracking_rms_deg": {name: float(v) for name, v in zip(SEGMENTS, seg_rms, strict=True)},
        "tracking_rms_overall_deg": float(np.sqrt(np.mean(err**2))),
        "ankle_rms_deg": float(np.degrees(np.sqrt(np.mean((ankle - ankle_ref) ** 2)))),
        "residual_peak_N": [float(np.max(np.abs(res[:, 0]))), float(np.max(np.abs(res[:, 1])))],
        "residual_rms_N": [float(np.sqrt(np.mean(res[:, 0] ** 2))), float(np.sqrt(np.mean(res[:, 1] ** 2)))],
        "residual_moment_peak_Nm": float(np.max(np.abs(res[:, 2]))),
        "residual_moment_rms_Nm": float(np.sqrt(np.mean(res[:, 2] ** 2))),
        "residual_force_peak_bw": float(np.max(fres) / bw),
        "residual_force_rms_bw": float(np.sqrt(np.mean(fres**2)) / bw),
        "residual_peak_pct_peak_grf": float(100 * np.max(fres) / peak_grf),
        "vgrf_peak_bw": float(np.max(vgrf) / bw),
        "foot_strike_phase_pct": strike_phase,  # [right, left], % of the cycle late (+) against the data
        "body_weight_N": bw,
        "vertical_force_balance": balance,  # 1 = the 1 ms samples carry the weight; off 1: step too coarse
        "impulse_error_bw": impulse_error,  # (sampled vertical impulse - momentum change) / (BW x time)
    }
    return out


def body_mass(params: dict[str, float], amputation: str | None) -> float:
    """Total body mass (kg) from the Body parameters in params, else the FMU defaults of that model."""
    defaults = {
        None: {"body.mShank[1]": 3.031, "body.mFoot[1]": 0.959},
        "right": {"body.mShank[1]": 2.3, "body.mFoot[1]": 0.6},
    }[amputation]
    d = {"body.mHAT": 42.196, "body.mThigh[1]": 9.912, "body.mThigh[2]": 9.912, "body.mShank[2]": 3.031}
    d |= {"body.mFoot[2]": 0.959} | defaults
    return float(sum(float(params.get(k, v)) for k, v in d.items()))


def evaluate(
    params: dict[str, float], stop_time: float, amputation: str | None = None, step: float | None = None
) -> dict[str, Any]:
    """Simulate the monolithic runner with params and return metrics(): strides, fall, RMS, residuals, vGRF,
    force balance and impulse error. `step` None: the model's converged default (DEFAULT_STEP)."""
    tr = simulate(params, stop_time, amputation, step)
    return metrics(tr, stop_time, amputation)
