"""CLI smoke tests for `pyorchestrate reference` and `pyorchestrate subject` (exit codes, files written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.cli import main


def test_reference_writes_json_and_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ref"
    assert main(["reference", "--speed", "3.5", "--out", str(out)]) == 0
    doc = json.loads((out / "reference.json").read_text())
    assert doc["speed"] == 3.5 and doc["order"] == 6
    assert doc["omega"] == pytest.approx(2 * 3.141592653589793 / doc["stride_time"])
    for name, curve in doc["curves"].items():
        if curve["unit"] == "deg":
            assert curve["fit_rms_deg"] < 0.5, name
        assert len(curve["a"]) == 6 and len(curve["b"]) == 6
    assert "a[6,6]" in doc["controller_parameters"] and "phib[6]" in doc["residual_parameters"]
    assert doc["residual_parameters"]["vRef"] == 3.5
    for png in doc["plots"]:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"fits.png", "fit_knee_flex.png", "fit_vgrf.png"} <= set(doc["plots"])
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left behind
    assert "knee_flex" in capsys.readouterr().out


def test_reference_extrapolation_warns_on_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reference", "--speed", "5", "--order", "4", "--out", str(tmp_path)]) == 0
    assert "EXTRAPOLATED" in capsys.readouterr().err
    doc = json.loads((tmp_path / "reference.json").read_text())
    assert doc["warnings"] and len(doc["curves"]["hip_flex"]["a"]) == 4
    assert doc["controller_parameters"]["a[1,5]"] == 0.0  # order 4 padded to the FMU's 6 harmonics


def test_subject_writes_body_parameters(tmp_path: Path) -> None:
    args = ["subject", "--mass", "70", "--height", "1.75", "--sex", "female", "--amputation", "left"]
    assert main([*args, "--out", str(tmp_path / "subj")]) == 0
    doc = json.loads((tmp_path / "subj" / "subject.json").read_text())
    assert doc["sex"] == "female" and doc["amputation"] == "left"
    assert doc["total_mass"] < 70 and doc["parameters"]["mFoot[2]"] < doc["parameters"]["mFoot[1]"]
    assert doc["assumptions"]


@pytest.mark.parametrize(
    "argv",
    [
        ["reference", "--speed", "7", "--out", "{d}"],
        ["reference", "--speed", "3", "--order", "9", "--out", "{d}"],
        ["reference", "--data", "{d}/missing.csv", "--out", "{d}"],
        ["reference", "--out", "{d}"],
        ["subject", "--mass", "-3", "--height", "1.7", "--sex", "male", "--out", "{d}/s"],
        ["subject", "--mass", "70", "--height", "170", "--sex", "male", "--out", "{d}/s"],
        ["subject", "--mass", "70", "--height", "1.7", "--sex", "male", "--out", "{d}/s.json"],
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err


def test_bad_sex_is_an_argparse_error(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["subject", "--mass", "70", "--height", "1.7", "--sex", "x", "--out", str(tmp_path / "s")])
    assert exc.value.code == 2


def test_radians_user_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pyorchestrate.data.gaitdata import hamner_cycle

    c = hamner_cycle(3.0)
    cols = {"trunk_lean_deg": c.mean["trunk_lean"]}
    cols.update({f"{k}_deg": np.deg2rad(c.mean[k]) for k in ("hip_flex", "knee_flex", "ankle_dorsi")})
    lines = ["pct_gait_cycle," + ",".join(cols)]
    lines += [f"{p:g}," + ",".join(f"{v[i]:.5f}" for v in cols.values()) for i, p in enumerate(c.pct)]
    path = tmp_path / "rad.csv"
    path.write_text("# speed_ms: 3.0\n# stride_time_s: 0.72\n" + "\n".join(lines) + "\n")
    assert main(["reference", "--data", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "radians" in err and "rad.csv" in err and "hip_flex_deg" in err
    assert not (tmp_path / "o" / "reference.json").exists()


def test_existing_output_kept(tmp_path: Path) -> None:
    out = tmp_path / "s"
    assert main(["subject", "--mass", "80", "--height", "1.8", "--sex", "male", "--out", str(out)]) == 0
    assert json.loads((out / "subject.json").read_text())["mass"] == 80
    for mass in ("-1", "70"):  # bad input, or a non-empty --out without --force
        assert main(["subject", "--mass", mass, "--height", "1.8", "--sex", "male", "--out", str(out)]) == 2
        assert json.loads((out / "subject.json").read_text())["mass"] == 80  # the previous output intact
