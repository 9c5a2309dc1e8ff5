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
