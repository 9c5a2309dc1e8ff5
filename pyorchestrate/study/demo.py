"""`pyorchestrate demo`: the normal runner and the right-leg amputee with the shipped parameters."""

from __future__ import annotations

from pathlib import Path

from pyorchestrate.study.runs import base_parameters, log, save_run, simulate, summary_line


def demo(out: str | Path, stop: float = 10.0) -> list[dict]:
    """The normal runner and the right-leg amputee with the shipped parameters; prints a short summary."""
    out = Path(out)
    summaries = []
    for name, system, amp in (("normal", "normal", None), ("amputee", "amputee_right", "right")):
        log(f"demo: {name} runner, {stop:g} s")
        r = simulate(system, base_parameters(amp), stop)
        s = save_run(r, out / name, extra={"demo": True})
        summaries.append(s)
        print(summary_line(name, s))
    return summaries
