"""`make bench`: the project's co-simulation against a peer engine on the same system. Prints a table (not a test).

The peer is FMPy's container FMU (fmpy.container_fmu, shipped prebuilt in the FMPy wheel): the shipped amputee's
six FMUs, their connections and the system's parameter values, read from the same system file
(systems/amputee_right.ssd), packed into one FMU that steps its components in its own C loop. The project runs
the same system with the same algorithm (Gauss-Seidel, inputs held over the macro step). Both are timed on the
same machine in one run, alternating, best of several repeats; the segment angles of the two are compared at
every communication point.

Notes on the container (FMPy 0.3.32): its configuration names FMI 2 Real connections "Real" where its runtime
expects "Float64" (rewritten here), its own variables must not share a name with a component's, and its value
references are one above the modelDescription's (the runtime keeps 0 for time).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.container_fmu import Configuration  # noqa: E402
from fmpy.container_fmu.cli import create_container_fmu  # noqa: E402
from fmpy.container_fmu.config import Component, Connection  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.model_description import CoSimulation, ModelDescription, ModelVariable  # noqa: E402

from pyorchestrate.cosim.system import System  # noqa: E402
from pyorchestrate.running import Simulation  # noqa: E402

SYSTEM = ROOT / "systems" / "amputee_right.ssd"
STOP, H, REPEATS = 3.6, 1e-3, 3
ANGLES = [f"body.q[{i}]" for i in range(3, 10)]  # the seven segment angles


def container_config(system: System, outputs: list[str]) -> Configuration:
    """The container's configuration: components, connections, one parameter per system value (start = the
    value) and one output per recorded variable."""
    comps, md_of = {}, {}
    for name, comp in system.components.items():
        path = Path(comp.path)
        md_of[name] = read_model_description(str(path))
        comps[name] = Component(name=name, filename=path, modelDescription=md_of[name])
    var_of = {n: {v.name: v for v in md.modelVariables} for n, md in md_of.items()}
    variables, mappings = [], {}

    def container_var(label: str, unit: str, var: str, causality: str, start) -> None:
        v = ModelVariable(
            name=label, valueReference=len(variables), type="Real", causality=causality,
            variability="tunable" if causality == "parameter" else "continuous",
            initial="exact" if causality == "parameter" else None,
        )  # fmt: skip
        v.start = None if start is None else str(start)
        variables.append(v)
        mappings[v] = [(comps[unit], var_of[unit][var])]

    for unit, params in system.parameters_by_unit().items():
        for var, value in params.items():
            container_var(f"p_{unit}_{var}", unit, var, "parameter", repr(float(value)))
    for full in outputs:
        unit, var = full.split(".", 1)
        container_var(f"y_{unit}_{var}", unit, var, "output", None)
    conns = [
        Connection(comps[su], [var_of[su][sv]], comps[du], [var_of[du][dv]])
        for su, sv, du, dv in system.connection_tuples()
    ]
    md = ModelDescription(
        fmiVersion="2.0", modelName="Container", instantiationToken="{container-amputee-right}",
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=H),
        modelVariables=variables,
    )  # fmt: skip
    return Configuration(
        parallelDoStep=False, modelDescription=md, components=list(comps.values()),
        connections=conns, variableMappings=mappings,
    )  # fmt: skip


def build_container(system: System, outputs: list[str], folder: Path) -> Path:
    """The container FMU in folder (its JSON rewritten for FMI 2 Real connections)."""
    fmu = folder / "Container.fmu"
    work = folder / "unzipped"
    work.mkdir()
    create_container_fmu(container_config(system, outputs), work, fmu)
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    cfg = json.loads(members["resources/container.json"])
    for c in cfg["connections"]:
        c["variableType"] = {"Real": "Float64"}.get(c["variableType"], c["variableType"])
    members["resources/container.json"] = json.dumps(cfg, indent=1).encode()
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in members.items():
            z.writestr(n, data)
    return fmu


def run_container(fmu: Path, n_out: int) -> tuple[float, np.ndarray]:
    """(seconds of the doStep loop, outputs at every communication point)."""
    md = read_model_description(str(fmu))
    s = FMU2Slave(
        guid=md.instantiationToken,
        unzipDirectory=extract(str(fmu)),
        modelIdentifier="container_fmu",
        instanceName="peer",
    )
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    first_out = len(md.modelVariables) - n_out + 1  # one above the modelDescription's references
    vrs = list(range(first_out, first_out + n_out))
    n = round(STOP / H)
    rows = np.zeros((n + 1, n_out))
    rows[0] = s.getReal(vrs)
    t0 = time.perf_counter()
    for k in range(n):
        s.doStep(k * H, H)
        rows[k + 1] = s.getReal(vrs)
    wall = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return wall, rows


def main() -> None:
    system = System.load(SYSTEM)
    sim = Simulation(SYSTEM, record=ANGLES, input_derivatives=False, extrapolate_inputs=False)
    with tempfile.TemporaryDirectory(prefix="pyorch_peer_") as tmp:
        fmu = build_container(system, ANGLES, Path(tmp))
        t_peer, t_own, peer, own = [], [], None, None
        for _ in range(REPEATS):  # alternating: the machine's load hits both alike
            t, peer = run_container(fmu, len(ANGLES))
            t_peer.append(t)
            r = sim.run(STOP, H)
            t_own.append(r.summary["wall_time_s"])
            own = r
    sim.close()
    own_rows = np.column_stack([own[c] for c in ANGLES])
    m = min(len(own_rows), len(peer))
    diff = np.abs(own_rows[:m] - peer[:m]).max()
    print(f"\n{STOP} s of {SYSTEM.name}, 1 ms macro step, Gauss-Seidel with held inputs, best of {REPEATS}:")
    print(f"{'engine':52s} {'wall [s]':>9s} {'real-time x':>11s}")
    print(f"{'pyorchestrate (compiled loop)':52s} {min(t_own):9.3f} {STOP / min(t_own):11.1f}")
    print(f"{'FMPy container FMU (fmpy.container_fmu)':52s} {min(t_peer):9.3f} {STOP / min(t_peer):11.1f}")
    print(f"peer / pyorchestrate: {min(t_peer) / min(t_own):.2f}x")
    print(f"largest segment-angle difference over {m} communication points: {np.degrees(diff):.3g} deg")


if __name__ == "__main__":
    main()
