"""The second-order structure of a mechanical ODE, for a cheaper Rosenbrock step.

A model whose states split into positions q and velocities v with der(q) = P v (P a permutation) and one
linear block M(q) der(v) = b(t, q, v, u) for every der(v) (a multibody model as the optimal control writes
it: mass matrix and forces) is integrated by the wrapper without the 18x18 Jacobian of the solved ODE:
- f: M and b from one generated function, der(v) = M \\ b by a Cholesky factorisation (M is symmetric
  positive definite);
- J: the residual r = M a - b differentiated at a = der(v) (Rq = dr/dq, Rv = dr/dv, rt = dr/dt + dr/du du),
  which is far cheaper than differentiating M \\ b symbolically;
- the iteration matrix g I - J (g = 1 / (gamma h)) reduced to the velocities,
  S = g M + Rv + Rq P / g, an LU of n/2 x n/2 instead of n x n.
Models without this structure (a state outside q and v, several linear blocks) keep the dense Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from pyorchestrate.build.causalize import Ode, _nan_safe_sqrt


@dataclass
class SecondOrder:
    """q = x[q_idx], v = x[v_idx], der(q[i]) = v[sigma[i]]; residual r(t, x, u, p, a) = M(q) a - b."""

    q_idx: list[int]
    v_idx: list[int]
    sigma: list[int]
    residual: ca.SX
    a: ca.SX  # the block's unknowns der(v), in v order


def detect(ode: Ode) -> SecondOrder | None:
    """The second-order structure of `ode`, or None where it has none (see the module docstring)."""
    nx = ode.x.numel()
    if nx < 2 or len(ode.linear_blocks) != 1:
        return None
    rb, cols = ode.linear_blocks[0]
    if any(c >= nx for c in cols) or 2 * len(cols) != nx:
        return None
    v_idx = list(cols)
    q_idx = [i for i in range(nx) if i not in set(v_idx)]
    z = ca.vertcat(ode.t, ode.x, ode.u, ode.p)
    fq = ode.xdot[q_idx]
    jq = ca.jacobian(fq, z)
    if ca.depends_on(jq, z) or ca.depends_on(fq - ca.mtimes(jq, z), z):
        return None  # der(q) is not a constant linear map of the states
    sel = np.array(ca.evalf(jq))
    if np.any(np.array(ca.evalf(fq - ca.mtimes(jq, z))) != 0):
        return None
    sigma = []
    for row in sel:
        hits = np.flatnonzero(row)
        if len(hits) != 1 or row[hits[0]] != 1.0:
            return None
        j = int(hits[0]) - 1  # column in z: t first, then x
        if j not in v_idx:
            return None
        sigma.append(v_idx.index(j))
    if sorted(sigma) != list(range(len(v_idx))):
        return None
    a = ode.wsym[cols]
    if ca.depends_on(rb, ode.wsym[[k for k in range(ode.wsym.numel()) if k not in set(cols)]]):
        return None
    return SecondOrder(q_idx, v_idx, sigma, rb, a)


def functions(ode: Ode, so: SecondOrder, ident: str) -> tuple[ca.Function, ca.Function]:
    """mb(t,x,u,p) -> (M, b) and jacs(t,x,u,p,du,a) -> (Rq, Rv, rt): M dense column-major, Rq with the
    columns of q, Rv of v, rt = dr/dt + dr/du du (see the module docstring)."""
    args = [ode.t, ode.x, ode.u, ode.p]
    names = ["t", "x", "u", "p"]
    r = so.residual
    m = ca.densify(ca.jacobian(r, so.a))
    b = -ca.substitute(r, so.a, ca.DM.zeros(so.a.shape))
    f_mb = ca.Function(ident + "_mb", args, [m, b], names, ["M", "b"])
    du = ca.SX.sym("du", ode.u.shape)
    safe = _nan_safe_sqrt(r, [ode.t, ode.x, ode.u, ode.p, so.a])
    rq = ca.densify(ca.jacobian(safe, ode.x[so.q_idx]))
    rv = ca.densify(ca.jacobian(safe, ode.x[so.v_idx]))
    rt = ca.jtimes(safe, ca.vertcat(ode.t, ode.u), ca.vertcat(1, du))
    f_jacs = ca.Function(
        ident + "_jacs", [*args, du, so.a], [rq, rv, rt], [*names, "du", "a"], ["Rq", "Rv", "rt"]
    )
    return f_mb, f_jacs
