"""Gait-cycle data: the shipped Hamner & Delp (2013) mean cycles and users' own CSV files, one validated loader.

The CSV format is documented in docs/data.md. Every problem is reported as a UserError whose one-line
message names the file, the column and the line, so a lab can fix its export without reading this code.
"""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyorchestrate import limits
from pyorchestrate.data import conventions as cv
from pyorchestrate.errors import UserError

DATASETS = Path(__file__).with_name("datasets")
#: the speeds (m/s) at which mean cycles are shipped, and their files
SHIPPED_CYCLES: dict[float, str] = {3.0: "running_cycle_3p0ms.csv", 4.0: "running_cycle_4p0ms.csv"}


@dataclass(frozen=True)
class CurveSpec:
    """One curve a cycle file may hold: column name, unit and the plausible range of its values."""

    column: str
    unit: str
    lo: float
    hi: float
    kind: str  # "trunk", "joint", "segment", "grf"


#: Accepted curves. Column `X` or `X_mean` is the mean, `X_sd` its standard deviation (optional).
CURVES: dict[str, CurveSpec] = {
    "trunk_lean": CurveSpec("trunk_lean_deg", "deg", -60.0, 90.0, "trunk"),
    "pelvis_lean": CurveSpec("pelvis_lean_deg", "deg", -60.0, 90.0, "trunk"),
    "hip_flex": CurveSpec("hip_flex_deg", "deg", -90.0, 150.0, "joint"),
    "knee_flex": CurveSpec("knee_flex_deg", "deg", -30.0, 170.0, "joint"),
    "ankle_dorsi": CurveSpec("ankle_dorsi_deg", "deg", -90.0, 90.0, "joint"),
    "thigh_angle": CurveSpec("thigh_angle_deg", "deg", -120.0, 150.0, "segment"),
    "shank_angle": CurveSpec("shank_angle_deg", "deg", -150.0, 150.0, "segment"),
    "foot_angle": CurveSpec("foot_angle_deg", "deg", -180.0, 180.0, "segment"),
    "vgrf": CurveSpec("vgrf_bw", "BW", -0.2, 6.0, "grf"),
    "apgrf": CurveSpec("apgrf_bw", "BW", -2.0, 2.0, "grf"),
}
PCT_COLUMN = "pct_gait_cycle"
JOINT_SET = ("hip_flex", "knee_flex", "ankle_dorsi")
SEGMENT_SET = ("thigh_angle", "shank_angle", "foot_angle")
#: an angle curve of a running limb whose range is below this (deg) was almost certainly given in radians
MIN_LIMB_RANGE_DEG = 3.0
#: knee/ankle given both as joint and as segment angles must agree within this (deg)
CONSISTENCY_TOL_DEG = 1.0
MIN_ROWS = 20
HEADER_KEYS = {"speed_ms": "speed", "stride_time_s": "stride_time", "body_mass_kg": "body_mass"}
_HEADER_RE = re.compile(r"^#\s*(speed_ms|stride_time_s|body_mass_kg)\s*[:=]\s*(\S+)\s*$")
#: `# leg: left` — the file's limb curves are the left leg's, from left foot strike (default right)
_LEG_RE = re.compile(r"^#\s*leg\s*[:=]\s*(\S+)\s*$")


def half_cycle(pct: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The curve half a cycle later at the same percents: what it reads from the other foot's strike."""
    return np.interp((np.asarray(pct) + 50.0) % 100.0, pct, y, period=100.0)


@dataclass
class GaitCycle:
    """One mean gait cycle of the right leg: % of cycle (0 = right foot strike), mean and SD curves."""

    pct: np.ndarray
    mean: dict[str, np.ndarray]
    sd: dict[str, np.ndarray]
    speed: float
    stride_time: float
    source: str
    body_mass: float | None = None
    notes: list[str] = field(default_factory=list)
    #: the leg the file measured ("left": its limb curves from the left strike, used as the model's one-leg
    #: cycle; its trunk and pelvis were moved half a cycle to the right strike's time base)
    leg: str = "right"

    @property
    def omega(self) -> float:
        """Stride angular frequency ω = 2π / stride time (rad/s)."""
        return 2.0 * math.pi / self.stride_time

    def time(self) -> np.ndarray:
        """Sample times (s) from the right foot strike."""
        return self.pct / 100.0 * self.stride_time

    @property
    def uses_segments(self) -> bool:
        """True when the model's segment angles come from the file's segment columns (else from joints)."""
        return all(k in self.mean for k in SEGMENT_SET)

    def model_segments_deg(self) -> dict[str, np.ndarray]:
        """Model-convention segment angles φ_HAT, φ_thigh, φ_shank, φ_foot (degrees) of the right side."""
        phi_hat = cv.trunk_lean_to_phi_hat(self.mean["trunk_lean"])
        if self.uses_segments:
            th, sh, ft = (cv.file_segment_to_model(self.mean[k]) for k in SEGMENT_SET)
        else:  # the hip is relative to the trunk at the leg's own instant (half a cycle off for a left file)
            lean = (
                self.mean["trunk_lean"]
                if self.leg == "right"
                else half_cycle(self.pct, self.mean["trunk_lean"])
            )
            joints = cv.joints_anatomical_to_model(*(self.mean[k] for k in JOINT_SET))
            th, sh, ft = cv.segments_from_joints(cv.trunk_lean_to_phi_hat(lean), *joints)
        return {"phi_HAT": phi_hat, "phi_thigh": th, "phi_shank": sh, "phi_foot": ft}


def dataset_path(name: str) -> Path:
    """Path of a shipped dataset file (see datasets/SOURCES.md for provenance)."""
    path = DATASETS / name
    if not path.is_file():
        raise UserError(f"{path}: shipped dataset missing (reinstall pyorchestrate)")
    return path


def _read_table(path: Path) -> tuple[list[str], list[tuple[int, list[str]]], list[str]]:
    """Header names, data rows with their 1-based file line numbers, and the '#' comment lines."""
    limits.check_csv_size(path, "a gait data CSV")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise UserError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read as UTF-8 text ({exc.__class__.__name__})") from None
    comments: list[str] = []
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith("#"):
            comments.append(line.strip())
            continue
        if not line.strip():
            continue
        if len(line) > limits.MAX_CELL_CHARS and any(len(c) > limits.MAX_CELL_CHARS for c in line.split(",")):
            raise limits.long_cell(path, lineno)
        try:
            cells = [c.strip() for c in next(csv.reader(io.StringIO(line)))]
        except csv.Error as exc:
            raise UserError(f"{path}: line {lineno}: not valid CSV ({exc})") from None
        if header is None:
            header = cells
        else:
            rows.append((lineno, cells))
    if header is None:
        raise UserError(f"{path}: no header line (expected a CSV header starting with '{PCT_COLUMN}')")
    return header, rows, comments


def spatiotemporal_table(source_prefix: str = "this_processing") -> dict[str, np.ndarray]:
    """Columns of running_spatiotemporal.csv for the rows whose `source` starts with `source_prefix`."""
    path = dataset_path("running_spatiotemporal.csv")
    header, rows, _ = _read_table(path)
    picked = [cells for _, cells in rows if cells[0].startswith(source_prefix)]
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(header[1:], start=1):
        out[name] = np.array([float(c[i]) if c[i] else np.nan for c in picked])
    order = np.argsort(out["speed_ms"])
    return {k: v[order] for k, v in out.items()}


def _header_values(path: Path, comments: list[str]) -> dict[str, float]:
    vals: dict[str, float] = {}
    for line in comments:
        m = _HEADER_RE.match(line)
        if not m:
            continue
        key, raw = m.group(1), m.group(2)
        if HEADER_KEYS[key] in vals:
            raise UserError(f"{path}: header '{key}' is given twice (expected one '# {key}' line)")
        try:
            vals[HEADER_KEYS[key]] = float(raw)
        except ValueError:
            raise UserError(f"{path}: header '{key}' = '{raw}' is not a number") from None
    return vals


def _leg(path: Path, comments: list[str]) -> str:
    """The `# leg:` header: "right" (default) or "left"; one-line error for anything else or twice."""
    found = [m.group(1) for m in (_LEG_RE.match(line) for line in comments) if m]
    if len(found) > 1:
        raise UserError(f"{path}: header 'leg' is given twice (expected one '# leg: right|left' line)")
    leg = found[0].lower() if found else "right"
    if leg not in ("right", "left"):
        raise UserError(
            f"{path}: header leg = '{found[0]}': expected right or left (the leg the curves measure)"
        )
    return leg


def _column_map(
    path: Path, header: list[str], trunk_optional: bool = False
) -> tuple[dict[str, int], dict[str, int]]:
    """Map curve name → column index for means and SDs; reject unknown and duplicate columns."""
    seen: set[str] = set()
    means: dict[str, int] = {}
    sds: dict[str, int] = {}
    by_column = {spec.column: name for name, spec in CURVES.items()}
    for idx, col in enumerate(header):
        if col in seen:
            raise UserError(f"{path}: column '{col}' appears twice in the header")
        seen.add(col)
        if col == PCT_COLUMN:
            continue
        base, target = col, means
        if col.endswith("_sd"):
            base, target = col[:-3], sds
        elif col.endswith("_mean"):
            base = col[:-5]
        if base not in by_column:
            accepted = ", ".join([PCT_COLUMN] + [s.column for s in CURVES.values()])
            raise UserError(
                f"{path}: unknown column '{col}' (accepted: {accepted}, each optionally with _mean/_sd)"
            )
        name = by_column[base]
        if name in target:
            raise UserError(f"{path}: column '{col}' duplicates another column for {base}")
        target[name] = idx
    if PCT_COLUMN not in header:
        raise UserError(f"{path}: missing column '{PCT_COLUMN}' (percent of the gait cycle, 0-100)")
    if "trunk_lean" not in means and not trunk_optional:
        raise UserError(f"{path}: missing column 'trunk_lean_deg' (forward trunk lean, deg, + = forward)")
    for name in sds:
        if name not in means:
            raise UserError(f"{path}: column '{CURVES[name].column}_sd' has no mean column")
    if not all(k in means for k in SEGMENT_SET) and not all(k in means for k in JOINT_SET):
        have_seg = sum(k in means for k in SEGMENT_SET)
        have_jnt = sum(k in means for k in JOINT_SET)
        wanted = SEGMENT_SET if have_seg > have_jnt else JOINT_SET
        missing = [CURVES[k].column for k in wanted if k not in means]
        raise UserError(
            f"{path}: missing column '{missing[0]}' (need all of "
            f"{', '.join(CURVES[k].column for k in JOINT_SET)} or all of "
            f"{', '.join(CURVES[k].column for k in SEGMENT_SET)})"
        )
    return means, sds


def _numbers(path: Path, header: list[str], rows: list[tuple[int, list[str]]]) -> np.ndarray:
    data = np.empty((len(rows), len(header)))
    for r, (lineno, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise UserError(f"{path}: line {lineno} has {len(cells)} values, the header has {len(header)}")
        for c, cell in enumerate(cells):
            try:
                v = float(cell) if cell else math.nan
            except ValueError:
                raise UserError(
                    f"{path}: column '{header[c]}', line {lineno}: '{cell}' is not a number"
                ) from None
            if not math.isfinite(v):
                raise UserError(
                    f"{path}: column '{header[c]}', line {lineno}: value is "
                    f"{'empty' if not cell else cell} (every cell must be a finite number)"
                )
            data[r, c] = v
    return data


def _check_pct(path: Path, pct: np.ndarray, lines: list[int]) -> None:
    if len(pct) < MIN_ROWS:
        raise UserError(f"{path}: {len(pct)} data rows; at least {MIN_ROWS} samples of one cycle are needed")
    bad = np.nonzero(np.diff(pct) <= 0)[0]
    if bad.size:
        i = bad[0] + 1
        raise UserError(
            f"{path}: column '{PCT_COLUMN}', line {lines[i]}: {pct[i]:g} after {pct[i - 1]:g} "
            "(percent of cycle must increase strictly)"
        )
    if pct[0] < 0 or pct[-1] > 100:
        i = 0 if pct[0] < 0 else len(pct) - 1
        raise UserError(f"{path}: column '{PCT_COLUMN}', line {lines[i]}: {pct[i]:g} outside 0-100")
    if pct[0] > 5 or pct[-1] < 95:
        raise UserError(
            f"{path}: column '{PCT_COLUMN}' spans {pct[0]:g}-{pct[-1]:g}; one whole cycle (0 to ~100) is needed"
        )


def _check_curve(path: Path, name: str, col: str, y: np.ndarray, lines: list[int], is_sd: bool) -> None:
    spec = CURVES[name]
    if is_sd:
        neg = np.nonzero(y < 0)[0]
        if neg.size:
            raise UserError(f"{path}: column '{col}', line {lines[neg[0]]}: SD {y[neg[0]]:g} is negative")
        return
    out = np.nonzero((y < spec.lo) | (y > spec.hi))[0]
    if spec.kind == "grf" and np.max(np.abs(y)) > 10:
        raise UserError(
            f"{path}: column '{col}': values up to {np.max(np.abs(y)):g} look like newtons; "
            "expected body weights (force / (m g))"
        )
    if out.size:
        i = out[0]
        raise UserError(
            f"{path}: column '{col}', line {lines[i]}: {y[i]:g} {spec.unit} outside the plausible range "
            f"{spec.lo:g} to {spec.hi:g} {spec.unit}"
        )
    if spec.kind in ("joint", "segment") and np.ptp(y) < MIN_LIMB_RANGE_DEG:
        raise UserError(
            f"{path}: column '{col}': range {np.ptp(y):.3g} over the cycle is implausibly small for running; "
            "degrees expected (were radians given?)"
        )


def _check_consistency(path: Path, mean: dict[str, np.ndarray], lines: list[int]) -> None:
    """Knee and ankle given both ways must agree (the hip may not: file hip is often pelvis-relative)."""
    checks = [
        ("knee_flex", "thigh_angle", "shank_angle", "thigh_angle_deg - shank_angle_deg"),
        ("ankle_dorsi", "foot_angle", "shank_angle", "foot_angle_deg - shank_angle_deg"),
    ]
    for name, plus, minus, how in checks:
        if not (name in mean and plus in mean and minus in mean):
            continue
        derived = mean[plus] - mean[minus]
        diff = np.abs(mean[name] - derived)
        i = int(np.argmax(diff))
        if diff[i] > CONSISTENCY_TOL_DEG:
            raise UserError(
                f"{path}: column '{CURVES[name].column}', line {lines[i]}: {mean[name][i]:g} differs from "
                f"{how} = {derived[i]:g} by more than {CONSISTENCY_TOL_DEG:g} deg (check sign conventions)"
            )


def load_cycle(
    path: str | Path,
    *,
    speed: float | None = None,
    stride_time: float | None = None,
    stride_time_for_speed: Callable[[float], float] | None = None,
    trunk_for_speed: Callable[[float], GaitCycle] | None = None,
) -> GaitCycle:
    """Load and validate one gait cycle CSV (docs/data.md), or an OpenSim inverse-kinematics .mot with its
    grf.mot (`data.opensim`: averaged over its strides into the same table, then validated the same way).

    `speed`/`stride_time` fill in or must match the header values; without a stride time in the header or
    the arguments, `stride_time_for_speed(speed)` supplies one (noted in `notes`), else it is an error.
    Without a trunk_lean_deg column, `trunk_for_speed(speed)` (a cycle, e.g. the shipped data's) supplies
    the trunk's mean and SD (noted), else it is an error.
    """
    path = Path(path)
    notes: list[str] = []
    if path.suffix.lower() == ".mot":  # an OpenSim inverse-kinematics file and the grf.mot beside it
        from pyorchestrate.data.opensim import mot_table

        header, cells, comments, made = mot_table(path)
        rows = [(i + 1, r) for i, r in enumerate(cells)]
        notes.append(
            f"OpenSim inverse kinematics {path} and {made['grf']}: the right leg's mean over {made['strides']} "
            f"whole strides (body weight {made['body_weight_N']:.1f} N from their mean vertical force"
            + ("" if any(h.endswith("_sd") for h in header) else "; no SD: fewer than three strides")
            + ")"
        )
    else:
        header, rows, comments = _read_table(path)
    means_idx, sds_idx = _column_map(path, header, trunk_optional=trunk_for_speed is not None)
    data = _numbers(path, header, rows)
    lines = [ln for ln, _ in rows]
    pct = data[:, header.index(PCT_COLUMN)]
    _check_pct(path, pct, lines)
    mean = {k: data[:, i].copy() for k, i in means_idx.items()}
    sd = {k: data[:, i].copy() for k, i in sds_idx.items()}
    for k, y in mean.items():
        _check_curve(path, k, header[means_idx[k]], y, lines, is_sd=False)
    for k, y in sd.items():
        _check_curve(path, k, header[sds_idx[k]], y, lines, is_sd=True)
    _check_consistency(path, mean, lines)

    hv = _header_values(path, comments)
    leg = _leg(path, comments)
    if leg == "left":  # the trunk's time base is the right strike's (the model's), the limbs' their own
        for curves in (mean, sd):
            for k in [k for k in curves if CURVES[k].kind == "trunk"]:
                curves[k] = half_cycle(pct, curves[k])
        notes.append(
            f"left-leg file: its leg curves are the model's one-leg cycle (both legs run it half a cycle "
            f"apart), its trunk and pelvis moved half a cycle to the right foot's strike ({path})"
        )
    for key, given, label in (("speed", speed, "speed_ms"), ("stride_time", stride_time, "stride_time_s")):
        if given is not None and key in hv and abs(hv[key] - given) > 1e-9 * max(1.0, abs(given)):
            raise UserError(f"{path}: header {label} = {hv[key]:g} but {given:g} was requested")
        if given is not None:
            hv[key] = float(given)
    if "speed" not in hv:
        raise UserError(f"{path}: header line '# speed_ms: <m/s>' missing (or pass the speed explicitly)")
    if not 0.5 <= hv["speed"] <= 12.0:
        raise UserError(f"{path}: speed_ms = {hv['speed']:g} outside 0.5-12 m/s")
    if "stride_time" not in hv and stride_time_for_speed is not None:
        hv["stride_time"] = float(stride_time_for_speed(hv["speed"]))
        notes.append(
            f"stride time {hv['stride_time']:.4f} s taken from the spatiotemporal table (not in {path})"
        )
    if "stride_time" not in hv:
        raise UserError(f"{path}: header line '# stride_time_s: <s>' missing (or pass the stride time)")
    if not 0.3 <= hv["stride_time"] <= 2.0:
        raise UserError(
            f"{path}: stride_time_s = {hv['stride_time']:g} outside 0.3-2 s (one stride = two steps)"
        )
    if "trunk_lean" not in mean and trunk_for_speed is not None:
        donor = trunk_for_speed(hv["speed"])
        mean["trunk_lean"] = np.interp(pct, donor.pct, donor.mean["trunk_lean"], period=100.0)
        if "trunk_lean" in donor.sd:
            sd["trunk_lean"] = np.interp(pct, donor.pct, donor.sd["trunk_lean"], period=100.0)
        notes.append(
            f"trunk lean (mean and SD) taken from {donor.source} at {donor.speed:g} m/s (not in {path})"
        )
    if "body_mass" in hv and not 10 <= hv["body_mass"] <= 300:
        raise UserError(f"{path}: body_mass_kg = {hv['body_mass']:g} outside 10-300 kg")

    if pct[0] == 0 and pct[-1] == 100:
        for k, y in mean.items():
            if CURVES[k].kind != "grf" and abs(y[-1] - y[0]) > 5.0:
                msg = (
                    f"{path}: column '{header[means_idx[k]]}' ends {y[-1] - y[0]:+.1f} deg away from its start; "
                    "a Fourier fit assumes one periodic cycle"
                )
                warnings.warn(msg, stacklevel=2)
                notes.append(msg)
    return GaitCycle(
        pct=pct,
        mean=mean,
        sd=sd,
        speed=hv["speed"],
        stride_time=hv["stride_time"],
        source=str(path),
        body_mass=hv.get("body_mass"),
        notes=notes,
        leg=leg,
    )


def hamner_cycle(speed: float) -> GaitCycle:
    """The shipped Hamner & Delp (2013) mean cycle at 3.0 or 4.0 m/s, stride time from the spatiotemporal table."""
    key = min(SHIPPED_CYCLES, key=lambda s: abs(s - speed))
    if abs(key - speed) > 1e-9:
        raise UserError(f"speed {speed:g} m/s: mean cycles are shipped at {sorted(SHIPPED_CYCLES)} m/s only")
    st = spatiotemporal_table()
    i = int(np.argmin(np.abs(st["speed_ms"] - key)))
    return load_cycle(dataset_path(SHIPPED_CYCLES[key]), speed=key, stride_time=float(st["stride_time_s"][i]))
