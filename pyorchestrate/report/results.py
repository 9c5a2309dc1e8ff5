"""Read a result directory (`result.csv`, `summary.json`), detect strides, and fold signals onto % of stride.

A result directory is what `pyorchestrate run` writes (docs/report.md). Columns are `<unit>.<FMI variable>`;
whatever is absent is simply not available to the figures (they skip and say so). Body parameters come from
`summary.json` `parameters` ("body.lThigh[1]"), else from the Body FMU's defaults, else from de Leva's
70 kg, 1.75 m male (the Body model's documented defaults), with a note saying which was used.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.report.kinematics import (
    DEFAULT_BODY_FMU,
    GEOMETRY_PARAMETERS,
    MASS_PARAMETERS,
    BodyGeometry,
    fmu_parameter_defaults,
)
from pyorchestrate.running.body import G, body_mass
from pyorchestrate.running.contacts import foot_strikes
from pyorchestrate.running.grf import N_POINTS, fold

DEFAULT_SPEED = 3.0


@dataclass
class RunData:
    """One run's recorded columns, summary and the body description the figures need."""

    path: Path
    time: np.ndarray
    columns: dict[str, np.ndarray]
    summary: dict
    parameters: dict[str, float]  # Body parameters without the unit prefix ("lThigh[1]")
    geometry: BodyGeometry
    body_mass: float  # kg, sum of the segment masses (prosthetic segments included)
    g: float
    speed: float
    amputation: str | None  # "right", "left" or None
    notes: list[str] = field(default_factory=list)

    @property
    def body_weight(self) -> float:
        """m g (N)."""
        return self.body_mass * self.g

    @property
    def label(self) -> str:
        """Short name for titles: the result directory's name and the system file's stem."""
        name = self.path.name
        if name.startswith(".") and ".tmp-" in name:  # `pyorchestrate run` draws in .OUT.tmp-XXXX
            name = name[1 : name.index(".tmp-")]
        system = self.summary.get("system")
        stem = Path(str(system)).stem if system else ""
        return f"{name} ({stem})" if stem and stem not in name and name not in stem else name

    def has(self, *names: str) -> bool:
        """True when every named column was recorded."""
        return all(n in self.columns for n in names)

    def missing(self, *names: str) -> list[str]:
        """The named columns that were not recorded."""
        return [n for n in names if n not in self.columns]

    def col(self, name: str) -> np.ndarray:
        """One column (KeyError naming it when absent)."""
        return self.columns[name]

    def vector(self, base: str, indices: Sequence[int]) -> np.ndarray | None:
        """Columns base[i] for the 1-based indices stacked as (N, len(indices)), or None if any is absent."""
        names = [f"{base}[{i}]" for i in indices]
        if not self.has(*names):
            return None
        return np.stack([self.columns[n] for n in names], axis=-1)

    @property
    def prosthetic_side(self) -> int | None:
        """0 for a right, 1 for a left amputation, else None."""
        return {"right": 0, "left": 1}.get(self.amputation or "")

    def strikes(self, side: int) -> np.ndarray:
        """Foot-strike times (s) of side 0 (right, body.grfR[2]) or 1 (left, body.grfL[2])."""
        name = "body.grfR[2]" if side == 0 else "body.grfL[2]"
        if name not in self.columns:
            return np.empty(0)
        return foot_strikes(self.time, self.columns[name])


def _read_csv(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            rows = [r for r in reader if r]
    except FileNotFoundError:
        raise UserError(
            f"{path}: file not found (a result directory holds result.csv and summary.json)"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    if not header:
        raise UserError(f"{path}: empty file (expected a header row starting with 'time')")
    header = [h.strip() for h in header]
    if "time" not in header:
        raise UserError(
            f"{path}: no 'time' column in the header (expected time in s and one column per variable)"
        )
    if len(rows) < 2:
        raise UserError(f"{path}: {len(rows)} data rows; at least 2 are needed")
    data = np.empty((len(rows), len(header)))
    for r, cells in enumerate(rows):
        if len(cells) != len(header):
            raise UserError(f"{path}: line {r + 2} has {len(cells)} values, the header has {len(header)}")
        for c, cell in enumerate(cells):
            try:
                data[r, c] = float(cell)
            except ValueError:
                raise UserError(
                    f"{path}: column '{header[c]}', line {r + 2}: '{cell}' is not a number"
                ) from None
    t = data[:, header.index("time")]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise UserError(f"{path}: column 'time' must be finite and strictly increasing")
    cols = {h: data[:, i] for i, h in enumerate(header) if h != "time"}
    return t, cols


def _read_summary(path: Path, notes: list[str]) -> dict:
    if not path.is_file():
        notes.append(
            f"{path.name} missing: body defaults, {DEFAULT_SPEED:g} m/s reference, no amputation assumed"
        )
        return {}
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise UserError(f"{path}: expected a JSON object at the top level")
    return obj


def _body_parameters(summary: Mapping, notes: list[str]) -> dict[str, float]:
    """Body parameters from the run, completed by the FMU's (or de Leva's) defaults for any absent name."""
    given = summary.get("parameters") or {}
    run = {k[len("body.") :]: float(v) for k, v in given.items() if k.startswith("body.") and _is_number(v)}
    needed = [*GEOMETRY_PARAMETERS, *MASS_PARAMETERS, "g"]
    absent = [n for n in needed if n not in run]
    if not absent:
        return run
    fmu = None
    src = (summary.get("fmus") or {}).get("body", {})
    if isinstance(src, Mapping) and src.get("source") and Path(str(src["source"])).is_file():
        fmu = Path(str(src["source"]))
    elif DEFAULT_BODY_FMU.is_file():
        fmu = DEFAULT_BODY_FMU
    if fmu is not None:
        defaults = fmu_parameter_defaults(fmu)
        where = f"{fmu.name} defaults"
    else:
        from pyorchestrate.data.anthropometry import subject_parameters

        defaults = {**subject_parameters(mass=70.0, height=1.75, sex="male").parameters, "g": G}
        where = "de Leva 70 kg / 1.75 m male (no Body FMU found)"
    filled = [n for n in absent if n in defaults]
    if [n for n in absent if n not in defaults]:
        raise UserError(f"body parameters: {', '.join(n for n in absent if n not in defaults)} unknown")
    notes.append(
        f"body parameters {', '.join(filled[:4])}{' ...' if len(filled) > 4 else ''} not in summary.json: "
        f"taken from {where}"
    )
    return {**{n: defaults[n] for n in filled}, **run}


def _is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


def _amputation(summary: Mapping) -> str | None:
    amp = summary.get("amputation")
    if amp in ("right", "left"):
        return amp
    if amp is None and "amputation" in summary:
        return None
    joint = summary.get("prosthetic_joint")  # the master's AnkleMetric: "ankleR" / "ankleL"
    if joint in ("ankleR", "ankleL"):
        return "right" if joint == "ankleR" else "left"
    # older summaries: infer from the system file name (systems/amputee_right.ssd) or a prosthesis unit
    system = str(summary.get("system") or "").lower()
    for side in ("right", "left"):
        if f"amputee_{side}" in system:
            return side
    if any(str(k).startswith(("sach.", "lock.")) for k in summary.get("parameters") or {}):
        return "right"
    return None


def load_run(result_dir: str | Path) -> RunData:
    """Load a result directory; bad or missing result.csv raises UserError naming the file."""
    path = Path(result_dir)
    if not path.is_dir():
        raise UserError(f"{path}: not a result directory (expected a folder with result.csv)")
    notes: list[str] = []
    t, cols = _read_csv(path / "result.csv")
    summary = _read_summary(path / "summary.json", notes)
    params = _body_parameters(summary, notes)
    geom = BodyGeometry.from_parameters(params)
    g = float(params.get("g", G))
    mass = body_mass(params.get, body="")
    bw = summary.get("body_weight_N")
    if _is_number(bw) and abs(float(bw) / g - mass) > 0.01 * mass:
        notes.append(
            f"summary body_weight_N {float(bw):.1f} N differs from the segment masses' {mass * g:.1f} N"
        )
    speed = summary.get("speed")  # the gait's own speed (its system's annotation)
    if speed is None:
        speed = DEFAULT_SPEED
        notes.append(f"no speed in summary.json: reference at {DEFAULT_SPEED:g} m/s")
    elif not _is_number(speed) or not 0.5 <= float(speed) <= 12:
        raise UserError(f"{path / 'summary.json'}: speed = {speed!r}; expected a number in m/s (0.5-12)")
    return RunData(
        path=path,
        time=t,
        columns=cols,
        summary=summary,
        parameters=params,
        geometry=geom,
        body_mass=float(mass),
        g=g,
        speed=float(speed),
        amputation=_amputation(summary),
        notes=notes,
    )


# ---------------------------------------------------------------------------------------------- strides


def fold_strides(
    time: np.ndarray,
    y: np.ndarray,
    strikes: np.ndarray,
    n_points: int = N_POINTS,
    skip_first: bool = True,
) -> np.ndarray:
    """Resample y over each complete stride (strike k → strike k+1) onto 0..100 % (n_points samples).

    Returns shape (n_strides, n_points); with `skip_first` the first complete stride (start-up transient)
    is left out. y may be (N,) or (N, m) (then (n_strides, n_points, m)).
    """
    y = np.asarray(y, dtype=float)
    pct = np.linspace(0.0, 1.0, n_points)
    out = []
    for k in range(len(strikes) - 1):
        t0, t1 = strikes[k], strikes[k + 1]
        if t0 < time[0] or t1 > time[-1]:
            continue
        tt = t0 + pct * (t1 - t0)
        if y.ndim == 1:
            out.append(np.interp(tt, time, y))
        else:
            out.append(np.stack([np.interp(tt, time, y[:, j]) for j in range(y.shape[1])], axis=-1))
    if skip_first:
        out = out[1:]
    shape = (0, n_points) if y.ndim == 1 else (0, n_points, y.shape[1])
    return np.asarray(out) if out else np.empty(shape)


def fold_intervals(
    time: np.ndarray, y: np.ndarray, intervals: Sequence[tuple[float, float]], n_points: int = N_POINTS
) -> np.ndarray:
    """Resample y over each (t0, t1) onto 0..100 % of the interval: shape (n_intervals, n_points)."""
    rows = [fold(time, y, t0, t1, n_points) for t0, t1 in intervals]
    return np.asarray(rows) if rows else np.empty((0, n_points))


# ---------------------------------------------------------------------------------------------- reference


@dataclass
class ReferenceCurves:
    """Measured reference at a speed: per-curve mean, SD (own units) and rate of the mean over 0..100 %."""

    speed: float
    stride_time: float
    source: str
    pct: np.ndarray
    mean: dict[str, np.ndarray]
    sd: dict[str, np.ndarray]
    rate: dict[str, np.ndarray]  # d(mean)/dt per second, from an order-6 Fourier fit of the mean
    stance_pct: np.ndarray
    stance_mean: dict[str, np.ndarray]  # "vgrf", "apgrf" over % stance (BW)
    stance_sd: dict[str, np.ndarray]
    notes: list[str] = field(default_factory=list)


def _stance_grf(speed: float, notes: list[str]) -> tuple[np.ndarray, dict, dict]:
    """running_grf_stance.csv (3.0 and 4.0 m/s columns), linear in speed between them, clamped outside."""
    from pyorchestrate.running.stance import stance_grf_data

    if not 3.0 <= speed <= 4.0:
        w = min(max(speed - 3.0, 0.0), 1.0)
        notes.append(f"stance GRF measured at 3.0 and 4.0 m/s only: the {3.0 + w:g} m/s curve is shown")
    return stance_grf_data(speed)


def reference_curves(speed: float = DEFAULT_SPEED) -> ReferenceCurves:
    """The shipped Hamner & Delp reference at `speed` (blended/extrapolated as pyorchestrate.data does)."""
    from pyorchestrate.data.fourier import fit_fourier
    from pyorchestrate.data.reference import interpolate_cycle

    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cycle = interpolate_cycle(float(speed))
    notes += [str(w.message) for w in caught]
    t = cycle.time()
    rate = {k: fit_fourier(t, y, cycle.omega, 6).series.rate(t) for k, y in cycle.mean.items()}
    spct, smean, ssd = _stance_grf(float(speed), notes)
    return ReferenceCurves(
        speed=float(speed),
        stride_time=cycle.stride_time,
        source=cycle.source,
        pct=cycle.pct,
        mean=dict(cycle.mean),
        sd=dict(cycle.sd),
        rate=rate,
        stance_pct=spct,
        stance_mean=smean,
        stance_sd=ssd,
        notes=notes,
    )
