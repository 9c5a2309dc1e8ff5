"""The compiled stepping loop gives bit-identical results to the same FMI calls made from Python, records at
the requested rate, and reports a failing call with its function and step."""

from __future__ import annotations

import numpy as np
from conftest import CSRun

from pyorchestrate.cosim.native import OP_GET, OP_REC, OP_SET, OP_STEP, NativeLoop, Op


def _pair(test_fmus):
    pend = CSRun(test_fmus("BuildTests.Pendulum"), "pend")
    gain = CSRun(test_fmus("BuildTests.Gain"), "gain")
    return pend, gain


def _python_loop(pend, gain, n, h):
    out = []
    for k in range(n):
        t = k * h
        phi = pend.slave.getReal([pend.vr["phi"]])
        gain.slave.setReal([gain.vr["u"]], phi)
        tau = gain.slave.getReal([gain.vr["y"]])
        pend.slave.setReal([pend.vr["tau"]], tau)
        out.append([t, phi[0], tau[0]])
        pend.slave.doStep(t, h)
        gain.slave.doStep(t, h)
    return np.array(out)


def _program(pend, gain):
    # buffer slots: 0 = phi, 1 = tau
    ops = [
        Op(OP_GET, 0, [pend.vr["phi"]], [0]),
        Op(OP_SET, 1, [gain.vr["u"]], [0]),
        Op(OP_GET, 1, [gain.vr["y"]], [1]),
        Op(OP_SET, 0, [pend.vr["tau"]], [1]),
        Op(OP_REC, -1, [], []),
        Op(OP_STEP, 0, [], []),
        Op(OP_STEP, 1, [], []),
    ]
    units = [(pend.slave.component, pend.slave.dll), (gain.slave.component, gain.slave.dll)]
    return NativeLoop(units, ops, n_buf=2, rec_idx=[0, 1])


def test_native_loop_equals_python_loop(test_fmus):
    pend, gain = _pair(test_fmus)
    n, h = 2000, 1e-3
    pend.start()
    gain.start()
    ref = _python_loop(pend, gain, n, h)
    pend.start()
    gain.start()
    loop = _program(pend, gain)
    rows = []
    for k0 in range(0, n, 250):  # in chunks, as the master runs it between observer calls
        rec, failure = loop.run(k0, 250, h, rec_every=1)
        assert failure is None
        rows.append(rec)
    got = np.vstack(rows)
    assert got.shape == ref.shape
    assert np.array_equal(got, ref)
    # recording every 10th step gives the matching subset
    pend.start()
    gain.start()
    sub, _ = _program(pend, gain).run(0, n, h, rec_every=10)
    assert np.array_equal(sub, ref[::10])


def test_native_loop_reports_the_failing_call(test_fmus):
    pend, gain = _pair(test_fmus)
    pend.start({"d": 0.0})
    gain.start({"k": -1e7})  # positive feedback: the pendulum diverges and doStep fails on a non-finite state
    rec, failure = _program(pend, gain).run(0, 5000, 1e-3, rec_every=1)
    assert failure is not None
    assert failure.function == "fmi2DoStep" and failure.op.unit == 0
    assert 0 < failure.step < 5000 and len(rec) == failure.step + 1
