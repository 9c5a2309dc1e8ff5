"""Input extrapolation for units without output derivatives: the derivative estimate is the backward
difference of the last two exchanged values (0 at a run's first point) in both loops; a derivative-less copy
of the SACH unit follows the stock unit far more closely extrapolated than held; the Python and compiled
loops agree; systems whose units all give derivatives run exactly as before."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.cosim.execution import Execution, _extrapolator
from pyorchestrate.cosim.native import OP_EXTRAP, OP_REC, NativeLoop, Op
from pyorchestrate.cosim.observer import Recorder
from pyorchestrate.cosim.plan import make_plan
from pyorchestrate.cosim.system import System
from pyorchestrate.running import Simulation

AMPUTEE = ROOT / "systems" / "amputee_right.ssd"
ANKLE = "body.theta[3]"


def _without_output_derivatives(tmp_path: Path) -> Path:
    """SACHSpring.fmu declaring maxOutputDerivativeOrder 0, as a foreign FMU might."""
    fmu, out = project_fmu("SACHSpring"), tmp_path / "SACHNoDerivatives.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'maxOutputDerivativeOrder="1"', b'maxOutputDerivativeOrder="0"')
            dst.writestr(info, data)
    return out


def test_the_estimate_is_the_backward_difference_in_both_loops():
    """d_n = (y_n - y_{n-1}) / h, 0 at the first point (no previous value), the same bits in C and Python."""
    h, ys = 1e-3, [0.3, 0.7, 0.65, 1e-9, -2.0]
    py_buf, py_d = np.array([0.0, math.nan]), np.zeros(2)
    c_buf, c_d = py_buf.copy(), np.zeros(2)
    step = _extrapolator([0, 1], py_buf, py_d, h)
    loop = NativeLoop([(0, {})], [Op(OP_EXTRAP, 0, [], [0, 1]), Op(OP_REC, -1, [], [])], 1, [0], c_buf, c_d)
    got_py, got_c = [], []
    for k, y in enumerate(ys):
        py_buf[0] = c_buf[0] = y
        assert step() == 0
        loop.run(k, 1, h)
        got_py.append(py_d[0])
        got_c.append(c_d[0])
    want = [0.0] + [(b - a) / h for a, b in zip(ys, ys[1:], strict=False)]
    assert got_py == want and got_c == want


@pytest.fixture(scope="module")
def foreign(tmp_path_factory) -> Path:
    return _without_output_derivatives(tmp_path_factory.mktemp("foreign"))


def _ankle(replace: Path | None, extrapolate: bool = True, stop: float = 1.0) -> np.ndarray:
    with Simulation(
        AMPUTEE,
        replace={"sach": replace} if replace else None,
        record=[ANKLE],
        extrapolate_inputs=extrapolate,
    ) as sim:
        res = sim.run(stop, 1e-3)
    assert res.summary["status"] == "completed"
    return res[ANKLE]


def test_extrapolated_outputs_follow_the_stock_unit_far_more_closely_than_held(foreign, capsys):
    """1 s of the shipped amputee at 1 ms, prosthetic ankle angle against the stock SACHSpring unit
    (python bench/input_extrapolation.py --stop 1: RMS 0.082° held, 0.0023° extrapolated)."""
    stock = _ankle(None)
    rms = {
        ex: math.degrees(float(np.sqrt(np.mean((_ankle(foreign, ex) - stock) ** 2)))) for ex in (False, True)
    }
    assert rms[True] < 0.005 and rms[False] > 0.04
    assert rms[True] < rms[False] / 10


def _run(system: System, native: bool, extrapolate: bool = True) -> tuple[np.ndarray, bool]:
    slaves = system.instantiate()
    try:
        ex = Execution(
            slaves,
            system.connection_tuples(),
            input_derivatives=True,
            extrapolate_inputs=extrapolate,
            native=native,
        )
        rec = Recorder([ANKLE, "sach.tau0", "body.q[1]"])
        ex.run(0.5, 1e-3, parameters=system.parameters_by_unit(None), observers=[rec])
        return rec.data, ex.used_native
    finally:
        for s in slaves.values():
            s.close()


def test_python_and_compiled_loops_extrapolate_alike(foreign):
    system = System.load(AMPUTEE)
    system.replace("sach", foreign)
    (c, used_c), (py, used_py) = _run(system, True), _run(system, False)
    assert used_c and not used_py
    assert np.abs(c - py).max() <= 1e-12
    held, _ = _run(system, True, extrapolate=False)
    assert np.abs(held - c).max() > 1e-4  # the extrapolation did act


def test_systems_whose_units_give_derivatives_run_exactly_as_before():
    """No estimate enters the shipped amputee's plan, and its results do not depend on the switch."""
    system = System.load(AMPUTEE)
    slaves = system.instantiate()
    try:
        ex = Execution(slaves, system.connection_tuples(), input_derivatives=True)
        plans = [
            make_plan(slaves, ex.connections, ex.algorithm, [], True, [], extrapolate=on)
            for on in (True, False)
        ]
    finally:
        for s in slaves.values():
            s.close()
    assert plans[0] == plans[1] and plans[0].nhist == 0
    assert all(c.kind != OP_EXTRAP for c in plans[0].exchange)
    a, _ = _run(system, True, extrapolate=True)
    b, _ = _run(system, True, extrapolate=False)
    assert np.array_equal(a, b)


def test_run_no_extrapolation_holds_the_outputs_and_says_so(foreign, tmp_path, capsys):
    from pyorchestrate.cli import main

    out = tmp_path / "held"
    argv = ["run", str(AMPUTEE), "--replace", f"sach={foreign}", "--stop", "0.01", "--no-figures"]
    assert main([*argv, "--no-extrapolation", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert (
        f"warning: sach: {foreign.name} exports no output derivatives; its outputs are held constant" in err
    )
    assert json.loads((out / "summary.json").read_text())["extrapolate_inputs"] is False
    assert main([*argv, "--out", str(tmp_path / "extrapolated")]) == 0
    assert "its outputs are extrapolated from their last two values" in capsys.readouterr().err
