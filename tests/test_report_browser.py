"""A report as a browser shows it (headless Chromium's DOM): no internal key in the visible text, every
image a numbered, captioned figure, a failed run marked FAILED and a quick run labelled as such."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pyorchestrate.report.figures import FIGURES
from pyorchestrate.report.html import QUICK_BANNER, run_report
from pyorchestrate.report.optreport import optimisation_report
from tests.report_page import (
    ROOT,
    caption_problems,
    fake_optimisation_result,
    parse,
    raw_keys_in,
    study_like_report,
)

CHROMIUM = next(
    (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (apt-get install chromium; .ci/run installs it)"
)


def dump_dom(page: Path) -> str:
    """The page's DOM after Chromium has loaded and rendered it."""
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", page.resolve().as_uri()]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)
    assert "<figure" in out.stdout or "<table" in out.stdout, out.stderr[-2000:]
    return out.stdout


def _run_report(tmp: Path) -> Path:
    """`pyorchestrate run systems/normal.ssd --stop 1` and that run's report (its gait fails: too short)."""
    out = tmp / "short"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pyorchestrate", "run", str(ROOT / "systems" / "normal.ssd"), "--stop", "1",
           "--out", str(out), "--no-figures"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, env=env, timeout=300)
    return run_report(out, gif=False)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["run", "study", "optimisation"])
def test_report_in_a_browser_shows_no_internal_key_and_numbered_figures(kind, tmp_path):
    if kind == "optimisation":
        html = optimisation_report(fake_optimisation_result(tmp_path / "opt"))
    else:
        html = _run_report(tmp_path) if kind == "run" else study_like_report(tmp_path)
    page = parse(dump_dom(html))
    text = page.visible
    assert raw_keys_in(text) == []
    assert page.images and caption_problems(page) == []
    red = [" ".join(r.split()) for r in page.red]
    if kind == "run":  # the run's figures in the paper's order
        order = [f.removesuffix(".png") for f, *_ in FIGURES if f.endswith(".png")]
        shown = [o for o in order if f'id="fig-{o}"' in html.read_text(encoding="utf-8")]
        assert shown == [o for o in order if (html.parent / "figures" / f"{o}.png").is_file()]
        assert len(shown) == 6  # all but the prosthetic ankle (no amputation) and the animation
        # a 1 s run has no whole stride: the first gate it fails is named in red
        assert "Run FAILED: contacts per stride, left: n/a (limit 1 ± 0.1)" in red
        assert "completed" not in text  # the run ended, but its gait failed
    elif kind == "study":
        assert QUICK_BANNER in text
        assert red.count("FAILED: fell at 2.10 s (hip below 0.6 m)") == 2  # the amputee and the open-loop run
        assert "optimiser convergence" in text.lower()
        assert "residual force peak (whole run) [% BW]" in text and "16.08" in text  # 0.1608 BW shown as % BW
