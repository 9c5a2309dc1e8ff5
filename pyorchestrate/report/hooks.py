"""The report's figures as the hook the run-directory writer (pyorchestrate.rundir) calls: the writer sits
below the running layer and is handed the figures, it does not import them."""

from __future__ import annotations

from pathlib import Path

from pyorchestrate.rundir import FigureHook


def run_figure_hook(figures: bool = True, *, gif: bool = True) -> FigureHook | None:
    """write_run_dir's `figures`: every figure of a run folder (`gif=False`: no stick-figure animation), or
    None when `figures` is False. matplotlib is imported only when a figure is drawn."""
    if not figures:
        return None

    def draw(run_dir: Path) -> None:
        from pyorchestrate.report.figures import run_figures

        run_figures(run_dir, gif=gif)

    return draw
