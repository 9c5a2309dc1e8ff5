"""`pyorchestrate run`: results written atomically, bad input → one-line error and exit code 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pyorchestrate.cli import main

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
FMUS = ROOT / "fmus"
UNIT_FMUS = (
    "Body",
    "JointController",
    "ResidualUnit",
    "SACHSpring",
    "LockUnit",
    "ChannelSum2",
    "LinearSpring",
)
pytestmark = pytest.mark.skipif(
    not all((FMUS / f"{n}.fmu").is_file() for n in UNIT_FMUS), reason="fmus/*.fmu not built (make fmus)"
)
SUMMARY_KEYS = {
    "strides", "fell", "fall_time", "fall_reason", "tracking_rms_deg", "ankle_rms_deg", "residual_peak_N",
    "residual_rms_N", "residual_peak_bw", "grf_peak_bw", "wall_time_s", "realtime_factor", "fmus", "parameters",
}  # fmt: skip


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(["run", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_amputee_run_with_swapped_unit_writes_csv_and_summary(tmp_path, capsys):
    out = tmp_path / "res"
    rc, stdout, err = run(
        capsys, str(SYSTEMS / "amputee_right.ssd"), "--stop", "0.4", "--replace", f"sach={FMUS / 'LinearSpring.fmu'}",
        "--set", "sach.stiffness=250", "--set", "controller.K[1]=1400", "--out", str(out), "--no-figures",
    )  # fmt: skip
    assert rc == 0, err
    assert "completed" in stdout and "real time" in stdout
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert s["parameters"]["sach.stiffness"] == 250.0 and s["parameters"]["controller.K[1]"] == 1400.0
    assert s["parameters"]["controller.enable[3]"] == 0.0
    assert s["fmus"]["sach"]["source"].endswith("LinearSpring.fmu") and len(s["fmus"]["body"]["sha256"]) == 64
    assert set(s["tracking_rms_deg"]) == {
        "HAT",
        "thighR",
        "shankR",
        "footR",
        "thighL",
        "shankL",
        "footL",
        "overall",
        "tracked",
    }
    assert s["ankle_rms_deg"] > 0 and s["prosthetic_joint"] == "ankleR"
    header = (out / "result.csv").read_text().splitlines()
    cols = header[0].split(",")
    assert cols[0] == "time" and "body.q[2]" in cols and "sach.tau0" in cols
    assert len(header) == 1 + 201  # 0.4 s at the default 2 ms record interval, both ends
    assert [p.name for p in tmp_path.iterdir()] == ["res"]  # no temporary directories left behind


def test_existing_out_is_refused_then_moved_aside_with_force(tmp_path, capsys):
    out = tmp_path / "res"
    out.mkdir()
    (out / "marker").write_text("old")
    args = [str(SYSTEMS / "normal.ssd"), "--stop", "0.05", "--out", str(out), "--no-figures"]
    rc, _, err = run(capsys, *args)
    assert rc == 2 and "already exists" in err and "--force" in err
    assert (out / "marker").read_text() == "old"
    # a --force run that fails on bad input leaves the old result as it was
    rc, _, err = run(capsys, *args, "--force", "--set", "controller.K[1]=nan")
    assert rc == 2 and (out / "marker").exists()
    rc, _, err = run(capsys, *args, "--force")
    assert rc == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "summary.json"]
    # the old contents are kept beside it, nothing else is left behind
    (aside,) = [p for p in tmp_path.iterdir() if p.name != "res"]
    assert aside.name.startswith("res.previous-") and (aside / "marker").read_text() == "old"
    assert "moved the previous" in err and aside.name in err


def test_failure_during_the_run_leaves_no_partial_directory(tmp_path, capsys, monkeypatch):
    import pyorchestrate.cosim.simulation as master

    def boom(self, *a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(master.RunResult, "to_csv", boom)
    out = tmp_path / "res"
    rc = main(["run", str(SYSTEMS / "normal.ssd"), "--stop", "0.05", "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1 and "RuntimeError: disk full" in err  # one line, no traceback
    assert list(tmp_path.iterdir()) == []


def _bad_ssd(tmp_path: Path) -> Path:
    p = tmp_path / "bad.ssd"
    p.write_text("<ssd:SystemStructureDescription")
    return p


def _missing_fmu_ssd(tmp_path: Path) -> Path:
    for f in SYSTEMS.glob("normal*"):
        shutil.copy(f, tmp_path / f.name)
    p = tmp_path / "normal.ssd"
    p.write_text(p.read_text().replace("../fmus/", f"{FMUS}/").replace("JointController.fmu", "Gone.fmu"))
    return p


@pytest.mark.parametrize(
    "make_args,match",
    [
        (lambda t: [str(t / "nope.ssd")], "file not found"),
        (lambda t: [str(_bad_ssd(t))], "malformed XML"),
        (lambda t: [str(_missing_fmu_ssd(t))], "component 'controller': FMU .*Gone.fmu not found"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--set", "ctrl.K[1]=3"], "unknown unit 'ctrl'"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--set", "controller.Kp=3"], "has no variable 'Kp'"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--set", "controller.K[1]"], "expected unit.variable=value"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--set", "controller.K[1]=inf"], "not finite"),
        (
            lambda t: [str(SYSTEMS / "amputee_right.ssd"), "--replace", f"sach={FMUS / 'ChannelSum2.fmu'}"],
            "mismatch",
        ),
        (
            lambda t: [str(SYSTEMS / "amputee_right.ssd"), "--replace", "sach=missing.fmu"],
            "FMU file not found",
        ),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--step", "0"], "--step 0.0: expected a finite number > 0"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--step=-1e-3"], "expected a finite number > 0"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--stop", "-1"], "stop time"),
        (lambda t: [str(SYSTEMS / "normal.ssd"), "--record", "body.nope"], "--record body.nope"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, make_args, match):
    import re

    out = tmp_path / "out"
    rc, stdout, err = run(capsys, *make_args(tmp_path), "--out", str(out), "--no-figures")
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and re.search(match, lines[0]), err
    assert not out.exists()


def test_time_series_input_replaces_a_connection(tmp_path, capsys):
    """Recorded torques drive a joint channel open loop: the body applies exactly the CSV's torque."""
    csv = tmp_path / "torque.csv"
    csv.write_text("time,body.tau0[1],body.k[1],body.b[1]\n0,0,0,0\n0.1,20,0,0\n1,20,0,0\n")
    out = tmp_path / "res"
    rc, _, err = run(
        capsys, str(SYSTEMS / "normal.ssd"), "--stop", "0.2", "--input", str(csv), "--record", "body.tauApplied[1]",
        "--record-interval", "0.001", "--out", str(out), "--no-figures",
    )  # fmt: skip
    assert rc == 0, err
    rows = [line.split(",") for line in (out / "result.csv").read_text().splitlines()[1:]]
    t, tau = (float(r[0]) for r in rows), [float(r[1]) for r in rows]
    expected = [200.0 * min(ti, 0.1) for ti in t]  # linear ramp to 20 N·m at 0.1 s, then held
    assert max(abs(a - b) for a, b in zip(tau, expected, strict=True)) < 1e-9
    bad = tmp_path / "bad.csv"
    bad.write_text("time,body.q[1]\n0,0\n1,1\n")
    rc, _, err = run(capsys, str(SYSTEMS / "normal.ssd"), "--input", str(bad), "--out", str(out / "x"))
    assert rc == 2 and "is not an input" in err


def test_figures_hook_sees_the_results_and_cannot_lose_them(tmp_path, capsys, monkeypatch):
    import sys
    import types

    seen = {}

    def run_figures(result_dir, gif=True):
        d = Path(result_dir)
        seen["files"] = sorted(p.name for p in d.iterdir())
        (d / "fig.png").write_bytes(b"png")

    fake = types.ModuleType("pyorchestrate.report.figures")
    fake.run_figures = run_figures
    monkeypatch.setitem(sys.modules, "pyorchestrate.report.figures", fake)
    out = tmp_path / "res"
    rc, _, err = run(capsys, str(SYSTEMS / "normal.ssd"), "--stop", "0.05", "--out", str(out))
    assert rc == 0, err
    assert seen["files"] == ["result.csv", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["figures"] == ["fig.png"]

    def broken(result_dir, gif=True):
        raise ValueError("no data")

    fake.run_figures = broken
    rc, _, err = run(capsys, str(SYSTEMS / "normal.ssd"), "--stop", "0.05", "--out", str(out), "--force")
    assert rc == 0 and "figures failed" in err
    s = json.loads((out / "summary.json").read_text())
    assert s["figures"].startswith("failed: ValueError") and s["status"] == "completed"


def test_result_csv_is_compact_and_reads_back_within_its_digits(tmp_path):
    """result.csv: time exact, values to 7 significant digits (half the size of full repr); reading it back
    gives every value within 5e-7 of its magnitude."""
    import numpy as np

    from pyorchestrate.cosim.observer import write_csv

    rng = np.random.default_rng(1)
    t = np.arange(2000) * 2e-3 + 1000.0  # long runs: the time column must not round
    data = rng.normal(size=(2000, 30)) * 10.0 ** rng.integers(-4, 4, size=30)
    write_csv(tmp_path / "short.csv", t, [f"c{i}" for i in range(30)], data)
    write_csv(tmp_path / "full.csv", t, [f"c{i}" for i in range(30)], data, digits=None)
    back = np.loadtxt(tmp_path / "short.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(back[:, 0], t)
    np.testing.assert_allclose(back[:, 1:], data, rtol=5e-7, atol=0)
    assert (tmp_path / "short.csv").stat().st_size < 0.6 * (tmp_path / "full.csv").stat().st_size
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "full.csv", delimiter=",", skiprows=1)[:, 1:], data)


def test_version_option(capsys):
    import pyorchestrate
    from pyorchestrate.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"pyorchestrate {pyorchestrate.__version__}"


def test_export_refuses_a_file_name_and_a_non_empty_folder(tmp_path, capsys):
    from pyorchestrate.cli import main

    assert main(["export", "normal", "--out", str(tmp_path / "x.ssp")]) == 2
    assert "expected a folder" in capsys.readouterr().err and not (tmp_path / "x.ssp").exists()
    out = tmp_path / "exp"
    out.mkdir()
    (out / "normal.ssp").write_bytes(b"old")
    assert main(["export", "normal", "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err and (out / "normal.ssp").read_bytes() == b"old"
