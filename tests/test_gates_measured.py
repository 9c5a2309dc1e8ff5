"""The shipped runners pass every run's gate; the measured ways to walk through the old gates now fail
(the foam SACH foot that slows the amputee from 3.0 to about 2.4 m/s in 16 s)."""

from __future__ import annotations

import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.running import Simulation


def _run(system: str, overrides: dict[str, float] | None = None, stop: float = 16.0) -> dict:
    project_fmu("Body")
    with Simulation(ROOT / "systems" / f"{system}.ssd", overrides) as sim:
        return sim.run(stop, 1e-3).summary


@pytest.mark.parametrize("system", ["normal", "amputee_right"])
def test_the_shipped_runners_pass_every_gate_and_report_their_foot(system):
    s = _run(system)
    assert s["gait_verdict"] == "passed", s["gait_failures"]
    assert s["speed"] == pytest.approx(3.0)
    assert abs(s["stride_speed_ms"]["mean"] - 3.0) <= 0.05 * 3.0
    # the rigid two-point foot sinks deeper than heel pad and shoe compress: reported, not in the verdict
    names = [c["name"] for c in s["foot_checks"] if not c["pass"]]
    assert any(n.startswith("penetration") for n in names)
    assert s["foot_checks_not_met"]


def test_the_foam_sach_foot_slows_the_amputee_and_fails_the_speed_gate():
    s = _run("amputee_right", {"sach.hyst": 0.35})
    assert not s["fell"]
    assert s["stride_speed_ms"]["mean"] < 0.95 * 3.0
    assert s["gait_verdict"] == "failed"
    failed = [f.split(":")[0] for f in s["gait_failures"]]
    assert "mean speed over whole strides [m/s]" in failed and "stride length [m]" in failed
