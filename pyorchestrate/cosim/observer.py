"""Observers (libcosim's term): what watches a run. The base class, the context an observer gets at
start, and the recorder.

Each observer declares the "unit.variable" names it reads (`variables`), gets their slot indices at
`start`, and sees the consistent values at every communication point (`observe`), where returning a
reason string stops the run cleanly.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence

import numpy as np

from pyorchestrate.cosim.fmi import Slave
from pyorchestrate.errors import UserError

ConnectionTuple = tuple[str, str, str, str]


class ObserverContext:
    """What an observer may ask the execution at start: slot indices of variables, slow reads, setup."""

    def __init__(
        self,
        slaves: Mapping[str, Slave],
        connections: Sequence[ConnectionTuple],
        slots: dict[str, int],
        t0: float,
        h: float,
        n_steps: int,
    ):
        self._slaves = slaves
        self._connections = list(connections)
        self._slots = slots
        self.start_time, self.step, self.n_steps = t0, h, n_steps

    def index(self, names: Sequence[str]) -> np.ndarray:
        """Indices into the `values` vector passed to observe() for "unit.variable" names."""
        missing = [n for n in names if n not in self._slots]
        if missing:
            raise UserError(
                f"variables not available to observers: {', '.join(missing)} (declare them in variables())"
            )
        return np.array([self._slots[n] for n in names], dtype=np.intp)

    def has(self, name: str) -> bool:
        """True if "unit.variable" exists in the system (whether or not it was declared)."""
        unit, _, var = name.partition(".")
        s = self._slaves.get(unit)
        return s is not None and var in s.interface.variables

    def get(self, name: str) -> float:
        """Current value of any "unit.variable" (slow path: parameters at start)."""
        unit, _, var = name.partition(".")
        try:
            slave = self._slaves[unit]
        except KeyError:
            raise UserError(f"unknown unit '{unit}' in '{name}'") from None
        return float(slave.get([var])[0])

    @property
    def connections(self) -> list[ConnectionTuple]:
        return list(self._connections)


class Observer:
    """Base class (libcosim's observer). Call order per run: variables(), start(ctx), observe(n, t, values)
    at every communication point, finish(n, t, values) once (also after a stop or an FMI error)."""

    name = "observer"

    def variables(self, ctx_has) -> Sequence[str]:
        """ "unit.variable" names this observer reads every step (`ctx_has(name)` tells what exists)."""
        return ()

    def start(self, ctx: ObserverContext) -> None:
        """Look up slot indices and parameters; reset accumulators."""

    def observe(self, n: int, t: float, values: np.ndarray) -> str | None:
        """Inspect the consistent values at t_n; return a reason string to stop the run cleanly."""
        return None

    def finish(self, n: int, t: float, values: np.ndarray) -> None:
        """Called once when the run ends (normally, stopped, or by an FMI error)."""

    # Block interface, used by the compiled loop (pyorchestrate.cosim.native): an observer that defines
    # observe_block(n0, t, rows) gets consecutive communication points at once (rows[i] is the value
    # vector at t[i], step n0 + i); stop_index(n0, t, rows) must be free of side effects and return the
    # first row at which the observer would stop the run, or None. Observers without observe_block make
    # the execution use the Python loop.
    observe_block = None

    def stop_index(self, n0: int, t: np.ndarray, rows: np.ndarray) -> int | None:
        return None

    def summary(self) -> dict:
        """JSON-serialisable results of this observer."""
        return {}


#: significant digits of the values in result.csv (time is written exactly): 7 is float32's resolution,
#: ~1e-7 relative, far below what the report and the metrics resolve; full repr() doubles the file
CSV_DIGITS = 7


def write_csv(
    path: str | os.PathLike,
    time: np.ndarray,
    columns: Sequence[str],
    data: np.ndarray,
    digits: int | None = CSV_DIGITS,
) -> None:
    """time (exact, repr) + columns as CSV with `digits` significant digits (None: full repr), one header row.

    The rows are formatted a block at a time by one %-format of the whole block (the same text as
    csv.writer with repr / format(x, ".7g") per value, at a fraction of the cost)."""
    time = np.asarray(time, dtype=float).ravel()
    data = np.asarray(data, dtype=float).reshape(time.size, len(columns))
    cell = "%r" if digits is None else f"%.{digits}g"
    row = "%r" + ("," + cell) * len(columns) + "\r\n"  # csv.writer's line terminator
    table = np.column_stack([time, data])
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerow(["time", *columns])
        for k in range(0, table.shape[0], CSV_BLOCK_ROWS):
            block = table[k : k + CSV_BLOCK_ROWS]
            fh.write((row * block.shape[0]) % tuple(block.ravel().tolist()))


#: rows formatted at once by write_csv (bounds the size of one formatted string)
CSV_BLOCK_ROWS = 1000


class Recorder(Observer):
    """Records chosen variables every `interval` seconds (rounded to a whole number of macro steps)."""

    name = "recorder"

    def __init__(self, variables: Sequence[str], interval: float | None = None, *, strict: bool = True):
        self.requested = list(variables)
        self.interval = interval
        self.strict = strict
        self.columns: list[str] = []
        self.time = np.zeros(0)
        self.data = np.zeros((0, 0))
        self.every = 1
        self.h = 0.0

    def variables(self, has) -> Sequence[str]:
        self.columns = [v for v in self.requested if self.strict or has(v)]
        return self.columns

    def start(self, ctx: ObserverContext) -> None:
        self.idx = ctx.index(self.columns)
        h = self.h = ctx.step
        self.every = max(1, round((self.interval or h) / h))
        rows = ctx.n_steps // self.every + 2
        self._t = np.zeros(rows)
        self._d = np.zeros((rows, len(self.columns)))
        self._k = 0
        self._last_n = -1
        self._last_recorded = -1

    def observe(self, n: int, t: float, values: np.ndarray) -> None:
        self._last_n = n
        if n % self.every == 0:
            self._store(n, t, values)
        return None

    def observe_block(self, n0: int, t: np.ndarray, rows: np.ndarray) -> None:
        first = (-n0) % self.every
        sel = slice(first, rows.shape[0], self.every)
        m = len(range(first, rows.shape[0], self.every))
        if m:
            if self._k + m > self._t.size:  # only if the run is longer than planned
                grow = max(self._t.size, self._k + m - self._t.size)
                self._t = np.concatenate([self._t, np.zeros(grow)])
                self._d = np.concatenate([self._d, np.zeros((grow, self._d.shape[1]))])
            self._t[self._k : self._k + m] = t[sel]
            self._d[self._k : self._k + m] = rows[sel][:, self.idx]
            self._k += m
            self._last_recorded = n0 + first + (m - 1) * self.every
        self._last_n = n0 + rows.shape[0] - 1

    def _store(self, n: int, t: float, values: np.ndarray) -> None:
        if self._k >= self._t.size:  # only if the run is longer than planned
            self._t = np.concatenate([self._t, np.zeros(self._t.size)])
            self._d = np.concatenate([self._d, np.zeros_like(self._d)])
        self._t[self._k] = t
        np.take(values, self.idx, out=self._d[self._k])
        self._k += 1
        self._last_recorded = n

    def finish(self, n: int, t: float, values: np.ndarray) -> None:
        # keep the last observed point (the stop or fall time) even off the recording grid
        if self._last_n >= 0 and self._last_recorded != self._last_n and n == self._last_n:
            self._store(n, t, values)
        self.time = self._t[: self._k].copy()
        self.data = self._d[: self._k].copy()

    def summary(self) -> dict:
        return {"recorded_samples": int(self.time.size), "record_interval_s": self.every * self.h}
