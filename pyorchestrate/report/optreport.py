"""The HTML page of an optimisation folder (`pyorchestrate report OPT_DIR`): the convergence figure, the
best values with their units and meanings from the FMUs, and the evaluation counts; for more than one
objective the Pareto front (figure and table)."""

from __future__ import annotations

import json
from pathlib import Path

from pyorchestrate.errors import UserError
from pyorchestrate.report.elements import Section, Table
from pyorchestrate.report.html import write_report
from pyorchestrate.report.labels import label
from pyorchestrate.report.opt_plots import convergence_figure, pareto_figure
from pyorchestrate.report.parameters import parameter_rows


def is_optimisation_dir(path: str | Path) -> bool:
    """True for a folder `pyorchestrate optimize` wrote (log.csv and result.json, no run summary)."""
    d = Path(path)
    return (d / "log.csv").is_file() and (d / "result.json").is_file() and not (d / "summary.json").exists()


def optimisation_report(opt_dir: str | Path, out_html: str | Path | None = None) -> Path:
    """Write opt_dir/report.html (or out_html) and opt_dir/figures/convergence.png; returns the page."""
    d = Path(opt_dir)
    try:
        doc = json.loads((d / "result.json").read_text(encoding="utf-8"))
        best = doc["best"]
        variables = dict(best["variables"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UserError(
            f"{d / 'result.json'}: not an optimiser's result ({type(exc).__name__}: {exc})"
        ) from None
    name = label(str(doc.get("scenario") or d.name), with_unit=False)
    fig = convergence_figure(d, d / "figures" / "convergence.png")
    system = (best.get("info") or {}).get("system")
    rows = None
    if system and Path(str(system)).is_file():
        try:
            rows = parameter_rows(str(system), variables)
        except UserError:
            rows = None
    run = {
        "objective": best.get("f"),
        "best evaluation": best.get("status"),
        "method": doc.get("method"),
        "seed": doc.get("seed"),
        "evaluations": (doc.get("counts") or {}).get("evaluations"),
        "cached evaluations": (doc.get("counts") or {}).get("cached"),
        "failed evaluations": (doc.get("counts") or {}).get("failed"),
    }
    text = f"Scenario {name}" + (f": {doc['description']}" if doc.get("description") else "") + "."
    sections = [
        Section(
            "Convergence",
            text,
            figures=[fig],
            tables=[Table("", {k: v for k, v in run.items() if v is not None})],
        ),
        Section(
            "Best values",
            "The optimised variables of the best evaluation, with their units and meanings from the FMUs.",
            tables=[Table("", rows or [{"parameter": k, "value": v} for k, v in variables.items()])],
        ),
    ]
    if doc.get("pareto_front") is not None:
        sections.insert(1, _pareto_section(d, doc))
    prov = {"versions": doc["versions"]} if isinstance(doc.get("versions"), dict) else None
    out = Path(out_html) if out_html is not None else d / "report.html"
    return write_report(out, f"Optimisation: {name}", sections, prov)


def _pareto_section(d: Path, doc: dict) -> Section:
    """The Pareto front of a multi-objective run: its figure and one table row per point."""
    points = doc["pareto_front"]
    rows = [{**p["objectives"], **p["variables"], "run": p.get("verdict", "ok")} for p in points]
    text = (
        f"{len(points)} non-dominated points of the final NSGA-II population (failed evaluations left out), "
        "ordered by the first objective; every point is also in pareto.csv. The 'best values' below are the "
        "front's point with the lowest first objective."
    )
    if not points:
        return Section("Pareto front", text, alerts=["no evaluation of the final population succeeded"])
    return Section(
        "Pareto front",
        text,
        figures=[pareto_figure(d, d / "figures" / "pareto.png")],
        tables=[Table("", rows)],
    )
