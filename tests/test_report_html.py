"""The HTML report is one self-contained file holding every figure and the numbers it was given."""

from __future__ import annotations

import argparse
import base64
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pyorchestrate.errors import UserError
from pyorchestrate.report.cli import register
from pyorchestrate.report.html import Section, Table, provenance, run_report, write_report
from pyorchestrate.report.synthetic import synthetic_result


def _png(path: Path, colour: tuple[int, int, int]) -> Path:
    Image.fromarray(np.full((20, 30, 3), colour, dtype=np.uint8)).save(path)
    return path


def _assert_self_contained(page: str) -> None:
    assert "http://" not in page and "https://" not in page
    assert 'src="file' not in page and "<script" not in page.lower() and "<link" not in page.lower()
    # every src is an inline data URI
    assert all(s.startswith("data:") for s in re.findall(r'src="([^"]*)"', page))


def test_write_report_embeds_figures_and_tables(tmp_path):
    figs = [_png(tmp_path / "a.png", (200, 0, 0)), _png(tmp_path / "b.png", (0, 0, 200))]
    sections = [
        Section(
            "Normal running",
            "Tracking after optimisation.\n\nSecond paragraph <with> markup.",
            figures=[(figs[0], "tracking"), figs[1]],
            tables=[
                Table("metrics", {"tracking_rms_deg": 2.3456, "strides": 21, "fell": False, "note": None}),
                Table("per segment", {"HAT": {"rms": 1.0, "max": 3.0}, "thighR": {"rms": 2.0}}),
            ],
        ),
        {"heading": "Amputee", "tables": [{"title": "runs", "data": [{"k": 0.8, "rms": 4.1}, {"k": 1.2}]}]},
    ]
    prov = provenance({"fmus": {"body": {"sha256": "ab" * 32, "source": "fmus/Body.fmu"}}, "seed": 7})
    out = write_report(tmp_path / "out" / "report.html", "Study <1>", sections, prov)
    page = out.read_text(encoding="utf-8")
    _assert_self_contained(page)
    for f in figs:
        assert base64.b64encode(f.read_bytes()).decode() in page
    assert page.count("<img ") == 2
    assert "2.346" in page and ">21<" in page and "Study &lt;1&gt;" in page and "&lt;with&gt;" in page
    assert "ab" * 32 in page and "fmpy" in page and ">7<" in page  # provenance: hash, versions, seed
    assert "<th>max</th>" in page and "4.1" in page


def test_missing_figure_or_unknown_format_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="figure file not found"):
        write_report(tmp_path / "r.html", "t", [Section("s", figures=[tmp_path / "none.png"])])
    (tmp_path / "x.pdf").write_bytes(b"%PDF")
    with pytest.raises(UserError, match="cannot embed"):
        write_report(tmp_path / "r.html", "t", [Section("s", figures=[tmp_path / "x.pdf"])])


def test_run_report_holds_every_written_figure(tmp_path):
    d = synthetic_result(tmp_path / "run", duration=2.2, amputation="right", drop=("body.resApplied[1]",))
    out = run_report(d, gif=False)
    page = out.read_text(encoding="utf-8")
    _assert_self_contained(page)
    written = sorted((d / "figures").glob("*.png"))
    assert len(written) == 6  # all but the GIF (not asked for) and the residuals (column missing)
    for f in written:
        assert base64.b64encode(f.read_bytes()).decode() in page, f.name
    assert "result.csv lacks body.resApplied[1]" in page
    assert "lThigh[1]" in page  # the parameters table


def test_cli_report_command(tmp_path, capsys):
    d = synthetic_result(tmp_path / "run", duration=2.2)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["report", str(d), "--no-gif", "--out", str(tmp_path / "r")])
    assert args.func(args) == 0
    assert (tmp_path / "r" / "report.html").is_file()
    assert "joint_angles.png" in capsys.readouterr().out
    args = parser.parse_args(["sensitivity-figure", "--run", "bad", "--out", str(tmp_path / "s")])
    with pytest.raises(UserError, match="LABEL=RESULT_DIR"):
        args.func(args)


def test_tables_show_registry_labels_units_and_percent_body_weight(tmp_path):
    data = {
        "residual_peak_bw": 0.1608,
        "fell": True,
        "end_time": 2.0,
        "residual": {"fx": {"unit": "N", "peak": 50.0, "peak_bw": 0.07}},
        "torque_peak_Nm_per_kg": {"hip": 2.1},
        "some_new_key_s": 1.5,
    }
    page = write_report(tmp_path / "r.html", "t", [Section("s", tables=[Table("", data)])]).read_text()
    assert 'residual force peak (whole run) [% BW]</th><td class="num">16.08<' in page  # as the CLI: 16 % BW
    assert '>forward residual peak [N]</th><td class="num">50<' in page
    assert ">joint torque peak, hip [N.m/kg]<" in page and ">end time [s]<" in page and ">yes<" in page
    assert ">some new key [s]<" in page
    assert not re.search(r">[^<]*\w_\w[^<]*<", page.split("</style>")[1])  # no key with "_" shown


def test_every_known_key_has_a_label_without_underscores():
    from pyorchestrate.report.labels import LABELS, label
    from pyorchestrate.running.schema import STUDY, SUMMARY

    bad = {k: label(k) for k in [*SUMMARY, *STUDY, *LABELS] if "_" in label(k)}
    assert bad == {}


def test_a_run_whose_gait_failed_or_that_fell_is_failed_not_completed():
    from pyorchestrate.report.labels import run_status

    ok = run_status({"status": "completed", "gait_verdict": "passed"})
    assert (ok.text, ok.failed) == ("completed", False)
    s = run_status({"status": "completed", "gait_verdict": "failed", "gait_failures": ["double contacts: 2"]})
    assert (s.text, s.failed) == ("FAILED: double contacts: 2", True)
    fell = {"status": "fell", "fell": True, "fall_time": 3.25, "fall_reason": "trunk angle", "gait_verdict": "failed",
            "gait_failures": ["no fall: 3.25 (limit none)"]}  # fmt: skip
    assert run_status(fell).text == "FAILED: fell at 3.25 s (trunk angle)"


def test_figures_are_numbered_in_page_order_and_a_banner_is_shown(tmp_path):
    from pyorchestrate.report.html import QUICK_BANNER, Figure

    a, b = _png(tmp_path / "a.png", (200, 0, 0)), _png(tmp_path / "b.png", (0, 0, 200))
    sections = [Section("one", figures=[Figure(b, "Second file first.", "b")]), Section("two", figures=[a])]
    page = write_report(tmp_path / "r.html", "t", sections, banner=QUICK_BANNER).read_text()
    caps = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    assert caps == ["<b>Figure 1.</b> Second file first.", "<b>Figure 2.</b> a"]
    assert page.index(base64.b64encode(b.read_bytes()).decode()) < page.index(
        base64.b64encode(a.read_bytes()).decode()
    )
    assert f'<p class="banner">{QUICK_BANNER.replace(chr(39), "&#x27;")}</p>' in page


def test_parameter_rows_carry_the_fmus_units_and_descriptions():
    from pyorchestrate.report.parameters import parameter_rows

    root = Path(__file__).resolve().parents[1]
    rows = parameter_rows(
        root / "systems" / "normal.ssd", {"body.mHAT": 42.2, "controller.K[1]": 750.0, "x.y": 1}
    )
    assert rows[0] == {
        "parameter": "body.mHAT",
        "value": 42.2,
        "unit": "kg",
        "description": "HAT (head, arms, trunk) mass",
    }
    assert rows[1]["unit"] == "N.m/rad" and "gains" in rows[1]["description"]
    assert rows[2] == {
        "parameter": "x.y",
        "value": 1,
        "unit": "",
        "description": "",
    }  # unknown unit: no crash


def test_run_figures_come_in_the_papers_order_with_captions(tmp_path):
    from pyorchestrate.report.figures import captioned_figures

    d = synthetic_result(tmp_path / "amp", duration=2.2, amputation="right")
    figs = captioned_figures(d, "Amputee")  # draws them: the run has none yet
    keys = [f.key for f in figs]
    assert keys == ["stick_figure", "segment_angles", "prosthetic_ankle", "grf", "residuals", "joint_torques",
                    "joint_angles"]  # fmt: skip
    assert all(f.caption.startswith("Amputee: ") and Path(f.path).is_file() for f in figs)


def test_convergence_figure_from_an_optimisation_folder(tmp_path):
    from pyorchestrate.report.opt_plots import convergence_figure
    from tests.report_page import fake_optimisation

    fig = convergence_figure(fake_optimisation(tmp_path / "opt"), tmp_path / "conv.png")
    assert Image.open(fig.path).size[0] > 400
    assert "3 GA generations, 3 pattern-search evaluations" in fig.caption
    with pytest.raises(UserError, match=r"log.csv: not found"):
        convergence_figure(tmp_path / "nothing", tmp_path / "c.png")
    assert not (tmp_path / "c.png").exists()


def test_cli_report_of_an_optimisation_folder_shows_its_convergence_and_units(tmp_path, capsys):
    from tests.report_page import fake_optimisation_result

    d = fake_optimisation_result(tmp_path / "opt")
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["report", str(d)])
    assert args.func(args) == 0
    page = (d / "report.html").read_text(encoding="utf-8")
    assert "<b>Figure 1.</b> Optimiser convergence (3 GA generations, 3 pattern-search evaluations)" in page
    assert '<td>controller.K[1]</td><td class="num">2105</td><td>N.m/rad</td>' in page
    assert (d / "figures" / "convergence.png").is_file() and "normal_gains" not in page.split("</style>")[1]
    (d / "result.json").write_text("{")
    with pytest.raises(UserError, match=r"result.json: not an optimiser's result"):
        args.func(args)


def test_figures_section_of_a_run_that_fell_says_failed(tmp_path):
    import json

    from pyorchestrate.report.html import figures_section

    d = synthetic_result(tmp_path / "amp", duration=2.2, amputation="right")
    s = json.loads((d / "summary.json").read_text())
    s.update(status="fell", fell=True, fall_time=2.05, fall_reason="trunk angle", gait_verdict="failed")
    (d / "summary.json").write_text(json.dumps(s))
    sec = figures_section(d, "Amputee running", "Amputee")
    assert sec.alerts == ["Amputee: run FAILED: fell at 2.05 s (trunk angle)"]
    assert [f.key for f in sec.figures][:3] == ["stick_figure", "segment_angles", "prosthetic_ankle"]
    page = write_report(tmp_path / "r.html", "t", [sec]).read_text()
    assert '<p class="failed">Amputee: run FAILED: fell at 2.05 s (trunk angle)</p>' in page
