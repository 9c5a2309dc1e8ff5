"""Checks of a run's time span that the CLI makes before any simulation (one-line UserErrors)."""

from __future__ import annotations

from typing import Any

from pyorchestrate.errors import UserError


def check_run_span(system: Any, stop: float, step: float) -> None:
    """Refuse a macro step longer than the run (it would simulate past --stop and report completed)."""
    start = float(getattr(system, "start_time", 0.0) or 0.0)
    span = stop - start
    if step > span * (1 + 1e-12):
        raise UserError(
            f"--step {step:g}: longer than the run ({start:g} .. {stop:g} s = {span:g} s); "
            "choose --step <= --stop minus the start time"
        )
