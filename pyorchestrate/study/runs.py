"""One run of the study: its sizes (`Settings`), the shipped systems and scenarios, a co-simulation and its
run folder, and the run-summary values the study keeps of it (`brief`, under the summary's own keys)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pyorchestrate.running.schema import lookup


@dataclass(frozen=True)
class Settings:
    """Sizes of one study: population, generations, horizons (s) and workers."""

    pop: int
    gens: int
    pattern_evals: int
    opt_stop: float
    gate_stop: float
    final_stop: float
    workers: int
    gif: bool = True
    #: run each gait the study synthesises perturbed too (`gait.robustness`); the quick study skips them
    perturbed_runs: bool = True


FULL = Settings(pop=24, gens=10, pattern_evals=60, opt_stop=16.0, gate_stop=16.0, final_stop=16.0, workers=2)

QUICK = Settings(
    pop=6,
    gens=2,
    pattern_evals=6,
    opt_stop=2.0,
    gate_stop=3.0,
    final_stop=3.0,
    workers=2,
    gif=False,
    perturbed_runs=False,
)


def log(msg: str) -> None:
    from pyorchestrate import progress  # the CLI's --quiet / --verbose level

    progress.say(progress.stamped(msg))
    progress.stage(msg)  # the heartbeat of a long stage names it


def system_path(name: str | Path) -> Path:
    """A shipped system by name ("normal"), or a system file the study wrote (a path to an .ssd)."""
    from pyorchestrate.resources import shipped

    if isinstance(name, Path) or str(name).endswith(".ssd"):
        return Path(name)
    return shipped("systems") / f"{name}.ssd"


def shipped_scenario(name: str) -> Path:
    from pyorchestrate.resources import shipped

    return shipped("scenarios") / name


def base_parameters(amputation: str | None) -> dict[str, float]:
    """The shipped gait of a 70 kg, 1.75 m male at 3.0 m/s (systems/*.ssd, made by `pyorchestrate gait`),
    keyed unit.parameter."""
    from pyorchestrate.gait import shipped_parameters

    return shipped_parameters(amputation)


def simulate(system: str, params: dict[str, float], stop: float, step: float = 1e-3, **kwargs):
    """One co-simulation of systems/<system>.ssd with `params`; returns the master's RunResult."""
    from pyorchestrate.running import Simulation

    with Simulation(system_path(system), params, **kwargs) as sim:
        return sim.run(stop, step)


def save_run(result, out: Path, figures: bool = True, gif: bool = True, extra: dict | None = None) -> dict:
    """result.csv + summary.json (+ figures) into out (written to a temporary folder, then moved)."""
    from pyorchestrate.report.hooks import run_figure_hook
    from pyorchestrate.rundir import write_run_dir

    return write_run_dir(result, out, figures=run_figure_hook(figures, gif=gif), extra=extra)


#: the run-summary keys the study keeps of each run (running.schema.SUMMARY names them)
BRIEF_KEYS = (
    "status", "end_time", "strides", "fell", "fall_time", "fall_reason", "gait_lost", "tracking_rms_deg",
    "tracking_rms_strike_deg", "ankle_rms_deg", "residual_peak_N", "residual_peak_bw",
    "residual_peak_steady_bw", "residual_rms_N", "grf_peak_bw", "foot_strike_phase_pct",
    "foot_strike_phase_pct_left", "residual", "double_contacts", "gait_verdict", "gait_failures", "wall_time_s",
)  # fmt: skip


def brief(s: dict) -> dict:
    """The values of a run summary that the study tables show, under the summary's own keys."""
    return {k: s.get(k) for k in BRIEF_KEYS}


def summary_line(name: str, s: dict) -> str:
    """The one line `demo` prints per run: its verdict and the headline metrics as the gates and the README
    define them (running.schema.HEADLINE_KEYS: tracked segments, stance vGRF peaks)."""
    b = brief(s)

    def f(v, spec=".2f"):
        return "n/a" if v is None else format(v, spec)

    res = b.get("residual") or {}
    verdict = (
        "gait passed"
        if b.get("gait_verdict") == "passed"
        else "gait FAILED: " + "; ".join(b.get("gait_failures") or [])
    )
    text = (
        f"{name:8s} run {b['status']}, {verdict}: {b['strides']} strides in {f(b['end_time'], '.1f')} s, "
        f"tracking RMS (tracked segments) {f(lookup(s, 'tracking_rms_deg.tracked'))} deg clock-aligned / "
        f"{f(lookup(s, 'tracking_rms_strike_deg.tracked'))} deg "
        f"strike-aligned, residual x / y / HAT moment peak {f((res.get('fx') or {}).get('peak'), '.0f')} N / "
        f"{f((res.get('fy') or {}).get('peak'), '.0f')} N / {f((res.get('mz') or {}).get('peak'), '.1f')} N.m, "
        f"vGRF stance peak right / left {f(lookup(s, 'stance_right.stance_peak_bw'))} / "
        f"{f(lookup(s, 'stance_left.stance_peak_bw'))} BW"
    )
    if b["ankle_rms_deg"] is not None:
        text += f", prosthetic ankle RMS {f(b['ankle_rms_deg'])} deg"
    return text + f", {f(s.get('realtime_factor'), '.0f')}x real time"
