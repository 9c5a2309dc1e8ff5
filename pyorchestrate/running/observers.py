"""The running layer's observers for a co-simulation: one that keeps the body's channels for the summary
and one that stops the run at a fall (both by the definitions in this package)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pyorchestrate.cosim.observer import Observer, ObserverContext
from pyorchestrate.running.falls import FallRule
from pyorchestrate.running.footpoints import GEOMETRY
from pyorchestrate.running.trajectory import Trajectory, channel_names


class TrajectoryObserver(Observer):
    """Keeps every running channel that the system has, at every communication point."""

    name = "running"

    def __init__(self, body: str = "body", controller: str = "controller", hat_ref: str | None = None):
        """`hat_ref`: the HAT reference variable; None = the controller's `phiRef` when its trunk law is
        on (`trunkEnable` = 1), else the residual unit's `phiRef`."""
        self.body, self.controller, self.hat_ref_option = body, controller, hat_ref
        self.hat_ref = hat_ref or "residual.phiRef"
        self.names: list[str] = []
        self.trajectory: Trajectory | None = None
        self.params: dict[str, float] = {}

    def variables(self, has) -> Sequence[str]:
        groups = channel_names(self.body, self.controller, self.hat_ref)
        self.names = [n for names in groups.values() if names and all(has(v) for v in names) for n in names]
        own = f"{self.controller}.phiRef"
        if self.hat_ref_option is None and has(own) and has(f"{self.controller}.trunkEnable"):
            self.names.append(own)
        return self.names

    #: parameters read at start (when the system has them): the gait clock and speed, and the body's
    #: masses and contact-point geometry
    PARAMETERS = (
        "controller.omegaGait",
        "controller.phase",
        "controller.trunkEnable",
        "controller.psiStrikeR",
        "controller.psiStrikeL",
    )

    def start(self, ctx: ObserverContext) -> None:
        from pyorchestrate.running.body import BODY_MASSES

        body = (*BODY_MASSES, "g", *GEOMETRY)
        wanted = [*self.PARAMETERS, *(f"{self.body}.{m}" for m in body)]
        wanted = [w.replace("controller.", f"{self.controller}.", 1) for w in wanted]
        self.params = {w: ctx.get(w) for w in wanted if ctx.has(w)}
        self.idx = ctx.index(self.names)
        self._t = np.zeros(ctx.n_steps + 2)
        self._d = np.zeros((ctx.n_steps + 2, len(self.names)))
        self._k = 0
        self.ctx = ctx
        self.trajectory = None

    def observe(self, n: int, t: float, values: np.ndarray) -> None:
        k = self._k
        self._t[k] = t
        np.take(values, self.idx, out=self._d[k])
        self._k = k + 1
        return None

    def observe_block(self, n0: int, t: np.ndarray, rows: np.ndarray) -> None:
        k, m = self._k, rows.shape[0]
        self._t[k : k + m] = t
        self._d[k : k + m] = rows[:, self.idx]
        self._k = k + m

    def finish(self, n: int, t: float, values: np.ndarray) -> None:
        tt, d = self._t[: self._k], self._d[: self._k]
        cols = {name: d[:, j] for j, name in enumerate(self.names)}
        hat_ref = self.hat_ref
        if (
            f"{self.controller}.phiRef" in cols
            and self.params.get(f"{self.controller}.trunkEnable", 0.0) > 0.5
        ):
            hat_ref = f"{self.controller}.phiRef"
        self.hat_ref_used = hat_ref if hat_ref in cols else None
        if f"{self.body}.q[1]" in cols and self._k:
            self.trajectory = Trajectory.from_columns(tt, cols.get, self.body, self.controller, hat_ref)


class FallDetector(Observer):
    """Stops the run at the first sample that is a fall by `FallRule` (`rule`, or its options as keywords);
    `fell`, `fall_time` and `fall_reason` say what happened."""

    name = "fall"

    def __init__(self, body: str = "body", rule: FallRule | None = None, **rule_options):
        self.body = body
        self.rule = rule or FallRule(**rule_options)
        self.available = False
        self.fell, self.fall_time, self.fall_reason = False, None, None

    def variables(self, has) -> Sequence[str]:
        names = [f"{self.body}.q[2]", f"{self.body}.q[3]"]
        self.available = all(has(v) for v in names)
        return names if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        self.threshold: float | None = None
        self._lim = math.radians(self.rule.max_hat_deg)
        self.fell, self.fall_time, self.fall_reason = False, None, None
        if self.available:
            self.iy, self.iphi = (int(i) for i in ctx.index([f"{self.body}.q[2]", f"{self.body}.q[3]"]))

    def _fire(self, t: float, y: float, phi: float) -> str | None:
        reason = self.rule.reason(y, phi, self.threshold)  # type: ignore[arg-type]
        if reason:
            self.fell, self.fall_time, self.fall_reason = True, t, reason
        return reason

    def observe(self, n: int, t: float, values: np.ndarray) -> str | None:
        if not self.available:
            return None
        y, phi = values[self.iy], values[self.iphi]
        if self.threshold is None:
            self.threshold = self.rule.threshold(float(y))
        if y >= self.threshold and -self._lim <= phi <= self._lim:
            return None  # the common case, two comparisons (NaN fails both)
        return self._fire(t, float(y), float(phi))

    def stop_index(self, n0: int, t: np.ndarray, rows: np.ndarray) -> int | None:
        if not self.available or rows.shape[0] == 0:
            return None
        thr = self.threshold if self.threshold is not None else self.rule.threshold(float(rows[0, self.iy]))
        return self.rule.first(rows[:, self.iy], rows[:, self.iphi], thr)

    def observe_block(self, n0: int, t: np.ndarray, rows: np.ndarray) -> str | None:
        if not self.available or rows.shape[0] == 0:
            return None
        if self.threshold is None:
            self.threshold = self.rule.threshold(float(rows[0, self.iy]))
        i = self.rule.first(rows[:, self.iy], rows[:, self.iphi], self.threshold)
        return (
            None if i is None else self._fire(float(t[i]), float(rows[i, self.iy]), float(rows[i, self.iphi]))
        )

    def summary(self) -> dict:
        return {"fell": self.fell, "fall_time": self.fall_time, "fall_reason": self.fall_reason}
