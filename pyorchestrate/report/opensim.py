"""A run directory as OpenSim input: the kinematics and ground reaction forces of the 2D gait model.

`write_opensim(run_dir, out_dir)` writes three files (docs/report.md, "OpenSim"):

- `kinematics.mot`: the coordinates of OpenSim's planar gait model gait10dof18musc, rotations in degrees,
  translations in metres (`inDegrees=yes`);
- `grf.mot`: each foot's ground reaction force, centre of pressure and (zero) torque in the ground frame;
- `external_loads.xml`: an ExternalLoads file applying them to `calcn_r` and `calcn_l`.

Mapping (docs/interfaces.md for the model's angles; OpenSim: x forward, y up, z to the right, rotations about
z counter-clockwise seen from the right side, the same sense as the model's):

- the model has one rigid HAT (head, arms, trunk and pelvis). Its angle φ_HAT is split between the pelvis
  and the lumbar joint by `lumbar_share` s (default 0): pelvis_tilt = (1 − s) φ_HAT, lumbar_extension = s φ_HAT.
  With s = 0 the pelvis carries the whole HAT rotation and lumbar_extension is 0; any s keeps the trunk's
  world angle (pelvis_tilt + lumbar_extension = φ_HAT) and every thigh's world angle;
- hip_flexion = φ_thigh − pelvis_tilt (the model's θ_hip when s = 0), knee_angle = θ_knee = φ_shank − φ_thigh
  (negative in flexion, as OpenSim's knee), ankle_angle = θ_ankle = φ_foot − φ_shank (dorsiflexion +), with the
  model's neutral foot taken as OpenSim's ankle_angle 0;
- pelvis_tx, pelvis_ty: the pelvis origin, placed so that the model's hip joint centre (x_hip, y_hip) is
  where the hip joints of the pelvis frame are: origin = hip − R(pelvis_tilt) · `hip_in_pelvis` (the unscaled
  model's hip joint location in the pelvis, (−0.0707, −0.0661) m; the lateral offset plays no part in 2D).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError

#: gait10dof18musc's coordinates, in the order kinematics.mot lists them after `time`
COORDINATES: tuple[str, ...] = (
    "pelvis_tilt",
    "pelvis_tx",
    "pelvis_ty",
    "hip_flexion_r",
    "knee_angle_r",
    "ankle_angle_r",
    "hip_flexion_l",
    "knee_angle_l",
    "ankle_angle_l",
    "lumbar_extension",
)
#: hip joint centre in the unscaled gait10dof18musc pelvis frame (x, y), m
HIP_IN_PELVIS: tuple[float, float] = (-0.0707, -0.0661)
#: column-name prefix and OpenSim body of each foot
FEET: tuple[tuple[str, str, str], ...] = (("r", "R", "calcn_r"), ("l", "L", "calcn_l"))
FILES = ("kinematics.mot", "grf.mot", "external_loads.xml")
NEEDED = (
    *(f"body.q[{i}]" for i in range(1, 10)),
    "body.grfR[1]",
    "body.grfR[2]",
    "body.grfL[1]",
    "body.grfL[2]",
    "body.copR",
    "body.copL",
)


def grf_columns() -> list[str]:
    """grf.mot's columns after `time`: r_ force and point, l_ force and point, then r_ and l_ torques."""
    cols = []
    for p, _, _ in FEET:
        cols += [f"{p}_ground_force_v{a}" for a in "xyz"] + [f"{p}_ground_force_p{a}" for a in "xyz"]
    for p, _, _ in FEET:
        cols += [f"{p}_ground_torque_{a}" for a in "xyz"]
    return cols


def kinematics(
    columns: dict[str, np.ndarray],
    lumbar_share: float = 0.0,
    hip_in_pelvis: Sequence[float] = HIP_IN_PELVIS,
) -> dict[str, np.ndarray]:
    """gait10dof18musc coordinates (degrees, metres) from the Body's q[1..9] (m, rad)."""
    if not 0.0 <= lumbar_share <= 1.0:
        raise UserError(f"lumbar share {lumbar_share}: expected a fraction from 0 to 1")
    q = {i: np.asarray(columns[f"body.q[{i}]"], dtype=float) for i in range(1, 10)}
    pelvis = (1.0 - lumbar_share) * q[3]
    hx, hy = float(hip_in_pelvis[0]), float(hip_in_pelvis[1])
    c, s = np.cos(pelvis), np.sin(pelvis)
    out = {
        "pelvis_tilt": np.degrees(pelvis),
        "pelvis_tx": q[1] - (c * hx - s * hy),
        "pelvis_ty": q[2] - (s * hx + c * hy),
    }
    for side, (thigh, shank, foot) in (("r", (4, 5, 6)), ("l", (7, 8, 9))):
        out[f"hip_flexion_{side}"] = np.degrees(q[thigh] - pelvis)
        out[f"knee_angle_{side}"] = np.degrees(q[shank] - q[thigh])
        out[f"ankle_angle_{side}"] = np.degrees(q[foot] - q[shank])
    out["lumbar_extension"] = np.degrees(lumbar_share * q[3]) + 0.0  # + 0.0: no "-0" in the file
    return {k: out[k] for k in COORDINATES}


def ground_loads(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """grf.mot's columns: force (N) and centre of pressure (m) in the ground frame; 2D, so z terms are 0."""
    n = len(columns["body.copR"])
    zero = np.zeros(n)
    out: dict[str, np.ndarray] = {}
    for p, s, _ in FEET:
        out[f"{p}_ground_force_vx"] = np.asarray(columns[f"body.grf{s}[1]"], dtype=float)
        out[f"{p}_ground_force_vy"] = np.asarray(columns[f"body.grf{s}[2]"], dtype=float)
        out[f"{p}_ground_force_vz"] = zero
        out[f"{p}_ground_force_px"] = np.asarray(columns[f"body.cop{s}"], dtype=float)
        out[f"{p}_ground_force_py"] = zero  # on the ground, y = 0
        out[f"{p}_ground_force_pz"] = zero
        for a in "xyz":
            out[f"{p}_ground_torque_{a}"] = zero  # no free moment in the plane model
    return {k: out[k] for k in grf_columns()}


def write_mot(
    path: str | Path, name: str, time: np.ndarray, columns: dict[str, np.ndarray], in_degrees: bool
) -> Path:
    """An OpenSim Storage (.mot) file: name, version=1, nRows, nColumns (time included), inDegrees,
    endheader, a tab-separated header row and one row per sample."""
    path = Path(path)
    names = list(columns)
    data = np.column_stack([np.asarray(time, dtype=float), *(columns[n] for n in names)])
    lines = [
        name,
        "version=1",
        f"nRows={data.shape[0]}",
        f"nColumns={data.shape[1]}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        "endheader",
        "\t".join(["time", *names]),
    ]
    lines += ["\t".join(f"{v:.10g}" for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def external_loads_xml(datafile: str = "grf.mot") -> str:
    """ExternalLoads with one ExternalForce per foot, force and point in the ground frame."""
    forces = []
    for p, _, body in FEET:
        forces.append(
            f"""\t\t\t<ExternalForce name="{"right" if p == "r" else "left"}">
\t\t\t\t<applied_to_body>{body}</applied_to_body>
\t\t\t\t<force_expressed_in_body>ground</force_expressed_in_body>
\t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>
\t\t\t\t<force_identifier>{p}_ground_force_v</force_identifier>
\t\t\t\t<point_identifier>{p}_ground_force_p</point_identifier>
\t\t\t\t<torque_identifier>{p}_ground_torque_</torque_identifier>
\t\t\t</ExternalForce>"""
        )
    return (
        '<?xml version="1.0" encoding="UTF-8" ?>\n<OpenSimDocument Version="40000">\n'
        '\t<ExternalLoads name="externalloads">\n\t\t<objects>\n'
        + "\n".join(forces)
        + f"\n\t\t</objects>\n\t\t<groups />\n\t\t<datafile>{datafile}</datafile>\n"
        "\t</ExternalLoads>\n</OpenSimDocument>\n"
    )


def write_opensim(
    run_dir: str | Path,
    out_dir: str | Path,
    *,
    lumbar_share: float = 0.0,
    hip_in_pelvis: Sequence[float] = HIP_IN_PELVIS,
    force: bool = False,
) -> list[Path]:
    """Write kinematics.mot, grf.mot and external_loads.xml of a run directory into out_dir."""
    from pyorchestrate.report.results import load_run

    run = load_run(run_dir)
    missing = run.missing(*NEEDED)
    if missing:
        raise UserError(
            f"{Path(run_dir) / 'result.csv'}: no column {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}"
            " (OpenSim export needs the Body's q[1..9], grfR/grfL and copR/copL)"
        )
    for name in NEEDED:
        if not np.all(np.isfinite(run.columns[name])):
            raise UserError(f"{Path(run_dir) / 'result.csv'}: column '{name}' has non-finite values")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    existing = [f for f in FILES if (out / f).exists()]
    if existing and not force:
        raise UserError(f"--out {out}: already holds {', '.join(existing)}; pass --force to replace them")
    if not math.isfinite(lumbar_share):
        raise UserError(f"lumbar share {lumbar_share}: expected a fraction from 0 to 1")
    kin = kinematics(run.columns, lumbar_share, hip_in_pelvis)
    loads = ground_loads(run.columns)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        write_mot(out / "kinematics.mot", "kinematics", run.time, kin, in_degrees=True),
        write_mot(out / "grf.mot", "grf", run.time, loads, in_degrees=False),
    ]
    xml = out / "external_loads.xml"
    xml.write_text(external_loads_xml("grf.mot"), encoding="utf-8")
    return [*paths, xml]
