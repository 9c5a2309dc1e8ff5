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


#: residual gains that hold the hip and trunk up (the ResidualUnit's defaults, stiffer in y)
HOLD = {
    "residual.ky": 20000.0,
    "residual.by": 2000.0,
    "residual.kphi": 2000.0,
    "residual.bphi": 200.0,
    "residual.bx": 1000.0,
}


def test_too_soft_a_foot_loses_the_gait_and_says_so():
    # the shipped amputee runs on its own; a 150 N m/rad linear foot with the residual unit holding the hip
    # and trunk keeps the hip up while the legs leave the gait (measured 22.6 deg, 14 double contacts);
    # a linear foot of 800 N m/rad keeps this gait without help (measured 3.4 deg, largest intact vGRF
    # 3.06 BW) but the intact foot lands harder than a runner's: loading rate 148 BW/s in its hardest stance
    # (mean 79), its only failed gate
    soft, stiff = _run(150.0, HOLD), _run(800.0)
    assert soft["status"] == "completed" and soft["gait_lost"]  # the hip stays up: no fall, but no gait
    assert soft["tracking_rms_deg"]["overall"] > 15.0 and soft["gait_verdict"] == "failed"
    assert stiff["status"] == "completed" and not stiff["gait_lost"]
    assert stiff["tracking_rms_deg"]["overall"] < 5.0 and stiff["gait_verdict"] == "failed"
    assert [f.split(":")[0] for f in stiff["gait_failures"]] == ["loading rate, largest, left [BW/s]"]


def test_a_degraded_gait_without_assist_is_flagged_too():
    """The shipped amputee on a 150 or 300 N m/rad linear foot without help: it does not run (measured: a
    fall within 0.7 s), and the summary says so: never a passed gait."""
    from pyorchestrate.running import GAIT_LOST_DEG

    for k in (150.0, 300.0):
        s = _run(k)
        assert s["gait_verdict"] == "failed" and (s["fell"] or s["gait_lost"])
        assert s["tracking_rms_deg"]["overall"] > GAIT_LOST_DEG
