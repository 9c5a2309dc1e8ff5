"""The shipped runners pass every run's gate; the measured ways to walk through the old gates now fail
(the foam SACH foot that slowed the earlier amputee gait from 3.0 to about 2.3 m/s in 16 s without a fall)."""

from __future__ import annotations

from pathlib import Path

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


#: the amputee gait shipped before the order-24 controller (order-6 references): with the foam SACH it slowed
#: from 3.0 to 2.31 m/s in 16 s without falling, and its verdict said "passed" before the speed gate existed.
#: The shipped gait does not slow with that foot: it falls (at 1.46 s), which every gate catches anyway.
SLOWING = Path(__file__).resolve().parent / "data" / "order6_amputee" / "amputee_right.ssd"


def test_a_run_that_slows_without_falling_fails_the_speed_gate():
    project_fmu("Body")
    with Simulation(SLOWING, {"sach.hyst": 0.35}) as sim:
        s = sim.run(16.0, 1e-3).summary
    assert not s["fell"]
    assert s["stride_speed_ms"]["mean"] < 0.95 * 3.0
    assert s["gait_verdict"] == "failed"
    failed = [f.split(":")[0] for f in s["gait_failures"]]
    assert "mean speed over whole strides [m/s]" in failed and "stride length [m]" in failed


def test_the_foam_sach_foot_fails_the_shipped_amputee():
    s = _run("amputee_right", {"sach.hyst": 0.35})
    assert s["gait_verdict"] == "failed" and s["fell"]
