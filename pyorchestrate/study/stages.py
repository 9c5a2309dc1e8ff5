"""The study's stages apart from the pipeline: a GA stage (`study_scenario`, `optimise`), a gait synthesised
with a foot in the dynamics (`own_gait`), the paper's mode and the two open loops."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate.running.gates import gait_lost
from pyorchestrate.running.schema import lookup
from pyorchestrate.study.runs import Settings, brief, log, save_run, simulate, system_path


def study_scenario(path: Path, parameters: dict[str, float], settings: Settings, seed: int, stop: float):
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
    log(f"{name}: GA over {', '.join(scenario.names)} ({a.pop_size} x {a.n_gen})")

    def echo(msg: str) -> None:
        if msg.lstrip().startswith(("ga ", "pattern ", "warning")):
            log(f"{name}: {msg.strip()}")

    res = optimize(scenario, out, progress=False, echo=echo)
    log(f"{name}: best F = {res.f:.6g} ({res.status}), {res.counts}")
    best = dict(scenario.parameters)
    best.update(res.parameters)
    return StageResult(best, list(res.at_bound), float(res.f), res.status)


def own_gait(foot, out: Path, settings: Settings) -> tuple[Path, dict]:
    """The amputee's gait synthesised with `foot` in the optimal control (pyorchestrate.gait.synthesize, the
    study's subject and speed); returns its system and what the stage reports (gates, timing)."""
    from pyorchestrate.gait import GaitSpec, synthesize
    from pyorchestrate.gait.system import foot_prosthesis

    log(f"gait synthesised with the {foot.label.split(',')[0]} in the dynamics")
    spec = GaitSpec(speed=3.0, amputation="right", foot=foot.fmu, prosthesis=foot_prosthesis(foot.fmu),
                    check_time=settings.final_stop, robustness=settings.perturbed_runs)  # fmt: skip
    res = synthesize(spec, out, figures=False, log=lambda m: None)
    failed = [g.as_dict() for g in res.gates if not g.ok]
    return res.system, {
        "system": str(res.system.relative_to(out.parent)),
        "gates_passed": res.passed,
        "failed_gates": failed,
        "timing_s": res.report.get("timing_s"),
        "perturbed_runs": (
            {k: res.report["perturbed_runs"][k] for k in ("runs", "passed")}
            if res.report.get("perturbed_runs")
            else "not run (the quick study skips them)"
        ),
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
    b = brief(s)
    if b["fell"]:
        verdict = f"fell at t={b['fall_time']:.2f} s after {b['strides']} strides ({b['fall_reason']})"
    elif b["status"] == "failed":
        verdict = f"the simulation failed at t={b['end_time']:.2f} s ({s.get('error')})"
    elif gait_lost(b):
        verdict = (
            f"the legs leave the gait (tracking RMS {lookup(b, 'tracking_rms_deg.overall'):.0f} deg, vGRF peak "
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
