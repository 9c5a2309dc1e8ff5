"""Observers: the recorder, the online metrics of the study, and the fall detector (libcosim's term).

Each observer declares the "unit.variable" names it reads (`variables`), gets their slot indices at
`start`, and sees the consistent values at every communication point (`observe`), where returning a
reason string stops the run cleanly (the fall detector does). Integrals use the trapezoidal rule over the
communication points; an RMS is sqrt(integral / duration).

Reference angles for the tracking metrics (Eq. 4 and Eq. 7) come from the units themselves: the joint
controller's `thetaRef[1..6]` (the Fourier reference it tracks) and, for the HAT, the residual unit's
`phiRef` when that output exists (otherwise the HAT is left out of Eq. 4 and the summary says so).
Reference segment angles are built down the chain exactly as `pyorchestrate.data.conventions` does:
φ_thigh = φ_HAT + θ_hip, φ_shank = φ_thigh + θ_knee, φ_foot = φ_shank + θ_ankle. A caller can pass any
other reference as a function t → 7 segment angles (`TrackingMetric(reference=...)`).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from pyorchestrate.master import Observer, ObserverContext

SEGMENTS = ("HAT", "thighR", "shankR", "footR", "thighL", "shankL", "footL")
JOINTS = ("hipR", "kneeR", "ankleR", "hipL", "kneeL", "ankleL")
BODY_MASSES = ("mHAT", "mThigh[1]", "mThigh[2]", "mShank[1]", "mShank[2]", "mFoot[1]", "mFoot[2]")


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
    """time (exact, repr) + columns as CSV with `digits` significant digits (None: full repr), one header row."""
    fmt = f"{{:.{digits}g}}" if digits else None
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time", *columns])
        for t, row in zip(time, data, strict=True):
            vals = (repr(float(x)) for x in row) if fmt is None else (fmt.format(x) for x in row.tolist())
            w.writerow([repr(float(t)), *vals])


class _Integral:
    """Trapezoidal ∫ f dt over equally spaced communication points, fed in blocks of rows."""

    def __init__(self, size: int, h: float):
        self.h = h
        self.acc = np.zeros(size)
        self.first: np.ndarray | None = None
        self.last = np.zeros(size)
        self.count = 0

    def add(self, f: np.ndarray) -> None:
        """f: (rows, size) integrand values at consecutive communication points."""
        if f.shape[0] == 0:
            return
        if self.first is None:
            self.first = f[0].copy()
        self.acc += f.sum(axis=0)
        self.last = f[-1].copy()
        self.count += f.shape[0]

    def value(self) -> np.ndarray:
        if self.count < 2 or self.first is None:
            return np.zeros_like(self.acc)
        return self.h * (self.acc - 0.5 * (self.first + self.last))

    def duration(self) -> float:
        return max(self.count - 1, 0) * self.h


def _window_start(
    ctx: ObserverContext, controller: str, skip_first_stride: bool, start: float | None
) -> float:
    """Start time of the Eq. 4 / Eq. 7 integrals: `start` if given, else one stride period (2π/omegaGait
    of the controller) after the run's start when skip_first_stride (the paper's 'strides after the
    first': the start-up transient is left out), else the run's start."""
    if start is not None:
        return float(start)
    if skip_first_stride and ctx.has(f"{controller}.omegaGait"):
        w = ctx.get(f"{controller}.omegaGait")
        if w > 0:
            return ctx.start_time + 2 * math.pi / w
    return ctx.start_time


def _from(t: np.ndarray, t_start: float) -> int:
    """First row at or after t_start (rows are consecutive communication points)."""
    return int(np.searchsorted(t, t_start - 1e-12))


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


class Metric:
    """An online metric fed blocks of consecutive communication points by `MetricSet` (vectorised, so the
    per-step cost is one row copy for all metrics together). Call order: variables(has), start(ctx),
    update(t, block) repeatedly (block columns in variables() order), summary()."""

    def variables(self, has) -> Sequence[str]:
        return ()

    def start(self, ctx: ObserverContext) -> None:
        pass

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        pass

    def summary(self) -> dict:
        return {}


class MetricSet(Observer):
    """Buffers the union of its metrics' variables at every communication point and hands each metric
    its columns in blocks of `chunk` rows (and the remainder at the end)."""

    name = "metrics"

    def __init__(self, metrics: Sequence[Metric], chunk: int = 512):
        self.metrics = list(metrics)
        self.chunk = chunk

    def variables(self, has) -> Sequence[str]:
        self.names: list[str] = []
        self.cols: list[list[int]] = []
        for m in self.metrics:
            own = list(m.variables(has))
            for v in own:
                if v not in self.names:
                    self.names.append(v)
            self.cols.append([self.names.index(v) for v in own])
        return self.names

    def start(self, ctx: ObserverContext) -> None:
        self.idx = ctx.index(self.names)
        self.buf = np.zeros((self.chunk, len(self.names)))
        self.tbuf = np.zeros(self.chunk)
        self.k = 0
        for m in self.metrics:
            m.start(ctx)

    def observe(self, n: int, t: float, values: np.ndarray) -> None:
        k = self.k
        np.take(values, self.idx, out=self.buf[k])
        self.tbuf[k] = t
        self.k = k + 1
        if self.k == self.chunk:
            self._flush()
        return None

    def observe_block(self, n0: int, t: np.ndarray, rows: np.ndarray) -> None:
        self._flush()
        block = rows[:, self.idx]
        for m, cols in zip(self.metrics, self.cols, strict=True):
            if cols:
                m.update(t, block[:, cols])

    def _flush(self) -> None:
        if self.k == 0:
            return
        block, t = self.buf[: self.k], self.tbuf[: self.k]
        for m, cols in zip(self.metrics, self.cols, strict=True):
            if cols:
                m.update(t, block[:, cols])
        self.k = 0

    def finish(self, n: int, t: float, values: np.ndarray) -> None:
        self._flush()

    def summary(self) -> dict:
        out: dict = {}
        for m in self.metrics:
            out.update(m.summary())
        return out


class TrackingMetric(Metric):
    """Eq. 4: ∫ Σ_i (φ_ref,i − φ_i)² dt over the 7 segment angles; RMS per segment and overall (degrees).

    `reference`, if given, is a vectorised function t (array) → (len(t), 7) reference segment angles (rad)
    used instead of the units' reference outputs."""

    def __init__(
        self,
        body: str = "body",
        controller: str = "controller",
        hat_ref: str = "residual.phiRef",
        reference: Callable[[np.ndarray], np.ndarray] | None = None,
        skip_first_stride: bool = True,
        start: float | None = None,
    ):
        self.body, self.controller, self.hat_ref_name, self.reference = body, controller, hat_ref, reference
        self.skip_first_stride, self.start_option = skip_first_stride, start
        self.available = False
        self.use_hat = False
        self.note = ""

    def variables(self, has) -> Sequence[str]:
        seg = [f"{self.body}.q[{i}]" for i in range(3, 10)]
        if not all(has(v) for v in seg):
            self.note = f"{self.body}.q[3..9] not available"
            return ()
        if self.reference is not None:
            self.available, self.use_hat = True, True
            return seg
        refs = [f"{self.controller}.thetaRef[{j}]" for j in range(1, 7)]
        if not all(has(v) for v in refs):
            self.note = f"{self.controller}.thetaRef[1..6] not available"
            return ()
        self.available = True
        self.use_hat = has(self.hat_ref_name)
        if not self.use_hat:
            self.note = f"{self.hat_ref_name} not available: HAT left out of Eq. 4"
        return seg + refs + ([self.hat_ref_name] if self.use_hat else [])

    def start(self, ctx: ObserverContext) -> None:
        self.integral = _Integral(7, ctx.step)
        self.whole = _Integral(7, ctx.step)  # fallback for runs that end before the window starts
        self.t_start = _window_start(ctx, self.controller, self.skip_first_stride, self.start_option)

    @staticmethod
    def reference_segments(hat: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
        """Reference segment angles (rows × 7) down the chain from the HAT and joint references (rad)."""
        r = np.empty((hat.shape[0], 7))
        r[:, 0] = hat
        r[:, 1] = hat + theta_ref[:, 0]
        r[:, 2] = r[:, 1] + theta_ref[:, 1]
        r[:, 3] = r[:, 2] + theta_ref[:, 2]
        r[:, 4] = hat + theta_ref[:, 3]
        r[:, 5] = r[:, 4] + theta_ref[:, 4]
        r[:, 6] = r[:, 5] + theta_ref[:, 5]
        return r

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        seg = block[:, :7]
        if self.reference is not None:
            ref = np.asarray(self.reference(t), dtype=float).reshape(len(t), 7)
        else:
            hat = block[:, 13] if self.use_hat else seg[:, 0]
            ref = self.reference_segments(hat, block[:, 7:13])
        e2 = (ref - seg) ** 2
        self.whole.add(e2)
        self.integral.add(e2[_from(t, self.t_start) :])

    def summary(self) -> dict:
        if not self.available or self.whole.duration() == 0:
            return {"tracking_rms_deg": None, "eq4_integral_rad2s": None, "tracking_note": self.note or None}
        acc, t_from = self.integral, self.t_start
        if acc.duration() == 0:  # the run ended before the window: report the whole run, say so
            acc, t_from = self.whole, None
            self.note = (
                self.note + "; " if self.note else ""
            ) + "run shorter than the skipped first stride: whole run"
        self.integral = acc
        integ = acc.value()
        segs = [k for k, s in enumerate(SEGMENTS) if self.use_hat or s != "HAT"]
        rms = np.degrees(np.sqrt(np.maximum(integ, 0.0) / self.integral.duration()))
        per = {SEGMENTS[k]: float(rms[k]) for k in segs}
        per["overall"] = float(math.sqrt(np.mean([rms[k] ** 2 for k in segs])))
        return {
            "tracking_rms_deg": per,
            "eq4_integral_rad2s": float(integ[segs].sum()),
            "metrics_from_s": t_from,
            "tracking_note": self.note or None,
        }


class AnkleMetric(Metric):
    """Eq. 7: ∫ (θ_ankle,normal − θ_ankle,prosthesis)² dt, the normal ankle being the controller's
    reference for that joint (thetaRef[j]); RMS in degrees."""

    def __init__(
        self,
        joint: int,
        body: str = "body",
        controller: str = "controller",
        skip_first_stride: bool = True,
        start: float | None = None,
    ):
        self.joint, self.body, self.controller = joint, body, controller
        self.skip_first_stride, self.start_option = skip_first_stride, start
        self.available = False

    def variables(self, has) -> Sequence[str]:
        names = [f"{self.body}.theta[{self.joint}]", f"{self.controller}.thetaRef[{self.joint}]"]
        self.available = all(has(v) for v in names)
        return names if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        self.integral = _Integral(1, ctx.step)
        self.whole = _Integral(1, ctx.step)
        self.t_start = _window_start(ctx, self.controller, self.skip_first_stride, self.start_option)

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        e = block[:, 1:2] - block[:, 0:1]
        self.whole.add(e * e)
        self.integral.add((e * e)[_from(t, self.t_start) :])

    def summary(self) -> dict:
        if not self.available or self.whole.duration() == 0:
            return {"ankle_rms_deg": None, "eq7_integral_rad2s": None}
        acc = self.integral if self.integral.duration() > 0 else self.whole
        v = float(acc.value()[0])
        return {
            "ankle_rms_deg": math.degrees(math.sqrt(max(v, 0.0) / acc.duration())),
            "eq7_integral_rad2s": v,
            "prosthetic_joint": JOINTS[self.joint - 1],
        }


def _body_weight(ctx: ObserverContext, body: str) -> float | None:
    names = [f"{body}.{m}" for m in BODY_MASSES]
    if not all(ctx.has(n) for n in names):
        return None
    g = ctx.get(f"{body}.g") if ctx.has(f"{body}.g") else 9.81
    return sum(ctx.get(n) for n in names) * abs(g)


class ResidualMetric(Metric):
    """Peak and RMS of the pelvis residual force magnitude |(Fx, Fy)| (N, and in body weights) and of the
    residual HAT torque (N·m), from what the body actually applied (`resApplied`). The peak is over the
    whole run (start-up included); `residual_peak_steady_*` is over the strides after the first, the same
    window as Eq. 4."""

    def __init__(self, body: str = "body", controller: str = "controller"):
        self.body, self.controller = body, controller
        self.available = False

    def variables(self, has) -> Sequence[str]:
        names = [f"{self.body}.resApplied[{i}]" for i in (1, 2, 3)]
        self.available = all(has(v) for v in names)
        return names if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        self.bw = _body_weight(ctx, self.body)
        self.integral = _Integral(2, ctx.step)
        self.peak_f = self.peak_m = 0.0
        self.peak_steady: float | None = None
        self.t_start = _window_start(ctx, self.controller, True, None)

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        sq = np.empty((block.shape[0], 2))
        sq[:, 0] = block[:, 0] ** 2 + block[:, 1] ** 2
        sq[:, 1] = block[:, 2] ** 2
        self.integral.add(sq)
        self.peak_f = max(self.peak_f, float(sq[:, 0].max()))
        self.peak_m = max(self.peak_m, float(np.abs(block[:, 2]).max()))
        steady = sq[_from(t, self.t_start) :, 0]
        if steady.size:
            self.peak_steady = max(self.peak_steady or 0.0, float(steady.max()))

    def summary(self) -> dict:
        out: dict = {"body_weight_N": getattr(self, "bw", None)}
        if not self.available or self.integral.duration() == 0:
            out.update(residual_peak_N=None, residual_rms_N=None, residual_peak_bw=None)
            return out
        ms = self.integral.value() / self.integral.duration()
        peak = math.sqrt(self.peak_f)
        out.update(
            residual_peak_N=peak,
            residual_rms_N=math.sqrt(max(ms[0], 0.0)),
            residual_peak_bw=peak / self.bw if self.bw else None,
            residual_torque_peak_Nm=self.peak_m,
            residual_torque_rms_Nm=math.sqrt(max(ms[1], 0.0)),
        )
        if self.peak_steady is not None:
            steady = math.sqrt(self.peak_steady)
            out.update(
                residual_peak_steady_N=steady, residual_peak_steady_bw=steady / self.bw if self.bw else None
            )
        return out


class GRFMetric(Metric):
    """Peak vertical ground reaction force per foot (N and body weights)."""

    def __init__(self, body: str = "body"):
        self.body = body
        self.available = False

    def variables(self, has) -> Sequence[str]:
        names = [f"{self.body}.grfR[2]", f"{self.body}.grfL[2]"]
        self.available = all(has(v) for v in names)
        return names if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        self.bw = _body_weight(ctx, self.body)
        self.peak = np.zeros(2)

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        self.peak = np.maximum(self.peak, block.max(axis=0))

    def summary(self) -> dict:
        if not self.available:
            return {"grf_peak_N": None, "grf_peak_bw": None}
        p = float(self.peak.max())
        bw = self.bw
        return {
            "grf_peak_N": p,
            "grf_peak_bw": p / bw if bw else None,
            "grf_peak_bw_right": float(self.peak[0]) / bw if bw else None,
            "grf_peak_bw_left": float(self.peak[1]) / bw if bw else None,
        }


class StrideCounter(Metric):
    """Counts right foot strikes from body.contactR: the starts of stance intervals, after dropping touches
    shorter than `min_touch` s (swing-phase toe scuffs) and merging a stance with a bounce that follows it
    within `merge_gap` s (the same rule as pyorchestrate.report.results.foot_strikes); a run that starts in
    contact has no strike at its first sample. Completed strides = strikes − 1."""

    def __init__(
        self,
        body: str = "body",
        signal: str = "contactR",
        min_touch: float = 0.02,
        merge_gap: float = 0.08,
        key_suffix: str = "",
        phase_offset: float = 0.0,
    ):
        """`key_suffix` names the summary keys (the left foot: "_left"); `phase_offset` is where in the
        reference cycle that foot's data strike is (left: 0.5, half a cycle after the right)."""
        self.name_sig = f"{body}.{signal}"
        self.key_suffix, self.phase_offset = key_suffix, phase_offset
        self.min_touch, self.merge_gap = min_touch, merge_gap
        self.strikes: list[float] = []
        self.available = False

    def variables(self, has) -> Sequence[str]:
        self.available = has(self.name_sig)
        return [self.name_sig] if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        # the reference's gait phase at a strike: 0 % is the data's right foot strike (pyorchestrate.data)
        self.omega = ctx.get("controller.omegaGait") if ctx.has("controller.omegaGait") else None
        self.phase = ctx.get("controller.phase") if ctx.has("controller.phase") else 0.0
        self.intervals: list[list[float]] = []  # [start, end] of contact; end = inf while open
        self.in_contact: bool | None = None
        self.t_first: float | None = None
        self.t_last = -math.inf

    def update(self, t: np.ndarray, block: np.ndarray) -> None:
        c = block[:, 0] > 0.5
        if self.in_contact is None:
            self.in_contact = bool(c[0])
            self.t_first = float(t[0])
            if self.in_contact:
                self.intervals.append([float(t[0]), math.inf])
        prev = np.concatenate([[self.in_contact], c[:-1]])
        for i in np.nonzero(c != prev)[0]:
            if c[i]:
                self.intervals.append([float(t[i]), math.inf])
            elif self.intervals:
                self.intervals[-1][1] = float(t[i])
        self.in_contact = bool(c[-1])
        self.t_last = float(t[-1])

    def _strikes(self) -> list[float]:
        merged: list[list[float]] = []
        for a, b in self.intervals:
            b = min(b, self.t_last)
            if b - a < self.min_touch and b < self.t_last:
                continue  # a scuff (an open interval at the end of the run is kept)
            if merged and a - merged[-1][1] < self.merge_gap:
                merged[-1][1] = b  # a bounce right after the stance
            else:
                merged.append([a, b])
        return [a for a, _ in merged if a > (self.t_first if self.t_first is not None else -math.inf)]

    def summary(self) -> dict:
        sfx = self.key_suffix
        strikes_key = "right_foot_strikes_s" if not sfx else f"foot_strikes_s{sfx}"
        if not self.available:
            return {f"strides{sfx}": None, strikes_key: None}
        self.strikes = self._strikes()
        out = {f"strides{sfx}": max(len(self.strikes) - 1, 0), strikes_key: list(self.strikes)}
        if self.omega and len(self.strikes) > 1:
            # where in the reference cycle the model's foot lands relative to the data's strike of that
            # foot (right: 0 %, left: 50 %); strikes after the first, wrapped to [-50, 50) %
            ph = [
                ((self.omega * t + self.phase) / (2 * math.pi) - self.phase_offset + 0.5) % 1.0 - 0.5
                for t in self.strikes[1:]
            ]
            out[f"foot_strike_phase_pct{sfx}"] = 100.0 * float(np.mean(ph))
        return out


class FallDetector(Observer):
    """Stops the run when the hip drops below `min_hip_height` (default: `hip_fraction` of its initial
    height), the HAT leans more than `max_hat_deg` from vertical, or a watched value is not finite."""

    name = "fall"

    def __init__(
        self,
        body: str = "body",
        min_hip_height: float | None = None,
        hip_fraction: float = 0.6,
        max_hat_deg: float = 60.0,
    ):
        self.body = body
        self.min_hip_height, self.hip_fraction, self.max_hat = (
            min_hip_height,
            hip_fraction,
            math.radians(max_hat_deg),
        )
        self.fell, self.fall_time, self.fall_reason = False, None, None

    def variables(self, has) -> Sequence[str]:
        names = [f"{self.body}.q[2]", f"{self.body}.q[3]"]
        self.available = all(has(v) for v in names)
        return names if self.available else ()

    def start(self, ctx: ObserverContext) -> None:
        self.fell, self.fall_time, self.fall_reason = False, None, None
        if self.available:
            self.iy, self.iphi = (int(i) for i in ctx.index([f"{self.body}.q[2]", f"{self.body}.q[3]"]))
            self.threshold = self.min_hip_height

    def observe(self, n: int, t: float, values: np.ndarray) -> str | None:
        if not self.available:
            return None
        y, phi = float(values[self.iy]), float(values[self.iphi])
        if self.threshold is None:
            self.threshold = self.hip_fraction * y
        if y >= self.threshold and -self.max_hat <= phi <= self.max_hat:
            return None  # the common case, decided with two comparisons (NaN fails both)
        reason = None
        if not (math.isfinite(y) and math.isfinite(phi)):
            reason = "non-finite body state"
        elif y < self.threshold:
            reason = f"hip height {y:.3f} m below {self.threshold:.3f} m"
        elif abs(phi) > self.max_hat:
            reason = f"HAT angle {math.degrees(phi):.1f} deg beyond ±{math.degrees(self.max_hat):.0f} deg"
        if reason:
            self.fell, self.fall_time, self.fall_reason = True, t, reason
        return reason

    def stop_index(self, n0: int, t: np.ndarray, rows: np.ndarray) -> int | None:
        if not self.available or rows.shape[0] == 0:
            return None
        y, phi = rows[:, self.iy], rows[:, self.iphi]
        thr = self.threshold if self.threshold is not None else self.hip_fraction * float(y[0])
        ok = (y >= thr) & (phi >= -self.max_hat) & (phi <= self.max_hat)  # NaN fails
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if bad.size else None

    def observe_block(self, n0: int, t: np.ndarray, rows: np.ndarray) -> str | None:
        if not self.available or rows.shape[0] == 0:
            return None
        if self.threshold is None:
            self.threshold = self.hip_fraction * float(rows[0, self.iy])
        i = self.stop_index(n0, t, rows)
        return None if i is None else self.observe(n0 + i, float(t[i]), rows[i])

    def summary(self) -> dict:
        return {"fell": self.fell, "fall_time": self.fall_time, "fall_reason": self.fall_reason}


def prosthetic_joints(system, body: str = "body", controller: str = "controller") -> list[int]:
    """Joints (1-based) whose body.tau0[j] is driven by a unit other than the controller."""
    out = []
    for c in system.connections:
        if c.end_element == body and c.end_connector.startswith("tau0[") and c.start_element != controller:
            out.append(int(c.end_connector[5:-1]))
    return sorted(set(out))


def default_observers(system, **options) -> list[Observer]:
    """The study's metrics for a system: Eq. 4 tracking, Eq. 7 per prosthetic ankle, residuals, GRF, strides,
    fall detection. `options` go to FallDetector (min_hip_height, hip_fraction, max_hat_deg),
    TrackingMetric (hat_ref, reference) and to both Eq. 4 and Eq. 7 (skip_first_stride, start)."""
    fall_opts = {k: options.pop(k) for k in ("min_hip_height", "hip_fraction", "max_hat_deg") if k in options}
    track_opts = {k: options.pop(k) for k in ("hat_ref", "reference") if k in options}
    window = {k: options.pop(k) for k in ("skip_first_stride", "start") if k in options}
    track_opts.update(window)
    if options:
        from pyorchestrate.errors import UserError

        raise UserError(f"unknown metric option(s): {', '.join(options)}")
    metrics: list[Metric] = [TrackingMetric(**track_opts)]
    metrics += [AnkleMetric(j, **window) for j in prosthetic_joints(system) if j in (3, 6)]
    metrics += [ResidualMetric(), GRFMetric(), StrideCounter()]
    metrics += [StrideCounter(signal="contactL", key_suffix="_left", phase_offset=0.5)]
    return [MetricSet(metrics), FallDetector(**fall_opts)]


def default_record(system) -> list[str]:
    """Every output of every unit (what result.csv holds by default)."""
    names = []
    for unit in system.components:
        for v in system.interface(unit).of_causality("output"):
            if v.type == "Real":
                names.append(f"{unit}.{v.name}")
    return names
