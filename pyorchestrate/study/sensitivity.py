"""The study's Fig. 9 over a sweep's run folders: the prosthetic ankle of each point against the normal
reference (`report.opt_plots.sensitivity_figure`). `pyorchestrate sweep` passes it to
`optimize.sweep.sweep(figure=...)`; the optimiser itself draws nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyorchestrate import progress

FIG9 = "fig9_sensitivity.png"


def sweep_figure(out: Path, records: list[dict[str, Any]]) -> Path | None:
    """Fig. 9 of the sweep's run folders into OUT/fig9_sensitivity.png when the system has a prosthetic
    ankle; None otherwise (no run folder, or no run with an amputation)."""
    from pyorchestrate.report.opt_plots import sensitivity_figure
    from pyorchestrate.report.results import load_run

    runs = {r["label"]: out / r["dir"] for r in records if r["dir"]}
    if not runs or all(load_run(d).amputation is None for d in runs.values()):
        return None
    progress.detail("sweep: drawing Fig. 9")
    return sensitivity_figure(runs, out / FIG9)
