"""The second-order structure of a mechanical ODE, for a cheaper Rosenbrock step.

A model whose states split into positions q and velocities v with der(q) = P v (P a permutation) and one
linear block M(q) der(v) = b(t, q, v, u) for every der(v) (a multibody model as the optimal control writes
it: mass matrix and forces) is integrated by the wrapper without the 18x18 Jacobian of the solved ODE:
- f: M and b from one generated function, der(v) = M \\ b by a Cholesky factorisation (a mass matrix is
  symmetric positive definite; an LU where the build finds M not symmetric or the factorisation fails);
- J: the residual r = M a - b differentiated at a = der(v) (Rq = dr/dq, Rv = dr/dv, rt = dr/dt + dr/du du),
  which is far cheaper than differentiating M \\ b symbolically;
- the iteration matrix g I - J (g = 1 / (gamma h)) reduced to the velocities,
  S = g M + Rv + Rq P / g, an LU of n/2 x n/2 instead of n x n.
States outside q and v (a controller's, in a monolithic model) keep their rows of the solved ODE and its
Jacobian; the reduced matrix then has their rows and columns too (n_v + n_r). Models without this structure
(no linear block, several, a velocity without its position) keep the dense Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from pyorchestrate.build.causalize import Ode
from pyorchestrate.build.symbolic import nan_safe_sqrt


@dataclass
class SecondOrder:
    """q = x[q_idx], v = x[v_idx], der(q[i]) = v[sigma[i]]; residual r(t, x, u, p, a) = M(q) a - b; the other
    states x[r_idx] (e.g. a controller's) with their own der(x) of the solved ODE."""

    q_idx: list[int]
    v_idx: list[int]
    sigma: list[int]
    residual: ca.SX
    a: ca.SX  # the block's unknowns der(v), in v order
    r_idx: list[int] = field(default_factory=list)
    symmetric: bool = True  # M symmetric at random points: a Cholesky solve (else, or where it fails, an LU)


def _selection(ode: Ode, i: int, v_idx: list[int]) -> int | None:
    """k when der(x[i]) is exactly x[v_idx[k]], else None."""
    z = ca.vertcat(ode.t, ode.x, ode.u, ode.p)
    fi = ode.xdot[i]
    ji = ca.jacobian(fi, z)
    if ca.depends_on(ji, z):
        return None
    row = np.array(ca.evalf(ji)).ravel()
    hits = np.flatnonzero(row)
    if len(hits) != 1 or row[hits[0]] != 1.0 or float(ca.evalf(fi - ca.mtimes(ji, z))) != 0.0:
        return None
    j = int(hits[0]) - 1  # column in z: t first, then x
    return v_idx.index(j) if j in v_idx else None


def detect(ode: Ode) -> SecondOrder | None:
    """The second-order structure of `ode`, or None where it has none (see the module docstring)."""
    nx = ode.x.numel()
    if nx < 2 or len(ode.linear_blocks) != 1:
        return None
    rb, cols = ode.linear_blocks[0]
    if any(c >= nx for c in cols):
        return None
    v_idx = list(cols)
    q_idx, r_idx, sigma = [], [], []
    for i in range(nx):
        if i in v_idx:
            continue
        k = _selection(ode, i, v_idx)
        if k is None:
            r_idx.append(i)
        else:
            q_idx.append(i)
            sigma.append(k)
    if sorted(sigma) != list(range(len(v_idx))):
        return None  # not one position per velocity
    a = ode.wsym[cols]
    if ca.depends_on(rb, ode.wsym[[k for k in range(ode.wsym.numel()) if k not in set(cols)]]):
        return None
    return SecondOrder(q_idx, v_idx, sigma, rb, a, r_idx, _symmetric(ode, rb, a))


def _symmetric(ode: Ode, rb: ca.SX, a: ca.SX, n: int = 5, seed: int = 0) -> bool:
    """M = dr/da symmetric (to rounding) at n random states near the start, inputs and default parameters."""
    m = ca.Function("m", [ode.t, ode.x, ode.u, ode.p], [ca.densify(ca.jacobian(rb, a))])
    rng = np.random.default_rng(seed)
    x0 = np.array([v.start for v in ode.states])
    p0 = np.array([v.start for v in ode.parameters])
    for _ in range(n):
        mm = np.array(m(0.0, x0 + 0.3 * rng.normal(size=x0.size), rng.normal(size=ode.u.numel()), p0))
        if not np.all(np.isfinite(mm)) or np.abs(mm - mm.T).max() > 1e-12 * (1.0 + np.abs(mm).max()):
            return False
    return True


def functions(ode: Ode, so: SecondOrder, ident: str) -> tuple[ca.Function, ca.Function]:
    """mb(t,x,u,p) -> (M, b, fr) and jacs(t,x,u,p,du,a) -> (Rq, Rv, Rr, rt, Fr, ftr): M dense column-major,
    Rq/Rv/Rr = dr/dx with the columns of q, v and the other states, rt = dr/dt + dr/du du; fr = der(x) of the
    other states, Fr their dense df/dx (all states), ftr their df/dt + df/du du (see the module docstring)."""
    args = [ode.t, ode.x, ode.u, ode.p]
    names = ["t", "x", "u", "p"]
    r = so.residual
    m = ca.densify(ca.jacobian(r, so.a))
    b = -ca.substitute(r, so.a, ca.DM.zeros(so.a.shape))
    fr = ode.xdot[so.r_idx] if so.r_idx else ca.SX(0, 1)
    f_mb = ca.Function(ident + "_mb", args, [m, b, fr], names, ["M", "b", "fr"])
    du = ca.SX.sym("du", ode.u.shape)
    tu, dtu = ca.vertcat(ode.t, ode.u), ca.vertcat(1, du)
    safe = nan_safe_sqrt(r, [ode.t, ode.x, ode.u, ode.p, so.a])
    rq = ca.densify(ca.jacobian(safe, ode.x[so.q_idx]))
    rv = ca.densify(ca.jacobian(safe, ode.x[so.v_idx]))
    rr = ca.densify(ca.jacobian(safe, ode.x[so.r_idx])) if so.r_idx else ca.SX(len(so.v_idx), 0)
    rt = ca.jtimes(safe, tu, dtu)
    if so.r_idx:
        fr_safe = nan_safe_sqrt(fr, [ode.t, ode.x, ode.u, ode.p])
        jr, ftr = ca.densify(ca.jacobian(fr_safe, ode.x)), ca.jtimes(fr_safe, tu, dtu)
    else:
        jr, ftr = ca.SX(0, ode.x.numel()), ca.SX(0, 1)
    f_jacs = ca.Function(
        ident + "_jacs", [*args, du, so.a], [rq, rv, rr, rt, jr, ftr], [*names, "du", "a"],
        ["Rq", "Rv", "Rr", "rt", "Fr", "ftr"],
    )  # fmt: skip
    return f_mb, f_jacs


def output_derivative_function(ode: Ode, ident: str) -> ca.Function:
    """outd(t,x,u,p,du,xdot) -> dy = dg/dt + dg/dx xdot + dg/du du: the outputs' time derivative with der(x)
    given (the wrapper has it from the mass matrix) instead of the solved ODE inside (1,318 operations for
    the Body instead of 3,676). Differentiated from the nan-safe rebuild, as the dense path's."""
    args = [ode.t, ode.x, ode.u, ode.p]
    du, xdot = ca.SX.sym("du", ode.u.shape), ca.SX.sym("xdot", ode.x.shape)
    if ode.y.numel():
        y_safe = nan_safe_sqrt(ode.y, args)
        dy = ca.jtimes(y_safe, ca.vertcat(ode.t, ode.x, ode.u), ca.vertcat(1, xdot, du))
    else:
        dy = ca.SX(0, 1)
    return ca.Function(ident + "_outd", [*args, du, xdot], [dy], ["t", "x", "u", "p", "du", "xdot"], ["dy"])
