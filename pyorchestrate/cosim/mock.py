"""A pure-Python slave (`MockSlave`) with the FMU slave's call order, for testing the master without FMUs
(libcosim's mock slaves)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from pyorchestrate.cosim.fmi import Accessor, FMIError, Interface, Slave, Variable, check_parameters
from pyorchestrate.errors import UserError


class MockSlave(Slave):
    """A pure-Python slave for testing the master: the user supplies the dynamics as Python functions.

    `step(t, h, state, inputs, params) -> new_state` advances the state; `outputs(t, state, inputs, params)
    -> dict` gives the outputs at the current point from the current inputs. `feedthrough[output]` lists
    the inputs an output reads directly (default: none), reported as its ModelStructure dependencies: keep
    it truthful, as for a real FMU, since the master orders its calls by it.
    """

    def __init__(
        self,
        name: str,
        inputs: Mapping[str, float],
        outputs: Sequence[str],
        parameters: Mapping[str, float] | None = None,
        *,
        state0: Callable[[Mapping[str, float]], dict] | None = None,
        step: Callable[..., dict] | None = None,
        output_fn: Callable[..., Mapping[str, float]] | None = None,
        feedthrough: Mapping[str, Sequence[str]] | None = None,
        units: Mapping[str, str] | None = None,
        fail_at: tuple[str, float] | None = None,
    ):
        self.name = name
        self.warnings = []
        self.time = 0.0
        self._input_defaults = dict(inputs)
        self._param_defaults = dict(parameters or {})
        self._state0 = state0 or (lambda p: {})
        self._step = step or (lambda t, h, s, u, p: s)
        self._output_fn = output_fn or (lambda t, s, u, p: {})
        self._fail_at = fail_at
        self.calls: list[tuple[str, float]] = []  # (function, time) log, for order tests
        units = dict(units or {})
        ft = {o: tuple(feedthrough.get(o, ())) if feedthrough else () for o in outputs}
        variables: dict[str, Variable] = {}
        vr = itertools.count()
        for n, v in self._input_defaults.items():
            variables[n] = Variable(n, next(vr), "input", "continuous", unit=units.get(n), start=v)
        for n in outputs:
            variables[n] = Variable(
                n, next(vr), "output", "continuous", initial="calculated", unit=units.get(n)
            )
        for n, v in self._param_defaults.items():
            variables[n] = Variable(
                n, next(vr), "parameter", "fixed", initial="exact", unit=units.get(n), start=v
            )
        self.interface = Interface(
            model_name=f"Mock_{name}",
            guid="mock",
            model_identifier=f"Mock_{name}",
            variables=variables,
            output_dependencies=ft,
            source=f"<mock {name}>",
        )
        self.sha256 = "mock"
        self._running = False
        self.setup_count = 0

    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        check_parameters(self, parameters)
        self.time = float(start_time)
        self.u = dict(self._input_defaults)
        self.p = dict(self._param_defaults)
        for n, v in parameters.items():
            if n in self.p:
                self.p[n] = float(v)
            else:
                self.u[n] = float(v)
        self.state = dict(self._state0(self.p))
        self._running = True
        self.setup_count += 1
        self.calls.append(("setup", self.time))

    def _outputs(self) -> Mapping[str, float]:
        return self._output_fn(self.time, self.state, self.u, self.p)

    def reader(self, names: Sequence[str], out: np.ndarray) -> Accessor:
        names = list(names)
        for n in names:
            self._var(n)

        def read() -> None:
            self.calls.append(("get", self.time))
            vals = self._outputs()
            for i, n in enumerate(names):
                var = self.interface.variables[n]
                if var.causality == "output":
                    out[i] = vals[n]
                elif var.causality == "input":
                    out[i] = self.u[n]
                else:
                    out[i] = self.p[n]

        return read

    def writer(self, names: Sequence[str], src: np.ndarray) -> Accessor:
        names = list(names)
        for n in names:
            if self._var(n).causality == "output":
                raise UserError(f"<mock {self.name}>: '{self.name}.{n}' is an output and cannot be set")

        def write() -> None:
            self.calls.append(("set", self.time))
            for i, n in enumerate(names):
                if n in self.p:
                    self.p[n] = float(src[i])
                else:
                    self.u[n] = float(src[i])

        return write

    def do_step(self, t: float, h: float) -> None:
        self.calls.append(("doStep", t))
        self.time = t
        if self._fail_at is not None and t >= self._fail_at[1] - 1e-12:
            raise FMIError(self.name, self._fail_at[0], t, "mock failure", 3)
        self.state = dict(self._step(t, h, self.state, self.u, self.p))
        self.time = t + h

    def terminate(self) -> None:
        self._running = False
