"""A run whose legs leave the gait while the residuals hold the hip up is marked gait_lost, not a success."""

from __future__ import annotations

from conftest import FMU_DIR, ROOT, project_fmu

from pyorchestrate.master import Simulation


def _run(stiffness: float) -> dict:
    project_fmu("LinearSpring")
    sim = Simulation(
        ROOT / "systems" / "amputee_right.ssd",
        {"sach.stiffness": stiffness},
        replace={"sach": FMU_DIR / "LinearSpring.fmu"},
        record=[],
    )
    with sim:
        return sim.run(4.0, 1e-3).summary


def test_too_soft_a_foot_loses_the_gait_and_says_so():
    soft, stiff = _run(150.0), _run(600.0)
    assert soft["status"] == "completed" and soft["gait_lost"]  # the hip stays up: no fall, but no gait
    assert soft["tracking_rms_deg"]["overall"] > 15.0
    assert stiff["status"] == "completed" and not stiff["gait_lost"]
    assert stiff["tracking_rms_deg"]["overall"] < 5.0
