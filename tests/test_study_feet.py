"""The amputee study's pieces: the paper's mode, the honest objective, bound flags, the comparison rows and the
whole-body metrics they read (intact vGRF, ankle stance range, joint torques)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pyorchestrate.optimize.run import optimize
from pyorchestrate.optimize.scenario import parse_scenario
from pyorchestrate.optimize.simulation import SummaryObjective, split_term
from pyorchestrate.running import balance
from pyorchestrate.running.gates import INTACT_GRF_PEAK_BW, verdict
from pyorchestrate.running.summary import stance_range
from pyorchestrate.study import comparison, modes


def _quadratic(tmp_path, optimum: float, upper: float = 1.0):
    text = f"""
name = "bounds"
[objective]
name = "quadratic"
options = {{ optimum = {{ "u.a" = {optimum}, "u.b" = 0.5 }} }}
[variables]
"u.a" = {{ lower = 0.0, upper = {upper}, start = 0.3 }}
"u.b" = {{ lower = 0.0, upper = 1.0, start = 0.3 }}
[algorithm]
method = "ga+pattern"
pop_size = 12
n_gen = 8
seed = 3
workers = 0
pattern_max_evals = 80
"""
    return parse_scenario(text, tmp_path / "s.toml")


def test_an_optimum_on_a_bound_is_flagged_in_the_result(tmp_path):
    res = optimize(_quadratic(tmp_path, optimum=2.0), tmp_path / "out", progress=False, echo=None)
    assert [h["name"] for h in res.at_bound] == ["u.a"] and res.at_bound[0]["side"] == "upper"
    doc = json.loads((tmp_path / "out" / "result.json").read_text())
    assert doc["best"]["at_bound"][0]["name"] == "u.a"


def test_an_interior_optimum_is_not_flagged(tmp_path):
    res = optimize(_quadratic(tmp_path, optimum=0.4), tmp_path / "out", progress=False, echo=None)
    assert abs(res.variables["u.a"] - 0.4) < 0.02 and res.at_bound == []


def test_a_limit_term_weighs_only_the_excess():
    assert split_term("intact_grf_peak_bw>3.2") == ("intact_grf_peak_bw", 3.2)
    assert split_term("eq7_integral_rad2s") == ("eq7_integral_rad2s", None)

    class _S:  # the scoring rule only, without a system
        scenario = type("Sc", (), {"weights": {"eq7_integral_rad2s": 1.0, "intact_grf_peak_bw>3.2": 2.0}})()

    score = SummaryObjective.score
    assert score(_S(), {"eq7_integral_rad2s": 0.1, "intact_grf_peak_bw": 3.0}) == pytest.approx(0.1)
    assert score(_S(), {"eq7_integral_rad2s": 0.1, "intact_grf_peak_bw": 3.7}) == pytest.approx(1.1)
    # a run without a whole stride has no intact peak: the fall's time lost carries the penalty
    assert score(
        _S(), {"eq7_integral_rad2s": 0.1, "intact_grf_peak_bw": None, "fell": True}
    ) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="not a finite number"):
        score(_S(), {"eq7_integral_rad2s": 0.1, "intact_grf_peak_bw": None, "strides": 20})


def test_a_malformed_limit_term_is_refused():
    from pyorchestrate.errors import UserError

    with pytest.raises(UserError, match="expected 'summary_key>number'"):
        split_term("intact_grf_peak_bw>high")


def test_the_paper_mode_gives_the_healthy_joints_the_normal_runners_controller():
    normal = {"controller.K[1]": 750.0, "controller.ff0[1]": 5.0, "controller.enable[3]": 1.0,
              "body.q[3]": 0.1, "body.mFoot[1]": 0.96, "residual.phi0": -0.2}  # fmt: skip
    amputee = {"controller.K[1]": 900.0, "controller.ff0[1]": 9.0, "controller.enable[3]": 0.0,
               "body.q[3]": 0.3, "body.mFoot[1]": 0.48, "sach.ccoef": 136.0, "residual.phi0": -0.1}  # fmt: skip
    p = modes.paper_parameters(normal, amputee)
    assert p["controller.K[1]"] == 750.0 and p["controller.ff0[1]"] == 5.0  # the normal runner's torques
    assert p["controller.enable[3]"] == 0.0  # the prosthetic ankle stays the prosthesis'
    assert p["body.mFoot[1]"] == 0.48 and p["sach.ccoef"] == 136.0  # the amputee's body and foot
    assert p["body.q[3]"] == 0.1 and p["residual.phi0"] == -0.2  # the normal runner's start and references


def test_feedforward_follows_the_controllers_fourier_law():
    p = {"controller.ff0[2]": 3.0, "controller.ffa[2,1]": 2.0, "controller.ffb[2,3]": -1.0}
    psi = np.array([0.0, 0.5, 2.0])
    want = 3.0 + 2.0 * np.cos(psi) - np.sin(3 * psi)
    assert np.allclose(modes.feedforward(p, 2, psi), want)
    same = modes.feedforward_difference(p, p, 70.0)
    assert all(v["rms_Nm"] == 0.0 for v in same.values())
    shifted = {**p, "controller.ff0[2]": 4.0}
    assert modes.feedforward_difference(p, shifted, 70.0)["kneeR"]["rms_Nm"] == pytest.approx(1.0)


def test_extra_torque_is_what_the_joint_applied_beyond_its_feedforward():
    t = np.linspace(0.0, 2.0, 2001)
    params = {"controller.omegaGait": 2 * math.pi, "controller.ff0[1]": 10.0, "controller.ffa[1,1]": 5.0}
    for j in range(2, 7):
        params[f"controller.enable[{j}]"] = 0.0
    tau = 10.0 + 5.0 * np.cos(2 * math.pi * t) + 3.0  # 3 N·m beyond the feed-forward

    class _R:
        time = t
        columns = ("body.tauApplied[1]",)

        def __getitem__(self, k):
            return tau

    out = modes.extra_torque(_R(), params, 70.0, 0.5)
    assert set(out) == {"hipR"}
    assert out["hipR"]["rms_Nm"] == pytest.approx(3.0) and out["hipR"]["rms_Nm_per_kg"] == pytest.approx(
        3 / 70
    )


def test_the_intact_side_gate_fails_an_overloaded_amputee_only():
    base = {"fell": False, "double_contacts": 0, "gait_lost": False, "residual": None}
    amputee = {**base, "prosthetic_joint": "ankleR", "intact_grf_peak_bw": INTACT_GRF_PEAK_BW + 0.3}
    v = verdict(amputee)
    assert v["gait_verdict"] == "failed" and v["gait_failures"][0].startswith(
        "intact-side largest stance vGRF peak [BW]: 3.5"
    )
    assert verdict({**amputee, "intact_grf_peak_bw": 2.5})["gait_verdict"] == "passed"
    assert verdict({**base, "intact_grf_peak_bw": 3.5})["gait_verdict"] == "passed"  # a normal runner


def test_stance_range_and_joint_torques_on_a_known_signal():
    t = np.linspace(0.0, 4.0, 4001)
    theta = 0.2 * np.sin(2 * math.pi * t)
    load = np.where(np.sin(2 * math.pi * t) > 0, 800.0, 0.0)  # stance while theta > 0
    assert stance_range(t, theta, load, (1.0, 3.0, 2)) == pytest.approx(math.degrees(0.2), rel=1e-3)
    tau = np.column_stack([70.0 * np.sin(2 * math.pi * t)] * 6)
    out = balance.joint_torques(t, tau, 70.0, (1.0, 3.0, 2), prosthetic_joints=(3,))
    assert out["joint_torque_peak_Nm_per_kg"]["hipR"] == pytest.approx(1.0, rel=1e-4)
    assert out["joint_torque_rms_Nm_per_kg"]["kneeL"] == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert out["torque_effort"] == pytest.approx(0.5, rel=1e-3)


def test_a_failed_gait_reads_failed_in_the_comparison_table():
    ok = {"gait_verdict": "passed", "gait_failures": [], "strides": 21, "residual": {}, "status": "completed"}
    bad = {**ok, "gait_verdict": "failed", "gait_failures": ["no fall: 3.55 (limit none)"], "fell": True,
           "fall_time": 3.55, "status": "fell"}  # fmt: skip
    rows = [
        comparison.row("normal runner", "normal", "", ok),
        comparison.row("SACH, paper's mode", "paper", "sach", bad),
    ]
    md = comparison.markdown(rows)
    assert "| normal runner | 21 | passed |" in md
    assert "FAILED: no fall: 3.55" in md and "fell at 3.55 s" in md


def test_the_optimal_control_carries_the_esr_foot_as_its_fmu_computes_it():
    """`gait --foot ESRFoot` puts the ESR law (+ lock) into the stride's dynamics: the same torque as the
    ESRFoot and LockUnit FMUs at the same angle and rate; an unknown or load-driven foot is refused."""
    from test_units_prosthesis import _eval, _unit

    from pyorchestrate.errors import UserError
    from pyorchestrate.gait.system import foot_prosthesis
    from pyorchestrate.ocp.model import passive_ankle_law

    prosthesis = {**foot_prosthesis("ESRFoot"), "sach.kHeel": 180.0}
    law = passive_ankle_law(prosthesis, foot="ESRFoot")
    esr, s_esr = _unit("ESRFoot", {"kHeel": 180.0})
    lock, s_lock = _unit(
        "LockUnit", {k.split(".")[1]: v for k, v in prosthesis.items() if k.startswith("lock.")}
    )
    for th in (-0.55, -0.2, -0.05, 0.0, 0.1, 0.3, 0.52):
        for om in (-3.0, 0.0, 2.0):
            want = _eval(esr, s_esr, th, om)[0] + _eval(lock, s_lock, th, om)[0]
            assert float(law(th, om)) == pytest.approx(want, rel=1e-9, abs=1e-9)
    esr.cleanup()
    lock.cleanup()
    with pytest.raises(UserError, match="expected one of SACHSpring, ESRFoot"):
        passive_ankle_law({}, foot="PoweredAnkle")
