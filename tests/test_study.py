"""The whole study in its quick form (every stage runs), the demo, and the work integral it reports."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.running.balance import joint_work


def test_joint_work_of_a_spring_is_exact_even_when_sampled_coarsely():
    """A linear spring rattling faster than 1 kHz samples (two incommensurate tones): ∫ τ dθ by the
    trapezoid rule in θ telescopes to the exact change of spring energy; ∫ τ θ̇ dt at the same samples,
    even with the exact θ̇, is off by tens of joules."""
    K = 2e4  # N m / rad
    t = np.arange(0, 1.0 + 1e-12, 1e-3)
    w1, w2 = 2 * np.pi * 377.3, 2 * np.pi * 91.7
    theta = 0.05 * np.sin(w1 * t + 0.3) + 0.03 * np.sin(w2 * t)
    omega = 0.05 * w1 * np.cos(w1 * t + 0.3) + 0.03 * w2 * np.cos(w2 * t)
    tau = -K * theta
    net, absorbed, returned = joint_work(tau, theta)
    exact = -0.5 * K * (theta[-1] ** 2 - theta[0] ** 2)
    assert net == pytest.approx(exact, rel=1e-9, abs=1e-9)
    assert net == pytest.approx(returned - absorbed, rel=1e-9)
    assert abs(np.trapezoid(tau * omega, t) - exact) > 10.0


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    project_fmu("Body")
    out = tmp_path_factory.mktemp("study") / "quick"
    cmd = [sys.executable, "-m", "pyorchestrate", "reproduce", "--quick", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert proc.returncode in (0, 3), proc.stderr[-2000:]  # 3: ran, some target not met
    return out, proc.stdout


@pytest.mark.slow
def test_reproduce_quick_runs_every_stage(quick_study):
    out, stdout = quick_study
    study = json.loads((out / "study.json").read_text())
    feet = ("sach", "esr", "powered")
    assert set(study["stages"]) == {
        "normal_gains", "normal_gate", *feet, *(f"{f}_gate" for f in feet), "sensitivity", "paper_mode",
        "ocp_feedforward_vs_normal", "open_loop", "open_loop_own", "gait_esr_own", "esr_own", "esr_own_gate",
    }  # fmt: skip
    for gate in ("normal_gate", *(f"{f}_gate" for f in feet), "esr_own_gate"):
        g = study["stages"][gate]
        h, half = g["internal_steps_s"]  # the system's own Body step (ROS3 at 0.5 ms) and half of it
        assert half == h / 2 and h == 5e-4
        assert set(g["summaries"]) == {"default_step", "half_step"}
        assert isinstance(g["passed"], bool) and len(g["segment_rms_difference_deg"]) == 7
    assert [r["factor"] for r in study["stages"]["sensitivity"]["runs"]] == [0.8, 1.0, 1.2]
    for r in study["stages"]["sensitivity"]["runs"]:  # the whole body, not only the ankle
        assert {"intact_grf_peak_bw", "residual", "gait_verdict", "joint_torque_peak_Nm_per_kg"} <= set(r)
    assert (out / study["stages"]["sensitivity"]["figure"]).stat().st_size > 10_000
    assert set(study["optimised_parameters"]) >= {
        "controller.K[1]", "sach.acoef", "sach.bcoef", "sach.ccoef", "sach.kKeel", "sach.kLS",
    }  # fmt: skip
    for stage in ("normal_gains", *feet):
        assert isinstance(study["stages"][stage]["at_bound"], list)
    work = study["results"]["sach"]["prosthetic_ankle_work"]
    # a passive ankle (spring + foam damping + stop) cannot do net positive work over a stride
    assert work["stored_J_per_stride"] > 0
    assert work["net_J_per_stride"] < 0.01 * work["stored_J_per_stride"]
    rows = study["comparison"]["rows"]
    assert [r["label"] for r in rows][:5] == ["normal runner", "SACH (foam heel)", "ESR foot (carbon keel)",
                                              "powered ankle", "ESR foot, its own gait"]  # fmt: skip
    # the ESR foot in the optimal control's dynamics: its own system written
    own = study["stages"]["gait_esr_own"]
    assert (out / own["system"]).is_file() and "ESRFoot.fmu" in (out / own["system"]).read_text()
    for r in rows:  # every residual channel with peak, mean and work; the failed ones say so
        assert set(r["residual"]) == {"fx", "fy", "mz"}
        assert r["failed"] == (r["gait_verdict"] != "passed")
    assert (out / study["comparison"]["figure"]).stat().st_size > 20_000
    assert "| run |" in (out / "comparison" / "comparison.md").read_text()
    assert set(study["stages"]["paper_mode"]["extra_torque"]) == {"hipR", "kneeR", "hipL", "kneeL", "ankleL"}
    assert "verdict" in study["stages"]["open_loop"]
    for t in study["targets"].values():
        assert t["label"] in stdout
    for run in ("normal", "sach"):
        assert (out / "runs" / run / "figures" / "stick_figure.png").exists()
    assert (out / "runs" / "sach" / "figures" / "prosthetic_ankle.png").exists()
    assert (out / "normal_gains" / "checkpoint.pkl").exists() and (out / "sach" / "result.json").exists()


@pytest.mark.slow
def test_report_is_one_self_contained_page(quick_study):
    out, _ = quick_study
    html = (out / "report.html").read_text()
    assert "http://" not in html and "https://" not in html and 'src="file' not in html
    assert html.count("data:image/png;base64,") >= 10
    for heading in (
        "Targets",
        "Validity gates",
        "Fig. 9",
        "Open loop",
        "Prosthetic feet compared",
        "normal torques on the healthy joints",
        "Quick run",
    ):
        assert heading in html


@pytest.mark.slow
def test_reproduce_refuses_a_non_empty_output(quick_study):
    out, _ = quick_study
    before = sorted(p.name for p in out.iterdir())
    proc = subprocess.run(
        [sys.executable, "-m", "pyorchestrate", "reproduce", "--quick", "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2 and "exists and is not empty" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == before


@pytest.mark.slow
def test_demo_writes_both_runs(tmp_path):
    project_fmu("Body")
    proc = subprocess.run(
        [sys.executable, "-m", "pyorchestrate", "demo", "--out", str(tmp_path / "d"), "--stop", "1.5"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "normal" in proc.stdout and "amputee" in proc.stdout and "prosthetic ankle RMS" in proc.stdout
    for run in ("normal", "amputee"):
        s = json.loads((tmp_path / "d" / run / "summary.json").read_text())
        assert s["status"] == "completed" and (tmp_path / "d" / run / "result.csv").exists()
    # a second demo into the same folder keeps the first unless told to replace it
    again = [sys.executable, "-m", "pyorchestrate", "demo", "--out", str(tmp_path / "d"), "--stop", "1.5"]
    proc = subprocess.run(again, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 2 and "--force" in proc.stderr
    proc = subprocess.run([*again, "--force"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
def test_quick_study_report_in_a_browser_has_no_raw_key_and_captioned_figures(quick_study):
    """The report of `reproduce --quick` as headless Chromium renders it: no internal key in the visible text,
    every image a numbered, captioned figure, the quick run labelled, every failed gait marked FAILED."""
    from tests.report_page import caption_problems, parse, raw_keys_in
    from tests.test_report_browser import CHROMIUM, dump_dom

    if CHROMIUM is None:
        pytest.skip("chromium is not installed (apt-get install chromium; .ci/run installs it)")
    out, _ = quick_study
    study = json.loads((out / "study.json").read_text())
    page = parse(dump_dom(out / "report.html"))
    text = page.visible
    assert raw_keys_in(text) == []
    assert len(page.images) >= 15 and caption_problems(page) == []
    assert "Quick run (--quick)" in text
    red = " | ".join(" ".join(r.split()) for r in page.red)
    for r in study["comparison"]["rows"]:
        if r["failed"]:
            assert f"gait FAILED: {r['label']}" in red
