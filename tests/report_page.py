"""What a reader sees on a report page: its visible text and its figures with their captions; and a
study-like report built from the report's building blocks with made-up study numbers."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

from pyorchestrate.report.figures import captioned_figures
from pyorchestrate.report.html import QUICK_BANNER, Figure, Section, Table, figures_section, write_report
from pyorchestrate.report.labels import LABELS
from pyorchestrate.report.opt_plots import SENSITIVITY_CAPTION, convergence_figure, sensitivity_figure
from pyorchestrate.report.parameters import parameter_rows
from pyorchestrate.report.synthetic import synthetic_result
from pyorchestrate.running.schema import STUDY, SUMMARY

ROOT = Path(__file__).resolve().parents[1]


class Page(HTMLParser):
    """Visible text (no script, style or head) and, per <img>, whether it sits in a <figure> and that
    figure's caption."""

    HIDDEN = {"script", "style", "head", "title", "noscript", "template"}
    VOID = {"img", "br", "meta", "link", "hr", "input", "source", "wbr", "col", "area", "base", "embed"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.text: list[str] = []
        self.images: list[dict] = []  # {"in_figure": bool, "figure": index or None}
        self.captions: dict[int, str] = {}
        self.figures = 0
        self._fig = -1
        self.red: list[str] = []  # text of elements of class "failed" (drawn red)
        self._red_depth: int | None = None

    def handle_starttag(self, tag: str, attrs) -> None:
        if tag == "figure":
            self.figures += 1
            self._fig = self.figures - 1
        if tag == "img":
            inside = "figure" in self.stack
            self.images.append({"in_figure": inside, "figure": self._fig if inside else None})
        if tag not in self.VOID:
            self.stack.append(tag)
            if self._red_depth is None and "failed" in (dict(attrs).get("class") or "").split():
                self._red_depth = len(self.stack)
                self.red.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag in self.stack:
            while self.stack and self.stack.pop() != tag:
                pass
            if self._red_depth is not None and len(self.stack) < self._red_depth:
                self._red_depth = None

    def handle_data(self, data: str) -> None:
        if any(t in self.HIDDEN for t in self.stack):
            return
        self.text.append(data)
        if self._red_depth is not None:
            self.red[-1] += data
        if "figcaption" in self.stack and "figure" in self.stack:
            self.captions[self._fig] = self.captions.get(self._fig, "") + data

    @property
    def visible(self) -> str:
        return " ".join(" ".join(self.text).split())


def parse(dom: str) -> Page:
    page = Page()
    page.feed(dom)
    page.close()
    return page


def internal_keys() -> list[str]:
    """Every registry and label-table key (and dotted part) that holds an underscore or a dot."""
    keys: set[str] = set()
    for k in [*SUMMARY, *STUDY, *LABELS]:
        keys.add(k)
        keys.update(p for p in k.split("."))
    return sorted(k for k in keys if "_" in k or "." in k)


def raw_keys_in(text: str) -> list[str]:
    """The internal keys that appear in text as whole words."""
    return [k for k in internal_keys() if re.search(rf"(?<![\w.]){re.escape(k)}(?![\w])", text)]


def caption_problems(page: Page) -> list[str]:
    """Every <img> in a <figure> whose caption starts "Figure N." with N = 1, 2, ... in page order."""
    problems = [
        f"image {i + 1} is not inside a <figure>" for i, im in enumerate(page.images) if not im["in_figure"]
    ]
    numbers = []
    for i in range(page.figures):
        cap = " ".join(page.captions.get(i, "").split())
        m = re.match(r"Figure (\d+)\. \S", cap)
        if not m:
            problems.append(f"figure {i + 1}: caption {cap!r} does not start 'Figure N.' and a text")
        else:
            numbers.append(int(m.group(1)))
    if numbers != list(range(1, len(numbers) + 1)):
        problems.append(f"figure numbers {numbers} are not 1, 2, 3, ...")
    return problems


def fake_optimisation(d: Path) -> Path:
    """log.csv and evaluations.jsonl as the optimiser writes them: 3 GA generations of 4, 3 pattern steps."""
    d.mkdir(parents=True)
    rows, evals, best, n = [], [], float("inf"), 0
    for stage, it, fs in [
        ("ga", 1, [3.9, 0.05, 0.8, 0.02]),
        ("ga", 2, [0.04, 0.015, 0.3, 0.02]),
        ("ga", 3, [0.012, 0.014, 0.02, 0.013]),
        ("pattern", 1, [0.011]),
        ("pattern", 2, [0.013]),
        ("pattern", 3, [0.0095]),
    ]:
        n += len(fs)
        best = min(best, *fs)
        rows.append(f"{stage},{it},{n},{len(fs)},0,0,{len(fs)},{best},{best},{sum(fs) / len(fs)},2.0,1.0,{n}")
        evals += [json.dumps({"stage": stage, "iteration": it, "f": f}) for f in fs]
    head = "stage,iteration,n_eval,n_fresh,n_cached,n_failed,batch,best,stage_best,mean,evals_per_s,wall_s,elapsed_s"
    (d / "log.csv").write_text("\n".join([head, *rows]) + "\n")
    (d / "evaluations.jsonl").write_text("\n".join(evals) + "\n")
    return d


def fake_optimisation_result(d: Path) -> Path:
    """fake_optimisation plus the result.json the optimiser writes last (best values, system)."""
    fake_optimisation(d)
    system = str(ROOT / "systems" / "normal.ssd")
    best = {"f": 0.0095, "status": "ok", "variables": {"controller.K[1]": 2105.0}, "info": {"system": system}}
    (d / "result.json").write_text(
        json.dumps({"scenario": "normal_gains", "method": "ga+pattern", "best": best})
    )
    return d


def _run_row(fell: bool) -> dict:
    """A final run's numbers as the study's tables hold them, upcoming keys included."""
    return {
        "status": "fell" if fell else "completed",
        "gait_verdict": "failed" if fell else "passed",
        "gait_failures": ["no fall: 2.1 (limit none)"] if fell else [],
        "end_time": 2.1 if fell else 3.0,
        "strides": 2 if fell else 4,
        "fell": fell,
        "fall_time": 2.1 if fell else None,
        "fall_reason": "hip below 0.6 m" if fell else None,
        "tracking_rms_deg": {"overall": 2.4, "tracked": 2.4},
        "tracking_rms_strike_deg": {"overall": 2.9, "tracked": 2.9},
        "ankle_rms_deg": 4.2 if fell else None,
        "residual_peak_N": 110.0,
        "residual_peak_bw": 0.1608,
        "residual_peak_steady_bw": 0.09,
        "residual_rms_N": 20.0,
        "grf_peak_bw": 2.94,
        "intact_grf_peak_bw": 2.9 if fell else None,
        "prosthetic_grf_peak_bw": 2.5 if fell else None,
        "foot_strike_phase_pct": 1.2,
        "foot_strike_phase_pct_left": -0.8,
        "double_contacts": 0,
        "residual": {
            ch: {
                "unit": "N",
                "peak": 50.0,
                "mean": 3.0,
                "rms": 9.0,
                "peak_bw": 0.07,
                "mean_bw": 0.004,
                "work_J_per_stride": -1.5,
            }
            for ch in ("fx", "fy")
        }
        | {
            "mz": {"unit": "N.m", "peak": 4.0, "mean": 0.1, "rms": 1.0, "work_J_per_stride": 0.2},
            "net_work_J_per_stride": -2.8,
        },  # fmt: skip
        "torque_peak_Nm_per_kg": {"hip": 2.1, "knee": 2.8, "ankle": 3.0},
        "extra_torque_rms_Nm": {"hipR": 4.0, "kneeR": 5.5, "hipL": 3.1},
        "ankle_work": {"stored_J_per_stride": 30.0, "returned_J_per_stride": 24.0, "net_J_per_stride": -6.0},
        "at_bound": [{"name": "controller.K[1]", "value": 1500.0, "bound": 1500.0, "side": "upper"}],
        "mode": "paper",
        "foot": "SACH",
        "wall_time_s": 1.2,
    }


def study_like_report(tmp: Path) -> Path:
    """A study report as write_study_report builds one from the building blocks, with made-up numbers."""
    normal = synthetic_result(tmp / "runs" / "normal", duration=2.2)
    amputee = synthetic_result(tmp / "runs" / "amputee", duration=2.2, amputation="right")
    conv = convergence_figure(
        fake_optimisation(tmp / "normal_gains"), tmp / "normal_gains" / "convergence.png"
    )
    fig9 = sensitivity_figure({"stiffness x0.8": amputee, "stiffness x1": amputee}, tmp / "fig9.png")
    gate = {
        "passed": False,
        "worst_difference_deg": 1.4,
        "horizon_s": 3.0,
        "internal_steps_s": [1e-4, 5e-5],
        "flags": ["gait changes at half the internal step: 1.40 deg RMS > 1.0 deg"],
        "segment_rms_difference_deg": {"HAT": 0.2, "thighR": 1.4},
        "impulse_balance": {"default_step": {"impulse_error_bw": 0.001, "mean_vertical_force_bw": 1.0}},
        "default_step strides": 3,
        "half_step impulse error (% BW x T)": 0.1,
    }
    targets = {
        "normal_strides_ge_20": {"value": 4, "met": False},
        "normal_residual_peak_le_10pct_bw": {"value": 0.1608, "met": False},
        "amputee_ankle_rms_le_5deg": {"value": 4.2, "met": True},
    }
    sens_rows = [{"factor": f, **_run_row(False)} for f in (0.8, 1.0, 1.2)]
    open_loop = {**_run_row(True), "joints_open_loop": [1, 2, 4, 5, 6], "verdict": "fell at t=2.10 s",
                 "note": "healthy joints replay the normal run's recorded torques"}  # fmt: skip
    params = parameter_rows(ROOT / "systems" / "normal.ssd", {"controller.K[1]": 750.0, "body.mHAT": 42.2})
    sections = [
        Section("Goals", "The study's goals against its final runs.", tables=[Table("", targets)]),
        Section(
            "Optimised parameters and metrics",
            tables=[
                Table("Optimised parameters", params),
                Table("Final runs", {"normal": _run_row(False), "amputee": _run_row(True)}),
                Table(
                    "Settings", {"quick": True, "seed": 1, "settings": {"pop": 6, "gens": 2, "opt_stop": 2.0}}
                ),
            ],
            figures=[conv],
        ),
        Section("Normal running", figures=captioned_figures(normal, "Normal runner")),
        figures_section(amputee, "Amputee running", "Amputee"),
        Section("Step-size checks", tables=[Table("Normal running", gate)]),
        Section(
            "SACH stiffness sensitivity",
            figures=[Figure(fig9, SENSITIVITY_CAPTION, "sensitivity")],
            tables=[Table("Runs", sens_rows)],
        ),
        Section("Open loop", tables=[Table("", open_loop)]),
    ]
    return write_report(tmp / "report.html", "Study", sections, banner=QUICK_BANNER)
