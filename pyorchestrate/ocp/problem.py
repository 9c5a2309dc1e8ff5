"""Tracking optimal control of one periodic running stride on the Body's own equations (trapezoidal collocation).

Variables at N nodes over one stride T: q, qd, qdd (9 each), joint torques tau (6) and the residual channels
res (3: pelvis x/y force, HAT moment). The grid is cyclic: node N is node 0 with x_hip advanced by speed * T,
so periodicity and the mean speed are exact by construction. Constraints: the implicit dynamics
M qdd = Q - h at every node (model.py) and trapezoidal integration of q and qd over every interval.

Objective (means over the nodes): segment angles vs data (/SD^2), right/left vertical and fore-aft GRF vs data
(/SD^2), effort (tau/m)^2, torque rate (dtau/dt/m)^2, the residuals (res/BW)^2 with a weight raised by
continuation (1e2 -> 1e4 -> 1e6, each stage warm-started), and a tiny joint-acceleration regulariser.

Why these choices: trapezoidal collocation resolves the stiff contact mode (|lambda| ~ 2e4 1/s at
kContact 3e5) with N = 40-200, while backward Euler damps it away numerically and Hermite-Simpson's midpoint
variables make IPOPT stall at N = 100; the exact Hessian (CasADi) and the variable/row scaling below make
IPOPT converge in ~100 iterations; the torque-rate term makes torque peaks mesh-independent; the continuation
on the residual weight halves the iteration count compared with the final weight directly.

`amputation="right"`: the right ankle torque is not free but equals a passive law tau(theta, omega) (SACH spring
+ lock, model.passive_ankle_law), and the right foot angle is tracked only loosely.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import casadi as ca
import numpy as np

from pyorchestrate.data.gaitdata import GaitCycle
from pyorchestrate.data.reference import Reference, stride_time_at
from pyorchestrate.errors import UserError
from pyorchestrate.ocp.check import stride_problems
from pyorchestrate.ocp.model import NQ, NRES, NTAU, BodyModel, body_mass, load_body, passive_ankle_law
from pyorchestrate.ocp.solution import StrideSolution
from pyorchestrate.ocp.targets import CONTACT_THRESHOLD_N, Targets, tracking_targets

RIGHT_ANKLE = 2  # index of the right ankle in the joint order
RIGHT_FOOT_SEGMENT = 3  # index of phi_footR in the 7 segment angles


STRIKE_MIN_NODES = 100


@dataclass(frozen=True)
class OcpSettings:
    """Weights, scaling and solver settings (defaults: the values the formulation was tested with)."""

    w_angles: float = 1.0  # on mean over angles of ((phi - ref) / SD)^2
    w_grf: float = 1.0  # on mean over the GRF curves of ((F / BW - ref) / SD)^2
    w_effort: float = 1e-2  # on sum over joints of (tau / m)^2, (N.m/kg)^2
    w_torque_rate: float = 1e-4  # on sum over joints of (dtau/dt / m)^2, ((N.m/kg)/s)^2
    #: continuation stages: the weight on (res / BW)^2 (moment / (BW * 1 m)) and the factor on w_torque_rate
    w_residual: tuple[float, ...] = (1e2, 1e4, 1e6)
    rate_stages: tuple[float, ...] = (0.0, 1.0, 1.0)  # missing entries = 1; all 1 when warm-started
    w_acceleration: float = 1e-3  # on sum over the leg segments of (qdd / 1000 rad/s^2)^2
    amputee_foot_weight: float = 0.05  # factor on the right-foot angle term in amputation mode
    #: each foot lands no later than the data's: its vertical force is above the contact threshold at the
    #: data's strike (right 0 %, left 50 %; a prosthetic foot is left free); landing early costs GRF tracking.
    #: Only on grids of at least STRIKE_MIN_NODES nodes (a node then is <= 1 % of the stride: a coarser node
    #: would move the strike by more than the data resolve)
    strike_at_data: bool = True
    amputee_warm_start: bool = True  # amputation mode without `initial`: first solve the free-ankle stride
    scale_q: float = 1.0
    scale_qd: float = 5.0
    scale_qdd: float = 50.0
    scale_tau: float = 100.0
    scale_res: float = 100.0
    row_dynamics: float = 100.0  # N, N.m
    row_velocity: float = 10.0  # m/s^2, rad/s^2
    hip_height_bounds: tuple[float, float] = (0.45, 1.3)  # fraction of the leg length (thigh + shank + ankle)
    guess_harmonics: int = 16  # Fourier harmonics of the data guess (12: N = 200 stalled in stage 3)
    #: harmonics of further data guesses, tried in turn when IPOPT fails or the stride is implausible
    #: (check.stride_problems), only without `initial`
    guess_retries: tuple[int, ...] = (12, 8)
    tol: float = 1e-6
    constr_viol_tol: float = 1e-8  # on the scaled rows: dynamics defects <= 1e-6 N / N.m
    max_iter: int = 1000
    expand: bool = False  # expand the MX graph to SX before IPOPT
    ipopt_output_file: str | None = None


class OcpSolveError(RuntimeError):
    """IPOPT did not converge; `solution` holds the last iterate (success = False) for inspection."""

    def __init__(self, message: str, solution: StrideSolution):
        super().__init__(message)
        self.solution = solution


def _as_cycle(reference: GaitCycle | Reference) -> GaitCycle:
    if isinstance(reference, Reference):
        return reference.cycle
    if isinstance(reference, GaitCycle):
        return reference
    raise UserError(
        f"reference: expected a GaitCycle or Reference from pyorchestrate.data, got {type(reference).__name__}"
    )


def _check_inputs(speed: float, stride_time: float, n: int, amputation: str | None) -> None:
    if not (math.isfinite(speed) and speed > 0):
        raise UserError(f"stride OCP: speed {speed} m/s: expected a positive running speed")
    if not (math.isfinite(stride_time) and 0.2 <= stride_time <= 2.0):
        raise UserError(f"stride OCP: stride time {stride_time} s: expected 0.2-2 s (one stride = two steps)")
    if not (isinstance(n, int) and 20 <= n <= 1000):
        raise UserError(f"stride OCP: N = {n}: expected an integer number of intervals, 20-1000")
    if amputation not in (None, "right"):
        raise UserError(f"stride OCP: amputation {amputation!r}: expected None or 'right'")


def _fourier_smooth(
    y: np.ndarray, period: float, harmonics: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Periodic Fourier truncation of node samples (n, m) -> value, d/dt, d2/dt2."""
    c = np.fft.rfft(y, axis=0)
    c[harmonics + 1 :] = 0.0
    w = 2.0 * np.pi * np.arange(c.shape[0]) / period
    n = y.shape[0]
    return (
        np.fft.irfft(c, n, axis=0),
        np.fft.irfft(1j * w[:, None] * c, n, axis=0),
        np.fft.irfft(-(w**2)[:, None] * c, n, axis=0),
    )


def _initial_guess(
    model: BodyModel,
    params: Mapping[str, float],
    targets: Targets,
    speed: float,
    period: float,
    settings: OcpSettings,
    ankle_law: ca.Function | None,
) -> tuple[np.ndarray, ...]:
    """Data angles; x = v t; hip height from the loaded foot's lowest point at the data's penetration;
    qd, qdd from a Fourier fit; tau and res by inverse dynamics of that motion (the residuals absorb the rest)."""
    full = model.full_parameters(params)
    bw = body_mass(full, model) * full["g"]
    n = targets.pct.size
    t = np.arange(n) * period / n
    parts = model.parts_function(full)
    q = np.zeros((n, NQ))
    q[:, 2:] = targets.angles
    for k in range(n):
        q_k = q[k].copy()
        q_k[1] = 0.0
        rel = np.array(parts(q_k, np.zeros(NQ), np.zeros(NTAU), np.zeros(NRES))[3]).ravel()
        heights = []
        for side, pts in ((0, rel[:2]), (1, rel[2:])):
            f = targets.vgrf[k, side] * bw
            pen = (f / full["kContact"]) ** (2.0 / 3.0) if f > CONTACT_THRESHOLD_N else 0.0
            heights.append(-pts.min() - pen)
        q[k, 1] = max(heights)
    val, vel, acc = _fourier_smooth(q, period, settings.guess_harmonics)
    val[:, 0] += speed * t
    vel[:, 0] += speed
    # inverse dynamics: Q - h is affine in u = [tau; res]: force = force0 + B u
    u_sym = ca.vertcat(model.tau, model.res)
    b_mat = np.array(ca.Function("b", [], [ca.jacobian(model._bind(model.force, full), u_sym)])()["o0"])
    u = np.zeros((n, NTAU + NRES))
    free = [j for j in range(NTAU + NRES) if not (ankle_law is not None and j == RIGHT_ANKLE)]
    for k in range(n):
        m_mat, force0, _, _ = parts(val[k], vel[k], np.zeros(NTAU), np.zeros(NRES))
        rhs = np.array(m_mat @ acc[k]).ravel() - np.array(force0).ravel()
        if ankle_law is not None:
            th = val[k, 5] - val[k, 4]
            om = vel[k, 5] - vel[k, 4]
            u[k, RIGHT_ANKLE] = float(ankle_law(th, om))
            rhs -= b_mat[:, RIGHT_ANKLE] * u[k, RIGHT_ANKLE]
        u[k, free] = np.linalg.lstsq(b_mat[:, free], rhs, rcond=None)[0]
    return val, vel, acc, u[:, :NTAU], u[:, NTAU:]


def _guess_from(previous: StrideSolution, n: int, speed: float, period: float) -> tuple[np.ndarray, ...]:
    """A previous solution resampled (periodic, in stride fraction) onto n nodes, x re-based on speed * t."""
    frac_old = np.arange(previous.n) / previous.n
    frac = np.arange(n) / n

    def per(y: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(frac, frac_old, y[:, j], period=1.0) for j in range(y.shape[1])], axis=1)

    q_old = previous.q.copy()
    q_old[:, 0] -= previous.speed * previous.t
    q = per(q_old)
    q[:, 0] += speed * frac * period
    qd, qdd = per(previous.qd), per(previous.qdd)
    qd[:, 0] += speed - previous.speed
    tau = per(previous.tau)
    res = per(previous.res)
    return q, qd, qdd, tau, res


def solve_stride(
    body: Mapping[str, float],
    reference: GaitCycle | Reference,
    *,
    speed: float | None = None,
    stride_time: float | None = None,
    n: int = 100,
    amputation: str | None = None,
    prosthesis: Mapping[str, float] | None = None,
    foot: str = "SACHSpring",
    ankle_law: Callable | None = None,
    settings: OcpSettings | None = None,
    initial: StrideSolution | None = None,
    raise_on_failure: bool = True,
    strike_fallback: bool = True,
) -> StrideSolution:
    """Solve the periodic tracking OCP for one stride and return the solution (nodes t_k = k T / n).

    body: Body parameter names -> values (e.g. `subject_parameters(...).parameters` plus kContact); missing names
    keep the Body.mo defaults. reference: a GaitCycle (`data.reference.interpolate_cycle(speed)` or a user CSV
    from `data.gaitdata.load_cycle`) or a Reference. speed defaults to the cycle's; stride_time to the cycle's
    (or the spatiotemporal table's at a different speed). amputation="right": the right ankle torque is
    `ankle_law(theta, omega)` (a CasADi-callable; default: the `foot` unit, SACHSpring or ESRFoot, + lock with
    `prosthesis` parameters).
    initial: warm start from a previous solution (any N; e.g. the normal stride for the amputee) instead of
    the data + inverse-dynamics guess.
    Raises OcpSolveError when IPOPT fails (unless raise_on_failure=False: then success is False). With
    `settings.strike_at_data` the feet land at the data's strikes; when no stride is found that way it is
    solved again with free strike timing (`strike_fallback`), which the notes say.
    """
    settings = settings or OcpSettings()
    user_initial = initial
    cycle = _as_cycle(reference)
    speed = float(cycle.speed if speed is None else speed)
    if stride_time is None:
        same = math.isfinite(speed) and abs(speed - cycle.speed) < 1e-9
        stride_time = cycle.stride_time if same or not (2.0 <= speed <= 5.0) else stride_time_at(speed)
    stride_time = float(stride_time)
    _check_inputs(speed, stride_time, n, amputation)
    model = load_body()
    full = model.full_parameters(body)
    mass = body_mass(full, model)
    bw = mass * full["g"]
    law = None
    if amputation == "right":
        law = ankle_law if ankle_law is not None else passive_ankle_law(prosthesis or {}, foot=foot)
        if not isinstance(law, ca.Function):
            th_s, om_s = ca.SX.sym("theta"), ca.SX.sym("omega")
            law = ca.Function("ankle_law", [th_s, om_s], [law(th_s, om_s)])
    targets = tracking_targets(cycle, n)
    warm_note = None
    if law is not None and initial is None and settings.amputee_warm_start:
        # start from the same body's free-ankle stride: from the data guess directly the amputee solve is erratic
        # (3.0 m/s: N = 100 140 iterations / 14 s, but N = 40 ~125 s of failed guesses and retries)
        t_warm = time.perf_counter()
        initial = solve_stride(body, cycle, speed=speed, stride_time=stride_time, n=n, settings=settings)
        warm_note = (
            f"warm start: the same body with a free right ankle ({time.perf_counter() - t_warm:.1f} s)"
        )
    s = settings
    h = stride_time / n
    t_build = time.perf_counter()

    xq, xv, xa = ca.MX.sym("q", NQ, n), ca.MX.sym("qd", NQ, n), ca.MX.sym("qdd", NQ, n)
    ut, ur = ca.MX.sym("tau", NTAU, n), ca.MX.sym("res", NRES, n)
    w_res, rate_on = ca.MX.sym("w_res"), ca.MX.sym("rate_on")
    q, qd, qdd = xq * s.scale_q, xv * s.scale_qd, xa * s.scale_qdd
    tau, res = ut * s.scale_tau, ur * s.scale_res
    dyn = model.node_function(full).map(n)
    defect, grf = dyn(q, qd, qdd, tau, res)
    shift = ca.DM.zeros(NQ, 1)
    shift[0] = speed * stride_time
    q_next = ca.horzcat(q[:, 1:], q[:, 0] + shift)
    qd_next = ca.horzcat(qd[:, 1:], qd[:, 0])
    qdd_next = ca.horzcat(qdd[:, 1:], qdd[:, 0])
    g = [
        ca.vec(defect) / s.row_dynamics,
        ca.vec((q_next - q) / h - 0.5 * (qd + qd_next)),
        ca.vec((qd_next - qd) / h - 0.5 * (qdd + qdd_next)) / s.row_velocity,
    ]
    free = [j for j in range(NTAU) if not (law is not None and j == RIGHT_ANKLE)]
    if law is not None:
        theta_a = q[5, :] - q[4, :]
        omega_a = qd[5, :] - qd[4, :]
        g.append((tau[RIGHT_ANKLE, :] - law.map(n)(theta_a, omega_a)).T / s.row_dynamics)

    ang_w = np.ones(7)
    if law is not None:
        ang_w[RIGHT_FOOT_SEGMENT] = s.amputee_foot_weight
    j_ang = 0
    for i in range(7):
        err = (q[2 + i, :] - targets.angles[:, i][None, :]) / targets.angle_sd[:, i][None, :]
        j_ang += ang_w[i] * ca.sumsqr(err)
    j_ang /= 7
    j_grf = 0
    curves = 0
    for side, (ix, iy) in enumerate(((0, 1), (2, 3))):
        j_grf += ca.sumsqr(
            (grf[iy, :] / bw - targets.vgrf[:, side][None, :]) / targets.vgrf_sd[:, side][None, :]
        )
        curves += 1
        if targets.track_apgrf:
            j_grf += ca.sumsqr(
                (grf[ix, :] / bw - targets.apgrf[:, side][None, :]) / targets.apgrf_sd[:, side][None, :]
            )
            curves += 1
    j_grf /= curves
    tau_free = tau[free, :]
    j_eff = ca.sumsqr(tau_free / mass)
    j_rate = ca.sumsqr((ca.horzcat(tau_free[:, 1:], tau_free[:, 0]) - tau_free) / (mass * h))
    j_res = ca.sumsqr(res / bw)
    j_acc = ca.sumsqr(qdd[3:, :] / 1000.0)
    terms = {
        "angles": s.w_angles * j_ang,
        "grf": s.w_grf * j_grf,
        "effort": s.w_effort * j_eff,
        "torque_rate": rate_on * s.w_torque_rate * j_rate,
        "residual": w_res * j_res,
        "acceleration": s.w_acceleration * j_acc,
    }
    objective = sum(terms.values()) / n

    x = ca.vertcat(*[ca.vec(v) for v in (xq, xv, xa, ut, ur)])
    n_eq = sum(int(v.numel()) for v in g)
    lbg_extra: list[float] = []
    if s.strike_at_data and n >= STRIKE_MIN_NODES:
        feet = (
            ((1, 0), (3, n // 2)) if law is None else ((3, n // 2),)
        )  # right at 0 %, left at 50 %; not a prosthesis
        for iy, k in feet:
            g.append(grf[iy, k] / bw)  # >= the threshold: in contact at the data's strike, not later
            lbg_extra.append(CONTACT_THRESHOLD_N / bw)
    gg = ca.vertcat(*g)
    lbg = np.r_[np.zeros(n_eq), lbg_extra]
    ubg = np.r_[np.zeros(n_eq), np.inf * np.ones(len(lbg_extra))]
    leg = full["lThigh[1]"] + full["lShank[1]"] - full["heelY[1]"]
    lbq = -np.inf * np.ones((NQ, n))
    ubq = np.inf * np.ones((NQ, n))
    lbq[1, :], ubq[1, :] = (b * leg / s.scale_q for b in s.hip_height_bounds)
    # x_hip(0) = 0: nothing else depends on the absolute x, so without this a uniform shift of x is a null
    # direction of the KKT system (IPOPT then takes 1e13-long steps and can stall in restoration)
    lbq[0, 0] = ubq[0, 0] = 0.0
    nx = x.numel()
    lbx, ubx = -np.inf * np.ones(nx), np.inf * np.ones(nx)
    lbx[: NQ * n], ubx[: NQ * n] = lbq.ravel(order="F"), ubq.ravel(order="F")
    opts = {
        "print_time": False,
        "expand": s.expand,
        "ipopt": {
            "tol": s.tol,
            "constr_viol_tol": s.constr_viol_tol,
            "max_iter": s.max_iter,
            "mu_strategy": "adaptive",
            "linear_solver": "mumps",
            "print_level": 5 if s.ipopt_output_file else 0,
            "sb": "yes",
            **({"output_file": s.ipopt_output_file, "file_print_level": 5} if s.ipopt_output_file else {}),
        },
    }
    nlp = {"x": x, "p": ca.vertcat(w_res, rate_on), "f": objective, "g": gg}
    solver = ca.nlpsol("stride", "ipopt", nlp, opts)
    f_terms = ca.Function("terms", [x, w_res, rate_on], [ca.vertcat(*[v / n for v in terms.values()])])
    f_out = ca.Function("out", [x], [q, qd, qdd, tau, res, grf, defect])
    build_s = time.perf_counter() - t_build

    if initial is not None:
        g_q, g_v, g_a, g_t, g_r = _guess_from(initial, n, speed, stride_time)
    else:
        g_q, g_v, g_a, g_t, g_r = _initial_guess(model, full, targets, speed, stride_time, s, law)
    g_q = g_q.copy()
    g_q[:, 0] -= g_q[0, 0]
    g_q[:, 1] = np.clip(g_q[:, 1], lbq[1, 0] * s.scale_q + 1e-6, ubq[1, 0] * s.scale_q - 1e-6)
    x0 = np.concatenate(
        [
            (g_q / s.scale_q).ravel(),
            (g_v / s.scale_qd).ravel(),
            (g_a / s.scale_qdd).ravel(),
            (g_t / s.scale_tau).ravel(),
            (g_r / s.scale_res).ravel(),
        ]
    )  # row-major (n, m) ravel == column-major vec of (m, n)
    lam_g, lam_x = np.zeros(gg.numel()), np.zeros(nx)
    stages = []
    t_solve = time.perf_counter()
    for si, wr in enumerate(s.w_residual):
        t1 = time.perf_counter()
        # by default the torque-rate term starts with the second stage: from the inverse-dynamics guess (torque
        # spikes of ~1 kN.m) it otherwise drives IPOPT into a poor local minimum (feet loaded at the wrong time)
        on = 1.0 if initial is not None or si >= len(s.rate_stages) else float(s.rate_stages[si])
        out = solver(x0=x0, p=[wr, on], lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_g0=lam_g, lam_x0=lam_x)
        st = solver.stats()
        stages.append(
            {
                "w_residual": wr,
                "rate_factor": on,
                "status": st["return_status"],
                "success": bool(st["success"]),
                "iterations": int(st["iter_count"]),
                "wall_s": time.perf_counter() - t1,
                "objective": float(out["f"]),
            }
        )
        x0, lam_g, lam_x = (np.array(out[k]).ravel() for k in ("x", "lam_g", "lam_x"))
    solve_s = time.perf_counter() - t_solve
    vals = [np.array(v) for v in f_out(x0)]
    qv, qdv, qddv, tauv, resv, grfv, defv = vals
    term_vals = np.array(f_terms(x0, s.w_residual[-1], 1.0)).ravel()
    success = all(stg["success"] for stg in stages[-1:])
    diagnostics = {
        "ipopt_stages": stages,
        "iterations": sum(stg["iterations"] for stg in stages),
        "solve_s": solve_s,
        "build_s": build_s,
        "objective_terms": dict(zip(terms, term_vals.tolist(), strict=True)),
        "max_dynamics_defect_nlp": float(np.abs(defv).max()),
        "n_variables": int(nx),
        "n_constraints": int(gg.numel()),
        "settings": asdict(s),
        "notes": list(targets.notes) + list(cycle.notes) + ([warm_note] if warm_note else []),
        "reference_source": cycle.source,
    }
    sol = StrideSolution(
        t=np.arange(n) * h,
        q=qv.T,
        qd=qdv.T,
        qdd=qddv.T,
        tau=tauv.T,
        res=resv.T,
        grfR=grfv[:2].T,
        grfL=grfv[2:].T,
        contact=np.stack([grfv[1] > CONTACT_THRESHOLD_N, grfv[3] > CONTACT_THRESHOLD_N], axis=1),
        stride_time=stride_time,
        speed=speed,
        body=full,
        amputation=amputation,
        prosthesis=dict(prosthesis or {}),
        foot=foot,
        success=bool(success),
        status=stages[-1]["status"],
        diagnostics=diagnostics,
        targets=targets.as_arrays(),
    )
    problems = stride_problems(sol) if success else []
    if problems:
        sol.success = False
        sol.status = "implausible stride: " + "; ".join(problems)
    attempt = {
        "guess_harmonics": s.guess_harmonics,
        "status": sol.status,
        "iterations": diagnostics["iterations"],
        "solve_s": solve_s,
    }
    if not sol.success and user_initial is None and s.guess_retries:
        retry = replace(s, guess_harmonics=s.guess_retries[0], guess_retries=s.guess_retries[1:])
        sol = solve_stride(
            body,
            cycle,
            speed=speed,
            stride_time=stride_time,
            n=n,
            amputation=amputation,
            prosthesis=prosthesis,
            foot=foot,
            ankle_law=ankle_law,
            settings=retry,
            raise_on_failure=False,
            strike_fallback=False,
        )
        sol.diagnostics["attempts"] = [attempt, *sol.diagnostics.get("attempts", [])]
    else:
        sol.diagnostics["attempts"] = [attempt]
    if not sol.success and s.strike_at_data and strike_fallback:
        # the strike timing is a wish, not physics: without it the stride may still be found (said in the notes)
        free = replace(s, strike_at_data=False)
        again = solve_stride(body, cycle, speed=speed, stride_time=stride_time, n=n, amputation=amputation,
                             prosthesis=prosthesis, foot=foot, ankle_law=ankle_law, settings=free,
                             raise_on_failure=False)  # fmt: skip
        again.diagnostics["attempts"] = [*sol.diagnostics["attempts"], *again.diagnostics.get("attempts", [])]
        again.diagnostics.setdefault("notes", []).append(
            "no stride with the feet landing at the data's strikes: solved with free strike timing"
        )
        sol = again
    if not sol.success and raise_on_failure:
        raise OcpSolveError(
            f"stride OCP failed: {sol.status} after {sol.diagnostics['iterations']} IPOPT iterations "
            f"(speed {speed:g} m/s, T {stride_time:.3f} s, N {n}; {len(sol.diagnostics['attempts'])} guess(es))",
            sol,
        )
    return sol


def default_settings(**changes: float | str | Sequence[float] | None) -> OcpSettings:
    """OcpSettings with some fields changed (e.g. `default_settings(w_torque_rate=0)`)."""
    base = asdict(OcpSettings())
    unknown = sorted(set(changes) - set(base))
    if unknown:
        raise UserError(f"OCP settings: unknown name(s) {', '.join(unknown)}")
    base.update(changes)
    for key in ("w_residual", "rate_stages", "guess_retries"):
        base[key] = tuple(base[key])
    return OcpSettings(**base)
