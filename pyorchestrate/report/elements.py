"""The parts of a report page: a section with its text, tables and figures, a table, a captioned figure.
pyorchestrate.report.html draws them; the figure makers return Figure."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Figure:
    """A figure of the report: the image file, its caption (without the number) and a short key used as
    its anchor (``#fig-KEY``). write_report numbers the figures "Figure 1.", "Figure 2." in page order."""

    path: Path | str
    caption: str
    key: str = ""


@dataclass
class Table:
    """A table: `data` is {key: value} (two columns), {row: {column: value}} or [{column: value}, ...].

    Keys are shown through the metric registry (label and unit), values in the key's display unit; nested
    dicts become rows "parent, child"; a wide {row: {column: value}} table is turned so quantities are rows.
    """

    title: str
    data: Mapping | Sequence[Mapping]


@dataclass
class Section:
    """A heading, a short text (plain; blank lines separate paragraphs), figures and tables."""

    heading: str
    text: str = ""
    figures: Sequence[Figure | Path | str | tuple[Path | str, str]] = ()  # Figure, path, or (path, caption)
    tables: Sequence[Table | Mapping] = ()  # Table, or {"title": ..., "data": ...}
    notes: Sequence[str] = field(default_factory=list)
    alerts: Sequence[str] = ()  # shown in red above the text, e.g. "FAILED: fell at 3.2 s"
