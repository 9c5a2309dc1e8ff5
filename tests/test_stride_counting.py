"""Stride counting ignores contact chatter and lifts shorter than a flight, counts a toe scuff, and agrees
with the figures' detector."""

from __future__ import annotations

import numpy as np
from conftest import ROOT, project_fmu

from pyorchestrate.running.contacts import foot_strikes, strides


def _count(t, vgrf):
    st = strides(t, vgrf)
    return {"strides": st.count, "right_foot_strikes_s": st.right}


def test_chatter_and_short_lifts_do_not_count_a_scuff_does():
    """A lift shorter than the merge window (20 ms, after toe-off) and a 4 ms touch (contact chatter) are
    no contact; a 7 ms toe scuff in swing is one (a trip: a strike between the foot's strides)."""
    t = np.arange(0, 3.0, 1e-3)
    c = np.zeros_like(t, dtype=bool)
    for k in range(5):  # strikes at 0.1 + 0.6 k, stance 0.25 s
        a = 0.1 + 0.6 * k
        c[(t >= a) & (t < a + 0.25)] = True
        c[(t >= a + 0.27) & (t < a + 0.29)] = True  # lands again 20 ms after toe-off
        c[(t >= a + 0.45) & (t < a + 0.4545)] = True  # 4 ms chatter in swing
    c = 800.0 * c  # N
    s = _count(t, c)
    assert s["strides"] == 4
    assert np.allclose(s["right_foot_strikes_s"], 0.1 + 0.6 * np.arange(5), atol=1e-9)
    assert np.allclose(s["right_foot_strikes_s"], foot_strikes(t, c))
    c[(t >= 1.25) & (t < 1.257)] = 800.0  # a 7 ms toe scuff in the third swing
    assert _count(t, c)["strides"] == 5


def test_cosim_stride_count_matches_the_figures_detector():
    project_fmu("Body")
    from pyorchestrate.running import Simulation

    sim = Simulation(ROOT / "systems" / "amputee_right.ssd")
    res = sim.run(4.0, 1e-3)
    sim.close()
    strikes = foot_strikes(res.time, res["body.grfR[2]"])
    assert res.summary["strides"] == len(strikes) - 1
    assert np.allclose(res.summary["right_foot_strikes_s"], strikes)
