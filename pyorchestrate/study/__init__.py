"""The paper's study, end to end (`pyorchestrate reproduce`), and the demo (`pyorchestrate demo`).

Stages of `reproduce`, each in its own folder under the output directory:
  1. normal_gains/   GA (+ pattern search) over the PD gains, Eq. 4 + fall penalty + residual weight
                     (scenarios/normal_gains.toml), starting from the shipped gait (pyorchestrate.gait)
  2. normal_gate/    validity gate: the best gains re-run at half the internal step and a longer horizon
  3. sach/           GA over the SACH coefficients a, b, c, Eq. 7 (scenarios/sach.toml), healthy joints
                     under the optimised PD gains
  4. sach_gate/      validity gate of the SACH result
  5. sensitivity/    the optimised SACH stiffness scaled by each factor of scenarios/sensitivity.toml (Fig. 9)
  6. open_loop/      the paper's mode: the amputee's healthy joints driven open loop by the normal run's
                     recorded torques (reported as it happens: it falls)
  7. runs/normal, runs/amputee: the final runs with every figure (Figs. 5-8, GRF, residuals, torques)
and study.json (numbers, figure paths, provenance) plus one self-contained report.html.
`--quick` runs every stage with a small population, few generations and short horizons (for CI).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate.data.conventions import SEGMENTS
from pyorchestrate.errors import UserError
from pyorchestrate.plain import plain
from pyorchestrate.running.balance import IMPULSE_LIMIT

ROOT = Path(__file__).resolve().parents[2]  # the checkout; shipped files come from pyorchestrate.resources
GATE_LIMIT_DEG = 1.0  # a gait that changes more than this at half the step is flagged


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


FULL = Settings(pop=24, gens=10, pattern_evals=60, opt_stop=16.0, gate_stop=16.0, final_stop=16.0, workers=2)
QUICK = Settings(
    pop=6, gens=2, pattern_evals=6, opt_stop=2.0, gate_stop=3.0, final_stop=3.0, workers=2, gif=False
)


def _log(msg: str) -> None:
    from pyorchestrate import progress  # the CLI's --quiet / --verbose level

    progress.say(progress.stamped(msg))


def system_path(name: str) -> Path:
    from pyorchestrate.resources import shipped

    return shipped("systems") / f"{name}.ssd"


def _shipped_scenario(name: str) -> Path:
    from pyorchestrate.resources import shipped

    return shipped("scenarios") / name


def base_parameters(amputation: str | None) -> dict[str, float]:
    """The shipped gait of a 70 kg, 1.75 m male at 3.0 m/s (systems/*.ssd, made by `pyorchestrate gait`),
    keyed unit.parameter."""
    from pyorchestrate.gait import shipped_parameters

    return shipped_parameters(amputation)


# ------------------------------------------------------------------------------------------ single runs
def simulate(system: str, params: dict[str, float], stop: float, step: float = 1e-3, **kwargs):
    """One co-simulation of systems/<system>.ssd with `params`; returns the master's RunResult."""
    from pyorchestrate.running import Simulation

    with Simulation(system_path(system), params, **kwargs) as sim:
        return sim.run(stop, step)


def save_run(result, out: Path, figures: bool = True, gif: bool = True, extra: dict | None = None) -> dict:
    """result.csv + summary.json (+ figures) into out (written to a temporary folder, then moved)."""
    from pyorchestrate.report.rundir import write_run_dir

    return write_run_dir(result, out, figures=figures, gif=gif, extra=extra)


def segment_rms_difference(a, b) -> dict[str, float]:
    """RMS difference (deg) of each segment angle between two runs over their common time span."""
    n = min(len(a.time), len(b.time))
    out = {}
    for k, seg in enumerate(SEGMENTS):
        col = f"body.q[{k + 3}]"
        d = np.asarray(a[col][:n]) - np.asarray(b[col][:n])
        out[seg] = float(np.degrees(np.sqrt(np.mean(d * d)))) if n else math.nan
    return out


def impulse_balance(result) -> dict[str, float | None]:
    """The run's impulse check (pyorchestrate.running.balance), as its summary has it."""
    s = result.summary
    return {k: s.get(k) for k in ("impulse_error_bw", "mean_vertical_force_bw")}


def validity_gate(system: str, params: dict[str, float], stop: float, base_step: float | None = None) -> dict:
    """Re-run at half the internal step over a longer horizon; flag a changed gait, a fall, or
    external impulses that do not match the momentum change (physics the 1 ms samples do not carry)."""
    if base_step is None:  # the system's own step: what the optimiser used
        from pyorchestrate.cosim.system import System

        sys_params = System.load(system_path(system)).parameters_by_unit().get("body", {})
        base_step = float(params.get("body.internalStepSize", sys_params.get("internalStepSize", 1e-4)))
    record = [f"body.q[{i}]" for i in range(3, 10)] + [
        "body.grfR[2]", "body.grfL[2]", "body.resApplied[2]", "body.momentum[2]", "body.contactR",
    ]  # fmt: skip
    runs = {}
    for label, h in (("default_step", base_step), ("half_step", base_step / 2)):
        p = dict(params)
        p["body.internalStepSize"] = h
        runs[label] = simulate(system, p, stop, record=record)
    diff = segment_rms_difference(runs["default_step"], runs["half_step"])
    worst = max(diff.values())
    balance = {k: impulse_balance(r) for k, r in runs.items()}
    flags = []
    if worst > GATE_LIMIT_DEG:
        flags.append(f"gait changes at half the internal step: {worst:.2f} deg RMS > {GATE_LIMIT_DEG} deg")
    for k, r in runs.items():
        s = r.summary
        if s["status"] != "completed":
            flags.append(
                f"{k} run {s['status']} at t={s['end_time']:.2f} s ({s.get('fall_reason') or s.get('error')})"
            )
        e = balance[k]["impulse_error_bw"]
        if e is not None and abs(e) > IMPULSE_LIMIT:
            flags.append(
                f"{k}: external impulse differs from the momentum change by {100 * e:.1f} % of body weight x time "
                f"(mean vertical force {balance[k]['mean_vertical_force_bw']:.3f} BW)"
            )
    return {
        "horizon_s": stop,
        "internal_steps_s": [base_step, base_step / 2],
        "segment_rms_difference_deg": diff,
        "worst_difference_deg": worst,
        "impulse_balance": balance,
        "passed": not flags,
        "flags": flags,
        "summaries": {k: _brief(r.summary) for k, r in runs.items()},
    }


def _brief(s: dict) -> dict:
    """The numbers of a run summary that the study tables show."""
    track = s.get("tracking_rms_deg") or {}
    return {
        "status": s.get("status"),
        "end_time_s": s.get("end_time"),
        "strides": s.get("strides"),
        "fell": s.get("fell"),
        "fall_time_s": s.get("fall_time"),
        "fall_reason": s.get("fall_reason"),
        "tracking_rms_deg": track.get("overall") if isinstance(track, dict) else None,
        "ankle_rms_deg": s.get("ankle_rms_deg"),
        "residual_peak_N": s.get("residual_peak_N"),
        "residual_peak_bw": s.get("residual_peak_bw"),
        "residual_peak_steady_bw": s.get("residual_peak_steady_bw"),
        "residual_rms_N": s.get("residual_rms_N"),
        "grf_peak_bw": s.get("grf_peak_bw"),
        "foot_strike_phase_pct": s.get("foot_strike_phase_pct"),
        "foot_strike_phase_pct_left": s.get("foot_strike_phase_pct_left"),
        "tracking_rms_strike_deg": (s.get("tracking_rms_strike_deg") or {}).get("overall"),
        "residual": s.get("residual"),
        "double_contacts": s.get("double_contacts"),
        "gait_verdict": s.get("gait_verdict"),
        "gait_failures": s.get("gait_failures"),
        "wall_time_s": s.get("wall_time_s"),
    }


def ankle_work(result) -> dict[str, float | None]:
    """Energy the prosthetic ankle absorbs and returns per stride (J), as the run's summary has it."""
    none = {"net_J_per_stride": None, "stored_J_per_stride": None, "returned_J_per_stride": None}
    return dict(result.summary.get("ankle_work") or none)


# ------------------------------------------------------------------------------------------ GA stages
def _scenario(path: Path, parameters: dict[str, float], settings: Settings, seed: int, stop: float):
    """A shipped scenario with the study's fixed parameters, starts at the base values and sizes."""
    from pyorchestrate.optimize.scenario import Variable, load_scenario

    sc = load_scenario(path)
    names = {v.name for v in sc.variables} | {t for v in sc.variables for t in v.tied}
    fixed = {k: v for k, v in parameters.items() if k not in names}
    fixed.update(sc.parameters)
    variables = []
    for v in sc.variables:
        start = parameters.get(v.name, v.start)
        if start is not None:
            start = float(min(max(start, v.lower), v.upper))
        variables.append(Variable(v.name, v.lower, v.upper, start, v.tied))
    sc = sc.replace(parameters=fixed, variables=tuple(variables), stop_time=stop)
    return sc.with_algorithm(
        pop_size=settings.pop, n_gen=settings.gens, seed=seed, workers=settings.workers,
        pattern_max_evals=settings.pattern_evals,
    )  # fmt: skip


def optimise(name: str, scenario, out: Path) -> dict[str, float]:
    from pyorchestrate.optimize.run import optimize

    _log(
        f"{name}: GA over {', '.join(scenario.names)} ({scenario.algorithm.pop_size} x {scenario.algorithm.n_gen})"
    )
    res = optimize(scenario, out, progress=False, echo=lambda m: None)
    _log(f"{name}: best F = {res.f:.6g} ({res.status}), {res.counts}")
    best = dict(scenario.parameters)
    best.update(res.parameters)
    return best


# ------------------------------------------------------------------------------------------ reproduce
def reproduce(
    out: str | Path, quick: bool = False, seed: int = 1, workers: int | None = None
) -> dict[str, Any]:
    from pyorchestrate.report.figures import sensitivity_figure

    settings = QUICK if quick else FULL
    if workers is not None:
        settings = Settings(**{**settings.__dict__, "workers": workers})
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise UserError(
            f"--out {out}: exists and is not empty; choose a new directory (nothing is overwritten)"
        )
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    study: dict[str, Any] = {"quick": quick, "seed": seed, "settings": settings.__dict__, "stages": {}}
    stages = study["stages"]

    def ga_stage(
        stage: str, gate: str, scenario: str, system: str, base: dict[str, float]
    ) -> dict[str, float]:
        """GA over the scenario's variables from `base`, then its validity gate; the best parameters."""
        t0 = time.perf_counter()
        sc = _scenario(_shipped_scenario(scenario), base, settings, seed, settings.opt_stop)
        best = optimise(stage, sc, out / stage)
        stages[stage] = {
            "variables": {k: best[k] for k in sc.names},
            "start": {k: base.get(k) for k in sc.names},
            "wall_time_s": time.perf_counter() - t0,
        }
        _log(f"{gate}: half internal step, longer horizon")
        stages[gate] = validity_gate(system, best, settings.gate_stop)
        return best

    # 1-2. normal running gains (Eq. 4)
    normal = ga_stage("normal_gains", "normal_gate", "normal_gains.toml", "normal", base_parameters(None))
    # 3-4. SACH coefficients (Eq. 7) with the healthy joints under the optimised gains
    gains = {
        k: v
        for k, v in normal.items()
        if k.startswith(("controller.K[", "controller.C[")) and not k.endswith("[3]")
    }
    amputee = ga_stage(
        "sach", "sach_gate", "sach.toml", "amputee_right", {**base_parameters("right"), **gains}
    )

    # 5. sensitivity (Fig. 9)
    from pyorchestrate.optimize.scenario import load_scenario

    sens = load_scenario(_shipped_scenario("sensitivity.toml")).sweep
    factors = list(sens.factors) if sens else [0.8, 1.0, 1.2]
    names = list(sens.parameters) if sens else ["sach.acoef", "sach.bcoef", "sach.ccoef"]
    sens_dirs, sens_rows = {}, []
    for f in factors:
        p = dict(amputee)
        p.update({n: amputee[n] * f for n in names if n in amputee})
        label = f"x{f:g}"
        _log(f"sensitivity {label}")
        r = simulate("amputee_right", p, settings.final_stop)
        d = out / "sensitivity" / label
        save_run(r, d, figures=False)
        sens_dirs[f"stiffness {label}"] = d
        sens_rows.append({"factor": f, **_brief(r.summary), **ankle_work(r)})
    fig9 = sensitivity_figure(sens_dirs, out / "sensitivity" / "fig9_sensitivity.png")
    stages["sensitivity"] = {"parameters": names, "runs": sens_rows, "figure": str(fig9.relative_to(out))}

    # 7. final runs with figures (before 6: the open-loop stage replays the normal run's torques)
    _log("final runs with figures")
    r_normal = simulate("normal", normal, settings.final_stop)
    s_normal = save_run(r_normal, out / "runs" / "normal", gif=settings.gif)
    r_amp = simulate("amputee_right", amputee, settings.final_stop)
    s_amp = save_run(r_amp, out / "runs" / "amputee", gif=settings.gif)
    work = ankle_work(r_amp)

    # 6. open loop: the paper's wording, recorded healthy torques replayed on the amputee
    _log("open loop: recorded normal torques on the amputee's healthy joints")
    stages["open_loop"] = open_loop(r_normal, amputee, settings.final_stop, out / "open_loop")

    study["results"] = {
        "normal": {**_brief(s_normal), "figures": s_normal.get("figures")},
        "amputee": {**_brief(s_amp), "figures": s_amp.get("figures"), "prosthetic_ankle_work": work},
    }
    study["optimised_parameters"] = {**stages["normal_gains"]["variables"], **stages["sach"]["variables"]}
    study["targets"] = targets(study)
    study["wall_time_s"] = time.perf_counter() - t_start
    from pyorchestrate.report.html import provenance

    study["provenance"] = provenance(s_amp, seed=seed)
    (out / "study.json").write_text(json.dumps(plain(study), indent=2) + "\n")
    write_study_report(out, study)
    _log(f"study done in {study['wall_time_s']:.0f} s -> {out}/report.html")
    return study


def open_loop(normal_run, amputee_params: dict[str, float], stop: float, out: Path) -> dict:
    """Healthy joints of the amputee driven by the normal run's applied torques (k = b = 0), prosthesis
    passive: what the paper describes. Reported as it happens."""
    from pyorchestrate.cosim.manipulators import TimeSeriesInput
    from pyorchestrate.running import Simulation

    joints = [1, 2, 4, 5, 6]
    t = np.asarray(normal_run.time)
    try:
        tau = np.column_stack([normal_run[f"body.tauApplied[{j}]"] for j in joints])
    except KeyError:
        return {"skipped": "the normal run did not record body.tauApplied"}
    targets_ = (
        [f"body.tau0[{j}]" for j in joints]
        + [f"body.k[{j}]" for j in joints]
        + [f"body.b[{j}]" for j in joints]
    )
    values = np.column_stack([tau, np.zeros((len(t), 2 * len(joints)))])
    manip = TimeSeriesInput(targets_, t, values, source="normal run tauApplied")
    with Simulation(system_path("amputee_right"), amputee_params) as sim:
        r = sim.run(stop, 1e-3, manipulators=[manip])
    s = save_run(r, out, figures=False)
    b = _brief(s)
    if b["fell"]:
        verdict = f"fell at t={b['fall_time_s']:.2f} s ({b['fall_reason']})"
    elif b["status"] == "failed":
        verdict = f"the simulation failed at t={b['end_time_s']:.2f} s ({s.get('error')})"
    elif (b["tracking_rms_deg"] or 0) > 20 or (b["grf_peak_bw"] or 0) > 10:
        verdict = (
            f"the legs leave the gait (tracking RMS {b['tracking_rms_deg']:.0f} deg, vGRF peak "
            f"{b['grf_peak_bw']:.0f} BW); only the pelvis residuals (peak {b['residual_peak_bw']:.1f} BW) keep "
            "the trunk up, so the fall detector (hip height, trunk angle) does not trigger"
        )
    else:
        verdict = f"ran {b['strides']} strides open loop"
    note = "healthy joints replay the normal run's recorded torques (k = b = 0, no feedback)"
    return {**b, "joints_open_loop": joints, "verdict": verdict, "note": note}


def targets(study: dict) -> dict[str, Any]:
    """Issue targets against what the study measured (met: True/False, with the values)."""
    n, a = study["results"]["normal"], study["results"]["amputee"]

    def chk(value, ok):
        return {"value": value, "met": bool(ok) if value is not None else False}

    return {
        "normal_strides_ge_20": chk(n["strides"], n["strides"] is not None and n["strides"] >= 20 and not n["fell"]),
        "normal_tracking_rms_le_3deg": chk(n["tracking_rms_deg"], n["tracking_rms_deg"] is not None and n["tracking_rms_deg"] <= 3.0),
        "normal_residual_peak_le_10pct_bw": chk(n["residual_peak_bw"], n["residual_peak_bw"] is not None and n["residual_peak_bw"] <= 0.10),
        "amputee_strides_ge_10": chk(a["strides"], a["strides"] is not None and a["strides"] >= 10 and not a["fell"]),
        "amputee_ankle_rms_le_5deg": chk(a["ankle_rms_deg"], a["ankle_rms_deg"] is not None and a["ankle_rms_deg"] <= 5.0),
    }  # fmt: skip


def write_study_report(out: Path, study: dict) -> Path:
    """One self-contained HTML page with the figures and tables of the study."""
    from pyorchestrate.report.html import Section, Table, write_report

    def figs(run_dir: str) -> list:
        d = out / run_dir / "figures"
        return [p for p in sorted(d.glob("*.png"))] if d.exists() else []

    st = study["stages"]
    sections = [
        Section(
            "Targets",
            "The issue's targets against this study's final runs (met = true/false).",
            tables=[Table("targets", {k: v for k, v in study["targets"].items()})],
        ),
        Section(
            "Optimised parameters and metrics",
            "GA (+ pattern search) results and the final runs' metrics. Residuals are the pelvis assist "
            "forces: their size is how far the model is from running on its own.",
            tables=[
                Table("optimised parameters", study["optimised_parameters"]),
                Table("final runs", {k: {kk: vv for kk, vv in v.items() if kk != "figures"} for k, v in study["results"].items()}),
            ],
        ),
        Section("Normal running (Figs. 5-7, GRF, residuals, torques)", "", figures=figs("runs/normal")),
        Section("Amputee running (Figs. 5-8, GRF, residuals, torques)", "", figures=figs("runs/amputee")),
        Section(
            "Validity gates",
            "Each optimised result re-run at half the internal step over a longer horizon (a GA "
            f"exploits integration error). Flagged when the gait changes by more than {GATE_LIMIT_DEG}° RMS "
            "or a run falls.",
            tables=[Table("normal gate", _gate_row(st["normal_gate"])), Table("SACH gate", _gate_row(st["sach_gate"]))],
        ),
        Section(
            "SACH stiffness sensitivity (Fig. 9)",
            "The optimised SACH coefficients scaled together.",
            figures=[out / st["sensitivity"]["figure"]],
            tables=[Table("sensitivity runs", st["sensitivity"]["runs"])],
        ),
        Section(
            "Open loop (the paper's mode)",
            "The amputee's healthy joints replay the normal run's recorded torques without feedback.",
            tables=[Table("open-loop run", {k: v for k, v in st["open_loop"].items()})],
        ),
    ]  # fmt: skip
    return write_report(
        out / "report.html", "Running with a below-knee prosthesis: study", sections, study.get("provenance")
    )


def _gate_row(g: dict) -> dict:
    return {
        "passed": g["passed"],
        "worst segment RMS difference (deg)": g["worst_difference_deg"],
        "horizon (s)": g["horizon_s"],
        "flags": "; ".join(g["flags"]) or "none",
        **{f"{k} strides": v["strides"] for k, v in g["summaries"].items()},
        **{
            f"{k} impulse error (% BW x T)": (
                None if v["impulse_error_bw"] is None else 100 * v["impulse_error_bw"]
            )
            for k, v in g.get("impulse_balance", {}).items()
        },  # fmt: skip
    }


# ------------------------------------------------------------------------------------------ demo
def demo(out: str | Path, stop: float = 10.0) -> list[dict]:
    """The normal runner and the right-leg amputee with the shipped parameters; prints a short summary."""
    out = Path(out)
    summaries = []
    for name, system, amp in (("normal", "normal", None), ("amputee", "amputee_right", "right")):
        _log(f"demo: {name} runner, {stop:g} s")
        r = simulate(system, base_parameters(amp), stop)
        s = save_run(r, out / name, extra={"demo": True})
        summaries.append(s)
        print(_summary_line(name, s))
    return summaries


def _summary_line(name: str, s: dict) -> str:
    b = _brief(s)

    def f(v, spec=".2f"):
        return "n/a" if v is None else format(v, spec)

    res = b.get("residual") or {}
    verdict = (
        "gait passed"
        if b.get("gait_verdict") == "passed"
        else "gait FAILED: " + "; ".join(b.get("gait_failures") or [])
    )
    text = (
        f"{name:8s} run {b['status']}, {verdict}: {b['strides']} strides in {f(b['end_time_s'], '.1f')} s, "
        f"tracking RMS {f(b['tracking_rms_deg'])} deg clock-aligned / {f(b.get('tracking_rms_strike_deg'))} deg "
        f"strike-aligned, residual x / y / HAT moment peak {f((res.get('fx') or {}).get('peak'), '.0f')} N / "
        f"{f((res.get('fy') or {}).get('peak'), '.0f')} N / {f((res.get('mz') or {}).get('peak'), '.1f')} N.m, "
        f"vGRF peak {f(b['grf_peak_bw'])} BW"
    )
    if b["ankle_rms_deg"] is not None:
        text += f", prosthetic ankle RMS {f(b['ankle_rms_deg'])} deg"
    return text + f", {f(s.get('realtime_factor'), '.0f')}x real time"
