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
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pyorchestrate.errors import UserError
from pyorchestrate.provenance import versions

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
h3{font-size:1.05em}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#555}table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}
.note{color:#8a4b00;font-size:.9em}nav a{margin-right:1em}code{font-size:.9em}
"""


@dataclass
class Table:
    """A table: `data` is {key: value} (two columns), {row: {column: value}} or [{column: value}, ...]."""

    title: str
    data: Mapping | Sequence[Mapping]


@dataclass
class Section:
    """A heading, a short text (plain; blank lines separate paragraphs), figures and tables."""

    heading: str
    text: str = ""
    figures: Sequence[Path | str | tuple[Path | str, str]] = ()  # path, or (path, caption)
    tables: Sequence[Table | Mapping] = ()  # Table, or {"title": ..., "data": ...}
    notes: Sequence[str] = field(default_factory=list)


def _fmt(v: object) -> str:
    """A cell: floats to 4 significant digits, None as a dash, lists comma-joined; escaped."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return html.escape(str(v))
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        if len(v) > 12:
            return html.escape(", ".join(_plain(x) for x in v[:12])) + f", … ({len(v)} values)"
        return html.escape(", ".join(_plain(x) for x in v))
    if isinstance(v, Mapping):
        return html.escape("; ".join(f"{k}: {_plain(x)}" for k, x in v.items()))
    return html.escape(str(v))


def _plain(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _cell(v: object) -> str:
    return f'<td class="num">{_fmt(v)}</td>' if _is_num(v) else f"<td>{_fmt(v)}</td>"


def table_html(title: str, data: Mapping | Sequence[Mapping]) -> str:
    """HTML of one table (see Table for the accepted shapes)."""
    out = [f"<h3>{html.escape(title)}</h3>" if title else "", "<table>"]
    if isinstance(data, Mapping) and data and all(isinstance(v, Mapping) for v in data.values()):
        cols: list[str] = []
        for row in data.values():
            cols += [c for c in row if c not in cols]
        out.append("<tr><th></th>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in cols) + "</tr>")
        for key, row in data.items():
            out.append(
                f"<tr><th>{html.escape(str(key))}</th>" + "".join(_cell(row.get(c)) for c in cols) + "</tr>"
            )
    elif isinstance(data, Mapping):
        out.append("<tr><th>quantity</th><th>value</th></tr>")
        for key, v in data.items():
            out.append(f"<tr><th>{html.escape(str(key))}</th>{_cell(v)}</tr>")
    else:
        rows = list(data)
        cols = []
        for row in rows:
            cols += [c for c in row if c not in cols]
        out.append("<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in cols) + "</tr>")
        for row in rows:
            out.append("<tr>" + "".join(_cell(row.get(c)) for c in cols) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def figure_html(path: str | Path, caption: str = "") -> str:
    """An <img> with the file's bytes inlined as a data: URI (PNG, GIF, JPEG, SVG)."""
    p = Path(path)
    mime = MIME.get(p.suffix.lower())
    if mime is None:
        raise UserError(
            f"{p}: cannot embed a '{p.suffix}' file in the report (PNG, GIF, JPEG or SVG expected)"
        )
    try:
        data = base64.b64encode(p.read_bytes()).decode("ascii")
    except FileNotFoundError:
        raise UserError(f"{p}: figure file not found") from None
    alt = html.escape(caption or p.stem)
    cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
    return f'<figure><img alt="{alt}" src="data:{mime};base64,{data}">{cap}</figure>'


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
) -> Path:
    """Write one self-contained HTML page; `provenance` is {table title: dict} shown last. Returns the path."""
    out = Path(out_html)
    secs = [_as_section(s) for s in sections]
    body = [f"<h1>{html.escape(title)}</h1>"]
    if len(secs) > 2:
        body.append(
            "<nav>" + "".join(f'<a href="#s{i}">{html.escape(s.heading)}</a>' for i, s in enumerate(secs))
        )
        body.append('<a href="#provenance">provenance</a></nav>' if provenance else "</nav>")
    for i, s in enumerate(secs):
        body.append(f'<section id="s{i}"><h2>{html.escape(s.heading)}</h2>')
        body.append(_text_html(s.text))
        for n in s.notes:
            body.append(f'<p class="note">{html.escape(n)}</p>')
        for t in s.tables:
            t = t if isinstance(t, Table) else Table(str(t.get("title", "")), t["data"])
            body.append(table_html(t.title, t.data))
        for f in s.figures:
            path, cap = f if isinstance(f, tuple) else (f, "")
            body.append(figure_html(path, cap))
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
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, out)
    return out


def run_report(result_dir: str | Path, out_html: str | Path | None = None, *, gif: bool = True) -> Path:
    """Figures (run_figures) and a one-page report of a result directory (default result_dir/report.html)."""
    from pyorchestrate.report.figures import FIGURES, read_index, run_figures
    from pyorchestrate.report.results import load_run

    run = load_run(result_dir)
    run_figures(run.path, gif=gif)
    index = {e["file"]: e for e in read_index(run.path)}
    summary = run.summary
    from pyorchestrate.running.schema import rows

    flat = dict(rows(summary))
    if summary.get("gait_failures"):
        flat["gait failures"] = "; ".join(summary["gait_failures"])
    tables: list[Table] = [Table("", flat)] if flat else []
    for k in ("tracking_rms_deg", "tracking_rms_strike_deg"):
        if isinstance(summary.get(k), Mapping):
            tables.append(Table(k.replace("_", " ").replace(" deg", " [deg]"), summary[k]))
    text = (
        f"System {summary.get('system', '?')}, speed {run.speed:g} m/s, "
        f"{'amputation: ' + run.amputation if run.amputation else 'no amputation'}, body mass {run.body_mass:.1f} kg. "
        "Model curves are folded on each foot's strikes and shown as mean ± 1 SD over the strides after the first; "
        "the reference is Hamner & Delp (2013), mean ± 1 SD between subjects."
    )
    sections: list[Section] = [Section("Summary", text, tables=tables, notes=list(run.notes))]
    for file, title, desc, _cols, _fn in FIGURES:
        entry = index.get(file, {})
        path = run.path / "figures" / file
        notes = list(entry.get("notes", []))
        if entry.get("written") and path.is_file():
            sections.append(Section(title, desc, figures=[(path, file)], notes=notes))
        else:
            sections.append(Section(title, desc, notes=[entry.get("note") or "not written", *notes]))
    params = summary.get("parameters") or {}
    if params:
        by_unit: dict[str, dict] = {}
        for k, v in params.items():
            unit, _, name = str(k).partition(".")
            by_unit.setdefault(unit, {})[name] = v
        sections.append(
            Section(
                "Parameters",
                "Every parameter set for the run.",
                tables=[Table(u, p) for u, p in by_unit.items()],
            )
        )
    out = Path(out_html) if out_html is not None else run.path / "report.html"
    return write_report(out, f"Run report: {run.label}", sections, provenance(summary))
