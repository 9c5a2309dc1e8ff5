"""A run whose legs leave the gait while the residuals hold the hip up is marked gait_lost, not a success."""

from __future__ import annotations

from conftest import FMU_DIR, ROOT, project_fmu

from pyorchestrate.running import Simulation


def _run(stiffness: float, extra: dict[str, float] | None = None) -> dict:
    project_fmu("LinearSpring")
    sim = Simulation(
        ROOT / "systems" / "amputee_right.ssd",
        {"sach.stiffness": stiffness, **(extra or {})},
        replace={"sach": FMU_DIR / "LinearSpring.fmu"},
        record=[],
    )
    with sim:
        return sim.run(4.0, 1e-3).summary


def test_too_soft_a_foot_loses_the_gait_and_says_so():
    # the shipped amputee has no vertical residual (docs/gait.md Stage 4): a soft foot there only degrades the
    # gait (measured 12.5 deg at 150 N m/rad, no fall); with the vertical residual switched on (the earlier
    # preset's ky 5000 N/m, by 500 N s/m) it holds the hip up while the legs leave the gait
    # (measured 23 deg). A linear foot needs 1000 N m/rad to keep this gait (3.5 deg; 600: 10 deg, 300: 13.7 deg)
    soft, stiff = _run(150.0, {"residual.ky": 5000.0, "residual.by": 500.0}), _run(1000.0)
    assert soft["status"] == "completed" and soft["gait_lost"]  # the hip stays up: no fall, but no gait
    assert soft["tracking_rms_deg"]["overall"] > 15.0
    assert stiff["status"] == "completed" and not stiff["gait_lost"]
    assert stiff["tracking_rms_deg"]["overall"] < 5.0


def test_a_degraded_gait_without_vertical_assist_is_flagged_too():
    """The shipped amputee (no vertical residual) on a 150 N m/rad linear foot: no fall, but the tracking
    degrades past GAIT_LOST_DEG (10 deg), which is what gait_lost is for."""
    from pyorchestrate.running import GAIT_LOST_DEG

    s = _run(150.0)
    assert s["status"] == "completed"
    assert s["tracking_rms_deg"]["overall"] > GAIT_LOST_DEG and s["gait_lost"]
