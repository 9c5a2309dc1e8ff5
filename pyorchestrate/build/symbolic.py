"""CasADi expression helpers shared by the compiler (build.causalize) and the optimal control (ocp.model)."""

from __future__ import annotations

import casadi as ca


def nan_safe_sqrt(expr: ca.SX, syms: list[ca.SX]) -> ca.SX:
    """expr rebuilt with every sqrt(a) as if_else(a > 0, sqrt(a), 0): the same values where a >= 0, but
    derivatives without 0 * inf = NaN at a = 0 (e.g. d(pen*sqrt(pen))/dy of a contact point off the
    ground, where d sqrt(pen) = 0/0). Only for differentiating; expr itself is emitted unchanged."""
    f = ca.Function("f", syms, [expr])
    ins = [ca.vertsplit(ca.vec(s)) if s.numel() else [] for s in syms]
    work: dict[int, ca.SX] = {}
    out = [ca.SX(0)] * expr.numel()
    for k in range(f.n_instructions()):
        op, a, r = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[r[0]] = ins[a[0]][a[1]]
        elif op == ca.OP_OUTPUT:
            out[r[1]] = work[a[0]]
        elif op == ca.OP_CONST:
            work[r[0]] = ca.SX(f.instruction_constant(k))
        elif op == ca.OP_SQRT:
            x = work[a[0]]
            work[r[0]] = ca.if_else(x > 0, ca.sqrt(x), 0)
        elif len(a) == 1:
            work[r[0]] = ca.SX.unary(op, work[a[0]])
        elif len(a) == 2:
            work[r[0]] = ca.SX.binary(op, work[a[0]], work[a[1]])
        else:  # an operation this rebuild does not know: differentiate the expression as it is
            return expr
    rebuilt = ca.vertcat(*out) if out else ca.SX(0, 1)
    return ca.reshape(rebuilt, expr.shape)
