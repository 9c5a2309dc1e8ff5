"""Quick evaluator of a running gait on the monolithic FMUs (MonolithicNormal / MonolithicAmputee).

One slave per (FMU, process) (`pyorchestrate.cosim.fmi.FmuSlave`) is instantiated once and reset between
runs; `simulate()` returns the sampled trajectory (1 ms communication steps, the FMU integrates with RK4 at
`internalStepSize` inside) and `metrics()` turns it into the running layer's summary
(`pyorchestrate.running.summarize`: the same keys and definitions as a co-simulation's summary). This is
the researcher's quick loop for experiments and tests; the co-simulation master is the production path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate import resources
from pyorchestrate.cosim.fmi import FMIError, FmuSlave
from pyorchestrate.errors import UserError
from pyorchestrate.running import RunInfo, Trajectory, summarize
from pyorchestrate.running.body import BODY_MASSES, G
from pyorchestrate.running.body import body_mass as _sum_masses
from pyorchestrate.running.falls import FallRule
from pyorchestrate.running.footpoints import GEOMETRY, FootGeometry
from pyorchestrate.running.gates import count_failure_as_fall
from pyorchestrate.running.simulation import strike_phase

#: communication step of the evaluator (the FMU's internal RK4 step is the parameter `internalStepSize`)
COMM_STEP = 1e-3
#: default internal RK4 step (s) per model (None = normal, "right" = amputee). The prosthetic foot
#: (0.48-0.6 kg, I_eff about the ankle 0.0037 kg m^2) loaded on its toe point has a fast damping mode,
#: lambda ~ -(dContact F x_toe^2 + mu F y_toe^2 / vFriction) / I_eff ~ -7e4 1/s at 2300 N: RK4 at 1e-4 s is
#: outside its stability bound (|lambda h| < 2.78); the foot then "hovers" over the ground between RK4 stages
#: and the sampled GRF misses 25 % of the stride impulse (docs/gait.md, "Stage 3"). 2.5e-5 s is converged.
# normal: 5e-5 s (at 1e-4 s the sampled stride impulse is off by +4.4 %, docs/gait.md); amputee: 2.5e-5 s
DEFAULT_STEP: dict[str | None, float] = {None: 5e-5, "right": 2.5e-5}
#: the FMU wrapper's integration parameters (per FMU, not per model component)
WRAPPER_SETTINGS = ("integrator", "internalStepSize")

OUTPUTS = (
    [f"q[{i}]" for i in range(1, 10)]
    + [f"qd[{i}]" for i in range(1, 10)]
    + [f"theta[{i}]" for i in range(1, 7)]
    + ["grfR[1]", "grfR[2]", "grfL[1]", "grfL[2]", "copR", "copL", "contactR", "contactL"]
    + [f"tauApplied[{i}]" for i in range(1, 7)]
    + [f"resApplied[{i}]" for i in range(1, 4)]
    + [f"thetaRef[{i}]" for i in range(1, 7)]
    + ["phiRef", "phaseShift", "momentum[1]", "momentum[2]"]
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


_CACHE: dict[str, FmuSlave] = {}


def _slave(path: Path) -> FmuSlave:
    """The FMU's slave, extracted and instantiated once per process (reset between runs)."""
    key = str(path)
    if key not in _CACHE:
        if not path.exists():
            raise UserError(f"{path}: FMU not found (build it: python -m pyorchestrate build)")
        _CACHE[key] = FmuSlave(path, "gait")
    return _CACHE[key]


def release() -> None:
    """Free every cached FMU instance (tests, long sessions)."""
    for s in _CACHE.values():
        s.close()
    _CACHE.clear()


@dataclass
class MonolithicRun:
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
) -> MonolithicRun:
    """Run the monolithic FMU from t = 0 with `params` (FMU names) at internal step `step` (None: the
    model's `default_step`); 1 ms samples; stops at a fall (`FallRule`) or an FMU failure."""
    path = fmu_path(amputation)
    slave = _slave(path)
    # a co-simulated unit's own integration settings (body.integrator, ...) do not apply: the monolithic
    # FMU integrates everything with its own `integrator` and `internalStepSize` (= step)
    params = {k: v for k, v in params.items() if not ("." in k and k.rsplit(".", 1)[1] in WRAPPER_SETTINGS)}
    if step is None:
        step = default_step(amputation)
    unknown = [k for k in params if k not in slave.interface.variables]
    if unknown:
        raise UserError(f"gait: params: unknown FMU variable(s) {', '.join(unknown[:5])} in {path.name}")
    n = int(round(stop_time / COMM_STEP))
    out = np.full((n + 1, len(OUTPUTS)), np.nan)
    row = np.zeros(len(OUTPUTS))
    read = slave.reader(list(OUTPUTS), row)
    slave.setup(0.0, {**{k: float(v) for k, v in params.items()}, "internalStepSize": float(step)})
    read()
    out[0] = row
    rule, iy, iphi = FallRule(), OUTPUTS.index("q[2]"), OUTPUTS.index("q[3]")
    threshold = rule.threshold(float(row[iy]))
    completed = True
    try:
        for i in range(1, n + 1):
            slave.do_step((i - 1) * COMM_STEP, COMM_STEP)
            read()
            out[i] = row
            if rule.reason(float(row[iy]), float(row[iphi]), threshold):
                out = out[: i + 1]
                break
    except FMIError:  # the body blew up: the run ends
        completed = False
        out = out[:i]
    finally:
        slave.terminate()
    tt = np.arange(out.shape[0]) * COMM_STEP
    return MonolithicRun(tt, {name: out[:, j] for j, name in enumerate(OUTPUTS)}, dict(params), completed)


def body_mass(params: dict[str, float], amputation: str | None) -> float:
    """Total body mass (kg) from the Body parameters in params, else the FMU defaults of that model."""
    slave = _slave(fmu_path(amputation))
    names = [f"body.{m}" for m in BODY_MASSES]
    defaults = dict(zip(names, slave.get(names), strict=True))
    return _sum_masses(lambda k: float(params.get(k, defaults[k])))  # type: ignore[return-value]


def run_info(params: dict[str, float], amputation: str | None, speed: float | None = None) -> RunInfo:
    """The facts of a monolithic run for the running summary (gait clock and body weight from the FMU's
    parameters, overridden by `params`; `speed`, the gait's own speed, for the pace gates)."""
    slave = _slave(fmu_path(amputation))
    names = ["controller.omegaGait", "controller.phase", "controller.psiStrikeR", "controller.psiStrikeL"]
    values = {k: float(params.get(k, d)) for k, d in zip(names, slave.get(names), strict=True)}
    omega, phase = values["controller.omegaGait"], values["controller.phase"]
    extra = [f"body.{n}" for n in GEOMETRY]
    more = {k: float(params.get(k, d)) for k, d in zip(extra, slave.get(extra), strict=True)}
    return RunInfo(
        body_weight_N=body_mass(params, amputation) * G,
        clock_period_s=2 * math.pi / omega if omega > 0 else None,
        clock_phase_rad=phase,
        prosthetic_joints=(3,) if amputation == "right" else (),
        strike_phase=strike_phase(values),
        speed_ms=speed,
        foot=FootGeometry.from_getter(more.get),
    )


def trajectory(tr: MonolithicRun) -> Trajectory:
    """The running layer's view of a monolithic run."""
    return Trajectory.from_columns(tr.t, tr.data.get, body="", controller="", hat_ref="phiRef")


def metrics(
    tr: MonolithicRun, stop_time: float, amputation: str | None = None, speed: float | None = None
) -> dict[str, Any]:
    """The running summary of a monolithic run (`pyorchestrate.running.summarize`); a run that ends
    before `stop_time` without a fall (the FMU failed) counts as a fall. `speed`: the gait's own speed
    (m/s; the pace gates need it)."""
    s = summarize(trajectory(tr), run_info(tr.params, amputation, speed))
    s["stop_time"] = stop_time
    if not tr.completed or tr.t[-1] < stop_time - 1e-9:
        s.update(count_failure_as_fall(s, float(tr.t[-1])))
    return s


def evaluate(
    params: dict[str, float],
    stop_time: float,
    amputation: str | None = None,
    step: float | None = None,
    speed: float | None = None,
) -> dict[str, Any]:
    """Simulate the monolithic runner with params and return metrics(). `step` None: the model's converged
    default (DEFAULT_STEP); `speed` the gait's own speed (m/s) for the pace gates."""
    return metrics(simulate(params, stop_time, amputation, step), stop_time, amputation, speed)
