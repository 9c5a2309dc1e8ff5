"""The closed-loop check of a written runner: the gates of a check run, and the search for the controller
settings that pass them (phase lock x trunk gains, then PD gains, then the strike phases).

The first 12 settings are independent runs: on the optimiser's worker pool (`optimize.runners.PoolRunner`)
when more than one core is free, in this process otherwise; both give the same runs in the same order.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyorchestrate.data.fourier import CONTROLLER_ORDER
from pyorchestrate.running.gates import Gate, all_gates

#: the controller settings tried in closed loop, around the gains above: the phase-locking gain, then a
#: factor on the trunk gains, then a factor on the PD gains (the best is kept: fewest failed gates, then
#: the closest tracking); measured: no one setting runs every subject (the 70 kg male needs a weak phase
#: lock, the 55 kg female a strong one: docs/gait.md)
PHASE_GAINS = (0.05, 0.1, 0.2, 0.4)
TRUNK_SCALES = (0.7, 1.0, 1.4)
PD_SCALES = (0.7, 1.4)
#: the perturbed runs the controller is chosen on: forward and backward pushes at these phases of the
#: stride (% from the right strike); the perturbed runs it is judged on (`gait.robustness`) are others
CHOICE_PUSH_PHASES_PCT = (10.0, 60.0)
#: the PD-gain factors on the chosen setting tried on the pushes above
CHOICE_PD_SCALES = (0.7, 1.0)
#: the reference harmonics tried with them: the controller's full order and half of it
CHOICE_ORDERS = (CONTROLLER_ORDER, CONTROLLER_ORDER // 2)
#: gates whose failure is not a matter of degree: each counts as this many failed gates in the choice
CRITICAL = {"fall": 100, "contacts": 100, "external help": 100}
#: gates of the optimal-control solution itself
OCP_RESIDUAL_BW = 0.01
OCP_RESIDUAL_NM = 2.0
OCP_DEFECT = 1e-6


@dataclass(frozen=True)
class AgainstData:
    """A check run against the data it was made from, per curve of the data's cycle (the trunk and the gated
    leg's angles folded on that foot's strikes, the strides after the first; its vGRF likewise): the share of
    the cycle inside the data's ±1 SD (angles; curves with an SD), the RMS from the data's mean (deg;
    every angle curve), and the vGRF's RMS from the data's mean (BW) and share inside its ±2 SD."""

    within_1sd: float | None
    within_1sd_per_curve: dict[str, float]
    rms_deg: dict[str, float]
    vgrf_rms_bw: float | None = None
    vgrf_within_2sd: float | None = None


def _folded(t: np.ndarray, y: np.ndarray, strikes: list[float], n: int) -> np.ndarray:
    from pyorchestrate.running.grf import fold

    return np.mean([fold(t, y, a, b, n) for a, b in zip(strikes[:-1], strikes[1:], strict=True)], axis=0)


def against_data(result, cycle, strikes: list[float], side: str = "right") -> AgainstData | None:
    """The check run against `cycle` (AgainstData), None with fewer than two strides after the first.
    The data are one leg's cycle from its strike; `side` is the leg compared (the intact one of an amputee)."""
    from pyorchestrate.data import conventions as cv

    t = np.asarray(result.time)
    s = [x for x in strikes if x >= t[0]][1:]  # strides after the first
    if len(s) < 2:
        return None
    q0, j0 = (4, 1) if side == "right" else (7, 4)
    curves = {
        "trunk_lean": -np.degrees(result["body.q[3]"]),
        "thigh_angle": np.degrees(result[f"body.q[{q0}]"]),
        "shank_angle": np.degrees(result[f"body.q[{q0 + 1}]"]),
        "foot_angle": np.degrees(result[f"body.q[{q0 + 2}]"]),
    }
    if not cycle.uses_segments:  # the data give joint angles: compare those
        th = cv.joints_model_to_anatomical(
            result[f"body.theta[{j0}]"], result[f"body.theta[{j0 + 1}]"], result[f"body.theta[{j0 + 2}]"]
        )
        curves = {
            "trunk_lean": curves["trunk_lean"],
            **dict(zip(("hip_flex", "knee_flex", "ankle_dorsi"), (np.degrees(x) for x in th), strict=True)),
        }
    inside, total = 0, 0
    per: dict[str, float] = {}
    rms: dict[str, float] = {}
    n = int(np.asarray(cycle.pct).size)
    for k, y in curves.items():
        if k not in cycle.mean:
            continue
        folded = _folded(t, y, s, n)
        mean, sd = cycle.mean[k], cycle.sd.get(k)
        if k == "trunk_lean" and side != "right":  # the one trunk, read from the left strike
            from pyorchestrate.data.gaitdata import half_cycle

            mean = half_cycle(cycle.pct, mean)
            sd = None if sd is None else half_cycle(cycle.pct, sd)
        rms[k] = float(np.sqrt(np.mean((folded - mean) ** 2)))
        if sd is not None:
            n_in = int(np.sum(np.abs(folded - mean) <= sd))
            per[k] = n_in / n
            inside += n_in
            total += n
    vg_rms = vg_in = None
    vg = cycle.mean.get("vgrf")
    bw = result.summary.get("body_weight_N")
    if vg is not None and bw:
        folded = _folded(t, np.asarray(result[f"body.grf{'R' if side == 'right' else 'L'}[2]"]) / bw, s, n)
        vg_rms = float(np.sqrt(np.mean((folded - vg) ** 2)))
        sd = cycle.sd.get("vgrf")
        if sd is not None:
            vg_in = float(np.mean(np.abs(folded - vg) <= 2.0 * sd))
    return AgainstData(inside / total if total else None, per, rms, vg_rms, vg_in)


def residual_knee(result, cycle, strikes: list[float], side: str) -> dict[str, float] | None:
    """The amputated side's knee (the residual limb, `side`) against the data's knee flexion, folded on that
    foot's strikes after the first: RMS (deg) and the share of the cycle inside the data's ±1 SD (None
    without a knee curve in the data, or with fewer than two strides)."""
    from pyorchestrate.data import conventions as cv

    t = np.asarray(result.time)
    s = [x for x in strikes if x >= t[0]][1:]
    data = cycle.mean.get("knee_flex")
    if data is None and "thigh_angle" in cycle.mean and "shank_angle" in cycle.mean:
        data = cycle.mean["thigh_angle"] - cycle.mean["shank_angle"]  # knee flexion from the segments
    if data is None or len(s) < 2:
        return None
    j = 2 if side == "right" else 5
    knee = np.degrees(cv.joints_model_to_anatomical(0.0, result[f"body.theta[{j}]"], 0.0)[1])
    folded = _folded(t, knee, s, int(np.asarray(cycle.pct).size))
    out = {"rms_deg": float(np.sqrt(np.mean((folded - data) ** 2)))}
    sd = cycle.sd.get("knee_flex")
    if sd is not None and "knee_flex" in cycle.mean:
        out["within_1sd"] = float(np.mean(np.abs(folded - data) <= sd))
    return out


def data_spread(cycle) -> dict[str, float]:
    """Per angle curve, how far a run may be from the data's mean (deg RMS over the cycle): the data's own SD
    (RMS over the cycle), else the shipped data's at the cycle's speed (the between-runner spread of the
    same curve). A tracking gait inside it is as close to the data as its runners are to each other."""
    from pyorchestrate.data.reference import SPEED_RANGE, quiet_cycle

    out = {k: float(np.sqrt(np.mean(np.asarray(v) ** 2))) for k, v in cycle.sd.items() if k in ANGLE_CURVES}
    missing = [k for k in ANGLE_CURVES if k in cycle.mean and k not in out]
    if missing:
        shipped = quiet_cycle(float(np.clip(cycle.speed, *SPEED_RANGE)))
        for k in missing:
            if k in shipped.sd:
                out[k] = float(np.sqrt(np.mean(np.asarray(shipped.sd[k]) ** 2)))
    return out


#: the angle curves a check run is compared on (segment or joint angles, as the data give them)
ANGLE_CURVES = (
    "trunk_lean",
    "thigh_angle",
    "shank_angle",
    "foot_angle",
    "hip_flex",
    "knee_flex",
    "ankle_dorsi",
)


def ocp_gates(v) -> list[Gate]:
    """The optimal-control solution's own gates: residuals, dynamics defects, IPOPT."""
    res_bw = max(v.residual_peak_pct_bw) / 100.0
    return [
        Gate("optimal control: IPOPT converged", None, v.status, bool(v.ok), "optimal control"),
        Gate("optimal control: residual force peak [BW]", res_bw, OCP_RESIDUAL_BW, res_bw <= OCP_RESIDUAL_BW, "optimal control"),
        Gate("optimal control: residual moment peak [N.m]", v.residual_peak_moment_Nm, OCP_RESIDUAL_NM, v.residual_peak_moment_Nm <= OCP_RESIDUAL_NM, "optimal control"),
        Gate("optimal control: dynamics defect [N, N.m]", max(v.max_defect_force_N, v.max_defect_moment_Nm), OCP_DEFECT, max(v.max_defect_force_N, v.max_defect_moment_Nm) <= OCP_DEFECT, "optimal control"),
    ]  # fmt: skip


def _candidate(base: Mapping[str, float], k_phase: float, trunk: float, pd: float) -> dict[str, float]:
    """Controller overrides for one closed-loop setting."""
    over = {"controller.kPhase": k_phase}
    for k in ("kTrunk", "dTrunk"):
        over[f"controller.{k}"] = base[f"controller.{k}"] * trunk
    return {**over, **_scaled_pd(base, pd)}


def _scaled_pd(base: Mapping[str, float], factor: float) -> dict[str, float]:
    """The PD gains K[j], C[j] of `base` times `factor`."""
    return {
        f"controller.{k}[{j}]": float(base[f"controller.{k}[{j}]"]) * factor
        for j in range(1, 7)
        for k in ("K", "C")
    }


def _score(gates: list[Gate], summary: Mapping[str, Any]) -> tuple[float, float]:
    """Lower is better: weighted failed gates, then clock- plus strike-aligned tracking RMS."""
    failed = sum(CRITICAL.get(g.group, 1) for g in gates if not g.ok)
    rms = [(summary.get(k) or {}).get("overall") for k in ("tracking_rms_deg", "tracking_rms_strike_deg")]
    return float(failed), float(sum(r if r is not None else 1e3 for r in rms))


@dataclass
class CheckGates:
    """Every gate of one check run: the optimal control's own, then the running layer's against the data
    (picklable: the pool's workers score their runs with it). `per_curve` keeps the last run's fraction of
    the cycle inside +-1 SD per curve."""

    ocp: list[Gate]
    data: dict[str, Any]
    cycle: Any
    amputation: str | None
    stop: float
    step: float
    per_curve: dict | None = None

    @property
    def side(self) -> str:
        """The leg whose angles are gated (the intact one of an amputee)."""
        from pyorchestrate.ocp.model import intact_side

        return intact_side(self.amputation)

    def __call__(self, res) -> list[Gate]:
        d = dict(self.data)
        got = against_data(res, self.cycle, _strikes(res.summary, self.side), self.side)
        if got is not None:
            if got.within_1sd is not None:
                d["angles_within_1sd"], self.per_curve = got.within_1sd, got.within_1sd_per_curve
            d["angles_rms_deg"] = got.rms_deg
            if got.vgrf_rms_bw is not None:
                d["vgrf_rms_data_bw"] = got.vgrf_rms_bw
            if got.vgrf_within_2sd is not None:
                d["vgrf_within_2sd_data"] = got.vgrf_within_2sd
        if self.amputation:
            knee = residual_knee(res, self.cycle, _strikes(res.summary, self.amputation), self.amputation)
            if knee is not None:
                d["residual_knee"] = knee
        return self.ocp + all_gates(res.summary, d, prosthetic_side=self.amputation)


def _strikes(summary: Mapping[str, Any], side: str) -> list[float]:
    """The run's strikes of the `side` foot (s)."""
    return summary.get("foot_strikes_s_left" if side == "left" else "right_foot_strikes_s") or []


def _record(gates: list[Gate], summary: Mapping[str, Any]) -> dict[str, Any]:
    """What the search (and a perturbed run) keeps of one run: its score, failed gates, strides, fall (and
    when), mean speed, right strikes and the push applied."""
    return {"score": list(_score(gates, summary)), "failed_gates": [g.name for g in gates if not g.ok],
            "strides": summary.get("strides"), "fell": summary.get("fell"),
            "fall_time_s": summary.get("fall_time"), "mean_speed_ms": summary.get("mean_speed_ms"),
            "strikes": _strikes(summary, "right"),
            "push": (summary.get("perturbations") or [None])[0]}  # fmt: skip


def _one_run(sim, check: CheckGates, item) -> dict[str, Any]:
    """One setting (overrides, or (overrides, push)) run in `sim` and scored."""
    from pyorchestrate.running.perturbation import push_manipulator

    over, push = item if isinstance(item, tuple) else (item, None)
    manip = [push_manipulator(*push)] if push else []
    res = sim.run(check.stop, check.step, overrides=over, manipulators=manip)
    return _record(check(res), res.summary)


class CheckTask:
    """Pool task: overrides -> one check run of the written system, scored (`_record`)."""

    takes_jobs = True

    def __init__(self, system: str | os.PathLike, check: CheckGates) -> None:
        self.system, self.check, self._sim = str(system), check, None

    def __getstate__(self) -> dict[str, Any]:
        return {"system": self.system, "check": self.check}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["system"], state["check"])

    def setup(self) -> None:
        from pyorchestrate.running import Simulation

        self._sim = Simulation(self.system)

    def __call__(self, item) -> tuple[float, dict[str, Any]]:
        return 0.0, _one_run(self._sim, self.check, item)

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None


class Ticker:
    """A progress line through `say` at most every `every_s` seconds (long stages without their own)."""

    def __init__(self, say: Callable[[str], None], every_s: float = 8.0) -> None:
        self.say, self.every_s, self.last = say, every_s, time.monotonic()

    def __call__(self, msg: str) -> None:
        now = time.monotonic()
        if now - self.last >= self.every_s:
            self.last = now
            self.say(msg)


def free_cores() -> int:
    """Cores of this process's CPU set not taken by the load average (at least 0)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(0, int(cores - os.getloadavg()[0]))


def check_workers(requested: int | None, runs: int) -> int:
    """Worker processes for `runs` independent check runs: `requested`, or the free cores; 1 = this process."""
    n = free_cores() if requested is None else requested
    return max(1, min(n, runs))


def run_settings(
    sim, system: Path, check: CheckGates, settings: Sequence[dict], workers: int, tick: Callable[[str], None]
) -> list[dict[str, Any]]:
    """The records of one check run per setting (overrides, or (overrides, push)), in order: in `sim`
    (workers 1) or on a pool."""
    if workers <= 1:
        out = []
        for i, item in enumerate(settings):
            out.append(_one_run(sim, check, item))
            tick(f"check run {i + 1}/{len(settings)}")
        return out
    from pyorchestrate.optimize.runners import PoolRunner

    done = [0]

    def finished(i: int, r: Any) -> None:
        done[0] += 1
        tick(f"check run {done[0]}/{len(settings)} ({workers} workers)")

    with PoolRunner(CheckTask(system, check), workers=workers) as pool:
        results = pool.map(list(settings), on_result=finished)
    bad = [r for r in results if not r.ok]
    if bad:
        raise RuntimeError(
            f"a check run failed on the worker pool: {bad[0].info.get('error', bad[0].status)}"
        )
    return [r.info for r in results]


def choose_controller(
    sim, system: Path, base: Mapping[str, float], check: CheckGates, log, workers: int = 1,
    tick: Callable[[str], None] = lambda msg: None,
) -> tuple[dict, list[dict]]:  # fmt: skip
    """Try the closed-loop settings (PHASE_GAINS x TRUNK_SCALES, then PD_SCALES at the best) on the written
    system; returns the best overrides and the record of every try."""
    tried: list[dict] = []

    def record(k_phase: float, trunk: float, pd: float, rec: dict) -> tuple:
        tried.append({"kPhase": k_phase, "trunk_scale": trunk, "pd_scale": pd, "failed_gates": rec["failed_gates"],
                      "score": tuple(rec["score"]), "strides": rec["strides"], "fell": rec["fell"]})  # fmt: skip
        return tuple(rec["score"]), _candidate(base, k_phase, trunk, pd)

    grid = [(kp, tr) for kp in PHASE_GAINS for tr in TRUNK_SCALES]
    recs = run_settings(sim, system, check, [_candidate(base, kp, tr, 1.0) for kp, tr in grid], workers, tick)
    best = min(
        (record(kp, tr, 1.0, rec) + ((kp, tr),) for (kp, tr), rec in zip(grid, recs, strict=True)),
        key=lambda x: x[0],
    )
    kp, tr = best[2]
    for pd in PD_SCALES:
        res = sim.run(check.stop, check.step, overrides=_candidate(base, kp, tr, pd))
        cand = record(kp, tr, pd, _record(check(res), res.summary))
        tick(f"check run {len(tried)}: PD gains x {pd:g}")
        if cand[0] < best[0]:
            best = (*cand, (kp, tr))
    log(f"controller: {len(tried)} closed-loop settings tried; kept kPhase {best[1]['controller.kPhase']:g}, "
        f"failed gates {int(best[0][0])}")  # fmt: skip
    return best[1], tried


def truncated(params: Mapping[str, float], order: int) -> dict[str, float]:
    """Overrides that leave the controller's references and feed-forward at `order` harmonics (the higher
    ones 0): on the stride's uniform nodes a least-squares Fourier fit truncated is the lower-order fit."""
    out: dict[str, float] = {}
    for n in range(order + 1, CONTROLLER_ORDER + 1):
        for j in range(1, 7):
            for k in ("a", "bcoef", "ffa", "ffb"):
                if f"controller.{k}[{j},{n}]" in params:
                    out[f"controller.{k}[{j},{n}]"] = 0.0
        for k in ("phia", "phib"):
            if f"controller.{k}[{n}]" in params:
                out[f"controller.{k}[{n}]"] = 0.0
    return out


def choose_on_pushes(
    sim, system: Path, params: Mapping[str, float], chosen: dict, check: CheckGates, tried: list, log,
    workers: int = 1, tick: Callable[[str], None] = lambda msg: None,
) -> dict:  # fmt: skip
    """The chosen setting with its PD gains scaled by each of CHOICE_PD_SCALES and its references at each of
    CHOICE_ORDERS harmonics: each run as the check run and pushed forward and backward at
    CHOICE_PUSH_PHASES_PCT; kept: fewest failed gates on the check run, then on the pushes (a fall counts
    100), then the closest tracking. These pushes are not the ones the written gait is judged on
    (`gait.robustness`). Measured: the stride's full order follows it closest, half of it is more forgiving
    when pushed (docs/gait.md)."""
    from pyorchestrate.gait.robustness import push_cases

    combos = [(f, order) for order in CHOICE_ORDERS for f in CHOICE_PD_SCALES]
    cands = []
    for f, order in combos:
        now = {**params, **chosen}
        cands.append({**chosen, **truncated(now, order), **_scaled_pd(now, f)})
    nominal = run_settings(sim, system, check, cands, workers, tick)
    items, owner = [], []
    for i, rec in enumerate(nominal):
        for c in push_cases(rec["strikes"], CHOICE_PUSH_PHASES_PCT):
            items.append((cands[i], c.push))
            owner.append(i)
    pushed = run_settings(sim, system, check, items, workers, tick) if items else []
    push_score = [0.0] * len(cands)
    falls = [0] * len(cands)
    for i, rec in zip(owner, pushed, strict=True):
        push_score[i] += rec["score"][0]
        falls[i] += bool(rec["fell"])
    for (f, order), rec, ps, nf in zip(combos, nominal, push_score, falls, strict=True):
        tried.append({"pd_scale_on_pushes": f, "harmonics": order, "failed_gates": rec["failed_gates"],
                      "score": rec["score"], "push_score": ps, "pushed_runs": len(pushed) // len(cands),
                      "pushed_falls": nf})  # fmt: skip
    k = min(range(len(cands)), key=lambda i: (nominal[i]["score"][0], push_score[i], nominal[i]["score"][1]))
    f, order = combos[k]
    log(f"controller: PD gains x {f:g}, {order} harmonics kept on {len(pushed)} pushed runs (falls: "
        + ", ".join(f"x{a:g}/{o} {n}" for (a, o), n in zip(combos, falls, strict=True)) + ")")  # fmt: skip
    return cands[k]


#: strike-phase calibration: at most this many corrections of the clock's stance phases
STRIKE_CALIBRATIONS = 2


def align_strikes(
    sim, params: Mapping[str, float], chosen: dict, check: CheckGates, tried: list, log
) -> dict:
    """Move the gait clock's stance phases (psiStanceR/L) by the strike-phase error of the check run, so that
    the feet land where the references put their strikes (the phase lock holds the load-weighted stance
    centre, which moves when the closed loop's stance is shorter than the stride's); kept while it does
    not make the chosen setting worse."""
    best = dict(chosen)
    res = sim.run(check.stop, check.step, overrides=best)
    best_score = _score(check(res), res.summary)
    for _ in range(STRIKE_CALIBRATIONS):
        e_r, e_l = (res.summary.get(k) for k in ("foot_strike_phase_pct", "foot_strike_phase_pct_left"))
        if e_r is None or e_l is None or max(abs(e_r), abs(e_l)) < 0.3:
            break
        trial = dict(best)
        for key, e in (("controller.psiStanceR", e_r), ("controller.psiStanceL", e_l)):
            trial[key] = float(trial.get(key, params[key]) - 2 * math.pi * e / 100.0)
        res = sim.run(check.stop, check.step, overrides=trial)
        gates = check(res)
        score = _score(gates, res.summary)
        tried.append({"strike_calibration": [trial["controller.psiStanceR"], trial["controller.psiStanceL"]],
                      "strike_phase_pct": [res.summary.get("foot_strike_phase_pct"), res.summary.get("foot_strike_phase_pct_left")],
                      "failed_gates": [g.name for g in gates if not g.ok], "score": score})  # fmt: skip
        if score > best_score:
            break
        best, best_score = trial, score
    e = [res.summary.get(k) for k in ("foot_strike_phase_pct", "foot_strike_phase_pct_left")]
    log(
        "strikes: "
        + " / ".join("n/a" if v is None else f"{v:+.2f}" for v in e)
        + " % of the cycle from the references'"
    )
    return best
