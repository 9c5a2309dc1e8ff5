"""Converter benchmark: build time of every manifest FMU from clean, and the per-doStep cost of the test
chain through FMPy (FMU2Slave calls, as a user writes them) and through preallocated ctypes arrays.

    .venv/bin/python bench/build_bench.py
"""

from __future__ import annotations

import ctypes
import shutil
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyorchestrate.build import build_all, build_fmu  # noqa: E402
from pyorchestrate.build.frontend import dependencies, find_sources  # noqa: E402


def build_time() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        build_all(ROOT / "fmus" / "manifest.toml", ROOT / "modelica", Path(tmp), verbose=False)
        return time.perf_counter() - t0


def chain_step_cost(n: int = 20000) -> dict[str, float]:
    tmp = Path(tempfile.mkdtemp())
    src = find_sources(ROOT / "tests" / "models")
    fmu = tmp / "Chain.fmu"
    build_fmu(dependencies(src, "BuildTests.Chain"), "BuildTests.Chain", fmu, ident="Chain", step=1e-4)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier="Chain", instanceName="b")
    s.instantiate()
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    vin = [vr[f"tau[{i}]"] for i in (1, 2, 3)]
    vout = [vr["tip[1]"], vr["tip[2]"], vr["Fc[1]"], vr["Fc[2]"]]
    res = {}
    t = 0.0
    for label, h in (("1 ms (10 RK4 substeps)", 1e-3), ("0.1 ms (1 substep)", 1e-4)):
        t0 = time.perf_counter()
        for _ in range(n):
            s.setReal(vin, [0.0, 0.0, 0.0])
            s.doStep(t, h)
            s.getReal(vout)
            t += h
        res[f"FMU2Slave setReal(3)+doStep+getReal(4), h = {label}"] = (time.perf_counter() - t0) / n
    # raw ctypes with preallocated arrays
    c = s.component
    vr_in = (ctypes.c_uint * 3)(*vin)
    vr_out = (ctypes.c_uint * 4)(*vout)
    u = (ctypes.c_double * 3)()
    y = (ctypes.c_double * 4)()
    set_real, do_step, get_real = s.fmi2SetReal, s.fmi2DoStep, s.fmi2GetReal
    t0 = time.perf_counter()
    for _ in range(n):
        set_real(c, vr_in, 3, u)
        do_step(c, t, 1e-4, 1)
        get_real(c, vr_out, 4, y)
        t += 1e-4
    res["raw ctypes, preallocated arrays, h = 0.1 ms (1 substep)"] = (time.perf_counter() - t0) / n
    s.terminate()
    s.freeInstance()
    shutil.rmtree(tmp, ignore_errors=True)
    return res


def main() -> None:
    print(f"build of every manifest FMU from clean: {build_time():.1f} s")
    for k, v in chain_step_cost().items():
        print(f"{k:65s} {v * 1e6:8.2f} µs per step")


if __name__ == "__main__":
    main()
