"""Standard short simulations of every model FMU, and the generator of their reference CSVs.

The same scenario functions are used by the tests (tests/test_units_reference.py compares a fresh run with
fmus/reference/<Name>.csv) and by this script, which rewrites the CSVs:

    .venv/bin/python tests/make_reference_csvs.py            # all FMUs listed in fmus/manifest.toml
    .venv/bin/python tests/make_reference_csvs.py Body LockUnit

Only FMPy and numpy are used; the FMUs are driven step by step with fmpy's FMU2Slave.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

ROOT = Path(__file__).resolve().parents[1]
FMU_DIR = ROOT / "fmus"
REF_DIR = FMU_DIR / "reference"
MODEL_NAMES = (
    "Body",
    "JointController",
    "ResidualUnit",
    "SACHSpring",
    "LockUnit",
    "LinearSpring",
    "KelvinVoigtHeel",
    "ESRFoot",
    "PoweredAnkle",
    "ChannelSum2",
    "MonolithicNormal",
    "MonolithicAmputee",
)

# Default Body geometry used to place it on the ground (thigh + shank length, ankle height above the sole).
LEG_LENGTH_THIGH = 0.4244
LEG_LENGTH_SHANK = 0.4426
LEG_LENGTH = LEG_LENGTH_THIGH + LEG_LENGTH_SHANK
ANKLE_HEIGHT = 0.0683
STAND_LEAN = 0.07  # rad: whole body inclined forward about the ankles, COM over the middle of the feet


def fmu_path(name: str) -> Path:
    """Path of the built FMU called `name` (fmus/<name>.fmu)."""
    return FMU_DIR / f"{name}.fmu"


def expand(name: str, n: int) -> list[str]:
    """Structured FMI names of a 1-based array variable: expand('q', 3) -> ['q[1]', 'q[2]', 'q[3]']."""
    return [f"{name}[{i}]" for i in range(1, n + 1)]


class Fmu:
    """One FMU extracted once; co-simulation or model-exchange instances addressed by variable name."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.path = fmu_path(name)
        self.md = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.tmp = tempfile.mkdtemp(prefix=f"fmu_{name}_")
        self.unzipdir = extract(str(self.path), unzipdir=self.tmp)
        self.n_states = len(self.md.derivatives)

    def names(self, base: str) -> list[str]:
        """All scalar names of variable `base` (a scalar name or an array's structured names)."""
        if base in self.vr:
            return [base]
        out = [n for n in self.vr if n.startswith(base + "[")]
        if not out:
            raise KeyError(f"{self.name}: no variable {base!r}")
        return sorted(out, key=lambda n: [int(i) for i in n[len(base) + 1 : -1].split(",")])

    def refs(self, names: Iterable[str]) -> list[int]:
        """Value references of scalar names."""
        return [self.vr[n] for n in names]

    def start(self, name: str) -> float:
        """Start value of a scalar variable as declared in modelDescription.xml."""
        return float(self.var[name].start)

    def slave(self, instance: str = "cs") -> FMU2Slave:
        """A new co-simulation instance (instantiated, not initialised)."""
        s = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance,
        )
        s.instantiate()
        return s

    def model(self, instance: str = "me") -> FMU2Model:
        """A new model-exchange instance (instantiated, not initialised)."""
        m = FMU2Model(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.modelExchange.modelIdentifier,
            instanceName=instance,
        )
        m.instantiate()
        return m

    def cleanup(self) -> None:
        """Remove the extracted files."""
        shutil.rmtree(self.tmp, ignore_errors=True)


def run_cs(
    fmu: Fmu,
    stop: float,
    dt: float,
    params: dict[str, float] | None = None,
    inputs: Callable[[float, dict[str, float]], dict[str, float]] | None = None,
    outputs: Iterable[str] = (),
    latch: bool = False,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Co-simulate one FMU alone with communication step dt up to `stop`.

    `params` are set before initialisation (parameters and state start values). `inputs(t, last)` returns
    input values for the step starting at t, given the outputs `last` recorded at t. With latch=True the
    Body's q0/qd0 inputs are connected from its own q/qd outputs (the self-connection of every system).
    Returns the communication times and a dict of recorded scalar outputs (at each communication point).
    """
    names = list(outputs)
    if latch:
        for base in ("q", "qd"):
            for n in expand(base, 9):
                if n not in names:
                    names.append(n)
    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        if params:
            s.setReal(fmu.refs(params), list(params.values()))
        s.enterInitializationMode()
        s.exitInitializationMode()
        n = int(round(stop / dt))
        t_all = np.arange(n + 1) * dt
        rec = np.zeros((n + 1, len(names)))
        ref = fmu.refs(names)
        for i in range(n + 1):
            t = t_all[i]
            vals = s.getReal(ref)
            rec[i] = vals
            if i == n:
                break
            last = dict(zip(names, vals, strict=True))
            u: dict[str, float] = {}
            if latch:
                for j in range(1, 10):
                    u[f"q0[{j}]"] = last[f"q[{j}]"]
                    u[f"qd0[{j}]"] = last[f"qd[{j}]"]
            if inputs is not None:
                u.update(inputs(t, last))
            if u:
                s.setReal(fmu.refs(u), list(u.values()))
            s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        return t_all, {nm: rec[:, k] for k, nm in enumerate(names)}
    finally:
        s.terminate()
        s.freeInstance()


def stand_params(drop: float = 0.001, lean: float = STAND_LEAN) -> dict[str, float]:
    """Start values of a standing pose of the default Body: straight legs and trunk inclined forward by
    `lean` about the ankles, feet flat, heel and toe points `drop` above the ground, at rest."""
    q = [0.0, ANKLE_HEIGHT + LEG_LENGTH * np.cos(lean) + drop, -lean, -lean, -lean, 0.0, -lean, -lean, 0.0]
    p = {f"q[{i + 1}]": v for i, v in enumerate(q)}
    p.update({f"qd[{i}]": 0.0 for i in range(1, 10)})
    return p


def held_joint_inputs(pose: dict[str, float], k: float = 3000.0, b: float = 60.0) -> dict[str, float]:
    """Joint channels holding every joint at the pose (tau0 = 0, stiff k, b, latch fixed at the pose)."""
    u = {n: k for n in expand("k", 6)}
    u.update({n: b for n in expand("b", 6)})
    for j in range(1, 10):
        u[f"q0[{j}]"] = pose.get(f"q[{j}]", 0.0)
        u[f"qd0[{j}]"] = 0.0
    return u


# ---------------------------------------------------------------------------------------------------------
# Standard scenarios: one short, deterministic simulation per FMU. Each returns (column names, rows).
# ---------------------------------------------------------------------------------------------------------
BODY_OUTPUTS = (
    expand("q", 9) + expand("qd", 9) + expand("grfR", 2) + expand("grfL", 2) + ["copR", "copL", "energy"]
)


def scenario_body(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """Body dropped 2 cm onto the ground, joints held by stiff channels, a hip torque pulse at 0.2-0.3 s."""
    pose = stand_params(0.02)
    held = held_joint_inputs(pose)

    def inputs(t: float, last: dict[str, float]) -> dict[str, float]:
        u = dict(held)
        u["tau0[1]"] = 20.0 if 0.2 <= t < 0.3 else 0.0
        return u

    t, rec = run_cs(fmu, 0.4, 1e-3, pose, inputs, BODY_OUTPUTS)
    return ["time", *BODY_OUTPUTS], np.column_stack([t] + [rec[n] for n in BODY_OUTPUTS])


def _sweep_inputs(t: float) -> tuple[float, float]:
    """A smooth ankle-like angle sweep (rad) and its rate over 1 s: -0.45 .. 0.45 rad."""
    w = 2 * np.pi
    return 0.45 * np.sin(w * t), 0.45 * w * np.cos(w * t)


def gait_inputs(t: float, stride: float = 0.7, stance: float = 0.4) -> tuple[float, float, float]:
    """A scripted running stride for ankle units: (theta [rad], omega [rad/s], load [N]) at time t.

    Stance (the first `stance` fraction): load 1500 sin(pi s) N, theta = -0.05 + 0.35 sin(pi s) - 0.15 s^3
    (dorsiflexes to about 0.27 rad, plantarflexes to -0.2 rad at toe-off); swing: load 0, theta back to
    -0.05 rad by a half cosine. Continuous angle; the rate is the exact derivative."""
    p = (t % stride) / stride
    if p < stance:
        s_ = p / stance
        th = -0.05 + 0.35 * np.sin(np.pi * s_) - 0.15 * s_**3
        om = (0.35 * np.pi * np.cos(np.pi * s_) - 0.45 * s_**2) / (stance * stride)
        return th, om, 1500.0 * np.sin(np.pi * s_)
    w = (p - stance) / (1 - stance)
    th = -0.2 + 0.15 * (1 - np.cos(np.pi * w)) / 2
    om = 0.15 * np.pi * np.sin(np.pi * w) / 2 / ((1 - stance) * stride)
    return th, om, 0.0


def scenario_ankle_unit(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """A prosthetic ankle unit driven by the standard angle sweep for 1 s."""
    outs = ["tau0", "k", "b"]

    def inputs(t: float, last: dict[str, float]) -> dict[str, float]:
        th, om = _sweep_inputs(t)
        return {"theta": th, "omega": om}

    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        rows = []
        for i in range(201):
            t = i * 0.005
            u = inputs(t, {})
            s.setReal(fmu.refs(u), list(u.values()))
            rows.append([t, u["theta"], u["omega"], *s.getReal(fmu.refs(outs))])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.005)
    finally:
        s.terminate()
        s.freeInstance()
    return ["time", "theta", "omega", *outs], np.array(rows)


def scenario_channel_sum(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """ChannelSum2 on two smooth channels for 1 s."""
    ins = ["tau0_1", "k_1", "b_1", "tau0_2", "k_2", "b_2"]
    outs = ["tau0", "k", "b"]
    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        rows = []
        for i in range(101):
            t = i * 0.01
            u = [np.sin(3 * t + j) * (10.0 ** (j % 3)) for j in range(6)]
            s.setReal(fmu.refs(ins), u)
            rows.append([t, *u, *s.getReal(fmu.refs(outs))])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
    finally:
        s.terminate()
        s.freeInstance()
    return ["time", *ins, *outs], np.array(rows)


def scenario_controller(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """JointController with its default reference and gains, fed joint angles lagging the reference."""
    outs = expand("tau0", 6) + expand("k", 6) + expand("b", 6) + expand("thetaRef", 6) + expand("omegaRef", 6)
    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        rows = []
        for i in range(101):
            t = i * 0.01
            th = [0.3 * np.sin(8.0 * t + j) for j in range(6)]
            om = [2.4 * np.cos(8.0 * t + j) for j in range(6)]
            s.setReal(fmu.refs(expand("theta", 6) + expand("omega", 6)), th + om)
            rows.append([t, *th, *om, *s.getReal(fmu.refs(outs))])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
    finally:
        s.terminate()
        s.freeInstance()
    return ["time", *expand("theta", 6), *expand("omega", 6), *outs], np.array(rows)


def scenario_residual(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """ResidualUnit with default gains and reference, fed a hip trajectory that drifts from the reference."""
    ins = expand("q", 9) + expand("qd", 9)
    outs = expand("res0", 3) + expand("kres", 3) + expand("bres", 3)
    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        rows = []
        for i in range(101):
            t = i * 0.01
            q = [2.8 * t, 0.9 + 0.02 * np.sin(17 * t), -0.2 + 0.05 * np.sin(9 * t)] + [0.1] * 6
            qd = [2.8, 0.34 * np.cos(17 * t), 0.45 * np.cos(9 * t)] + [0.0] * 6
            s.setReal(fmu.refs(ins), q + qd)
            rows.append([t, *q[:3], *qd[:3], *s.getReal(fmu.refs(outs))])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
    finally:
        s.terminate()
        s.freeInstance()
    cols = ["time", "q[1]", "q[2]", "q[3]", "qd[1]", "qd[2]", "qd[3]", *outs]
    return cols, np.array(rows)


MONO_OUTPUTS = (
    expand("q", 9)
    + expand("qd", 9)
    + expand("tauApplied", 6)
    + expand("resApplied", 3)
    + expand("grfR", 2)
    + expand("grfL", 2)
)


def scenario_powered_ankle(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """The powered ankle over two scripted strides (gait_inputs: angle, rate and foot load), 1.4 s."""
    outs = ["tau0", "k", "b", "wES", "wLS", "wSW"]
    s = fmu.slave()
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        rows = []
        for i in range(281):
            t = i * 0.005
            th, om, load = gait_inputs(t)
            s.setReal(fmu.refs(["theta", "omega", "load"]), [th, om, load])
            rows.append([t, th, om, load, *s.getReal(fmu.refs(outs))])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.005)
    finally:
        s.terminate()
        s.freeInstance()
    return ["time", "theta", "omega", "load", *outs], np.array(rows)


def scenario_monolithic(fmu: Fmu) -> tuple[list[str], np.ndarray]:
    """A monolithic model from its default initial state (touchdown on the reference) for 0.5 s."""
    t, rec = run_cs(fmu, 0.5, 1e-3, None, None, MONO_OUTPUTS)
    return ["time", *MONO_OUTPUTS], np.column_stack([t] + [rec[n] for n in MONO_OUTPUTS])


SCENARIOS: dict[str, Callable[[Fmu], tuple[list[str], np.ndarray]]] = {
    "Body": scenario_body,
    "JointController": scenario_controller,
    "ResidualUnit": scenario_residual,
    "SACHSpring": scenario_ankle_unit,
    "LockUnit": scenario_ankle_unit,
    "LinearSpring": scenario_ankle_unit,
    "KelvinVoigtHeel": scenario_ankle_unit,
    "ESRFoot": scenario_ankle_unit,
    "PoweredAnkle": scenario_powered_ankle,
    "ChannelSum2": scenario_channel_sum,
    "MonolithicNormal": scenario_monolithic,
    "MonolithicAmputee": scenario_monolithic,
}


def reference_path(name: str) -> Path:
    """fmus/reference/<name>.csv"""
    return REF_DIR / f"{name}.csv"


def run_scenario(name: str) -> tuple[list[str], np.ndarray]:
    """Run the standard scenario of FMU `name` on the built fmus/<name>.fmu."""
    fmu = Fmu(name)
    try:
        return SCENARIOS[name](fmu)
    finally:
        fmu.cleanup()


def read_reference(name: str) -> tuple[list[str], np.ndarray]:
    """Column names and data of fmus/reference/<name>.csv."""
    path = reference_path(name)
    with open(path, encoding="utf-8") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    cols = lines[0].strip().split(",")
    return cols, np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def write_reference(name: str) -> Path:
    """Run the standard scenario of `name` and write fmus/reference/<name>.csv."""
    cols, data = run_scenario(name)
    REF_DIR.mkdir(parents=True, exist_ok=True)
    path = reference_path(name)
    doc = (SCENARIOS[name].__doc__ or "").strip().splitlines()[0]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f"# Reference result of fmus/{name}.fmu: {doc}\n")
        fh.write("# Generated by tests/make_reference_csvs.py; compared by tests/test_units_reference.py.\n")
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.12g")
    return path


def main(argv: list[str]) -> int:
    """Regenerate the reference CSVs of the FMUs named in argv (all when empty)."""
    names = argv or list(MODEL_NAMES)
    for name in names:
        if name not in SCENARIOS:
            print(f"unknown FMU {name!r}; expected one of {', '.join(MODEL_NAMES)}", file=sys.stderr)
            return 2
        if not fmu_path(name).exists():
            print(f"fmus/{name}.fmu is missing: run `make fmus` first", file=sys.stderr)
            return 2
        print("wrote", write_reference(name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
