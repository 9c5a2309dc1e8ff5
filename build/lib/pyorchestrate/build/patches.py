"""Compatibility patches for pymoca 0.12.0 with casadi 3.8 (applied once, on import).

Each patch is needed by a construct the project's models use; tests/test_build_features.py shows each one:
- noEvent(e) -> e and smooth(p, e) -> e   (pymoca: 'Unknown function noEvent/smooth')
- asin/acos/atan/atan2 -> CasADi arcsin/arccos/arctan/atan2 (pymoca does not map them)
- a / b: pymoca maps '/' to MX.__div__, which casadi 3.8 removed -> __truediv__
- functions declared inside a package get CasADi-legal names ('P.f' -> 'P_f')
"""

from __future__ import annotations

import casadi as ca
from pymoca import ast
from pymoca.backends.casadi import generator as _g

_UNARY = {"asin": ca.asin, "acos": ca.acos, "atan": ca.atan}
_applied = False


def apply() -> None:
    """Install the patches (idempotent)."""
    global _applied
    if _applied:
        return
    orig_exit = _g.Generator.exitExpression
    orig_get_function = _g.Generator.get_function

    def exit_expression(self, tree):
        op = tree.operator.name if isinstance(tree.operator, ast.ComponentRef) else tree.operator
        if op == "noEvent":
            self.src[tree] = self.get_mx(tree.operands[0])
            return
        if op == "smooth":
            self.src[tree] = self.get_mx(tree.operands[1])
            return
        if op in _UNARY and len(tree.operands) == 1:
            self.src[tree] = _UNARY[op](ca.MX(self.get_mx(tree.operands[0])))
            return
        if op == "atan2" and len(tree.operands) == 2:
            y, x = (ca.MX(self.get_mx(o)) for o in tree.operands)
            self.src[tree] = ca.atan2(y, x)
            return
        orig_exit(self, tree)

    def get_function(self, function_name):
        tree = self.root.classes.get(function_name) if hasattr(self.root, "classes") else None
        if tree is not None and "." in tree.name:
            tree.name = tree.name.replace(".", "_")
        return orig_get_function(self, function_name)

    if not hasattr(ca.MX, "__div__"):
        _g.OP_MAP["/"] = "__truediv__"
    _g.Generator.exitExpression = exit_expression
    _g.Generator.get_function = get_function
    _applied = True
