"""The compiled inner loop (pyorchestrate.cosim.native) gives the same co-simulation as the Python loop: the
same recorded values bit for bit, the same metrics to round-off, the same fall time and FMI error."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.running import Simulation


def _run(system, native, stop, **overrides):
    import os

    sim = Simulation(ROOT / "systems" / system)
    old = os.environ.get("PYORCHESTRATE_NATIVE")
    os.environ["PYORCHESTRATE_NATIVE"] = "1" if native else "0"
    try:
        res = sim.run(stop, 1e-3, overrides=overrides)
    finally:
        if old is None:
            os.environ.pop("PYORCHESTRATE_NATIVE")
        else:
            os.environ["PYORCHESTRATE_NATIVE"] = old
        sim.close()
    return res


@pytest.mark.parametrize("system", ["normal.ssd", "amputee_right.ssd"])
def test_native_equals_python_loop(system):
    project_fmu("Body")
    a, b = _run(system, True, 1.5), _run(system, False, 1.5)
    assert a.columns == b.columns
    assert np.array_equal(a.data, b.data) and np.array_equal(a.time, b.time)
    for key in ("strides", "fell", "steps", "end_time"):
        assert a.summary[key] == b.summary[key]
    for seg, v in b.summary["tracking_rms_deg"].items():
        assert a.summary["tracking_rms_deg"][seg] == pytest.approx(v, rel=1e-12)
    assert a.summary["residual_peak_N"] == pytest.approx(b.summary["residual_peak_N"], rel=1e-12)


def test_native_fall_stops_at_the_same_step():
    project_fmu("Body")
    weak = {f"controller.enable[{i}]": 0.0 for i in range(1, 7)}
    weak.update(
        {f"residual.{g}": 0.0 for g in ("bx", "ky", "by", "kphi", "bphi")} | {"controller.trunkEnable": 0.0}
    )
    a, b = _run("normal.ssd", True, 3.0, **weak), _run("normal.ssd", False, 3.0, **weak)
    assert b.summary["fell"] and a.summary["fell"]
    assert (
        a.summary["fall_time"] == b.summary["fall_time"]
        and a.summary["fall_reason"] == b.summary["fall_reason"]
    )
    assert np.array_equal(a.data, b.data)
