"""dt-convergence of the Body's contact physics on a 1 s running-like motion, and its RHS cost.

The motion is the monolithic normal runner (Body + joint controller + residual unit, the oracle of every
co-simulation) from right foot strike at 3 m/s: heel strikes, stance and flight on both legs. Every segment
angle at the default internal step (1e-4 s) must agree with the run at half the step within 0.5 deg RMS.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from make_reference_csvs import Fmu, expand, fmu_path, run_cs


def _load(name: str) -> Fmu:
    if not fmu_path(name).exists():
        pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    return Fmu(name)


@pytest.fixture(scope="module", params=["MonolithicNormal", "MonolithicAmputee"])
def mono(request) -> Fmu:
    """Each monolithic FMU (skips when not built)."""
    f = _load(request.param)
    yield f
    f.cleanup()


def _angles(fmu: Fmu, h: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    outs = expand("q", 9) + ["grfR[2]", "grfL[2]", "contactR", "contactL"]
    _, rec = run_cs(fmu, 1.0, 1e-3, {"internalStepSize": h}, None, outs)
    return np.array([rec[f"q[{i}]"] for i in range(3, 10)]), rec


def test_running_motion_is_dt_converged(mono: Fmu) -> None:
    """Default step vs half of it: < 0.5 deg RMS in every segment angle over 1 s with both feet landing."""
    h = mono.start("internalStepSize")
    assert h == pytest.approx(1e-4)
    a, rec = _angles(mono, h)
    b, _ = _angles(mono, h / 2)
    assert rec["contactR"].max() == 1 and rec["contactL"].max() == 1, "both feet must touch the ground"
    assert min(rec["contactR"].min(), rec["contactL"].min()) == 0
    rms = np.rad2deg(np.sqrt(np.mean((a - b) ** 2, axis=1)))
    assert np.all(np.isfinite(a)) and rms.max() < 0.5, f"RMS difference per segment (deg): {np.round(rms, 4)}"


def test_body_rhs_cost_is_reported() -> None:
    """Cost of one internal step of the Body (4 RHS evaluations) through FMPy, for the record (< 50 us)."""
    body = _load("Body")
    try:
        s = body.slave()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        n = 200
        t0 = time.perf_counter()
        for i in range(n):
            s.doStep(currentCommunicationPoint=i * 1e-3, communicationStepSize=1e-3)
        per_step = (time.perf_counter() - t0) / (n * 10)
        s.terminate()
        s.freeInstance()
    finally:
        body.cleanup()
    print(f"Body: {per_step * 1e6:.2f} us per internal RK4 step (1 ms doStep, 10 substeps)")
    assert per_step < 50e-6
