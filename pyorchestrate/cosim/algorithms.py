"""Co-simulation algorithms as small objects: each turns the units and connections into the order in which
the units exchange values at a communication point and says where each unit's outputs are read (right
after its doStep, or during the exchange once its inputs are set): libcosim's algorithm. A new algorithm
is a new class; `make_plan` (pyorchestrate.cosim.plan) only follows what the object says.

- `GaussSeidel` (default): outputs are made consistent in dependency order at each communication point.
  Outputs that depend on no driven input (states) are read right after doStep; then the units are visited
  in a topological order of the direct-feedthrough graph (edge A→B when B reads an output of A that depends
  directly on A's inputs, from each FMU's ModelStructure): set inputs, read the feedthrough outputs. A cycle
  of feedthrough outputs (an algebraic loop) is refused with the loop named. Input derivatives can be
  handed on in the same order (interpolated inputs).
- `Jacobi`: every unit steps with the inputs read after the previous step (what FMPy's SSP simulator
  does): a feedthrough output arrives one macro step late per unit on the path.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from pyorchestrate.errors import UserError, did_you_mean

ConnectionTuple = tuple[str, str, str, str]  # (start unit, start variable, end unit, end variable)
IsFeedthrough = Callable[[str, str], bool]
#: one FMI read call: the variables of one unit read together (contiguous value slots)
ReadGroup = list[str]


@dataclass
class Reads:
    """Where one unit's outputs are read in a step: `after_step` right after its doStep, `in_exchange` at
    the communication point, after its inputs are set; each a list of read calls."""

    after_step: list[ReadGroup] = field(default_factory=list)
    in_exchange: list[ReadGroup] = field(default_factory=list)


class Algorithm:
    """How a communication point is made consistent: the exchange order and where outputs are read.
    The base is Jacobi's rule: every output read after the step, the exchange only sets inputs."""

    name = "algorithm"
    #: input derivatives (interpolated inputs) can be passed on
    supports_input_derivatives = False

    def order(
        self, units: Sequence[str], conns: Sequence[ConnectionTuple], is_ft: IsFeedthrough
    ) -> list[str]:
        """The order in which units set inputs (and read feedthrough outputs) at a communication point."""
        return list(units)

    def place_reads(
        self,
        order: Sequence[str],
        conns: Sequence[ConnectionTuple],
        is_ft: IsFeedthrough,
        outputs: Mapping[str, tuple[list[str], list[str]]],
    ) -> dict[str, Reads]:
        """unit -> where its (state outputs, feedthrough outputs and extra variables) are read. The two
        lists lie in that order in contiguous value slots, so a read call is one of them or both in order."""
        return {
            u: Reads(after_step=[g for g in (states, rest) if g]) for u, (states, rest) in outputs.items()
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class Jacobi(Algorithm):
    name = "jacobi"


class GaussSeidel(Algorithm):
    name = "gauss-seidel"
    supports_input_derivatives = True

    def place_reads(
        self,
        order: Sequence[str],
        conns: Sequence[ConnectionTuple],
        is_ft: IsFeedthrough,
        outputs: Mapping[str, tuple[list[str], list[str]]],
    ) -> dict[str, Reads]:
        """Feedthrough outputs are read in the exchange, after the unit's inputs are set. A unit's state
        outputs need a read of their own right after doStep only if a unit visited no later than itself
        (or itself, through a self-connection) consumes them; otherwise they are read together with its
        feedthrough outputs (one FMI call less per step)."""
        pos = {name: i for i, name in enumerate(order)}
        early = {su for su, sv, du, _ in conns if pos[du] <= pos[su] and not is_ft(su, sv)}
        out: dict[str, Reads] = {}
        for u, (states, rest) in outputs.items():
            if states and u in early:
                out[u] = Reads(after_step=[states], in_exchange=[rest] if rest else [])
            else:
                out[u] = Reads(in_exchange=[states + rest] if states or rest else [])
        return out

    def order(
        self, units: Sequence[str], conns: Sequence[ConnectionTuple], is_ft: IsFeedthrough
    ) -> list[str]:
        """Topological order of the direct-feedthrough graph; an algebraic loop is a UserError."""
        names = list(units)
        edges: dict[str, set[str]] = {n: set() for n in names}
        via: dict[tuple[str, str], str] = {}
        for su, sv, du, dv in conns:
            if is_ft(su, sv):
                if su == du:
                    raise UserError(
                        f"algebraic loop: {su}.{sv} depends directly on {du}'s inputs and feeds {du}.{dv}"
                    )
                edges[su].add(du)
                via.setdefault((su, du), f"{su}.{sv} -> {du}.{dv}")
        indeg = {n: 0 for n in names}
        for a in edges:
            for b in edges[a]:
                indeg[b] += 1
        ready = [n for n in names if indeg[n] == 0]
        order: list[str] = []
        while ready:
            n = ready.pop(0)
            order.append(n)
            for b in sorted(edges[n], key=names.index):
                indeg[b] -= 1
                if indeg[b] == 0:
                    ready.append(b)
            ready.sort(key=names.index)
        if len(order) < len(names):
            left = [n for n in names if n not in order]
            loop = [via[(a, b)] for a in left for b in edges[a] if b in left]
            raise UserError(
                "algebraic loop between units "
                + ", ".join(left)
                + " through feedthrough outputs: "
                + "; ".join(loop)
            )
        return order


ALGORITHMS: Mapping[str, type[Algorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def algorithm(name: str) -> Algorithm:
    """The Algorithm a command line names ("gauss-seidel", "jacobi")."""
    try:
        return ALGORITHMS[name]()
    except (KeyError, TypeError):
        raise UserError(
            f"algorithm '{name}': expected one of {', '.join(ALGORITHMS)}{did_you_mean(str(name), ALGORITHMS)}"
        ) from None


def checked(alg: object) -> Algorithm:
    """`alg` itself when it is an Algorithm object; a name or anything else is a UserError saying what to pass."""
    if isinstance(alg, Algorithm):
        return alg
    raise UserError(
        f"algorithm {alg!r}: expected an Algorithm object, e.g. pyorchestrate.cosim.GaussSeidel() or Jacobi() "
        "(pyorchestrate.cosim.algorithms.algorithm(name) maps a name to one)"
    )
