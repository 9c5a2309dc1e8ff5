"""CasADi DAE residual -> explicit ODE xdot = f(t, x, u, p), outputs y = g(t, x, u, p).

Block-triangular sorting (Dulmage-Mendelsohn, `Sparsity.btf`) of d r / d [der(x); z]; each block must be
affine in its own unknowns and is solved symbolically (scalar division or a linear solve, so a mass-matrix
equation `M*der(v) = rhs` becomes `der(v) = M \\ rhs`). `self_check` evaluates the original residual at the
solution, relative to the size of the terms, at random points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from pyorchestrate.build.frontend import FlatModel
from pyorchestrate.build.symbolic import nan_safe_sqrt as _nan_safe_sqrt
from pyorchestrate.errors import BuildError


def scalar_names(sym) -> list[str]:
    """Modelica-style scalar names in CasADi (column-major) vectorisation order."""
    name, (r, c) = sym.name(), sym.shape
    if r * c == 1:
        return [name]
    if c == 1:
        return [f"{name}[{i + 1}]" for i in range(r)]
    return [f"{name}[{k % r + 1},{k // r + 1}]" for k in range(r * c)]


def numeric_vec(value, shape) -> np.ndarray | None:
    """A pymoca attribute value (scalar, list, nested list, DM) as a column-major vector, or None."""
    if isinstance(value, ca.MX | ca.SX):
        return None
    if isinstance(value, ca.DM):
        value = np.array(value)
    a = np.array(value, dtype=float)
    n = shape[0] * shape[1]
    if a.size == 1:
        return np.full(n, float(a.ravel()[0]))
    if a.size != n:
        raise BuildError(f"value {value!r} does not fit shape {shape}")
    return a.reshape(shape).ravel(order="F")


@dataclass
class Variable:
    """One scalar FMI variable as the emitter needs it."""

    name: str
    unit: str = ""
    description: str = ""
    start: float | None = None
    min: float | None = None  # Modelica `min`/`max` attributes (None: unbounded or not a constant)
    max: float | None = None


def _bounds(v: object, attr: str, shape: tuple[int, ...]) -> list[float | None] | None:
    """Per-scalar values of a numeric `min`/`max` attribute (infinite -> None); None if absent/symbolic."""
    value = getattr(v, attr, None)
    if value is None or isinstance(value, ca.MX | ca.SX):
        return None
    try:
        vec = numeric_vec(value, shape)
    except Exception:  # an expression pymoca left symbolic: no bound in the modelDescription
        return None
    return [float(b) if np.isfinite(b) else None for b in vec]


@dataclass
class Ode:
    """The explicit ODE and its metadata (all CasADi expressions in SX)."""

    name: str
    description: str
    t: ca.SX
    x: ca.SX
    u: ca.SX
    p: ca.SX
    xdot: ca.SX
    y: ca.SX
    x0: ca.SX
    w: ca.SX
    wsym: ca.SX
    r: ca.SX
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]  # algebraic outputs (computed by y)
    parameters: list[Variable]
    state_outputs: list[int] = field(default_factory=list)  # indices of states declared `output`
    blocks: list[int] = field(default_factory=list)
    #: every block of more than one unknown: its residual (earlier blocks substituted, affine in its
    #: unknowns) and the indices of its unknowns in w = [der(x); z] (build.second_order reads them)
    linear_blocks: list[tuple[ca.SX, list[int]]] = field(default_factory=list)

    def functions(self, ident: str, jacobian: bool = True) -> tuple[ca.Function, ...]:
        """ode(t,x,u,p), out(t,x,u,p), x0(p), outd(t,x,u,p,du): the outputs' first time derivative, and
        (unless jacobian=False) jac(t,x,u,p,du): the ODE's Jacobian and time derivative (jacobian_function)."""
        args = [self.t, self.x, self.u, self.p]
        names = ["t", "x", "u", "p"]
        f_ode = ca.Function(ident + "_ode", args, [self.xdot], names, ["xdot"])
        f_out = ca.Function(ident + "_out", args, [self.y], names, ["y"])
        f_x0 = ca.Function(ident + "_x0", [self.p], [self.x0], ["p"], ["x0"])
        du = ca.SX.sym("du", self.u.shape)
        z = ca.vertcat(self.t, self.x, self.u)
        # nan-safe as for the Jacobian: d(pen*sqrt(pen)) of a contact point off the ground would be 0*inf = NaN in
        # the output derivatives of contact forces (read by a master that interpolates inputs)
        y_safe = _nan_safe_sqrt(self.y, [self.t, self.x, self.u, self.p]) if self.y.numel() else self.y
        dy = ca.jtimes(y_safe, z, ca.vertcat(1, self.xdot, du)) if self.y.numel() else ca.SX(0, 1)
        f_outd = ca.Function(ident + "_outd", [*args, du], [dy], [*names, "du"], ["dy"])
        if not jacobian:
            return f_ode, f_out, f_x0, f_outd
        return f_ode, f_out, f_x0, f_outd, self.jacobian_function(ident, du)

    def jacobian_function(self, ident: str, du: ca.SX) -> ca.Function:
        """jac(t,x,u,p,du) -> (J, ft) for the wrapper's Rosenbrock integrators: J = df/dx dense NX x NX
        (column-major), ft = df/dt + df/du du (the time derivative of f along interpolated inputs)."""
        f = _nan_safe_sqrt(self.xdot, [self.t, self.x, self.u, self.p])
        jac = ca.densify(ca.jacobian(f, self.x)) if self.x.numel() else ca.SX(0, 0)
        ft = ca.jtimes(f, ca.vertcat(self.t, self.u), ca.vertcat(1, du))
        args = [self.t, self.x, self.u, self.p, du]
        return ca.Function(ident + "_jac", args, [jac, ft], ["t", "x", "u", "p", "du"], ["J", "ft"])

    def output_dependencies(self) -> tuple[list[list[int]], list[list[int]]]:
        """For every output (algebraic, then state outputs): the states and inputs it depends on."""
        ys = ca.vertcat(self.y, *[self.x[i] for i in self.state_outputs]) if self.state_outputs else self.y
        dx = ca.jacobian(ys, self.x).sparsity() if self.x.numel() else None
        du = ca.jacobian(ys, self.u).sparsity() if self.u.numel() else None
        n = ys.numel()
        on_x = [
            sorted(set(dx.get_col()[k] for k in range(dx.nnz()) if dx.row()[k] == i)) if dx else []
            for i in range(n)
        ]
        on_u = [
            sorted(set(du.get_col()[k] for k in range(du.nnz()) if du.row()[k] == i)) if du else []
            for i in range(n)
        ]
        return on_x, on_u


def _sx_like(mx_syms):
    return [ca.SX.sym(s.name(), *s.shape) for s in mx_syms]


def _vars(syms, attrs, comments, value_attr) -> list[Variable]:
    out = []
    for sym, v in zip(syms, attrs, strict=True):
        vals = numeric_vec(getattr(v, value_attr), sym.shape) if value_attr else None
        unit = getattr(v, "unit", "")
        unit = unit if isinstance(unit, str) else ""
        lo, hi = _bounds(v, "min", sym.shape), _bounds(v, "max", sym.shape)
        for k, n in enumerate(scalar_names(sym)):
            start = float(vals[k]) if vals is not None else None
            out.append(
                Variable(
                    n,
                    unit,
                    comments.get(sym.name(), ""),
                    start,
                    lo[k] if lo is not None else None,
                    hi[k] if hi is not None else None,
                )
            )
    return out


def _parameter_values(flat: FlatModel, p: list) -> tuple[list, list[int]]:
    """Each parameter as an expression of the independent ones (a parameter bound to others is substituted,
    chains of bindings resolved), and the indices of the independent (numeric, exposed, tunable) ones."""
    model = flat.model
    mx_p = [v.symbol for v in model.parameters]
    p_expr = list(p)
    dependent = []
    for i, v in enumerate(model.parameters):
        if isinstance(v.value, ca.MX):
            dependent.append((i, ca.Function("pv", mx_p, [ca.MX(v.value)]).expand()))
    for _ in range(len(dependent) + 1):  # resolve chains of bindings
        for i, fv in dependent:
            p_expr[i] = ca.reshape(fv(*p_expr), p[i].shape)
    dep_idx = {i for i, _ in dependent}
    p_indep = [i for i in range(len(model.parameters)) if i not in dep_idx]
    for i in p_indep:
        v = model.parameters[i]
        val = numeric_vec(v.value, v.symbol.shape)
        if val is None or np.isnan(val).any():
            raise BuildError(f"model {flat.name}: parameter {v.symbol.name()} has no numeric value")
    return p_expr, p_indep


def _btf_blocks(name: str, r: ca.SX, wv: ca.SX) -> tuple[list[tuple[list[int], list[int]]], list[set[int]]]:
    """The residual's blocks (rows, columns) in block-triangular order of d r / d w, and for every row the
    unknowns it depends on."""
    nw = wv.numel()
    J = ca.jacobian(r, wv)
    nb, rowperm, colperm, rowblock, colblock, _crb, ccb = J.sparsity().btf()
    if ccb[3] != nw:
        raise BuildError(
            f"model {name}: structurally singular DAE (structural rank {ccb[3]} < {nw}); "
            "index reduction is not supported"
        )
    sp = J.sparsity()
    deps: list[set[int]] = [set() for _ in range(nw)]
    colind, row = sp.colind(), sp.row()
    for col in range(nw):
        for k in range(colind[col], colind[col + 1]):
            deps[row[k]].add(col)
    todo = []
    for b in range(nb):
        rows = [rowperm[k] for k in range(rowblock[b], rowblock[b + 1])]
        cols = [colperm[k] for k in range(colblock[b], colblock[b + 1])]
        todo.append((rows, cols))
    return todo, deps


def _solve_blocks(name: str, r: ca.SX, wv: ca.SX) -> tuple[ca.SX, list[int], list[tuple[ca.SX, list[int]]]]:
    """w = [der(x); z] solved block by block (each block affine in its own unknowns), the block sizes, and
    the residual and unknowns of every block of more than one unknown."""
    nw = wv.numel()
    todo, deps = _btf_blocks(name, r, wv)
    wsol: list = [None] * nw
    blocks = []
    linear: list[tuple[ca.SX, list[int]]] = []
    wnames = [str(wv[k]) for k in range(nw)]
    while todo:
        for bi, (rows, cols) in enumerate(todo):  # noqa: B007 (bi is used after the loop)
            need = set().union(*(deps[rr] for rr in rows)) - set(cols)
            if all(wsol[k] is not None for k in need):
                break
        else:
            raise BuildError(f"model {name}: no solvable block found (internal error)")
        rows, cols = todo.pop(bi)
        rb = r[rows]
        known = sorted(need)
        if known:
            rb = ca.substitute(rb, wv[known], ca.vertcat(*[wsol[k] for k in known]))
        wb = wv[cols]
        A = ca.jacobian(rb, wb)
        if ca.depends_on(A, wb):
            raise BuildError(
                f"model {name}: algebraic loop nonlinear in {[wnames[k] for k in cols]}; "
                "only blocks affine in their unknowns are supported"
            )
        b0 = ca.substitute(rb, wb, ca.DM.zeros(wb.shape))
        sol = -b0 / A if len(cols) == 1 else ca.solve(A, -b0)
        for k, col in enumerate(cols):
            wsol[col] = sol[k]
        blocks.append(len(cols))
        if len(cols) > 1:
            linear.append((rb, list(cols)))
    return (ca.vertcat(*wsol) if wsol else ca.SX(0, 1)), blocks, linear


def _outputs(flat: FlatModel, wexpr: ca.SX, nx: int) -> tuple[ca.SX, list[Variable], list[int]]:
    """The algebraic outputs' expressions and variables, and the indices of the states declared `output`
    (they stay one variable, the state)."""
    model = flat.model
    mx_x = [v.symbol for v in model.states]
    mx_z = [v.symbol for v in model.alg_states]
    state_names = [s.name() for s in mx_x]
    alg_names = [s.name() for s in mx_z]
    y_parts: list = []
    outputs: list[Variable] = []
    state_outputs: list[int] = []
    offsets = np.cumsum([0] + [s.numel() for s in mx_x])
    for name in model.outputs:
        if name in state_names:
            j = state_names.index(name)
            state_outputs += list(range(int(offsets[j]), int(offsets[j + 1])))
        elif name in alg_names:
            j = alg_names.index(name)
            off = sum(s.numel() for s in mx_z[:j])
            n = mx_z[j].numel()
            y_parts.append(wexpr[nx + off : nx + off + n])
            outputs += _vars([mx_z[j]], [model.alg_states[j]], flat.comments, None)
        else:
            raise BuildError(f"model {flat.name}: output {name} is neither a state nor an algebraic variable")
    yv = ca.vertcat(*y_parts) if y_parts else ca.SX(0, 1)
    return yv, outputs, state_outputs


def _start_states(flat: FlatModel, p_expr: list) -> ca.SX:
    """The states' start values as expressions of the parameters."""
    model = flat.model
    mx_p = [v.symbol for v in model.parameters]
    x0_parts = []
    for v in model.states:
        s = v.start
        if isinstance(s, ca.MX):
            fs = ca.Function("xs", mx_p, [s]).expand()
            val = fs(*p_expr)
            x0_parts.append(
                ca.vec(ca.reshape(val, v.symbol.shape))
                if val.numel() > 1
                else ca.repmat(val, v.symbol.numel(), 1)
            )
        else:
            x0_parts.append(ca.DM(numeric_vec(s, v.symbol.shape)))
    return ca.vertcat(*x0_parts) if x0_parts else ca.SX(0, 1)


def to_ode(flat: FlatModel) -> Ode:
    """The flat model's DAE solved for der(x) and the algebraic variables: the explicit ODE with its
    variables (start values of the states evaluated at the default parameters)."""
    model = flat.model
    mx_t = model.time
    mx_x = [v.symbol for v in model.states]
    mx_xd = [v.symbol for v in model.der_states]
    mx_z = [v.symbol for v in model.alg_states]
    mx_u = [v.symbol for v in model.inputs]
    mx_c = [v.symbol for v in model.constants]
    mx_p = [v.symbol for v in model.parameters]
    res_mx = ca.veccat(*model.equations)
    F = ca.Function("res", [mx_t, *mx_x, *mx_xd, *mx_z, *mx_u, *mx_c, *mx_p], [res_mx], {"allow_free": False})
    F = F.expand()

    t = ca.SX.sym("time")
    x, xd, z, u, p = (_sx_like(v) for v in (mx_x, mx_xd, mx_z, mx_u, mx_p))
    c_val = [ca.DM(numeric_vec(v.value, v.symbol.shape)).reshape(v.symbol.shape) for v in model.constants]
    p_expr, p_indep = _parameter_values(flat, p)

    r = F(t, *x, *xd, *z, *u, *c_val, *p_expr)
    xv, xdv, zv = ca.veccat(*x), ca.veccat(*xd), ca.veccat(*z)
    wv = ca.vertcat(xdv, zv)
    nw, nr = wv.numel(), r.numel()
    if nw != nr:
        raise BuildError(
            f"model {flat.name}: unbalanced: {nr} equations for {nw} unknowns (der(x) + algebraic)"
        )
    wexpr, blocks, linear = _solve_blocks(flat.name, r, wv)
    nx = xv.numel()
    xdot = wexpr[:nx] if nx else ca.SX(0, 1)

    states = _vars(mx_x, model.states, flat.comments, None)
    yv, outputs, state_outputs = _outputs(flat, wexpr, nx)
    uv = ca.veccat(*u) if u else ca.SX(0, 1)
    pv = ca.veccat(*[p[i] for i in p_indep]) if p_indep else ca.SX(0, 1)
    x0v = _start_states(flat, p_expr)
    x0_fun = ca.Function("x0", [pv], [x0v])

    inputs = _vars(mx_u, model.inputs, flat.comments, "start")
    for var in inputs:
        if var.start is None:
            var.start = 0.0
    params = _vars([mx_p[i] for i in p_indep], [model.parameters[i] for i in p_indep], flat.comments, "value")
    ode = Ode(
        name=flat.name,
        description=flat.description,
        t=t,
        x=xv,
        u=uv,
        p=pv,
        xdot=xdot,
        y=yv,
        x0=x0v,
        w=wexpr,
        wsym=wv,
        r=r,
        states=states,
        inputs=inputs,
        outputs=outputs,
        parameters=params,
        state_outputs=state_outputs,
        blocks=blocks,
        linear_blocks=linear,
    )
    p_default = np.array([v.start for v in params])
    x0 = np.array(x0_fun(p_default)).ravel() if nx else np.zeros(0)
    for var, val in zip(states, x0, strict=True):
        var.start = float(val)
    return ode


def self_check(ode: Ode, n: int = 20, seed: int = 0) -> float:
    """Largest relative residual of the original DAE at the causalised solution over random points.

    Relative to 1 + the largest magnitude of the solved unknowns at that point, so large contact forces
    do not trip an absolute limit."""
    rng = np.random.default_rng(seed)
    fw = ca.Function("fw", [ode.t, ode.x, ode.u, ode.p], [ode.w])
    fr = ca.Function("fr", [ode.t, ode.x, ode.wsym, ode.u, ode.p], [ode.r])
    p0 = np.array([v.start for v in ode.parameters])
    worst = 0.0
    for _ in range(n):
        t = rng.uniform(0, 1)
        x = np.array([v.start for v in ode.states]) + 0.1 * rng.normal(size=ode.x.numel())
        u = rng.normal(size=ode.u.numel())
        p = p0 * rng.uniform(0.8, 1.2, size=p0.size)
        w = np.array(fw(t, x, u, p)).ravel()
        res = np.abs(np.array(fr(t, x, w, u, p)).ravel())
        if not np.all(np.isfinite(w)):
            continue  # a random point outside the model's domain (e.g. sqrt of a negative)
        worst = max(worst, float(np.max(res, initial=0.0)) / (1.0 + float(np.max(np.abs(w), initial=0.0))))
    return worst
