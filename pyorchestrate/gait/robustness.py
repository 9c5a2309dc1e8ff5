"""A written gait on runs it was not chosen on: pushes at the hip at four phases of the stride, a start
speed off by ±10 %, segment masses off by ±5 %, a ground ±20 % stiffer or softer — each a check run of the
written system judged by the same gates as the check run itself (`CheckGates`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

#: the push impulse (N·s, forward and backward) and where in the right stride it begins (% from the strike)
PUSH_IMPULSE_NS = 30.0
PUSH_PHASES_PCT = (0.0, 25.0, 50.0, 75.0)
#: the push lands on the stride that begins at this right strike (counted from 0), or the last one that
#: leaves two strides after it
PUSH_STRIKE = 4
START_SPEED = 0.10
MASS = 0.05
CONTACT_STIFFNESS = 0.20


@dataclass(frozen=True)
class Case:
    """One perturbed run: a name, parameter overrides on top of the written system's, an optional push
    (time s, impulse x N·s, impulse y N·s)."""

    name: str
    kind: str
    overrides: dict[str, float] = field(default_factory=dict)
    push: tuple[float, float, float] | None = None


def push_cases(
    strikes: Sequence[float], phases_pct: Sequence[float], impulse: float = PUSH_IMPULSE_NS
) -> list[Case]:
    """Forward and backward pushes of `impulse` at each phase (% of the right stride) of the stride that
    begins at right strike PUSH_STRIKE (or the last that leaves two strides after it); [] for too few."""
    s = list(strikes)
    k = min(PUSH_STRIKE, len(s) - 3)
    if k < 1:
        return []
    t0, stride = s[k], s[k + 1] - s[k]
    return [
        Case(f"push {sign * impulse:+g} N·s at {pct:g} % of the stride", "push",
             push=(t0 + pct / 100.0 * stride, sign * impulse, 0.0))
        for pct in phases_pct for sign in (1, -1)
    ]  # fmt: skip


def cases(params: Mapping[str, float], strikes: Sequence[float]) -> tuple[list[Case], list[str]]:
    """The perturbed runs for a system with `params` whose check run struck the right foot at `strikes`;
    returns them and notes on any left out (a check run too short for a push)."""
    out = push_cases(strikes, PUSH_PHASES_PCT)
    notes = (
        [] if out else [f"pushes not run: the check run has {len(strikes)} right strikes (a push needs 4)"]
    )
    v = params.get("body.qd[1]")
    if v is not None:
        for f in (1 + START_SPEED, 1 - START_SPEED):
            out.append(Case(f"start speed x {f:g}", "start speed", {"body.qd[1]": v * f}))
    inertial = {k: v for k, v in params.items() if k.startswith(("body.m", "body.I")) and "Friction" not in k}
    for f in (1 + MASS, 1 - MASS):
        out.append(
            Case(f"segment masses and inertias x {f:g}", "masses", {k: v * f for k, v in inertial.items()})
        )
    kc = params.get("body.kContact")
    if kc is not None:
        for f in (1 + CONTACT_STIFFNESS, 1 - CONTACT_STIFFNESS):
            out.append(Case(f"contact stiffness x {f:g}", "contact stiffness", {"body.kContact": kc * f}))
    return out, notes


def run_cases(todo: Sequence[Case], run: Callable[[list], list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Each case's record: name, kind, passed, failed gates, fall, mean speed, strides, the push applied.
    `run(items)` runs the written system once per item (overrides, or (overrides, push)) and returns each
    run's record (`closedloop.run_settings`: in this process or on the check runs' workers)."""
    recs = run([(c.overrides, c.push) if c.push else c.overrides for c in todo])
    keep = ("failed_gates", "fell", "fall_time_s", "mean_speed_ms", "strides", "push")
    return [{"case": c.name, "kind": c.kind, "passed": not r["failed_gates"], **{k: r[k] for k in keep}}
            for c, r in zip(todo, recs, strict=True)]  # fmt: skip


def describe(rec: Mapping[str, Any]) -> str:
    """One line for a perturbed run: passed, or what it failed."""
    if rec["passed"]:
        return f"  pass  {rec['case']}"
    why = f"fell at {rec['fall_time_s']:.2f} s" if rec.get("fell") else "; ".join(rec["failed_gates"][:4])
    more = len(rec["failed_gates"]) - 4
    return f"  FAIL  {rec['case']}: {why}" + (f" (+{more} more)" if more > 0 and not rec.get("fell") else "")
