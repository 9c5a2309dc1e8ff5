"""Stride counting ignores swing-phase scuffs and landing bounces, and agrees with the figures' detector."""

from __future__ import annotations

import numpy as np
from conftest import ROOT, project_fmu

from pyorchestrate.running.contacts import foot_strikes, strides


def _count(t, vgrf):
    st = strides(t, vgrf)
    return {"strides": st.count, "right_foot_strikes_s": st.right}


def test_scuffs_and_bounces_do_not_count():
    t = np.arange(0, 3.0, 1e-3)
    c = np.zeros_like(t, dtype=bool)
    for k in range(5):  # strikes at 0.1 + 0.6 k, stance 0.25 s
        a = 0.1 + 0.6 * k
        c[(t >= a) & (t < a + 0.25)] = True
        c[(t >= a + 0.28) & (t < a + 0.30)] = True  # a bounce 30 ms after toe-off
        c[(t >= a + 0.45) & (t < a + 0.457)] = True  # a 7 ms toe scuff in swing
    c = 800.0 * c  # N
    s = _count(t, c)
    assert s["strides"] == 4
    assert np.allclose(s["right_foot_strikes_s"], 0.1 + 0.6 * np.arange(5), atol=1e-9)
    assert np.allclose(s["right_foot_strikes_s"], foot_strikes(t, c))


def test_cosim_stride_count_matches_the_figures_detector():
    project_fmu("Body")
    from pyorchestrate.running import Simulation

    sim = Simulation(ROOT / "systems" / "amputee_right.ssd")
    res = sim.run(4.0, 1e-3)
    sim.close()
    strikes = foot_strikes(res.time, res["body.grfR[2]"])
    assert res.summary["strides"] == len(strikes) - 1
    assert np.allclose(res.summary["right_foot_strikes_s"], strikes)
