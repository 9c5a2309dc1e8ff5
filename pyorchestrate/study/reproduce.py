"""`pyorchestrate reproduce`: every stage of the study into one folder (see pyorchestrate.study), its
study.json and report.html."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyorchestrate.errors import UserError
from pyorchestrate.plain import plain
from pyorchestrate.study.gates import validity_gate
from pyorchestrate.study.runs import (
    FULL,
    QUICK,
    Settings,
    base_parameters,
    brief,
    log,
    save_run,
    shipped_scenario,
    simulate,
)
from pyorchestrate.study.stages import (
    open_loop,
    open_loop_own,
    optimise,
    own_gait,
    paper_mode,
    study_scenario,
)
from pyorchestrate.study.targets import targets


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


@dataclass
class _Study:
    """What the stages of one study share: the output folder, sizes, seed, study.json's content so far,
    the timer, and the comparison rows with their run folders."""

    out: Path
    settings: Settings
    seed: int
    doc: dict[str, Any]
    t_start: float
    rows: list[dict[str, Any]] = field(default_factory=list)
    run_dirs: dict[str, Path] = field(default_factory=dict)

    @property
    def stages(self) -> dict[str, Any]:
        return self.doc["stages"]

    def ga_stage(self, stage: str, gate: str, scenario: str, system, base: dict[str, float], replace=None):
        """GA over the scenario's variables from `base`, then its validity gate; the best parameters."""
        t0 = time.perf_counter()
        st = self.settings
        sc = study_scenario(shipped_scenario(scenario), base, st, self.seed, st.opt_stop)
        if isinstance(system, Path):  # a system the study synthesised, instead of the scenario's own
            sc = sc.replace(system=system)
        res = optimise(stage, sc, self.out / stage)
        self.stages[stage] = {
            "variables": {k: res.parameters[k] for k in sc.names},
            "bounds": {v.name: [v.lower, v.upper] for v in sc.variables},
            "start": {k: base.get(k) for k in sc.names},
            "at_bound": res.at_bound,
            "objective": {"f": res.f, "status": res.status, "weights": dict(sc.weights)},
            "wall_time_s": time.perf_counter() - t0,
        }
        log(f"{gate}: half internal step, longer horizon")
        self.stages[gate] = validity_gate(system, res.parameters, st.gate_stop, replace=replace)
        return res.parameters


def _start(out: str | Path, quick: bool, seed: int, workers: int | None) -> _Study:
    """A new study in `out` (refused when it is not empty: nothing is overwritten)."""
    settings = QUICK if quick else FULL
    if workers is not None:
        settings = Settings(**{**settings.__dict__, "workers": workers})
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise UserError(
            f"--out {out}: exists and is not empty; choose a new directory (nothing is overwritten)"
        )
    out.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {"quick": quick, "seed": seed, "settings": settings.__dict__, "stages": {}}
    return _Study(out, settings, seed, doc, time.perf_counter())


def _ga_stages(sd: _Study) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, Path]]:
    """Stages 1-4: the normal gains (Eq. 4), each foot's GA under the optimised gains, and the feet on their
    own synthesised gait; returns the normal parameters, each foot's and the own-gait systems."""
    from pyorchestrate.study.feet import FEET, OWN_GAIT_FEET

    normal = sd.ga_stage("normal_gains", "normal_gate", "normal_gains.toml", "normal", base_parameters(None))
    gains = {
        k: v
        for k, v in normal.items()
        if k.startswith(("controller.K[", "controller.C[")) and not k.endswith("[3]")
    }
    amputee_base = {**base_parameters("right"), **gains}
    feet: dict[str, dict[str, float]] = {}
    for foot in FEET:
        feet[foot.key] = sd.ga_stage(
            foot.key, f"{foot.key}_gate", foot.scenario, "amputee_right", foot.parameters(amputee_base),
            replace=foot.replace(),
        )  # fmt: skip
    own_systems: dict[str, Path] = {}
    for foot in OWN_GAIT_FEET:
        own_systems[foot.key], sd.stages[f"gait_{foot.key}"] = own_gait(
            foot, sd.out / f"gait_{foot.key}", sd.settings
        )
        feet[foot.key] = sd.ga_stage(
            foot.key, f"{foot.key}_gate", foot.scenario, own_systems[foot.key], {}, replace=foot.replace()
        )
    return normal, feet, own_systems


def _sensitivity(sd: _Study, amputee: dict[str, float]) -> None:
    """Stage 5: the SACH stiffness scaled by each factor (Fig. 9) with the whole-body effects."""
    from pyorchestrate.optimize.scenario import load_scenario
    from pyorchestrate.report.opt_plots import sensitivity_figure
    from pyorchestrate.study import comparison
    from pyorchestrate.study.feet import SACH
    from pyorchestrate.study.sensitivity import FIG9

    sens = load_scenario(shipped_scenario("sensitivity.toml")).sweep
    factors = list(sens.factors) if sens else [0.8, 1.0, 1.2]
    names = list(sens.parameters) if sens else ["sach.acoef", "sach.bcoef", "sach.ccoef"]
    sens_dirs, sens_rows = {}, []
    for f in factors:
        p = dict(amputee)
        p.update({n: amputee[n] * f for n in names if n in amputee})
        label = f"x{f:g}"
        log(f"sensitivity {label}")
        r = simulate("amputee_right", p, sd.settings.final_stop)
        d = sd.out / "sensitivity" / label
        s = save_run(r, d, figures=False)
        sens_dirs[f"stiffness {label}"] = d  # the figure marks a failed run itself
        sens_rows.append(
            comparison.row(f"stiffness {label}", "ocp", SACH.key, s, str(d.relative_to(sd.out)), factor=f)
        )
    fig9 = sensitivity_figure(sens_dirs, sd.out / "sensitivity" / FIG9)
    sd.stages["sensitivity"] = {
        "parameters": names,
        "runs": sens_rows,
        "figure": str(fig9.relative_to(sd.out)),
    }


def _final_runs(sd: _Study, normal, feet, own_systems) -> tuple[Any, dict[str, dict]]:
    """Stage 6: the final runs with every figure (the normal run first: the open loop replays its torques);
    returns the normal run and every final run's summary."""
    from pyorchestrate.study import comparison
    from pyorchestrate.study.feet import FEET, OWN_GAIT_FEET, SACH

    log("final runs with figures")
    st = sd.settings
    r_normal = simulate("normal", normal, st.final_stop)
    s_normal = save_run(r_normal, sd.out / "runs" / "normal", gif=st.gif)
    finals = {"normal": s_normal}
    sd.rows.append(comparison.row("normal runner", "normal", "", s_normal, "runs/normal"))
    sd.run_dirs["normal runner"] = sd.out / "runs" / "normal"
    for foot in (*FEET, *OWN_GAIT_FEET):
        log(f"final run: {foot.label}")
        system = own_systems.get(foot.key, "amputee_right")
        r = simulate(system, feet[foot.key], st.final_stop, replace=foot.replace())
        d = sd.out / "runs" / foot.key
        finals[foot.key] = save_run(r, d, gif=st.gif and foot is SACH)
        mode = "own gait" if foot.own_gait else "ocp"
        sd.rows.append(comparison.row(foot.label, mode, foot.key, finals[foot.key], f"runs/{foot.key}"))
        sd.run_dirs[foot.label] = d
    return r_normal, finals


def _modes(sd: _Study, normal, amputee, r_normal, s_normal) -> None:
    """Stages 7-8: the paper's mode (the normal runner's torques and gains on the healthy joints) and the
    open loops (recorded torques replayed without feedback)."""
    from pyorchestrate.study import comparison, modes
    from pyorchestrate.study.feet import SACH

    stop, stages = sd.settings.final_stop, sd.stages
    log("paper's mode: the normal runner's torques and gains on the amputee's healthy joints")
    stages["paper_mode"] = paper_mode(normal, amputee, stop, sd.out / "runs" / "paper_mode")
    # the normal runner's own feedback, for scale
    stages["paper_mode"]["normal_extra_torque"] = modes.feedback_torque(r_normal, s_normal, normal)
    sd.rows.append(comparison.row("SACH, paper's mode", "paper", SACH.key, stages["paper_mode"]["summary"],
                                  "runs/paper_mode"))  # fmt: skip
    sd.run_dirs["SACH, paper's mode"] = sd.out / "runs" / "paper_mode"
    stages["ocp_feedforward_vs_normal"] = modes.feedforward_difference(
        normal, amputee, modes.mass_of(s_normal)
    )
    log("open loop: recorded normal torques on the amputee's healthy joints")
    stages["open_loop"] = open_loop(r_normal, amputee, stop, sd.out / "open_loop")
    sd.rows.append(comparison.row("SACH, open loop (normal run's torques)", "open loop", SACH.key,
                                  stages["open_loop"]["summary"], "open_loop"))  # fmt: skip
    log("open loop: the amputee stride's own torques, no feedback")
    stages["open_loop_own"] = open_loop_own(amputee, stop, sd.out / "open_loop_own")
    sd.rows.append(comparison.row("SACH, open loop (own stride's torques)", "open loop", SACH.key,
                                  stages["open_loop_own"]["summary"], "open_loop_own"))  # fmt: skip


def _finish(sd: _Study, finals: dict[str, dict]) -> dict[str, Any]:
    """The comparison (feet.png, comparison.md), the results, targets and provenance; study.json and
    report.html."""
    from pyorchestrate.report.comparison import feet_figure
    from pyorchestrate.report.html import provenance
    from pyorchestrate.study import comparison
    from pyorchestrate.study.feet import FEET, OWN_GAIT_FEET, SACH

    out, study, stages, rows = sd.out, sd.doc, sd.stages, sd.rows
    study["comparison"] = {"rows": rows}
    fig = feet_figure(
        sd.run_dirs, [r for r in rows if r["label"] in sd.run_dirs], out / "comparison" / "feet.png"
    )
    study["comparison"]["figure"] = str(fig.relative_to(out))
    (out / "comparison" / "comparison.md").write_text(comparison.markdown(rows))
    s_normal = finals["normal"]
    study["results"] = {
        "normal": {**brief(s_normal), "figures": s_normal.get("figures")},
        **{
            k: {**brief(s), "figures": s.get("figures"), "prosthetic_ankle_work": s.get("ankle_work")}
            for k, s in finals.items()
            if k != "normal"
        },
    }
    study["results"]["amputee"] = study["results"][SACH.key]  # the paper's amputee: the SACH
    ga = ("normal_gains", *(f.key for f in FEET))  # the own-gait feet share the parameter names of a foot
    study["optimised_parameters"] = {k: v for st in ga for k, v in stages[st]["variables"].items()}
    study["at_bound"] = {st: stages[st]["at_bound"] for st in (*ga, *(f.key for f in OWN_GAIT_FEET))}
    study["wall_time_s"] = time.perf_counter() - sd.t_start
    study["targets"] = targets(study)
    study["provenance"] = provenance(finals[SACH.key], seed=sd.seed)
    (out / "study.json").write_text(json.dumps(plain(study), indent=2) + "\n")
    write_study_report(out, study)
    log(f"study done in {study['wall_time_s']:.0f} s -> {out}/report.html")
    return study


def _reproduce(out: str | Path, quick: bool, seed: int, workers: int | None) -> dict[str, Any]:
    from pyorchestrate.study.feet import SACH

    sd = _start(out, quick, seed, workers)
    normal, feet, own_systems = _ga_stages(sd)
    amputee = feet[SACH.key]
    _sensitivity(sd, amputee)
    r_normal, finals = _final_runs(sd, normal, feet, own_systems)
    _modes(sd, normal, amputee, r_normal, finals["normal"])
    return _finish(sd, finals)


def write_study_report(out: Path, study: dict) -> Path:
    """One self-contained HTML page with the figures and tables of the study."""
    from pyorchestrate.study.report import write

    return write(out, study)
