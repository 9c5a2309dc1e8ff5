"""A run that fell or failed is never shown as a result: Fig. 9 marks it FAILED with the reason and no RMS,
a fall reads "fell at T s" (not "no fall: T (limit none)"), gate limits say how they are compared, and
a normal run's stick-figure caption does not describe a prosthetic leg."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pyorchestrate.running.gates import basic_gates, run_gates, stride_gates

pytest.importorskip("matplotlib")


def _fallen(d: Path) -> Path:
    s = json.loads((d / "summary.json").read_text())
    s.update(fell=True, fall_time=2.25, fall_reason="HAT angle 5e8 deg", status="fell", gait_verdict="failed")
    s["gait_failures"] = ["fell at 2.25 s"]
    (d / "summary.json").write_text(json.dumps(s))
    return d


def test_fig9_marks_a_fallen_point_failed_without_an_rms(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pyorchestrate.report import opt_plots
    from pyorchestrate.report.synthetic import synthetic_result

    ok = synthetic_result(tmp_path / "ok", duration=2.2, amputation="right")
    bad = _fallen(synthetic_result(tmp_path / "bad", duration=2.2, amputation="right", seed=1))
    labels: list[str] = []
    real = opt_plots.save_figure

    def keep_legend(fig, path):  # noqa: ANN001, ANN202
        labels.extend(t.get_text() for t in fig.axes[0].get_legend().get_texts())
        return real(fig, path)

    monkeypatch.setattr(opt_plots, "save_figure", keep_legend)
    opt_plots.sensitivity_figure({"x1": ok, "x0.8": bad}, tmp_path / "fig9.png")
    good = next(t for t in labels if t.startswith("x1:"))
    failed = next(t for t in labels if t.startswith("x0.8:"))
    assert "RMS" in good
    assert "FAILED" in failed and "fell at 2.25 s" in failed and "RMS" not in failed
    assert "FAILED" in opt_plots.SENSITIVITY_CAPTION


def test_a_fall_reads_as_a_fall() -> None:
    from pyorchestrate.running.gates import _failure

    g = basic_gates({"fell": True, "fall_time": 0.857})[0]
    assert not g.passed and _failure(g) == "fell at 0.857 s"


def test_gate_limits_say_how_they_are_compared() -> None:
    s = {"double_contacts": 0, "strides_expected": 20, "strides": 21, "strides_left": 21,
         "residual": {"fy": {"peak_bw": 0.01}}}  # fmt: skip
    texts = {g.name: g.limit_text for g in basic_gates(s) + stride_gates(s) + run_gates(s)}
    assert texts["double contacts"] == "= 0"
    assert texts["strides, right"] == "≥ 20"
    assert texts["vertical residual peak [BW]"].startswith("≤ ")
    assert texts["contacts per stride, right"].startswith("1 ± ")
    assert all(g.as_dict()["limit_text"] for g in run_gates(s))


def test_stick_caption_mentions_a_prosthetic_leg_only_when_there_is_one(tmp_path: Path) -> None:
    from pyorchestrate.report.figures import captioned_figures, run_figures
    from pyorchestrate.report.synthetic import synthetic_result

    captions = {}
    for name, amp in (("normal", None), ("amputee", "right")):
        d = synthetic_result(tmp_path / name, duration=2.2, amputation=amp)
        run_figures(d, gif=False)
        captions[name] = next(f.caption for f in captioned_figures(d) if f.key == "stick_figure")
    assert "prosthetic" not in captions["normal"]
    assert "prosthetic leg is drawn in red" in captions["amputee"]


def test_study_tables_show_no_number_of_a_run_that_fell() -> None:
    from pyorchestrate.study.comparison import markdown, row
    from pyorchestrate.study.report import comparison_rows

    blown = {"status": "fell", "fell": True, "fall_time": 2.25, "strides": 3, "gait_verdict": "failed",
             "gait_failures": ["fell at 2.25 s"], "ankle_rms_deg": 2.0e4,
             "tracking_rms_deg": {"tracked": 5.0e9}, "intact_grf_peak_bw": 40.0,
             "residual": {"fx": {"peak": 1e6}}}  # fmt: skip
    ok = {**blown, "status": "completed", "fell": False, "gait_verdict": "passed", "gait_failures": [],
          "ankle_rms_deg": 7.08, "tracking_rms_deg": {"tracked": 0.53}, "intact_grf_peak_bw": 2.49}  # fmt: skip
    rows = [row("stiffness x0.8", "ocp", "sach", blown), row("stiffness x1", "ocp", "sach", ok)]
    md = markdown(rows)
    bad_line = next(x for x in md.splitlines() if x.startswith("| stiffness x0.8"))
    assert "FAILED: fell at 2.25 s" in bad_line and "fell at 2.25 s" in bad_line
    assert "20000" not in md and "5000000000" not in md and "40.00" not in bad_line
    assert "7.08" in md  # the good run keeps its numbers
    table = comparison_rows(rows)
    assert table[0]["gait"] == "FAILED: fell at 2.25 s"
    assert table[0]["prosthetic ankle RMS, Eq. 7 (deg)"] in (None, "—")
    assert "5e+09" not in str(table[0]) and "2e+04" not in str(table[0]) and "20000" not in str(table[0])
    assert table[1]["prosthetic ankle RMS, Eq. 7 (deg)"] not in (None, "—")
