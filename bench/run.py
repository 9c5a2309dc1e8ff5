"""`make bench`: what the separation into FMUs costs. Prints a table (not a test).

Wall time of 5 strides (3.6 s at the 3 m/s stride time 0.716 s) of the right-leg amputee, every variant with
the same Body integration (the shipped system's, systems/amputee_right_body.ssv, and two RK4 settings) and
a 1 ms macro step, best of several repeats, one process on one core:
- monolithic: MonolithicAmputee.fmu alone (same physics in one FMU), doStep only;
- co-simulation, compiled inner loop (the default), with and without input interpolation;
- the same with the previous Body: built with `pyorchestrate build --dense-jacobian` (the dense 18 x 18
  Jacobian of the solved ODE and its LU, instead of the mass-matrix path), into build-cache/dense-jacobian/;
- co-simulation, the master's Python loop (PYORCHESTRATE_NATIVE=0);
- a naive FMPy loop as a first-time user writes it: FMU2Slave per unit, per-variable getReal/setReal by
  name for every connection, in dependency order, then doStep for each unit.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from pyorchestrate import resources  # noqa: E402
from pyorchestrate.build.manifest import build_all  # noqa: E402
from pyorchestrate.cosim.algorithms import GaussSeidel  # noqa: E402
from pyorchestrate.cosim.plan import make_plan  # noqa: E402
from pyorchestrate.cosim.system import System  # noqa: E402
from pyorchestrate.running import Simulation  # noqa: E402

STOP, H, REPEATS = 3.6, 1e-3, 5
SYSTEM = ROOT / "systems" / "amputee_right.ssd"


def best(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def slave(path: Path, name: str) -> tuple[FMU2Slave, dict[str, int]]:
    md = read_model_description(str(path))
    s = FMU2Slave(
        guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )  # fmt: skip
    s.instantiate()
    return s, {v.name: v.valueReference for v in md.modelVariables}


INTEGRATORS = {0: "RK4", 1: "ROS2", 2: "ROS3", 3: "RODAS3"}


def body_integration() -> tuple[int, float]:
    """The Body's integrator and internal step in the shipped system (the monolithic run uses the same)."""
    p = System.load(SYSTEM).parameters_by_unit()["body"]
    return int(p.get("integrator", 0)), float(p.get("internalStepSize", 1e-4))


def monolithic(integ: int, h_body: float) -> float:
    return best(monolithic_run(integ, h_body))


def monolithic_run(integ: int, h_body: float):  # noqa: ANN201 - a callable that runs it once
    s, vr = slave(ROOT / "fmus" / "MonolithicAmputee.fmu", "mono")

    def run():
        s.reset()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["internalStepSize"], vr["integrator"]], [h_body, float(integ)])
        s.exitInitializationMode()
        n = round(STOP / H)
        for k in range(n):
            s.doStep(k * H, H)

    return run


DENSE_DIR = ROOT / "build-cache" / "dense-jacobian"


def previous_body() -> Path:
    """The Body FMU as it was before its mass-matrix path (built once, incrementally, into DENSE_DIR)."""
    build_all(resources.manifest(), resources.shipped("modelica"), DENSE_DIR, ["Body"], verbose=False,
              dense_jacobian=True)  # fmt: skip
    return DENSE_DIR / "Body.fmu"


def cosim(
    native: bool, interpolate: bool, record: bool, integ: int, h_body: float, body_fmu: Path | None = None
) -> tuple[float, dict]:
    os.environ["PYORCHESTRATE_NATIVE"] = "1" if native else "0"
    body = {"body.internalStepSize": h_body, "body.integrator": float(integ)}
    replace = {"body": body_fmu} if body_fmu else None
    sim = Simulation(
        SYSTEM, body, replace=replace, record=None if record else [], input_derivatives=interpolate
    )
    sim.run(0.1, H)  # instantiate once, as a GA worker does
    out = {}

    def run():
        out["r"] = sim.run(STOP, H)

    t = best(run)
    sim.close()
    os.environ.pop("PYORCHESTRATE_NATIVE", None)
    return t, out["r"].summary


def headline(integ: int, h_body: float, old_body: Path, repeats: int = 2 * REPEATS) -> None:
    """The shipped amputee's real-time factor with the Body, the previous Body and the monolithic FMU, the
    three alternating (so the machine's load hits them alike); best of `repeats` each."""
    body = {"body.internalStepSize": h_body, "body.integrator": float(integ)}
    sims = {
        "Body": Simulation(SYSTEM, body, record=[]),
        "previous Body": Simulation(SYSTEM, body, replace={"body": old_body}, record=[]),
    }
    for sim in sims.values():
        sim.run(0.1, H)  # instantiate once, as a GA worker does
    runs = {name: (lambda sim=sim: sim.run(STOP, H)) for name, sim in sims.items()}
    runs["monolithic FMU"] = monolithic_run(integ, h_body)
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    for sim in sims.values():
        sim.close()
    best_t = {name: min(t) for name, t in times.items()}
    how = f"Body {INTEGRATORS[integ]} at {h_body * 1e6:g} µs"
    print(
        f"\nShipped amputee, {STOP} s, 1 ms macro step, interpolated inputs, {how}, alternating, best of {repeats}:"
    )
    for name, t in best_t.items():
        label = "monolithic FMU alone" if name == "monolithic FMU" else f"co-simulation with the {name}"
        print(
            f"  {label:40s} {t:7.3f} s  {STOP / t:6.1f}x real time  ({t / best_t['Body']:.2f}x the Body's time)"
        )


def naive(integ: int, h_body: float) -> float:
    system = System.load(SYSTEM)
    system.set("body.internalStepSize", h_body)
    system.set("body.integrator", float(integ))
    units = {n: slave(ROOT / "systems" / c.path if not Path(c.path).is_absolute() else Path(c.path), n)
             for n, c in system.components.items()}  # fmt: skip
    conns = system.connection_tuples()
    # dependency order the way the master derives it (a user would hand-write it)
    plan = make_plan(system.instantiate(), conns, GaussSeidel(), [], False, [])
    order = list(dict.fromkeys(c.unit for c in plan.exchange)) + [
        u for u in plan.units if u not in {c.unit for c in plan.exchange}
    ]
    params = system.parameters_by_unit()

    def run():
        for name, (s, vr) in units.items():
            s.reset()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            for k, v in params.get(name, {}).items():
                s.setReal([vr[k]], [v])
            s.exitInitializationMode()
        n = round(STOP / H)
        for k in range(n):
            t = k * H
            for dst in order:
                for su, sv, du, dv in conns:
                    if du == dst:
                        src, svr = units[su]
                        d, dvr = units[du]
                        d.setReal([dvr[dv]], [src.getReal([svr[sv]])[0]])
            for s, _ in units.values():
                s.doStep(t, H)

    return best(run, repeats=2)


def table(integ: int, h_body: float, old_body: Path) -> None:
    t_mono = monolithic(integ, h_body)
    rows = [("monolithic FMU (MonolithicAmputee.fmu), doStep only", t_mono, None)]
    for label, native, interp, record, fmu in (
        ("co-sim, compiled loop, held inputs, metrics only", True, False, False, None),
        ("co-sim, compiled loop, interpolated inputs, metrics only", True, True, False, None),
        ("co-sim, compiled loop, interpolated inputs, recording all outputs", True, True, True, None),
        ("co-sim, Python loop, interpolated inputs, metrics only", False, True, False, None),
        ("co-sim, compiled, interpolated, metrics only, PREVIOUS Body", True, True, False, old_body),
    ):
        t, summary = cosim(native, interp, record, integ, h_body, fmu)
        rows.append((label, t, summary))
    t_naive = naive(integ, h_body)
    rows.append(("naive FMPy loop (per-variable get/set by name)", t_naive, None))
    t_default = rows[2][1]
    how = f"body {INTEGRATORS[integ]} at {h_body * 1e6:g} µs"
    print(f"\n5 strides ({STOP} s) of the amputee, 1 ms macro step, {how}, best of {REPEATS}:")
    print(f"{'variant':68s} {'wall [s]':>9s} {'x mono':>7s} {'real-time x':>11s}")
    for label, t, _ in rows:
        print(f"{label:68s} {t:9.3f} {t / t_mono:7.2f} {STOP / t:11.1f}")
    print(f"co-sim (compiled, interpolated) / monolithic: {t_default / t_mono:.2f}x  (target <= 1.5x)")
    print(f"naive FMPy loop / co-sim (compiled, interpolated): {t_naive / t_default:.1f}x  (target >= 5x)")
    print(f"real-time factor, co-sim (compiled, interpolated): {STOP / t_default:.0f}x  (target >= 30x)")
    t_old = rows[5][1]
    print(
        f"real-time factor of the shipped amputee: {STOP / t_default:.0f}x with the Body, {STOP / t_old:.0f}x with "
        f"the previous Body ({t_old / t_default:.2f}x slower), monolithic FMU {STOP / t_mono:.0f}x"
    )
    s = rows[2][2]
    print(f"the timed run: status {s['status']}, {s.get('strides')} strides")


def main() -> None:
    integ, h = body_integration()
    print(
        f"Shipped amputee system: Body {INTEGRATORS[integ]} at {h * 1e6:g} µs (forces converged, docs/models.md)."
    )
    print("Also shown: RK4 at 25 µs (where RK4's contact forces converge) and RK4 at 100 µs (the Body FMU's")
    print(
        "default, where the amputee's contact forces are NOT converged: there only for the overhead ratios)."
    )
    old_body = previous_body()
    headline(integ, h, old_body)
    for cfg in dict.fromkeys([(integ, h), (0, 2.5e-5), (0, 1e-4)]):
        table(*cfg, old_body)


if __name__ == "__main__":
    main()
