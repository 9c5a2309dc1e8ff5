"""Dynamically consistent running for a subject, a speed and gait data (`pyorchestrate gait`).

1. The stride: tracking optimal control on the Body's own equations (`pyorchestrate.ocp`), one periodic
   stride, joint torques as controls and the residual channels driven to zero.
2. The controller: the stride's joint angles and torques as the JointController's references and
   feed-forward, PD around them, the trunk held through the stance hips and a gait clock phase-locked to
   the foot loads; the Body starts in the stride's state. The residual unit only measures.
3. The check: 16 s of closed-loop co-simulation through the master; every gate of the running layer
   (`pyorchestrate.running.gates`) against the data, and the optimal-control solution's own gates.
4. The output: DIR/<name>.ssd with its .ssv files (runnable with `pyorchestrate run`), DIR/gait.json
   (what was solved, every gate with value, limit and pass), DIR/stride.npz, DIR/check/ (the check run
   with its figures) and DIR/gait.html (a page of figures).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate import outdir, progress, resources
from pyorchestrate.data.reference import STANCE_THRESHOLD_BW
from pyorchestrate.errors import UserError
from pyorchestrate.gait.closedloop import (
    PHASE_GAINS,
    TRUNK_SCALES,
    CheckGates,
    Ticker,
    align_strikes,
    check_workers,
    choose_controller,
    choose_on_pushes,
    data_spread,
    ocp_gates,
    run_settings,
)
from pyorchestrate.gait.system import DEFAULT_PROSTHESIS
from pyorchestrate.running.body import G
from pyorchestrate.running.gates import Gate

#: PD gains of the controller for a 70 kg, 1.75 m runner (hip, knee, ankle; both legs), scaled by
#: mass × height for other subjects; the trunk law's gains and the gait clock's phase-locking gain
K_REF = (750.0, 750.0, 400.0)
C_REF = (42.0, 42.0, 21.0)
K_TRUNK_REF, D_TRUNK_REF = 450.0, 40.0
K_PHASE = 0.05
#: foot load (BW) at which the controller counts a foot fully in stance
LOAD_FULL_BW = 0.15
REF_MASS_HEIGHT = 70.0 * 1.75
#: vertical force (BW) below which the data's foot is off the ground (the one stance threshold)
STANCE_BW = STANCE_THRESHOLD_BW


@dataclass
class GaitSpec:
    """What to synthesise: a subject (mass, height, sex or a subject file), a speed, optional gait data."""

    speed: float | None = None
    mass: float = 70.0
    height: float = 1.75
    sex: str = "male"
    subject_file: str | None = None
    data: str | None = None
    #: the stride time [s] of `data` when its header has none (None: the spatiotemporal table at its speed)
    stride_time: float | None = None
    amputation: str | None = None
    name: str | None = None
    nodes: int = 100
    check_time: float = 16.0
    step: float = 1e-3
    prosthesis: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_PROSTHESIS))
    #: the amputee's foot unit, in the optimal control's dynamics and in the system (ocp.PASSIVE_FEET);
    #: `prosthesis` holds its sach.* parameters (and the lock's)
    foot: str = "SACHSpring"
    #: worker processes for the independent check runs (None: the free cores; 1: in this process)
    workers: int | None = None
    #: run the written system perturbed (pushes, start speed, masses, ground: `gait.robustness`)
    robustness: bool = True

    def system_name(self) -> str:
        return self.name or (f"amputee_{self.amputation}" if self.amputation else "normal")


@dataclass
class GaitResult:
    system: Path
    report: dict[str, Any]
    gates: list[Gate]

    @property
    def passed(self) -> bool:
        """Every gating gate passed."""
        return all(g.ok for g in self.gates)


def _log(msg: str) -> None:
    """A stage line (--quiet hides it)."""
    progress.say(progress.stamped(msg))


def subject(spec: GaitSpec):
    """The de Leva subject of the spec (from the subject file if given)."""
    from pyorchestrate.data.anthropometry import load_subject_file, subject_parameters

    if spec.subject_file:
        s = load_subject_file(spec.subject_file)
        if spec.amputation and s.amputation != spec.amputation:
            s = subject_parameters(s.mass, s.height, s.sex, spec.amputation)
        return s
    return subject_parameters(spec.mass, spec.height, spec.sex, spec.amputation)


def shipped_trunk(speed: float):
    """The shipped data's cycle at `speed` (clipped to the speeds they cover), for a file without a trunk
    angle."""
    from pyorchestrate.data.reference import SPEED_RANGE, quiet_cycle

    return quiet_cycle(float(np.clip(speed, *SPEED_RANGE)))


def similarity(subj) -> float:
    """The subject's leg length over the data's runners' (`anthropometry.leg_length`; the de Leva male of the
    data's mean stature, 1.77 m: ten male runners): the L ratio of dynamic similarity by which the shipped
    data are scaled to the subject. Leg, not stature: a woman's de Leva leg is 5.7 % shorter for her
    stature than a man's, and stature scaling gave her a man's stride on shorter legs (docs/gait.md)."""
    from pyorchestrate.data.anthropometry import leg_length, subject_parameters
    from pyorchestrate.data.reference import DEFAULT_SUBJECT

    data = subject_parameters(**DEFAULT_SUBJECT).parameters
    return leg_length(subj.parameters) / leg_length(data)


def reference_cycle(spec: GaitSpec, scale: float):
    """The gait data to track: the user's cycle CSV as it is, or the shipped data scaled to the subject by
    dynamic similarity (equal Froude number v² / (g L), L the leg length, `scale` = L / L_data from
    `similarity`): the curve shapes and stride time of the data's runners at v·sqrt(1 / scale), the stride
    time then × sqrt(scale) (Alexander & Jayes 1983). A 1.60 m woman at 3 m/s (legs 0.807 m against the
    data's 0.946 m) thus gets 0.651 s strides instead of 0.716 s."""
    import dataclasses
    import warnings

    from pyorchestrate.data.gaitdata import load_cycle
    from pyorchestrate.data.reference import interpolate_cycle

    if (
        spec.data
    ):  # a file without a stride time gets the spatiotemporal table's at its speed (a note says so)
        from pyorchestrate.data.reference import stride_time_at

        return load_cycle(
            spec.data, speed=spec.speed, stride_time=spec.stride_time, stride_time_for_speed=stride_time_at,
            trunk_for_speed=shipped_trunk,
        )  # fmt: skip
    if spec.stride_time is not None:
        raise UserError("gait: --stride-time: only with --data (the shipped data carry their stride time)")
    if spec.speed is None:
        raise UserError("gait: --speed: expected a running speed in m/s (or --data with a speed_ms header)")
    from pyorchestrate.data.reference import SPEED_RANGE

    ratio = scale
    v_equal = float(spec.speed) / math.sqrt(ratio)
    v_data = float(np.clip(v_equal, *SPEED_RANGE))  # the data's speeds end there
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cycle = interpolate_cycle(v_data)
    notes = [*cycle.notes, *(str(w.message) for w in caught)]
    if v_data != v_equal:
        notes.append(
            f"the equal-Froude data speed {v_equal:.3f} m/s is outside the data's {SPEED_RANGE[0]:g}-{SPEED_RANGE[1]:g} m/s: {v_data:g} m/s used"
        )
    if abs(ratio - 1.0) > 1e-9:
        notes.append(
            f"data scaled by equal Froude number to legs {ratio:.4f} × the data runners' (hip to sole): shapes at "
            f"{v_data:.3f} m/s, stride time {cycle.stride_time:.4f} s × {math.sqrt(ratio):.4f}"
        )
    return dataclasses.replace(
        cycle, speed=float(spec.speed), stride_time=cycle.stride_time * math.sqrt(ratio), notes=notes
    )


def stance_centre_phase(sol, side: int, load_full: float) -> float:
    """Gait phase ψ (rad) at which the controller's clock sees the middle of one foot's stance in the
    stride: the circular mean of ψ = 2π t / T weighted by the controller's stance weight of that foot's
    load (where its phase-locking is at rest)."""
    f = (sol.grfR if side == 0 else sol.grfL)[:, 1]
    x = np.clip(f / load_full, 0.0, 1.0)
    w = x * x * (3 - 2 * x)
    ang = 2 * math.pi * sol.t / sol.stride_time
    return float(np.mod(np.angle(np.sum(w * np.exp(1j * ang))), 2 * math.pi))


def _is_joint(key: str, joint: int, names: tuple[str, ...]) -> bool:
    """Whether `key` is controller.<name>[joint] or controller.<name>[joint,n] for one of `names`."""
    base, _, idx = key.partition("[")
    return base in {f"controller.{n}" for n in names} and idx.split(",")[0].rstrip("]") == str(joint)


def strike_time(sol, side: int = 0) -> float:
    """Time (s) in the stride at which the right (side 0) or left (1) foot touches down (its vertical force
    rises from 0, the Body's contact flag), interpolated between the nodes."""
    f = (sol.grfR if side == 0 else sol.grfL)[:, 1]
    n = f.size
    rises = [k for k in range(n) if f[k] > 0 and f[k - 1] <= 0]
    if not rises:
        raise UserError(f"gait: the optimal-control stride has no {('right', 'left')[side]} foot strike")
    k = rises[0]
    h = sol.stride_time / n
    f1, f2 = f[k], f[(k + 1) % n]
    back = h * f1 / (f2 - f1) if f2 > f1 else 0.0  # the force rises about linearly after touch-down
    return float((sol.t[k] - min(back, h)) % sol.stride_time)


def retimed(sol, t0: float):
    """The stride with its clock starting at t0 (the references' phase 0 at the right strike): node times
    t - t0 (mod T), same samples."""
    import dataclasses

    return dataclasses.replace(sol, t=np.mod(sol.t - t0, sol.stride_time))


def start_state(sol, t0: float) -> dict[str, float]:
    """body.q[i], body.qd[i] at stride time t0 (periodic linear interpolation; x_hip = 0)."""
    tt = np.r_[sol.t, sol.stride_time]
    out: dict[str, float] = {}
    for name, arr in (("q", sol.q), ("qd", sol.qd)):
        ext = np.vstack([arr, arr[:1]])
        if name == "q":
            ext[-1, 0] = arr[0, 0] + sol.speed * sol.stride_time
        for i in range(arr.shape[1]):
            out[f"body.{name}[{i + 1}]"] = float(np.interp(t0, tt, ext[:, i]))
    out["body.q[1]"] = 0.0
    return out


def controller_parameters(sol, export: Mapping[str, float], mass: float, height: float) -> dict[str, float]:
    """The exported references and feed-forward with the PD, trunk and gait-clock settings."""
    p = {k: v for k, v in export.items() if k.startswith("controller.")}
    s = mass * height / REF_MASS_HEIGHT
    for leg in (0, 3):
        for j in range(3):
            p[f"controller.K[{leg + j + 1}]"] = K_REF[j] * s
            p[f"controller.C[{leg + j + 1}]"] = C_REF[j] * s
    p["controller.trunkEnable"] = 1.0
    p["controller.kTrunk"] = K_TRUNK_REF * s
    p["controller.dTrunk"] = D_TRUNK_REF * s
    p["controller.kPhase"] = K_PHASE
    p["controller.loadFull"] = LOAD_FULL_BW * mass * G
    p["controller.psiStanceR"] = stance_centre_phase(sol, 0, p["controller.loadFull"])
    p["controller.psiStanceL"] = stance_centre_phase(sol, 1, p["controller.loadFull"])
    return p


def system_parameters(spec: GaitSpec, sol, export: Mapping[str, float], subj) -> dict[str, float]:
    """Every parameter of the runner's system: the Body (subject, contact, start state, integration),
    the controller, the residual unit (measuring only, with the stride's references for its outputs) and
    the prosthesis."""
    from pyorchestrate.data.fourier import RESIDUAL_ORDER
    from pyorchestrate.gait.system import BODY_INTEGRATION, RESIDUAL_OFF

    p: dict[str, float] = {f"body.{k}": float(v) for k, v in sol.body.items() if k not in ("g",)}
    p.update({k: v for k, v in export.items() if k.startswith("body.")})
    p.update({f"body.{k}": v for k, v in BODY_INTEGRATION.items()})
    p.update(controller_parameters(sol, export, sol.mass, subj.height))
    p.update({f"residual.{k}": v for k, v in RESIDUAL_OFF.items()})
    p["residual.vRef"] = float(sol.speed)
    p["residual.omega"] = 2 * math.pi / sol.stride_time
    p["residual.phase"] = 0.0
    n_h = range(
        1, RESIDUAL_ORDER + 1
    )  # the residual's trunk reference: the first harmonics of the controller's
    for k in ("phi0", *(f"phia[{n}]" for n in n_h), *(f"phib[{n}]" for n in n_h)):
        p[f"residual.{k}"] = export[f"controller.{k}"]
    if spec.amputation:
        p.update(spec.prosthesis)
    return p


def data_targets(cycle, speed: float, scale: float = 1.0) -> tuple[dict[str, Any], list[str]]:
    """The data's vGRF peak, toe-off and stride time with their SDs, and each angle curve's spread
    (`closedloop.data_spread`), for the gates (SDs missing from the data come from the spatiotemporal table
    at this speed, which is said)."""
    from pyorchestrate.data.gaitdata import spatiotemporal_table

    notes: list[str] = []
    out: dict[str, Any] = {}
    table = spatiotemporal_table()
    # the table's runners at the same Froude number (see reference_cycle); its SDs scale like the means
    sp = float(
        np.clip(
            speed / math.sqrt(scale),
            table["speed_ms"].min(),
            table["speed_ms"].max(),
        )
    )

    def tab(col: str) -> float:
        return float(np.interp(sp, table["speed_ms"], table[col]))

    out["angles_rms_limit_deg"] = data_spread(cycle)  # how far each angle curve may be from the data's mean
    out["stride_time_mean"] = float(cycle.stride_time)
    out["stride_time_sd"] = tab("stride_time_sd") * math.sqrt(scale)
    # stride length ∝ L at equal Froude number: the pace gate of every run of the written system reads it
    out["stride_length_mean"] = tab("stride_length_m") * scale
    out["stride_length_sd"] = tab("stride_length_sd") * scale
    notes.append(f"stride time SD {out['stride_time_sd']:.3f} s from the spatiotemporal table at {sp:g} m/s")
    vg = cycle.mean.get("vgrf")
    if vg is None:
        notes.append("the data have no vertical GRF: no ground-force or toe-off gates against them")
        return out, notes
    pct = np.asarray(cycle.pct, dtype=float)
    on = vg > STANCE_BW
    off = np.flatnonzero(~on & (pct > 5))
    toe = float(pct[off[0]]) if off.size else float(pct[-1])
    out["toe_off_pct_mean"] = toe
    out["toe_off_pct_sd"] = tab("toe_off_sd")
    notes.append(f"toe-off SD {out['toe_off_pct_sd']:.2f} % from the spatiotemporal table at {sp:g} m/s")
    sd = cycle.sd.get("vgrf")
    if sd is None:
        notes.append(
            "the data have no vGRF SD: no vGRF band against them (the stance foot check uses the shipped stance data)"
        )
        return out, notes
    i = int(np.argmax(vg))
    out["vgrf_peak_mean"], out["vgrf_peak_sd"] = float(vg[i]), float(sd[i])
    return out, notes


def planned_stride_length(data: Mapping[str, Any]) -> tuple[float, float] | None:
    """(mean, SD) of the stride length the gait was made for (data_targets), for the system's annotation."""
    m, sd = data.get("stride_length_mean"), data.get("stride_length_sd")
    return None if m is None or sd is None else (float(m), float(sd))


def _claim(out: Path, force: bool) -> tuple[outdir.Claim, Path]:
    """Lock `out` (outdir.claim: new, empty, or given with force) and make the staging folder beside it
    (`.NAME.tmp-PID-*`, swept once its process is gone), moved into place at the end."""
    held = outdir.claim(out, force=force)
    try:
        return held, outdir.publish_tempdir(out)
    except OSError as exc:
        held.release()
        raise UserError(f"--out {out}: cannot write there ({exc.strerror})") from None


def solve_strides(spec: GaitSpec, body: Mapping[str, float], cycle, speed: float, log: Callable[[str], None]):
    """The stride of the spec (for an amputee first the same body with a free right ankle: the normal ankle
    the prosthesis is measured against, Eq. 7, and the start of the amputee's solve); returns the free-ankle
    stride (or None), the stride, and every IPOPT attempt of both."""
    from pyorchestrate import ocp

    normal_sol = None
    if spec.amputation:
        normal_sol = ocp.solve_stride(body, cycle, speed=speed, n=spec.nodes, raise_on_failure=False, say=log)
    sol = ocp.solve_stride(
        body, cycle, speed=speed, n=spec.nodes, amputation=spec.amputation,
        prosthesis=dict(spec.prosthesis) if spec.amputation else None, initial=normal_sol,
        foot=spec.foot, raise_on_failure=False, say=log,
    )  # fmt: skip
    attempts = [{**a, "free_ankle": True} for a in normal_sol.diagnostics["attempts"]] if normal_sol else []
    return normal_sol, sol, attempts + sol.diagnostics["attempts"]


def stride_export(sol, normal_sol):
    """The controller export of the stride, its clock starting at the right foot strike (the references' 0 %),
    with the Body's start state there, the strike phases of both feet and, for an amputee, the normal
    ankle as the (undriven) prosthetic ankle's reference."""
    from pyorchestrate import ocp

    t_strike = strike_time(sol)
    export = ocp.controller_export(retimed(sol, t_strike))
    export.parameters.update(start_state(sol, t_strike))
    # where the references put each foot's strike (the running metrics' strike alignment)
    export.parameters["controller.psiStrikeR"] = 0.0
    export.parameters["controller.psiStrikeL"] = float(
        2 * math.pi * ((strike_time(sol, 1) - t_strike) % sol.stride_time) / sol.stride_time
    )
    if normal_sol is not None and normal_sol.success:
        from pyorchestrate.gait.system import PROSTHETIC_ANKLE_JOINT

        normal = ocp.controller_export(retimed(normal_sol, strike_time(normal_sol))).parameters
        ankle = PROSTHETIC_ANKLE_JOINT[sol.amputation]
        export.parameters.update(
            {k: v for k, v in normal.items() if _is_joint(k, ankle, ("a0", "a", "bcoef"))}
        )
    return export


def closed_loop_check(
    ssd: Path,
    stage: Path,
    name: str,
    params: dict,
    fmus: Path,
    spec: GaitSpec,
    check: CheckGates,
    log,
    speed: float,
):
    """Choose the controller settings by closed-loop runs of the written system (`closedloop`), write the
    system with them (`params` updated) and run the final check; returns that run, every try, the wall
    time of all runs and the number of worker processes used."""
    from pyorchestrate.gait.system import write_runner_system
    from pyorchestrate.running import Simulation

    workers = check_workers(spec.workers, len(PHASE_GAINS) * len(TRUNK_SCALES))
    log(f"checking: {spec.check_time:g} s closed loop through the co-simulation master"
        + (f", {workers} workers" if workers > 1 else ""))  # fmt: skip
    tick = Ticker(log)
    t_check = time.perf_counter()
    with Simulation(ssd) as sim:
        chosen, tried = choose_controller(sim, ssd, params, check, log, workers, tick)
        chosen = align_strikes(sim, {**params, **chosen}, chosen, check, tried, log)
        chosen = choose_on_pushes(sim, ssd, params, chosen, check, tried, log, workers, tick)
    params.update(chosen)
    ssd = write_runner_system(
        stage, name, params, fmus, spec.amputation, stop_time=spec.check_time, foot=spec.foot, speed=speed,
        stride_length=planned_stride_length(check.data),
    )  # fmt: skip
    check.per_curve = None  # the final run's own
    with Simulation(ssd) as sim:
        res = sim.run(spec.check_time, spec.step)
        per_curve = check.per_curve
        robust = (perturbed_runs(sim, params, res.summary, check, log, tick, ssd, workers)
                  if spec.robustness else None)  # fmt: skip
        check.per_curve = per_curve
    check_wall = time.perf_counter() - t_check
    return res, tried, check_wall, workers, robust


def perturbed_runs(
    sim, params: Mapping[str, float], summary: Mapping[str, Any], check: CheckGates, log, tick,
    system: Path | None = None, workers: int = 1,
):  # fmt: skip
    """The written system on runs it was not chosen on (`gait.robustness`), each judged by the check run's
    gates (on the check runs' workers when there are several); what gait.json keeps of them."""
    from pyorchestrate.gait import robustness

    todo, notes = robustness.cases(params, summary.get("right_foot_strikes_s") or [])
    log(f"perturbed runs: {len(todo)} (pushes, start speed, masses, ground), none of them chosen on")
    pool = workers if system is not None else 1
    recs = robustness.run_cases(todo, lambda items: run_settings(sim, system, check, items, pool, tick))
    for r in recs:
        log(robustness.describe(r))
    n_ok = sum(r["passed"] for r in recs)
    log(f"perturbed runs: {n_ok} of {len(recs)} pass every gate")
    return {"runs": len(recs), "passed": n_ok, "all_passed": n_ok == len(recs), "cases": recs, "notes": notes}


#: what gait.json keeps of the check run's summary
CHECK_RUN_KEYS = (
    "status", "gait_verdict", "gait_failures", "strides", "strides_left", "double_contacts",
    "contacts_per_stride", "fell", "fall_reason", "tracking_rms_deg", "tracking_rms_strike_deg",
    "ankle_rms_deg", "residual", "grf_peak_bw", "stance_right", "stance_left", "impulse_error_bw",
    "mean_speed_ms", "foot_strike_phase_pct", "foot_strike_phase_pct_left", "wall_time_s",
)  # fmt: skip


def check_run_record(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The check run's summary as gait.json keeps it (CHECK_RUN_KEYS, each stance without its mean curve)."""
    out = {k: summary.get(k) for k in CHECK_RUN_KEYS}
    for st in ("stance_right", "stance_left"):
        if isinstance(out.get(st), dict):
            out[st] = {k: v for k, v in out[st].items() if k != "stance_curve_bw"}
    return out


def synthesize(
    spec: GaitSpec,
    out: str | os.PathLike,
    *,
    force: bool = False,
    fmu_dir: str | os.PathLike | None = None,
    figures: bool = True,
    log: Callable[[str], None] = _log,
) -> GaitResult:
    """Solve, write, check (module docstring); returns the system path, gait.json's content and the gates."""
    from pyorchestrate import ocp
    from pyorchestrate.data.reference import stride_time_at
    from pyorchestrate.gait.system import write_runner_system
    from pyorchestrate.report.hooks import run_figure_hook
    from pyorchestrate.rundir import finite, write_run_dir

    out = Path(out)
    if spec.amputation not in (None, "right", "left"):
        raise UserError(f"gait: --amputation {spec.amputation}: expected right or left (or none)")
    if spec.check_time <= 0 or spec.nodes < 20:
        raise UserError("gait: expected a check time > 0 s and at least 20 nodes")
    fmus = Path(fmu_dir) if fmu_dir is not None else resources.fmu_dir()
    missing = [n for n in ("Body", "JointController", "ResidualUnit") if not (fmus / f"{n}.fmu").exists()]
    if missing:
        raise UserError(f"{fmus}: {', '.join(missing)}.fmu not built (run: pyorchestrate build)")
    subj = subject(spec)
    scale = similarity(subj)
    cycle = reference_cycle(spec, scale)
    speed = float(spec.speed if spec.speed is not None else cycle.speed)
    stride_time_at(speed)  # the running speeds the data and their table cover (the rule of `reference`)
    for note in cycle.notes if spec.data else ():
        log(f"data: {note}")
    name = outdir.plain_name(spec.system_name(), "gait: --name")
    held, stage = _claim(out, force)
    t_all = time.perf_counter()
    try:
        body = dict(subj.parameters, **ocp.DEFAULT_CONTACT)
        log(f"solving the stride: {subj.mass:g} kg, {subj.height:g} m {subj.sex}, {speed:g} m/s, "
            f"{cycle.source}{f', {spec.amputation} below-knee amputee' if spec.amputation else ''}, N = {spec.nodes}")  # fmt: skip
        normal_sol, sol, attempts = solve_strides(spec, body, cycle, speed, log)
        solve_s = sum(a["solve_s"] for a in attempts)  # every attempt of every solve
        val = ocp.validate(sol)
        log(val.summary().splitlines()[0])
        sol.to_npz(stage / "stride.npz")
        export = stride_export(sol, normal_sol)
        params = system_parameters(spec, retimed(sol, strike_time(sol)), export.parameters, subj)
        data, notes = data_targets(cycle, speed, scale)
        for note in sol.diagnostics.get("target_notes", []):  # what the optimal control filled in (the GRF)
            if note not in notes:
                log(f"data: {note}")
                notes.append(note)
        ssd = write_runner_system(
            stage, name, params, fmus, spec.amputation, stop_time=spec.check_time, foot=spec.foot,
            speed=float(sol.speed), stride_length=planned_stride_length(data),
        )  # fmt: skip

        check = CheckGates(ocp_gates(val), data, cycle, spec.amputation, spec.check_time, spec.step)
        res, tried, check_wall, workers, robust = closed_loop_check(
            ssd, stage, name, params, fmus, spec, check, log, float(sol.speed)
        )
        summary = res.summary
        gates = check(res)
        log("writing the check run" + (" and its figures" if figures else ""))
        write_run_dir(res, stage / "check", figures=run_figure_hook(figures, gif=False), extra={"gait": True})
        report = {
            "system": f"{name}.ssd",
            "subject": {"mass_kg": subj.mass, "height_m": subj.height, "sex": subj.sex, "amputation": spec.amputation,
                        "total_mass_kg": sol.mass, "assumptions": list(subj.assumptions)},
            "speed_ms": speed,
            "stride_time_s": sol.stride_time,
            "data": {"source": cycle.source, "file": str(Path(spec.data).resolve()) if spec.data else None,
                     "notes": list(cycle.notes) + notes},
            "optimal_control": {**val.to_dict(), "nodes": spec.nodes, "fit_rms": export.fit_rms, "attempts": attempts,
                                "iterations_all_solves": sum(a["iterations"] for a in attempts)},
            "check_run": check_run_record(summary),
            "gates": [g.as_dict() for g in gates],
            "angles_within_1sd_per_curve": check.per_curve,
            "controller_search": tried,
            "passed": all(g.ok for g in gates),
            "perturbed_runs": robust,
            "timing_s": {"solve": solve_s, "check_runs": check_wall, "check_workers": workers,
                         "total": time.perf_counter() - t_all},
        }  # fmt: skip
        if figures:
            from pyorchestrate.gait.figures import gait_page

            log("drawing gait.html")
            gait_page(stage, sol, cycle, data, report)
        report["timing_s"]["total"] = time.perf_counter() - t_all
        (stage / "gait.json").write_text(json.dumps(finite(report), indent=2) + "\n", encoding="utf-8")
        outdir.raise_if_interrupted()
        held.make_way()  # only a non-empty out (with force: claim refused it otherwise)
        outdir.apply_umask(stage)  # mkdtemp makes 0700; the published folder gets a plain mkdir's mode
        os.replace(stage, out)
    except BaseException:
        outdir.remove_tempdir(stage)
        raise
    finally:
        held.release()
    return GaitResult(out / f"{name}.ssd", report, gates)


def print_gates(gates: list[Gate]) -> None:
    """One line per gate: pass/FAIL, name, value, limit."""
    for g in gates:
        v = "n/a" if g.value is None else f"{g.value:.4g}"
        mark = "pass" if g.passed else ("FAIL" if g.gating else "off ")
        print(f"  {mark}  {g.name}: {v} (limit {g.limit_text})")
