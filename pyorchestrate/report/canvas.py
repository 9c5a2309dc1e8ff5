"""Figures on matplotlib's Agg canvas without pyplot: importing or drawing a figure never switches the
caller's backend (a notebook's or a GUI's stays theirs) and no figure is left in pyplot's registry."""

from __future__ import annotations

from typing import Any

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Colormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

__all__ = ["Axes", "Figure", "Line2D", "close", "get_cmap", "subplots"]


def subplots(
    nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] | None = None, **kwargs: Any
) -> tuple[Figure, Any]:
    """pyplot.subplots' (figure, axes), the figure on its own Agg canvas (layout= / constrained_layout=
    go to the Figure, the rest to Figure.subplots)."""
    fig_kw = {k: kwargs.pop(k) for k in ("layout", "constrained_layout", "dpi") if k in kwargs}
    fig = Figure(figsize=figsize, **fig_kw)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def close(fig: Figure) -> None:
    """Free a figure's artists (it was never registered with pyplot, so nothing else holds it)."""
    fig.clear()


def get_cmap(name: str) -> Colormap:
    """A registered colormap by name."""
    return matplotlib.colormaps[name]
