"""Every parameter of a tuned running gait, keyed `unit.parameter` (body, controller, residual, sach, lock).

`gait_parameters()` returns a shipped preset (pyorchestrate/gait/presets/*.json, made by
`python -m pyorchestrate.gait.make_presets`) when the subject and speed match one exactly, else it builds
the start parameters from the data and runs the tuning (`tune.tune`: ILC, vertical residual stepped down,
free vertical, ~20 s) once per process.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

from pyorchestrate.data.anthropometry import subject_parameters
from pyorchestrate.errors import UserError
from pyorchestrate.gait.consistent import consistent_hip_height
from pyorchestrate.gait.reference import data_reference
from pyorchestrate.gait.tune import (
    AMPUTEE_DESIGN,
    AMPUTEE_INTACT_TOE_FRACTION,
    CONTACT_SINK,
    DESIGN,
    NORMAL_EXTRA_SINK,
    NORMAL_TOE_FRACTION,
    ORDER,
    tune,
)

PRESET_DIR = Path(__file__).resolve().parent / "presets"
#: prosthetic ankle of the amputee gait (docs/gait.md, "Stage 3"): SACH spring with a neutral angle theta0
#: of -5 deg (rests plantarflexed), stiffening Ka(u) = a u^2 + b u + c (Ka > 0 and k > 0 on -0.6..0.45 rad),
#: foam damping d (damps the 50 Hz swing rattle of the undamped foot), range stop moved out to +28/-27 deg so
#: the stiffening spring, not the lock, ends dorsiflexion. Found by Nelder-Mead on Eq. 7 (130 runs of 6 s at
#: the amputee's 2.5e-5 s step): ankle RMS 8.19 -> 6.80 deg. FMU defaults: a = b = 0, c = 400, d = 0,
#: theta0 = 0, lock +15/-20 deg.
PROSTHESIS = {
    "sach.acoef": 1040.0,
    "sach.bcoef": 407.0,
    "sach.ccoef": 136.0,
    "sach.d": 0.55,
    "sach.theta0": -0.087,
    "lock.E": 2e4,
    "lock.thetaDorsi": 0.486,
    "lock.thetaPlantar": -0.478,
}


def preset_name(speed: float, mass: float, height: float, sex: str, amputation: str | None) -> str:
    """File stem of the preset for one subject and speed."""
    return f"{'normal' if amputation is None else 'amputee_' + amputation}_{speed:.2f}ms_{mass:g}kg_{height:g}m_{sex}"


def _check(speed: float, amputation: str | None) -> None:
    if not (2.0 <= speed <= 5.0) or not math.isfinite(speed):
        raise UserError(f"gait_parameters: speed: expected 2-5 m/s (the data's range), got {speed}")
    if amputation not in (None, "right"):
        raise UserError(f"gait_parameters: amputation: expected None or 'right', got {amputation!r}")


def start_parameters(
    speed: float = 3.0,
    mass: float = 70.0,
    height: float = 1.75,
    sex: str = "male",
    amputation: str | None = None,
) -> dict[str, float]:
    """The untuned start: subject Body, data joint references, consistent hip reference, design gains."""
    _check(speed, amputation)
    sub = subject_parameters(mass, height, sex, amputation=amputation)
    body = dict(sub.parameters)
    ref = data_reference(speed)
    p: dict[str, float] = {f"body.{k}": float(v) for k, v in body.items()}
    for k, v in ref.controller_parameters().items():
        p["controller." + ("omegaGait" if k == "omega" else k)] = float(v)
    for k, v in ref.residual_parameters().items():
        p[f"residual.{k}"] = float(v)
    hip = consistent_hip_height(speed, body, ORDER)
    p["residual.y0"] = float(hip.a0) - CONTACT_SINK
    for n in range(1, ORDER + 1):
        p[f"residual.ya[{n}]"] = float(hip.a[n - 1])
        p[f"residual.yb[{n}]"] = float(hip.b[n - 1])
        p[f"residual.va[{n}]"] = 0.0
        p[f"residual.vb[{n}]"] = 0.0
    p.update(DESIGN)
    if amputation is not None:
        p["controller.enable[3]"] = 0.0
        p.update(PROSTHESIS)
        p.update(AMPUTEE_DESIGN)
        p["body.toeX[2]"] = p["body.toeX[2]"] * AMPUTEE_INTACT_TOE_FRACTION  # the intact (left) foot
    else:
        p["body.toeX[1]"] = p["body.toeX[1]"] * NORMAL_TOE_FRACTION
        p["body.toeX[2]"] = p["body.toeX[2]"] * NORMAL_TOE_FRACTION
        p["residual.y0"] -= NORMAL_EXTRA_SINK
    return p


@functools.lru_cache(maxsize=8)
def _learned(
    speed: float, mass: float, height: float, sex: str, amputation: str | None
) -> tuple[tuple[str, float], ...]:
    p, _ = tune(start_parameters(speed, mass, height, sex, amputation), amputation)
    return tuple(p.items())


def load_preset(name: str) -> dict:
    """A shipped preset file's content (parameters, provenance, metrics)."""
    path = PRESET_DIR / f"{name}.json"
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def gait_parameters(
    speed: float = 3.0,
    mass: float = 70.0,
    height: float = 1.75,
    sex: str = "male",
    amputation: str | None = None,
) -> dict[str, float]:
    """Every parameter to set on the monolithic FMU (or the co-simulated units of the same names)."""
    _check(speed, amputation)
    name = preset_name(speed, mass, height, sex, amputation)
    if (PRESET_DIR / f"{name}.json").exists():
        return {k: float(v) for k, v in load_preset(name)["parameters"].items()}
    return dict(_learned(float(speed), float(mass), float(height), sex, amputation))
