"""Each gait metric has one definition: the stance threshold every layer uses is the running layer's, and
every key a run summary writes is registered with a label and a unit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyorchestrate.running import RunInfo, Trajectory, summarize
from pyorchestrate.running.body import G
from pyorchestrate.running.contacts import STANCE_THRESHOLD_N, in_stance
from pyorchestrate.running.footpoints import FootGeometry
from pyorchestrate.running.schema import SUMMARY, TARGETS, key_info


def test_stance_is_one_force_threshold_everywhere():
    from pyorchestrate.data.reference import DEFAULT_SUBJECT, STANCE_THRESHOLD_BW
    from pyorchestrate.gait.synthesis import STANCE_BW
    from pyorchestrate.ocp.targets import CONTACT_THRESHOLD_N

    assert list(in_stance(np.array([0.0, 19.9, 20.0, 20.1]))) == [False, False, False, True]
    assert CONTACT_THRESHOLD_N == STANCE_THRESHOLD_N
    assert STANCE_THRESHOLD_BW * DEFAULT_SUBJECT["mass"] * G == pytest.approx(STANCE_THRESHOLD_N)
    assert STANCE_BW == STANCE_THRESHOLD_BW


def _trajectory() -> tuple[Trajectory, RunInfo]:
    """A periodic amputee-like record: 0.7 s strides, both feet loaded 40 % of the stride."""
    t = np.arange(0.0, 5.0, 1e-3)
    w = 2 * math.pi / 0.7
    n = t.size

    def foot(shift: float) -> np.ndarray:
        ph = ((t / 0.7 - shift) % 1.0) / 0.4
        return np.where(ph < 1.0, 1500.0 * np.sin(math.pi * np.clip(ph, 0, 1)), 0.0)

    q = np.zeros((n, 9))
    q[:, 0], q[:, 1] = 3.0 * t, 0.95
    q[:, 2:] = 0.1 * np.sin(w * t)[:, None]
    qd = np.gradient(q, t, axis=0)
    grf_r = np.stack([np.zeros(n), foot(0.0)], axis=1)
    grf_l = np.stack([np.zeros(n), foot(0.5)], axis=1)
    theta = 0.2 * np.sin(w * t)[:, None] * np.ones((1, 6))
    tr = Trajectory(
        t=t, q=q, qd=qd, grf_r=grf_r, grf_l=grf_l, theta=theta, theta_ref=0.9 * theta,
        hat_ref=np.zeros(n), res=np.ones((n, 3)), tau=50.0 * theta, momentum=np.zeros((n, 2)),
    )  # fmt: skip
    foot = FootGeometry((0.42, 0.42), (0.44, 0.44), ((-0.05, -0.07),) * 2, ((0.2, -0.07),) * 2)
    return tr, RunInfo(
        body_weight_N=700.0, clock_period_s=0.7, prosthetic_joints=(3,), speed_ms=3.0, foot=foot
    )


def _leaves(d, prefix=""):
    for k, v in d.items():
        key = prefix + k
        if isinstance(v, dict) and key_info(key) is None:
            yield from _leaves(v, key + ".")
        else:
            yield key


def test_every_key_the_summary_writes_is_registered():
    tr, info = _trajectory()
    s = summarize(tr, info)
    assert s["strides"] >= 5 and s["ankle_work"]["strides_used"] >= 1
    missing = [k for k in _leaves(s) if key_info(k) is None]
    assert missing == []
    for k in ("eq4_integral_rad2s", "eq7_integral_rad2s", "time_lost_s"):  # the GA objectives' keys
        assert SUMMARY[k].unit
    assert "amputee_ankle_rms_le_5deg" not in TARGETS
