"""OpenSim in as well as out: `gait --data kinematics.mot` (an inverse-kinematics file of gait10dof18musc
and the grf.mot beside it) reads back what `pyorchestrate opensim` wrote of a run — the run's own mean
segment angles, speed, stride time and body weight — and refuses what it cannot read in one line."""

from __future__ import annotations

import csv
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.cli import main
from pyorchestrate.data.gaitdata import load_cycle
from pyorchestrate.errors import UserError
from pyorchestrate.running.contacts import foot_strikes


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, Path]:
    """An 8 s run of the shipped normal runner and its OpenSim export."""
    project_fmu("Body")
    base = tmp_path_factory.mktemp("osim")
    assert main(["run", str(ROOT / "systems" / "normal.ssd"), "--stop", "8", "--no-figures", "--out",
                 str(base / "run"), "-q"]) == 0  # fmt: skip
    assert main(["opensim", str(base / "run"), "--out", str(base / "os"), "-q"]) == 0
    return base / "run", base / "os"


def _run_columns(run: Path) -> dict[str, np.ndarray]:
    with open(run / "result.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in ("time", "body.q[3]", "body.q[4]", "body.q[5]",
                                                                 "body.q[6]", "body.grfR[2]")}  # fmt: skip


def test_the_export_reads_back_as_the_runs_own_cycle(exported) -> None:
    run, os_dir = exported
    c = load_cycle(os_dir / "kinematics.mot")
    col = _run_columns(run)
    t = col["time"]
    hits = foot_strikes(t, col["body.grfR[2]"])
    pct = np.linspace(0.0, 1.0, 101)

    def fold(y: np.ndarray) -> np.ndarray:
        return np.mean(
            [np.interp(a + pct * (b - a), t, y) for a, b in zip(hits[:-1], hits[1:], strict=True)], axis=0
        )

    for name, q in (("thigh_angle", "body.q[4]"), ("shank_angle", "body.q[5]"), ("foot_angle", "body.q[6]")):
        assert np.abs(c.mean[name] - fold(np.degrees(col[q]))).max() < 1e-5, name  # the .mot's 10 digits
    assert np.abs(c.mean["trunk_lean"] + fold(np.degrees(col["body.q[3]"]))).max() < 1e-5  # lean = −φ_HAT
    assert c.stride_time == pytest.approx(np.mean(np.diff(hits)), abs=1e-9)
    span = (hits[-1] - hits[0]) / (len(hits) - 1)
    assert c.speed == pytest.approx(3.0, abs=0.05) and span == pytest.approx(c.stride_time)
    assert c.leg == "right" and set(c.sd) >= {"thigh_angle", "shank_angle", "foot_angle", "vgrf"}
    note = next(n for n in c.notes if "OpenSim" in n)
    bw = float(note.split("body weight ")[1].split(" N")[0])
    assert bw == pytest.approx(
        70.0 * 9.81, rel=0.005
    )  # steady running: the mean vertical force is the weight


def test_a_file_in_radians_reads_the_same(exported, tmp_path: Path) -> None:
    _, os_dir = exported
    lines = (os_dir / "kinematics.mot").read_text().splitlines()
    end = lines.index("endheader")
    names = lines[end + 1].split("\t")
    rad = [i for i, n in enumerate(names) if n not in ("time", "pelvis_tx", "pelvis_ty")]
    out = [ln.replace("inDegrees=yes", "inDegrees=no") for ln in lines[: end + 2]]
    for ln in lines[end + 2 :]:
        v = ln.split("\t")
        out.append("\t".join(f"{np.radians(float(x)):.15g}" if i in rad else x for i, x in enumerate(v)))
    (tmp_path / "kinematics.mot").write_text("\n".join(out) + "\n")
    shutil.copy(os_dir / "grf.mot", tmp_path / "grf.mot")
    a, b = load_cycle(os_dir / "kinematics.mot"), load_cycle(tmp_path / "kinematics.mot")
    for k in ("thigh_angle", "shank_angle", "foot_angle", "trunk_lean"):
        assert np.abs(a.mean[k] - b.mean[k]).max() < 1e-6


def test_gait_reads_it_as_its_data(exported) -> None:
    """What `gait --data X.mot` tracks: the file's cycle at the file's speed, said in its notes."""
    from pyorchestrate.gait.synthesis import GaitSpec, reference_cycle

    _, os_dir = exported
    cycle = reference_cycle(GaitSpec(speed=None, data=str(os_dir / "kinematics.mot")), 1.0)
    assert cycle.speed == pytest.approx(3.0, abs=0.05) and any("OpenSim" in n for n in cycle.notes)


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        ("no grf", "no grf.mot beside it"),
        ("no endheader", "no 'endheader' line"),
        ("no knee", "column 'knee_angle_r' missing"),
        ("backwards", "expected running toward +x"),
    ],
)
def test_what_it_cannot_read_is_one_line_and_nothing_is_written(
    exported, tmp_path: Path, capsys, edit: str, says: str
) -> None:
    _, os_dir = exported
    text = (os_dir / "kinematics.mot").read_text()
    if edit == "no endheader":
        text = text.replace("endheader\n", "")
    elif edit == "no knee":
        text = text.replace("knee_angle_r", "knee_r")
    elif edit == "backwards":
        lines = text.splitlines()
        end = lines.index("endheader")
        i = lines[end + 1].split("\t").index("pelvis_tx")
        rows = [ln.split("\t") for ln in lines[end + 2 :]]
        for r in rows:
            r[i] = repr(-float(r[i]))
        text = "\n".join(lines[: end + 2] + ["\t".join(r) for r in rows]) + "\n"
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "kinematics.mot").write_text(text)
    if edit != "no grf":
        shutil.copy(os_dir / "grf.mot", tmp_path / "in" / "grf.mot")
    with pytest.raises(UserError, match=re.escape(says)):
        load_cycle(tmp_path / "in" / "kinematics.mot")
    rc = main(["gait", "--data", str(tmp_path / "in" / "kinematics.mot"), "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err
    assert rc == 2 and says in err and err.count("\n") == 1, err
    assert not (tmp_path / "g").exists()
