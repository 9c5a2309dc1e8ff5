"""OpenSim files as gait data: an inverse-kinematics `.mot` of the planar gait model (gait10dof18musc's
coordinates) and the `grf.mot` beside it, averaged over their whole strides into one cycle in the CSV
format of docs/data.md — the mapping `pyorchestrate opensim` writes (`report.opensim`), in reverse:

- trunk (world) = pelvis_tilt + lumbar_extension, trunk_lean = −trunk (forward lean +), pelvis_lean = −pelvis_tilt;
- thigh = hip_flexion + pelvis_tilt, shank = thigh + knee_angle, foot = shank + ankle_angle (the segments'
  world angles, the file format's segment columns);
- strides from the leg's strikes by the one stance rule every run uses (`running.contacts.foot_strikes`: the
  vertical force above 20 N, as the shipped data were processed); the body
  weight is the mean vertical force of both feet over the whole strides (steady running: their impulse
  is the body weight's), the speed the pelvis' forward travel over them, the stride time their mean.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pyorchestrate import limits
from pyorchestrate.errors import UserError
from pyorchestrate.running.contacts import STANCE_THRESHOLD_N, foot_strikes

#: the cycle's percents
PCT = np.linspace(0.0, 100.0, 101)
#: standard deviations come with the mean from this many whole strides on
MIN_STRIDES_FOR_SD = 3
ROTATIONS = ("pelvis_tilt", "lumbar_extension", "hip_flexion", "knee_angle", "ankle_angle")


def read_mot(path: str | Path) -> dict[str, np.ndarray]:
    """An OpenSim Storage file (.mot / .sto): its columns by name, rotations in degrees (`inDegrees=no`
    files converted; translations as they are)."""
    path = Path(path)
    limits.check_csv_size(path, "an OpenSim .mot file")
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except FileNotFoundError:
        raise UserError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read as text ({exc.__class__.__name__})") from None
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise UserError(f"{path}: no 'endheader' line (expected an OpenSim Storage file, .mot)")
    head = {
        k.strip().lower(): v.strip().lower() for k, _, v in (ln.partition("=") for ln in lines[:end]) if v
    }
    degrees = head.get("indegrees", "yes") == "yes"
    body = [ln for ln in lines[end + 1 :] if ln.strip()]
    if not body:
        raise UserError(f"{path}: no column names after 'endheader'")
    names = body[0].split()
    if names[:1] != ["time"] or len(set(names)) != len(names):
        raise UserError(f"{path}: line {end + 2}: expected the column names, 'time' first, each once")
    rows = []
    for k, ln in enumerate(body[1:]):
        cells = ln.split()
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise UserError(f"{path}: data row {k + 1}: expected {len(names)} numbers") from None
        if len(values) != len(names) or not np.all(np.isfinite(values)):
            raise UserError(
                f"{path}: data row {k + 1}: expected {len(names)} finite numbers, got {len(cells)}"
            )
        rows.append(values)
    if len(rows) < 2:
        raise UserError(f"{path}: fewer than two rows of data")
    data = np.array(rows)
    if np.any(np.diff(data[:, 0]) <= 0):
        raise UserError(f"{path}: column 'time': not strictly increasing")
    out = {n: data[:, i] for i, n in enumerate(names)}
    if not degrees:
        for n in out:
            if n.startswith(ROTATIONS):
                out[n] = np.degrees(out[n])
    return out


def _need(path: Path, cols: dict[str, np.ndarray], names: list[str]) -> None:
    missing = [n for n in names if n not in cols]
    if missing:
        raise UserError(f"{path}: column '{missing[0]}' missing (expected gait10dof18musc's coordinates: "
                        f"{', '.join(names)})")  # fmt: skip


def mot_table(kin_path: str | Path, leg: str = "right") -> tuple[list[str], list[list[str]], list[str], dict]:
    """(header, rows, comment lines) of the cycle CSV that `kin_path` and the grf.mot beside it give: the
    mean over their whole strides of `leg` (and each curve's SD from MIN_STRIDES_FOR_SD strides on), and
    what it was made of (strides, body weight, the grf file)."""
    kin_path = Path(kin_path)
    grf_path = kin_path.with_name("grf.mot")
    if not grf_path.is_file():
        raise UserError(f"{kin_path}: no grf.mot beside it (the strides come from each foot's vertical force: "
                        f"expected {grf_path})")  # fmt: skip
    s = "r" if leg == "right" else "l"
    kin, grf = read_mot(kin_path), read_mot(grf_path)
    _need(
        kin_path, kin, ["pelvis_tilt", "pelvis_tx", f"hip_flexion_{s}", f"knee_angle_{s}", f"ankle_angle_{s}"]
    )
    _need(grf_path, grf, [f"{p}_ground_force_v{a}" for p in "rl" for a in "xy"])
    t = kin["time"]
    tg = grf["time"]
    fy = {p: np.interp(t, tg, grf[f"{p}_ground_force_vy"]) for p in "rl"}
    fx = np.interp(t, tg, grf[f"{s}_ground_force_vx"])
    hits = foot_strikes(t, fy[s])
    if len(hits) < 2:
        raise UserError(f"{grf_path}: {s}_ground_force_vy rises through {STANCE_THRESHOLD_N:g} N {len(hits)} time(s): "
                        "expected at least one whole stride of that foot (two strikes)")  # fmt: skip
    t0, t1 = hits[0], hits[-1]
    span = (t >= t0) & (t <= t1)
    body_weight = float(np.trapezoid(fy["r"][span] + fy["l"][span], t[span]) / (t[span][-1] - t[span][0]))
    if not body_weight > 0:
        raise UserError(
            f"{grf_path}: the vertical forces average {body_weight:g} N over the strides: expected > 0"
        )
    speed = float((np.interp(t1, t, kin["pelvis_tx"]) - np.interp(t0, t, kin["pelvis_tx"])) / (t1 - t0))
    if not speed > 0:
        raise UserError(f"{kin_path}: pelvis_tx moves {speed:+.3g} m/s over the strides: expected running "
                        "toward +x (OpenSim's forward)")  # fmt: skip
    pelvis = kin["pelvis_tilt"]
    trunk = pelvis + kin.get("lumbar_extension", np.zeros_like(pelvis))
    thigh = kin[f"hip_flexion_{s}"] + pelvis
    shank = thigh + kin[f"knee_angle_{s}"]
    foot = shank + kin[f"ankle_angle_{s}"]
    curves = {"trunk_lean_deg": -trunk, "pelvis_lean_deg": -pelvis, "thigh_angle_deg": thigh,
              "shank_angle_deg": shank, "foot_angle_deg": foot,
              "vgrf_bw": fy[s] / body_weight, "apgrf_bw": fx / body_weight}  # fmt: skip
    folded = {k: [] for k in curves}
    for a, b in zip(hits[:-1], hits[1:], strict=True):
        at = a + PCT / 100.0 * (b - a)
        for k, y in curves.items():
            folded[k].append(np.interp(at, t, y))
    n = len(hits) - 1
    header = ["pct_gait_cycle"]
    cols = [PCT]
    for k, ys in folded.items():
        arr = np.array(ys)
        header.append(k)
        cols.append(arr.mean(axis=0))
        if n >= MIN_STRIDES_FOR_SD:
            header.append(f"{k}_sd")
            cols.append(arr.std(axis=0, ddof=1))
    rows = [[f"{v:.10g}" for v in row] for row in np.column_stack(cols)]
    comments = [
        f"# speed_ms: {speed:.10g}",
        f"# stride_time_s: {float(np.mean(np.diff(hits))):.10g}",
        f"# leg: {leg}",
    ]
    return header, rows, comments, {"strides": n, "body_weight_N": body_weight, "grf": str(grf_path)}
