"""One self-contained HTML page: figures embedded as base64, tables of numbers from dicts, provenance.

No external asset of any kind (no CDN, no linked image, no script): the file can be mailed or archived
and still shows everything. `run_report` builds the page of one result directory; the study report
(`pyorchestrate reproduce`) calls `write_report` with its own sections.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from pyorchestrate import outdir
from pyorchestrate.errors import UserError
from pyorchestrate.provenance import versions
from pyorchestrate.report.elements import Figure, Section, Table
from pyorchestrate.report.labels import Status, describe, flatten, label, records, scaled

MIME = {
    ".png": "image/png",
    ".gif": "image/gif",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".svg": "image/svg+xml",
}

_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #ccc;padding-bottom:.3em}h2{font-size:1.25em;margin-top:2em}
h3{font-size:1.05em}figure{margin:1.2em 0;break-inside:avoid}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#333;margin-top:.3em}figcaption b{color:#000}
.table-wrap{overflow-x:auto;max-width:100%;margin:.6em 0}
table{border-collapse:collapse;font-size:.85em}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top;overflow-wrap:anywhere}
td{max-width:36em}th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.failed{color:#b00000;font-weight:600}.banner{background:#fff3cd;border:1px solid #d9b44a;padding:.6em 1em;
font-weight:600}.note{color:#8a4b00;font-size:.9em}nav a{margin-right:1em}code{font-size:.9em}
@media print{body{max-width:none;margin:0;font-size:10pt}nav{display:none}.table-wrap{overflow:visible}
table{font-size:7.5pt}th,td{padding:.1em .3em}h2{break-after:avoid}tr{break-inside:avoid}}
"""

#: the banner of a `--quick` study (write_report's `banner`)
QUICK_BANNER = "Quick run: small population and short horizons; numbers are not the study's."


def _num(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def _plain(v: object) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return _num(v)
    if isinstance(v, Mapping) and {"name", "value", "side"} <= set(v):  # a parameter at its bound
        return f"{v['name']} = {_plain(v['value'])} ({v['side']} bound {_plain(v.get('bound'))})"
    if isinstance(v, Mapping):
        return ", ".join(f"{label(k, with_unit=False)} {_plain(x)}" for k, x in v.items())
    return str(v)


def _fmt(v: object) -> str:
    """A cell's text: floats to 4 significant digits, None as a dash, booleans yes/no, lists joined; escaped."""
    if v is None:
        return "—"
    if isinstance(v, list | tuple):
        if records(v):
            return "; ".join(html.escape(_plain(x)) for x in v)
        if len(v) > 12:
            return html.escape(", ".join(_plain(x) for x in v[:12])) + f", … ({len(v)} values)"
        return html.escape(", ".join(_plain(x) for x in v)) if v else "none"
    return html.escape(_plain(v))


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _cell(key: str, v: object) -> str:
    v = scaled(key, v)
    if isinstance(v, Status):
        return f'<td class="failed">{_fmt(v.text)}</td>' if v.failed else f"<td>{_fmt(v.text)}</td>"
    return f'<td class="num">{_fmt(v)}</td>' if _is_num(v) else f"<td>{_fmt(v)}</td>"


def _th(key: str, *, with_unit: bool = True) -> str:
    """A heading cell: the key's readable label (the registry's description as its tooltip)."""
    info = describe(key)
    tip = f' title="{html.escape(info.description)}"' if info.description else ""
    return f"<th{tip}>{html.escape(label(key, with_unit=with_unit))}</th>"


def _union(rows: Sequence[list[tuple[str, object]]]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        cols += [k for k, _ in row if k not in cols]
    return cols


def _grid(heads: list[str], names: list[str], rows: list[dict[str, object]]) -> list[str]:
    """Rows = quantities (names), columns = entities (heads), values rows[entity][quantity]."""
    out = ["<tr><th></th>" + "".join(heads) + "</tr>"]
    for n in names:
        out.append("<tr>" + _th(n) + "".join(_cell(n, r.get(n)) for r in rows) + "</tr>")
    return out


def table_html(title: str, data: Mapping | Sequence[Mapping]) -> str:
    """HTML of one table (see Table for the accepted shapes), in a wrapper that scrolls when too wide."""
    out = [f"<h3>{html.escape(title)}</h3>" if title else "", '<div class="table-wrap"><table>']
    if isinstance(data, Mapping) and data and all(isinstance(v, Mapping) for v in data.values()):
        flat = [flatten(v) for v in data.values()]
        cols = _union(flat)
        rows = [dict(f) for f in flat]
        if len(cols) > len(rows):  # wide: one column per entity, one row per quantity
            out += _grid([_th(str(k), with_unit=False) for k in data], cols, rows)
        else:
            out.append("<tr><th></th>" + "".join(_th(c) for c in cols) + "</tr>")
            for key, row in zip(data, rows, strict=True):
                cells = "".join(_cell(f"{key}.{c}", row.get(c)) for c in cols)
                out.append(f"<tr>{_th(str(key), with_unit=False)}{cells}</tr>")
    elif isinstance(data, Mapping):
        out.append("<tr><th>quantity</th><th>value</th></tr>")
        for key, v in flatten(data):
            out.append(f"<tr>{_th(key)}{_cell(key, v)}</tr>")
    else:
        flat = [flatten(r) for r in data]
        cols = _union(flat)
        rows = [dict(f) for f in flat]
        if len(cols) > 8 and len(rows) <= 6:  # wide and short: quantities as rows
            first = cols[0]
            heads = [
                f"<th>{html.escape(label(first, with_unit=False) + ' ' + _plain(r.get(first)))}</th>"
                for r in rows
            ]
            out += _grid(heads, cols[1:], rows)
        else:
            out.append("<tr>" + "".join(_th(c) for c in cols) + "</tr>")
            for row in rows:
                out.append("<tr>" + "".join(_cell(c, row.get(c)) for c in cols) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def as_figure(f: Figure | Path | str | tuple[Path | str, str]) -> Figure:
    """A Figure from what a Section accepts; a bare path gets its file name in words as the caption."""
    if isinstance(f, Figure):
        return f
    path, cap = f if isinstance(f, tuple) else (f, "")
    p = Path(path)
    return Figure(p, cap or p.stem.replace("_", " "), p.stem)


def figure_html(fig: Figure | str | Path, number: int | None = None) -> str:
    """A <figure>: the image inlined as a data: URI (PNG, GIF, JPEG, SVG) and "Figure N. caption"."""
    fig = as_figure(fig)
    p = Path(fig.path)
    mime = MIME.get(p.suffix.lower())
    if mime is None:
        raise UserError(
            f"{p}: cannot embed a '{p.suffix}' file in the report (PNG, GIF, JPEG or SVG expected)"
        )
    try:
        data = base64.b64encode(p.read_bytes()).decode("ascii")
    except FileNotFoundError:
        raise UserError(f"{p}: figure file not found") from None
    caption = fig.caption.strip()
    num = f"<b>Figure {number}.</b> " if number is not None else ""
    anchor = f' id="fig-{html.escape(fig.key)}"' if fig.key else ""
    return (
        f'<figure{anchor}><img alt="{html.escape(caption)}" src="data:{mime};base64,{data}">'
        f"<figcaption>{num}{html.escape(caption)}</figcaption></figure>"
    )


def _text_html(text: str) -> str:
    paras = [p.strip() for p in text.split("\n\n") if p.strip()]
    return "\n".join(f"<p>{html.escape(p)}</p>" for p in paras)


def _as_section(s: Section | Mapping) -> Section:
    if isinstance(s, Section):
        return s
    try:
        return Section(**s)
    except TypeError as exc:
        raise UserError(f"report section {s.get('heading', '?')!r}: {exc}") from None


def provenance(summary: Mapping | None = None, seed: int | None = None) -> dict[str, dict]:
    """Provenance tables for a run summary: FMU SHA-256 hashes and sources, seed, versions, date."""
    summary = summary or {}
    fmus = summary.get("fmus") or {}
    hashes = {}
    for unit, info in fmus.items():
        if isinstance(info, Mapping):
            hashes[unit] = {"sha256": info.get("sha256"), "source": info.get("source")}
        else:
            hashes[unit] = {"sha256": info, "source": None}
    run = {
        "system": summary.get("system"),
        "seed": seed if seed is not None else summary.get("seed"),
        "generated": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
    }
    out: dict[str, dict] = {"run": run, "versions": versions()}
    if hashes:
        out["FMUs (SHA-256)"] = hashes
    return out


def write_report(
    out_html: str | Path,
    title: str,
    sections: Sequence[Section | Mapping],
    provenance: Mapping[str, Mapping] | None = None,
    *,
    banner: str | None = None,
) -> Path:
    """Write one self-contained HTML page; `provenance` is {table title: dict} shown last, `banner` a line
    shown above everything (e.g. QUICK_BANNER). Figures are numbered in page order. Returns the path."""
    out = Path(out_html)
    secs = [_as_section(s) for s in sections]
    body = [f"<h1>{html.escape(title)}</h1>"]
    if banner:
        body.append(f'<p class="banner">{html.escape(banner)}</p>')
    if len(secs) > 2:
        body.append(
            "<nav>" + "".join(f'<a href="#s{i}">{html.escape(s.heading)}</a>' for i, s in enumerate(secs))
        )
        body.append('<a href="#provenance">provenance</a></nav>' if provenance else "</nav>")
    number = 0
    for i, s in enumerate(secs):
        body.append(f'<section id="s{i}"><h2>{html.escape(s.heading)}</h2>')
        for a in s.alerts:
            body.append(f'<p class="failed">{html.escape(a)}</p>')
        body.append(_text_html(s.text))
        for n in s.notes:
            body.append(f'<p class="note">{html.escape(n)}</p>')
        for t in s.tables:
            t = t if isinstance(t, Table) else Table(str(t.get("title", "")), t["data"])
            body.append(table_html(t.title, t.data))
        for f in s.figures:
            number += 1
            body.append(figure_html(f, number))
        body.append("</section>")
    if provenance:
        body.append('<section id="provenance"><h2>Provenance</h2>')
        for name, data in provenance.items():
            body.append(table_html(name, data))
        body.append("</section>")
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    with outdir.replacing(out) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return out


def run_summary_table(summary: Mapping) -> dict[str, object]:
    """The registry's metrics a run summary holds, keyed as the registry has them (for a Table)."""
    from pyorchestrate.running.schema import SUMMARY, lookup

    keep = ("status", "gait_verdict", "fell", "fall_time", "fall_reason", "gait_failures", "error")
    out: dict[str, object] = {k: summary[k] for k in keep if summary.get(k) is not None}
    if "status" not in out:
        out["status"] = summary.get("status")
    for k, info in SUMMARY.items():
        v = lookup(summary, k)
        nested = isinstance(v, Mapping) or (isinstance(v, list) and any(isinstance(x, Mapping) for x in v))
        if info.table and v is not None and k not in out and not nested:
            out[k] = v  # the foot checks show as their "not met" lines
    return out


def figures_section(run_dir: str | Path, heading: str, label: str | None = None, text: str = "") -> Section:
    """A section of one run folder's figures in the paper's order with captions (`label` starts each), a
    line for each figure not drawn, and the run's FAILED status in red when its gait failed or it fell."""
    import json

    from pyorchestrate.report.figures import captioned_figures, skipped_figures
    from pyorchestrate.report.labels import run_status

    d = Path(run_dir)
    try:
        summary = json.loads((d / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        summary = {}
    status = run_status(summary) if isinstance(summary, Mapping) else None
    alerts = (
        [f"{label + ': ' if label else ''}run {status.text}"] if status is not None and status.failed else []
    )
    notes = [f"Not drawn: {line}" for line in skipped_figures(d)]
    return Section(heading, text, figures=captioned_figures(d, label), notes=notes, alerts=alerts)


def run_report(result_dir: str | Path, out_html: str | Path | None = None, *, gif: bool = True) -> Path:
    """Figures (run_figures) and a one-page report of a result directory (default result_dir/report.html)."""
    from pyorchestrate.report.figures import run_figures
    from pyorchestrate.report.labels import run_status
    from pyorchestrate.report.parameters import fmu_sources, parameter_rows
    from pyorchestrate.report.results import load_run

    run = load_run(result_dir)
    run_figures(run.path, gif=gif)
    summary = run.summary
    tables: list[Table] = [Table("Metrics", run_summary_table(summary))]
    for k in ("tracking_rms_deg", "tracking_rms_strike_deg"):
        if isinstance(summary.get(k), Mapping):
            tables.append(Table(f"{label(k, with_unit=False)} per segment [deg]", summary[k]))
    text = (
        f"System {Path(str(summary.get('system', '?'))).name}, speed {run.speed:g} m/s, "
        f"{'amputation: ' + run.amputation if run.amputation else 'no amputation'}, body mass {run.body_mass:.1f} kg. "
        "Model curves are folded on each foot's strikes and shown as mean ± 1 SD over the strides after the first; "
        "the reference is Hamner & Delp (2013), mean ± 1 SD between subjects."
    )
    status = run_status(summary)
    alerts = [f"Run {status.text}"] if status is not None and status.failed else []
    sections: list[Section] = [Section("Summary", text, tables=tables, notes=list(run.notes), alerts=alerts)]
    sections.append(figures_section(run.path, "Figures"))
    sections[-1].alerts = []  # the summary above says it
    params = summary.get("parameters") or {}
    if params:
        source = fmu_sources(summary) or summary.get("system")
        try:
            rows = parameter_rows(source, params) if source else None
        except UserError:
            rows = None
        data = rows or [{"parameter": k, "value": v} for k, v in params.items()]
        sections.append(
            Section(
                "Parameters",
                "Every parameter set for the run, with its unit and meaning from its FMU.",
                tables=[Table("", data)],
            )
        )
    out = Path(out_html) if out_html is not None else run.path / "report.html"
    return write_report(out, f"Run report: {run.label}", sections, provenance(summary))
