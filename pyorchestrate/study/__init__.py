"""The paper's study, end to end (`pyorchestrate reproduce`), and the demo (`pyorchestrate demo`).

Stages of `reproduce`, each in its own folder under the output directory:
  1. normal_gains/   GA (+ pattern search) over the PD gains, Eq. 4 + fall penalty + residual + effort weights
                     (scenarios/normal_gains.toml), starting from the shipped gait (pyorchestrate.gait)
  2. normal_gate/    validity gate: the best gains re-run at half the internal step and a longer horizon
  3. sach/, esr/, powered/   one GA per prosthetic foot (scenarios/sach.toml, esr.toml, powered.toml: Eq. 7 +
                     intact vGRF above 3.2 BW + effort, the SACH also its stance range above 20°), healthy
                     joints under the gait synthesised with the prosthesis and the optimised gains; each
                     with its validity gate (*_gate); optima on a bound are flagged
  4. sensitivity/    the optimised SACH stiffness scaled by each factor of scenarios/sensitivity.toml (Fig. 9),
                     each run with its whole-body effects (intact vGRF, residuals, torques, gait verdict)
  5. runs/normal, runs/sach, runs/esr, runs/powered: the final runs with every figure
  6. runs/paper_mode the paper's mode (pyorchestrate.study.modes): the normal runner's feed-forward,
                     references and gains on the amputee's healthy joints; the torque beyond them measured
  7. open_loop/      the normal run's recorded torques replayed on the amputee's healthy joints
  8. comparison/     the feet side by side (comparison.md, feet.png)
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


def system_path(name: str | Path) -> Path:
    """A shipped system by name ("normal"), or a system file the study wrote (a path to an .ssd)."""
    from pyorchestrate.resources import shipped

    if isinstance(name, Path) or str(name).endswith(".ssd"):
        return Path(name)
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
    from pyorchestrate.report.hooks import run_figure_hook
    from pyorchestrate.rundir import write_run_dir

    return write_run_dir(result, out, figures=run_figure_hook(figures, gif=gif), extra=extra)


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


def validity_gate(
    system: str, params: dict[str, float], stop: float, base_step: float | None = None, replace=None
) -> dict:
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
        runs[label] = simulate(system, p, stop, record=record, replace=replace)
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


@dataclass
class StageResult:
    """Best parameters of one GA stage (fixed + optimised) and the optimised variables on a bound."""

    parameters: dict[str, float]
    at_bound: list[dict[str, Any]]
    f: float
    status: str


def optimise(name: str, scenario, out: Path) -> StageResult:
    from pyorchestrate.optimize.run import optimize

    a = scenario.algorithm
    _log(f"{name}: GA over {', '.join(scenario.names)} ({a.pop_size} x {a.n_gen})")

    def echo(msg: str) -> None:
        if msg.lstrip().startswith(("ga ", "pattern ", "warning")):
            _log(f"{name}: {msg.strip()}")

    res = optimize(scenario, out, progress=False, echo=echo)
    _log(f"{name}: best F = {res.f:.6g} ({res.status}), {res.counts}")
    best = dict(scenario.parameters)
    best.update(res.parameters)
    return StageResult(best, list(res.at_bound), float(res.f), res.status)


# ------------------------------------------------------------------------------------------ reproduce
def reproduce(
    out: str | Path, quick: bool = False, seed: int = 1, workers: int | None = None
) -> dict[str, Any]:
    """Every stage of the study into `out` (see the module docstring); returns study.json's content."""
    import warnings

    with warnings.catch_warnings():  # each foot run drops the system's SACH values: known, said once in docs
        warnings.filterwarnings(
            "ignore", message=r"sach: the system's values for .* belong to the replaced FMU"
        )
        return _reproduce(out, quick, seed, workers)


def _reproduce(out: str | Path, quick: bool, seed: int, workers: int | None) -> dict[str, Any]:
    from pyorchestrate.report.comparison import feet_figure
    from pyorchestrate.report.figures import sensitivity_figure
    from pyorchestrate.study import comparison, modes
    from pyorchestrate.study.feet import FEET, OWN_GAIT_FEET, SACH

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

    def ga_stage(stage: str, gate: str, scenario: str, system, base: dict[str, float], replace=None):
        """GA over the scenario's variables from `base`, then its validity gate; the best parameters."""
        t0 = time.perf_counter()
        sc = _scenario(_shipped_scenario(scenario), base, settings, seed, settings.opt_stop)
        if isinstance(system, Path):  # a system the study synthesised, instead of the scenario's own
            sc = sc.replace(system=system)
        res = optimise(stage, sc, out / stage)
        stages[stage] = {
            "variables": {k: res.parameters[k] for k in sc.names},
            "bounds": {v.name: [v.lower, v.upper] for v in sc.variables},
            "start": {k: base.get(k) for k in sc.names},
            "at_bound": res.at_bound,
            "objective": {"f": res.f, "status": res.status, "weights": dict(sc.weights)},
            "wall_time_s": time.perf_counter() - t0,
        }
        _log(f"{gate}: half internal step, longer horizon")
        stages[gate] = validity_gate(system, res.parameters, settings.gate_stop, replace=replace)
        return res.parameters

    # 1-2. normal running gains (Eq. 4)
    normal = ga_stage("normal_gains", "normal_gate", "normal_gains.toml", "normal", base_parameters(None))
    gains = {
        k: v
        for k, v in normal.items()
        if k.startswith(("controller.K[", "controller.C[")) and not k.endswith("[3]")
    }
    amputee_base = {**base_parameters("right"), **gains}
    # 3-4. each foot's GA (Eq. 7 + intact load + effort) with the healthy joints under the optimised gains
    feet: dict[str, dict[str, float]] = {}
    for foot in FEET:
        feet[foot.key] = ga_stage(
            foot.key, f"{foot.key}_gate", foot.scenario, "amputee_right", foot.parameters(amputee_base),
            replace=foot.replace(),
        )  # fmt: skip
    amputee = feet[SACH.key]
    # 4b. feet on their own gait: synthesised with the foot in the optimal control's dynamics
    own_systems: dict[str, Path] = {}
    for foot in OWN_GAIT_FEET:
        own_systems[foot.key], stages[f"gait_{foot.key}"] = own_gait(foot, out / f"gait_{foot.key}", settings)
        feet[foot.key] = ga_stage(
            foot.key, f"{foot.key}_gate", foot.scenario, own_systems[foot.key], {}, replace=foot.replace()
        )

    # 5. sensitivity (Fig. 9) with the whole-body effects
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
        s = save_run(r, d, figures=False)
        sens_dirs[f"stiffness {label}" + ("" if s.get("gait_verdict") == "passed" else " (gait FAILED)")] = d
        sens_rows.append(
            comparison.row(f"stiffness {label}", "ocp", SACH.key, s, str(d.relative_to(out)), factor=f)
        )
    fig9 = sensitivity_figure(sens_dirs, out / "sensitivity" / "fig9_sensitivity.png")
    stages["sensitivity"] = {"parameters": names, "runs": sens_rows, "figure": str(fig9.relative_to(out))}

    # 6. final runs with figures (before the open loop: it replays the normal run's torques)
    _log("final runs with figures")
    r_normal = simulate("normal", normal, settings.final_stop)
    s_normal = save_run(r_normal, out / "runs" / "normal", gif=settings.gif)
    finals = {"normal": s_normal}
    rows = [comparison.row("normal runner", "normal", "", s_normal, "runs/normal")]
    run_dirs = {"normal runner": out / "runs" / "normal"}
    for foot in (*FEET, *OWN_GAIT_FEET):
        _log(f"final run: {foot.label}")
        system = own_systems.get(foot.key, "amputee_right")
        r = simulate(system, feet[foot.key], settings.final_stop, replace=foot.replace())
        d = out / "runs" / foot.key
        finals[foot.key] = save_run(r, d, gif=settings.gif and foot is SACH)
        mode = "own gait" if foot.own_gait else "ocp"
        rows.append(comparison.row(foot.label, mode, foot.key, finals[foot.key], f"runs/{foot.key}"))
        run_dirs[foot.label] = d

    # 7. the paper's mode: the normal runner's feed-forward, references and gains on the healthy joints
    _log("paper's mode: the normal runner's torques and gains on the amputee's healthy joints")
    stages["paper_mode"] = paper_mode(normal, amputee, settings.final_stop, out / "runs" / "paper_mode")
    # the normal runner's own feedback, for scale
    stages["paper_mode"]["normal_extra_torque"] = modes.feedback_torque(r_normal, s_normal, normal)
    rows.append(comparison.row("SACH, paper's mode", "paper", SACH.key, stages["paper_mode"]["summary"],
                               "runs/paper_mode"))  # fmt: skip
    run_dirs["SACH, paper's mode"] = out / "runs" / "paper_mode"
    stages["ocp_feedforward_vs_normal"] = modes.feedforward_difference(
        normal, amputee, modes.mass_of(s_normal)
    )

    # 8. open loop: the paper's wording, recorded healthy torques replayed on the amputee
    _log("open loop: recorded normal torques on the amputee's healthy joints")
    stages["open_loop"] = open_loop(r_normal, amputee, settings.final_stop, out / "open_loop")
    rows.append(comparison.row("SACH, open loop (normal run's torques)", "open loop", SACH.key, stages["open_loop"]["summary"],
                               "open_loop"))  # fmt: skip

    _log("open loop: the amputee stride's own torques, no feedback")
    stages["open_loop_own"] = open_loop_own(amputee, settings.final_stop, out / "open_loop_own")
    rows.append(
        comparison.row("SACH, open loop (own stride's torques)", "open loop", SACH.key,
                       stages["open_loop_own"]["summary"], "open_loop_own")
    )  # fmt: skip

    study["comparison"] = {"rows": rows}
    fig = feet_figure(run_dirs, [r for r in rows if r["label"] in run_dirs], out / "comparison" / "feet.png")
    study["comparison"]["figure"] = str(fig.relative_to(out))
    (out / "comparison" / "comparison.md").write_text(comparison.markdown(rows))
    study["results"] = {
        "normal": {**_brief(s_normal), "figures": s_normal.get("figures")},
        **{
            k: {**_brief(s), "figures": s.get("figures"), "prosthetic_ankle_work": s.get("ankle_work")}
            for k, s in finals.items()
            if k != "normal"
        },
    }
    study["results"]["amputee"] = study["results"][SACH.key]  # the paper's amputee: the SACH
    ga = ("normal_gains", *(f.key for f in FEET))  # the own-gait feet share the parameter names of a foot
    study["optimised_parameters"] = {k: v for st in ga for k, v in stages[st]["variables"].items()}
    study["at_bound"] = {st: stages[st]["at_bound"] for st in (*ga, *(f.key for f in OWN_GAIT_FEET))}
    study["wall_time_s"] = time.perf_counter() - t_start
    study["targets"] = targets(study)
    from pyorchestrate.report.html import provenance

    study["provenance"] = provenance(finals[SACH.key], seed=seed)
    (out / "study.json").write_text(json.dumps(plain(study), indent=2) + "\n")
    write_study_report(out, study)
    _log(f"study done in {study['wall_time_s']:.0f} s -> {out}/report.html")
    return study


def own_gait(foot, out: Path, settings: Settings) -> tuple[Path, dict]:
    """The amputee's gait synthesised with `foot` in the optimal control (pyorchestrate.gait.synthesize, the
    study's subject and speed); returns its system and what the stage reports (gates, timing)."""
    from pyorchestrate.gait import GaitSpec, synthesize
    from pyorchestrate.gait.system import foot_prosthesis

    _log(f"gait synthesised with the {foot.label.split(',')[0]} in the dynamics")
    spec = GaitSpec(speed=3.0, amputation="right", foot=foot.fmu, prosthesis=foot_prosthesis(foot.fmu),
                    check_time=settings.final_stop)  # fmt: skip
    res = synthesize(spec, out, figures=False, log=lambda m: None)
    failed = [g.as_dict() for g in res.gates if not g.ok]
    return res.system, {
        "system": str(res.system.relative_to(out.parent)),
        "gates_passed": res.passed,
        "failed_gates": failed,
        "timing_s": res.report.get("timing_s"),
    }


def paper_mode(normal: dict[str, float], amputee: dict[str, float], stop: float, out: Path) -> dict:
    """The amputee body with the normal runner's controller on the healthy joints (pyorchestrate.study.modes):
    how far it runs, and the torque its healthy joints applied beyond the normal runner's feed-forward."""
    from pyorchestrate.study import modes

    params = modes.paper_parameters(normal, amputee)
    r = simulate("amputee_right", params, stop)
    s = save_run(r, out)
    extra = modes.feedback_torque(r, s, params)
    verdict = (
        f"fell at t={s['fall_time']:.2f} s after {s.get('strides')} strides" if s.get("fell")
        else f"ran {s.get('strides')} strides"
    )  # fmt: skip
    return {
        "summary": s,
        "verdict": verdict,
        "extra_torque": extra,
        "note": "healthy joints: the normal runner's feed-forward, references, PD gains, trunk law and clock; "
        "the extra torque is what the feedback applied beyond that feed-forward, strides after the first "
        "(up to the last strike before a fall)",
    }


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
        return {"skipped": "the normal run did not record body.tauApplied", "summary": {}}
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
        verdict = f"fell at t={b['fall_time_s']:.2f} s after {b['strides']} strides ({b['fall_reason']})"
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
    return {**b, "summary": s, "joints_open_loop": joints, "verdict": verdict, "note": note}


def open_loop_own(amputee: dict[str, float], stop: float, out: Path) -> dict:
    """The amputee's own synthesised stride torques (dynamically consistent for its body: the controller's
    feed-forward) with every gain, the trunk law and the clock's phase lock off: how long it stays up."""
    p = dict(amputee)
    for j in range(1, 7):
        p[f"controller.K[{j}]"] = 0.0
        p[f"controller.C[{j}]"] = 0.0
    p.update({"controller.trunkEnable": 0.0, "controller.kPhase": 0.0})
    s = save_run(simulate("amputee_right", p, stop), out, figures=False)
    verdict = (
        f"fell at t={s['fall_time']:.2f} s after {s.get('strides')} strides ({s.get('fall_reason')})"
        if s.get("fell")
        else f"ran {s.get('strides')} strides"
    )
    note = (
        "healthy joints: the synthesised stride's feed-forward only (K = C = 0, no trunk law, no phase lock)"
    )
    return {"summary": s, "verdict": verdict, "note": note}


#: what the study must show, each (label, limit text)
TARGET_LABELS = {
    "normal_strides_ge_20": "normal runner: at least 20 strides, no fall",
    "normal_tracking_rms_le_3deg": "normal runner: tracking RMS ≤ 3° (clock-aligned, tracked segments)",
    "normal_residual_peak_le_10pct_bw": "normal runner: residual force peak ≤ 10 % BW",
    "every_foot_gait_passed": "every foot: gait passed (no fall, no double contact, no external help, "
    "intact vGRF ≤ 3.2 BW)",
    "every_foot_intact_grf_le_3p2bw": "every foot: intact-side vGRF peak ≤ 3.2 BW",
    "sach_ankle_rms_le_5deg": "SACH: prosthetic ankle RMS ≤ 5° (Eq. 7)",
    "sach_stance_range_le_20deg": "SACH: prosthetic ankle stance range ≤ 20°",
    "powered_ankle_rms_le_3deg": "powered ankle: prosthetic ankle RMS ≤ 3° (Eq. 7)",
    "powered_net_work_positive": "powered ankle: positive net ankle work per stride",
    "reproduce_le_10min": "the whole study within 10 minutes",
}


def targets(study: dict) -> dict[str, Any]:
    """The study's targets against what it measured: {key: {label, value, met}}."""
    from pyorchestrate.study.feet import FEET

    res = study["results"]
    n = res["normal"]
    rows = {r["foot"]: r for r in study["comparison"]["rows"] if r["mode"] == "ocp"}

    def chk(key: str, value, ok) -> tuple[str, dict]:
        return key, {
            "label": TARGET_LABELS[key],
            "value": value,
            "met": bool(ok) if value is not None else False,
        }

    feet = [rows[f.key] for f in FEET if f.key in rows]
    intact = [r["intact_grf_peak_bw"] for r in feet]
    sach, powered = rows.get("sach", {}), rows.get("powered", {})
    net = (powered.get("ankle_work") or {}).get("net_J_per_stride")
    t = [
        chk("normal_strides_ge_20", n["strides"], n["strides"] is not None and n["strides"] >= 20 and not n["fell"]),
        chk("normal_tracking_rms_le_3deg", n["tracking_rms_deg"], n["tracking_rms_deg"] is not None and n["tracking_rms_deg"] <= 3.0),
        chk("normal_residual_peak_le_10pct_bw", n["residual_peak_bw"], n["residual_peak_bw"] is not None and n["residual_peak_bw"] <= 0.10),
        chk("every_foot_gait_passed", ", ".join(f"{r['foot']}: {r['gait_verdict']}" for r in feet), all(not r["failed"] for r in feet)),
        chk("every_foot_intact_grf_le_3p2bw", max((v for v in intact if v is not None), default=None), all(v is not None and v <= 3.2 for v in intact)),
        chk("sach_ankle_rms_le_5deg", sach.get("ankle_rms_deg"), (sach.get("ankle_rms_deg") or 99) <= 5.0),
        chk("sach_stance_range_le_20deg", sach.get("ankle_stance_range_deg"), (sach.get("ankle_stance_range_deg") or 99) <= 20.0),
        chk("powered_ankle_rms_le_3deg", powered.get("ankle_rms_deg"), (powered.get("ankle_rms_deg") or 99) <= 3.0),
        chk("powered_net_work_positive", net, net is not None and net > 0),
        chk("reproduce_le_10min", study.get("wall_time_s"), (study.get("wall_time_s") or 1e9) <= 600),
    ]  # fmt: skip
    return dict(t)


def write_study_report(out: Path, study: dict) -> Path:
    """One self-contained HTML page with the figures and tables of the study."""
    from pyorchestrate.study.report import write

    return write(out, study)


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
