"""The terminal's headline numbers are the gates' and the README's: tracking over the tracked segments
(not all of them, a prosthetic foot included) and the vGRF as each foot's stance peak."""

from __future__ import annotations

import pytest

from pyorchestrate import progress
from pyorchestrate.running.cli import print_summary
from pyorchestrate.running.gates import _tracked
from pyorchestrate.study.runs import summary_line

AMPUTEE = {
    "system": "amputee_right", "status": "completed", "end_time": 16.0, "strides": 21, "fell": False,
    "gait_verdict": "passed", "wall_time_s": 10.0, "realtime_factor": 1.6, "double_contacts": 0,
    "tracking_rms_deg": {"footR": 6.96, "overall": 2.67, "tracked": 0.53},
    "tracking_rms_strike_deg": {"overall": 2.9, "tracked": 0.67},
    "grf_peak_bw": 2.64, "stance_right": {"stance_peak_bw": 2.26}, "stance_left": {"stance_peak_bw": 2.49},
}  # fmt: skip


def test_demo_line_prints_the_tracked_segments_and_the_stance_peaks() -> None:
    line = summary_line("amputee", AMPUTEE)
    assert "0.53 deg clock-aligned" in line and "0.67 deg" in line and "2.26 / 2.49 BW" in line
    assert "2.67" not in line and "2.64" not in line


def test_run_prints_what_the_gate_judges(capsys: pytest.CaptureFixture) -> None:
    before = progress.level()
    progress.set_level(progress.NORMAL)
    try:
        print_summary(AMPUTEE)
    finally:
        progress.set_level(before)
    out = capsys.readouterr().out
    assert _tracked(AMPUTEE, "tracking_rms_deg") == 0.53  # what the tracking gates hold against 3 deg
    assert "0.53" in out and "2.67" not in out
    assert "2.26" in out and "2.49" in out and "2.64" not in out


def test_quick_study_reports_its_targets_and_exits_on_whether_it_ran(capsys: pytest.CaptureFixture) -> None:
    from pyorchestrate.study.cli import EXIT_TARGET_NOT_MET, report_targets

    targets = {"eq7": {"label": "Eq. 7 below 5 deg", "value": 7.1, "met": False},
               "strides": {"label": "20 strides", "value": 21, "met": True}}  # fmt: skip
    assert report_targets(targets, quick=True) == 0
    out = capsys.readouterr().out
    assert "Eq. 7 below 5 deg: NOT met (7.1)" in out and "1 of 2 targets met" in out and "not judged" in out
    assert report_targets(targets) == EXIT_TARGET_NOT_MET
