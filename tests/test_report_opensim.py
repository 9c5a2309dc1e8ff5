"""`pyorchestrate opensim`: a run directory as gait10dof18musc kinematics and OpenSim external loads."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.report.opensim import COORDINATES, grf_columns

KIN = ["time", *COORDINATES]
PHI = {3: -0.2, 4: 0.4, 5: 0.1, 6: 0.25, 7: -0.3, 8: -0.9, 9: -0.8}  # rad: lean 11.5° forward, ...


def _read_mot(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    end = lines.index("endheader")
    header = dict(ln.split("=", 1) for ln in lines[1:end])
    names = lines[end + 1].split("\t")
    data = np.array([[float(v) for v in ln.split("\t")] for ln in lines[end + 2 :]])
    return lines[0], header, names, data


def _known_run(tmp_path):
    """Three samples of a body held in one pose while the hip moves forward; right foot loaded."""
    t = np.array([0.0, 0.01, 0.02])
    cols = {"body.q[1]": 1.0 + 3.0 * t, "body.q[2]": np.full(3, 0.95)}
    cols |= {f"body.q[{i}]": np.full(3, v) for i, v in PHI.items()}
    cols |= {
        "body.grfR[1]": np.array([-100.0, 0.0, 150.0]),
        "body.grfR[2]": np.array([1500.0, 1800.0, 1200.0]),
    }
    cols |= {"body.grfL[1]": np.zeros(3), "body.grfL[2]": np.zeros(3)}
    cols |= {"body.copR": np.array([1.05, 1.10, 1.15]), "body.copL": np.array([0.7, 0.72, 0.74])}
    run = tmp_path / "run"
    run.mkdir()
    names = list(cols)
    rows = [",".join(["time", *names])] + [
        ",".join(repr(float(v)) for v in [t[k], *(cols[n][k] for n in names)]) for k in range(3)
    ]
    (run / "result.csv").write_text("\n".join(rows) + "\n")
    return run, t, cols


def _cli(*args):
    cmd = [sys.executable, "-m", "pyorchestrate", "opensim", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_known_pose_gives_opensim_coordinates_units_and_signs(tmp_path):
    run, t, cols = _known_run(tmp_path)
    proc = _cli(run, "--out", tmp_path / "os")
    assert proc.returncode == 0, proc.stderr
    name, header, names, data = _read_mot(tmp_path / "os" / "kinematics.mot")
    assert name == "kinematics" and names == KIN
    assert header == {"version": "1", "nRows": "3", "nColumns": "11", "inDegrees": "yes"}
    k = {n: data[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(k["time"], t)
    deg = np.degrees
    # forward trunk lean is a negative (anterior) pelvis_tilt; the rigid HAT is all pelvis by default
    np.testing.assert_allclose(k["pelvis_tilt"], deg(PHI[3]), rtol=1e-9)
    np.testing.assert_allclose(k["lumbar_extension"], 0.0)
    np.testing.assert_allclose(k["hip_flexion_r"], deg(PHI[4] - PHI[3]), rtol=1e-9)  # θ_hip, flexion +
    np.testing.assert_allclose(k["knee_angle_r"], deg(PHI[5] - PHI[4]), rtol=1e-9)  # θ_knee < 0: flexed
    np.testing.assert_allclose(k["ankle_angle_r"], deg(PHI[6] - PHI[5]), rtol=1e-9)  # dorsiflexion +
    np.testing.assert_allclose(k["hip_flexion_l"], deg(PHI[7] - PHI[3]), rtol=1e-9)
    np.testing.assert_allclose(k["knee_angle_l"], deg(PHI[8] - PHI[7]), rtol=1e-9)
    np.testing.assert_allclose(k["ankle_angle_l"], deg(PHI[9] - PHI[8]), rtol=1e-9)
    assert np.all(k["knee_angle_r"] < 0) and np.all(k["knee_angle_l"] < 0)
    # metres: the pelvis origin sits so that its hip joint (-0.0707, -0.0661) in the tilted frame is the hip
    c, s = np.cos(PHI[3]), np.sin(PHI[3])
    hip_x = k["pelvis_tx"] + c * -0.0707 - s * -0.0661
    hip_y = k["pelvis_ty"] + s * -0.0707 + c * -0.0661
    np.testing.assert_allclose(hip_x, cols["body.q[1]"], atol=1e-9)
    np.testing.assert_allclose(hip_y, cols["body.q[2]"], atol=1e-9)

    name, header, names, data = _read_mot(tmp_path / "os" / "grf.mot")
    assert name == "grf" and names == ["time", *grf_columns()]
    assert header == {"version": "1", "nRows": "3", "nColumns": "19", "inDegrees": "no"}
    assert names[1:7] == [f"r_ground_force_{a}" for a in ("vx", "vy", "vz", "px", "py", "pz")]
    assert names[-3:] == ["l_ground_torque_x", "l_ground_torque_y", "l_ground_torque_z"]
    g = {n: data[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(g["r_ground_force_vx"], cols["body.grfR[1]"])  # N, +x forward
    np.testing.assert_allclose(g["r_ground_force_vy"], cols["body.grfR[2]"])  # N, +y up
    np.testing.assert_allclose(g["r_ground_force_px"], cols["body.copR"])  # m
    np.testing.assert_allclose(g["l_ground_force_px"], cols["body.copL"])
    for n in ("r_ground_force_vz", "r_ground_force_py", "r_ground_force_pz", "l_ground_force_vy"):
        np.testing.assert_array_equal(g[n], 0.0)
    for n in names:
        if "torque" in n:
            np.testing.assert_array_equal(g[n], 0.0)

    root = ET.parse(tmp_path / "os" / "external_loads.xml").getroot()
    loads = root.find("ExternalLoads")
    assert loads.findtext("datafile") == "grf.mot"
    forces = {f.findtext("applied_to_body"): f for f in loads.iter("ExternalForce")}
    assert set(forces) == {"calcn_r", "calcn_l"}
    for body, p in (("calcn_r", "r"), ("calcn_l", "l")):
        f = forces[body]
        assert f.findtext("force_identifier") == f"{p}_ground_force_v"
        assert f.findtext("point_identifier") == f"{p}_ground_force_p"
        assert f.findtext("torque_identifier") == f"{p}_ground_torque_"
        assert f.findtext("force_expressed_in_body") == f.findtext("point_expressed_in_body") == "ground"


def test_lumbar_share_splits_the_hat_and_keeps_the_thigh(tmp_path):
    from pyorchestrate.report.opensim import write_opensim

    run, _, _ = _known_run(tmp_path)
    write_opensim(run, tmp_path / "os", lumbar_share=0.25)
    _, _, names, data = _read_mot(tmp_path / "os" / "kinematics.mot")
    k = {n: data[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(k["pelvis_tilt"], np.degrees(0.75 * PHI[3]), rtol=1e-9)
    np.testing.assert_allclose(k["lumbar_extension"], np.degrees(0.25 * PHI[3]), rtol=1e-9)
    np.testing.assert_allclose(k["pelvis_tilt"] + k["hip_flexion_r"], np.degrees(PHI[4]), rtol=1e-9)


def test_synthetic_running_has_opensim_signs(tmp_path):
    """A reference-driven run: the knee is always flexed (knee_angle < 0), the trunk leans forward
    (pelvis_tilt < 0), feet push up (vy >= 0) and the hip is about a metre up."""
    from pyorchestrate.report.opensim import write_opensim
    from pyorchestrate.report.synthetic import synthetic_result

    run = synthetic_result(tmp_path / "run", duration=1.0, seed=1)
    write_opensim(run, tmp_path / "os")
    _, _, names, data = _read_mot(tmp_path / "os" / "kinematics.mot")
    k = {n: data[:, i] for i, n in enumerate(names)}
    assert np.all(k["knee_angle_r"] < 0) and np.all(k["knee_angle_l"] < 0)
    assert np.all(k["pelvis_tilt"] < 0) and 0.8 < np.median(k["pelvis_ty"]) < 1.2
    _, _, names, data = _read_mot(tmp_path / "os" / "grf.mot")
    g = {n: data[:, i] for i, n in enumerate(names)}
    assert np.all(g["r_ground_force_vy"] >= 0) and g["r_ground_force_vy"].max() > 1000  # N, not BW


@pytest.mark.parametrize("make", ["missing", "no_q"])
def test_bad_rundir_is_one_line_exit_2(tmp_path, make):
    run = tmp_path / "run"
    if make == "no_q":
        run.mkdir()
        (run / "result.csv").write_text("time,body.copR\n0,0\n0.1,0\n")
    proc = _cli(run, "--out", tmp_path / "os")
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr and str(run) in proc.stderr
    assert not (tmp_path / "os" / "kinematics.mot").exists()


def test_existing_files_need_force(tmp_path):
    run, _, _ = _known_run(tmp_path)
    assert _cli(run, "--out", tmp_path / "os").returncode == 0
    proc = _cli(run, "--out", tmp_path / "os")
    assert proc.returncode == 2 and "--force" in proc.stderr
    assert _cli(run, "--out", tmp_path / "os", "--force").returncode == 0


def test_short_real_run_agrees_with_the_bodys_anatomical_angles(tmp_path):
    """0.3 s of the shipped normal runner: hip_flexion, -knee_angle and ankle_angle are the Body FMU's own
    jointAngle outputs (hip/knee flexion, dorsiflexion) in degrees, and the feet's forces are its grf."""
    for name in ("Body", "JointController", "ResidualUnit"):
        project_fmu(name)
    cmd = [
        sys.executable,
        "-m",
        "pyorchestrate",
        "run",
        "systems/normal.ssd",
        "--stop",
        "0.3",
        "--no-figures",
    ]
    proc = subprocess.run(
        [*cmd, "--out", str(tmp_path / "run")], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert _cli(tmp_path / "run", "--out", tmp_path / "os").returncode == 0
    from pyorchestrate.report.results import load_run

    run = load_run(tmp_path / "run")
    _, _, names, data = _read_mot(tmp_path / "os" / "kinematics.mot")
    k = {n: data[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(k["time"], run.time)
    ja = {j: np.degrees(run.col(f"body.jointAngle[{j}]")) for j in range(1, 7)}
    tol = {"atol": 1e-4}  # result.csv holds 7 significant digits
    for side, (h, kn, a) in (("r", (1, 2, 3)), ("l", (4, 5, 6))):
        np.testing.assert_allclose(k[f"hip_flexion_{side}"], ja[h], **tol)
        np.testing.assert_allclose(-k[f"knee_angle_{side}"], ja[kn], **tol)
        np.testing.assert_allclose(k[f"ankle_angle_{side}"], ja[a], **tol)
    np.testing.assert_allclose(k["pelvis_tilt"], np.degrees(run.col("body.q[3]")), **tol)
    _, _, names, data = _read_mot(tmp_path / "os" / "grf.mot")
    g = {n: data[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(g["r_ground_force_vy"], run.col("body.grfR[2]"), rtol=1e-9)
    np.testing.assert_allclose(g["l_ground_force_px"], run.col("body.copL"), rtol=1e-9)
