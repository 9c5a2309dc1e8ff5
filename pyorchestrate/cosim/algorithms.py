"""Co-simulation algorithms as small objects: each turns the units and connections into the order in which
the units exchange values at a communication point (libcosim's algorithm).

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

from pyorchestrate.errors import UserError

ConnectionTuple = tuple[str, str, str, str]  # (start unit, start variable, end unit, end variable)
IsFeedthrough = Callable[[str, str], bool]


class Algorithm:
    """How a communication point is made consistent."""

    name = "algorithm"
    #: feedthrough outputs are read during the exchange, after the unit's inputs are set
    reads_in_exchange = False
    #: input derivatives (interpolated inputs) can be passed on
    supports_input_derivatives = False

    def order(
        self, units: Sequence[str], conns: Sequence[ConnectionTuple], is_ft: IsFeedthrough
    ) -> list[str]:
        """The order in which units set inputs (and read feedthrough outputs) at a communication point."""
        return list(units)


class Jacobi(Algorithm):
    name = "jacobi"


class GaussSeidel(Algorithm):
    name = "gauss-seidel"
    reads_in_exchange = True
    supports_input_derivatives = True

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


def algorithm(spec: str | Algorithm) -> Algorithm:
    """An Algorithm from its name ("gauss-seidel", "jacobi") or itself."""
    if isinstance(spec, Algorithm):
        return spec
    try:
        return ALGORITHMS[spec]()
    except (KeyError, TypeError):
        raise UserError(f"algorithm '{spec}': expected one of {', '.join(ALGORITHMS)}") from None
