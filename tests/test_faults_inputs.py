"""Fault injection, inputs: every corrupt or implausible input file or value is refused before the run
with one line (exit 2, no traceback): .ssd, .ssv, FMU, scenario, time-series CSV, parameter ranges,
step sizes; unexpected failures are one line too unless --debug asks for the traceback."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest
from conftest import copy_system, one_line_error

from pyorchestrate import outdir
from pyorchestrate.cli import main

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
FMUS = ROOT / "fmus"
pytestmark = pytest.mark.skipif(not (FMUS / "Body.fmu").is_file(), reason="fmus/*.fmu not built (make fmus)")


@pytest.fixture(autouse=True)
def _private_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setattr(outdir, "_signal", [])
    return tmp


def run_args(ssd: Path, tmp_path: Path, *extra: str) -> list[str]:
    return ["run", str(ssd), "--stop", "0.01", "--out", str(tmp_path / "res"), "--no-figures", *extra]


def test_corrupt_ssd(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    ssd = copy_system(tmp_path)
    ssd.write_text(ssd.read_text()[:500])
    assert str(ssd) in one_line_error(capsys, run_args(ssd, tmp_path))


def test_ssv_boolean_that_is_not_a_boolean(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    ssd = copy_system(tmp_path)
    ssv = ssd.with_name("normal_body.ssv")
    text = ssv.read_text()
    bad = text.replace(
        '<ssv:Parameter name="mHAT">\n      <ssv:Real value="42.196"/>',
        '<ssv:Parameter name="mHAT">\n      <ssv:Boolean value="maybe"/>',
    )
    assert bad != text
    ssv.write_text(bad)
    err = one_line_error(capsys, run_args(ssd, tmp_path))
    assert "normal_body.ssv" in err and "mHAT" in err and "maybe" in err


def test_missing_fmu_names_its_path_once(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    ssd = copy_system(tmp_path)
    ssd.write_text(ssd.read_text().replace("../fmus/Body.fmu", "../fmus/NoBody.fmu"))
    err = one_line_error(capsys, run_args(ssd, tmp_path))
    assert err.count(str(ssd)) == 1 and err.count("NoBody.fmu") == 1, err


def _rezip(src: Path, dst: Path, edit: dict[str, bytes | None]) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename in edit:
                data = edit.pop(item.filename)
                if data is None:
                    continue
            zout.writestr(item, data)
        for name, data in edit.items():
            zout.writestr(zipfile.ZipInfo(name), data or b"")
    return dst


def test_fmu_with_an_absolute_member_path(
    tmp_path: Path, capsys: pytest.CaptureFixture, _private_tmp: Path
) -> None:
    evil = _rezip(FMUS / "LinearSpring.fmu", tmp_path / "evil.fmu", {"/tmp/evil.txt": b"x"})
    err = one_line_error(
        capsys, run_args(SYSTEMS / "amputee_right.ssd", tmp_path, "--replace", f"sach={evil}")
    )
    assert "evil.fmu" in err and "cannot extract" in err
    assert list(_private_tmp.iterdir()) == []  # the extraction folder went with the error


def test_model_exchange_only_fmu(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    with zipfile.ZipFile(FMUS / "LinearSpring.fmu") as z:
        md = z.read("modelDescription.xml").decode()
    start = md.index("<CoSimulation")
    end = md.index(">", md.index("</CoSimulation>") if "</CoSimulation>" in md else md.index("/>", start)) + 1
    me = md[:start] + '<ModelExchange modelIdentifier="LinearSpring"/>' + md[end:]
    fmu = _rezip(FMUS / "LinearSpring.fmu", tmp_path / "me.fmu", {"modelDescription.xml": me.encode()})
    err = one_line_error(
        capsys, run_args(SYSTEMS / "amputee_right.ssd", tmp_path, "--replace", f"sach={fmu}")
    )
    assert "Model Exchange-only" in err and "got FMI 2.0\n" not in err


def test_truncated_fmu(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    fmu = tmp_path / "cut.fmu"
    fmu.write_bytes((FMUS / "LinearSpring.fmu").read_bytes()[:300])
    err = one_line_error(
        capsys, run_args(SYSTEMS / "amputee_right.ssd", tmp_path, "--replace", f"sach={fmu}")
    )
    assert "cut.fmu" in err and "not a readable FMU" in err


def test_corrupt_time_series_csv(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    csv = tmp_path / "in.csv"
    csv.write_text("time,residual.vRef\n0,3\n0.1,fast\n")
    assert "in.csv" in one_line_error(capsys, run_args(SYSTEMS / "normal.ssd", tmp_path, "--input", str(csv)))


def test_corrupt_scenario(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[objective\nname = "quadratic"\n')
    assert str(path) in one_line_error(
        capsys, ["optimize", str(path), "--out", str(tmp_path / "o"), "--quiet"]
    )


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--set", "body.mHAT=-50"], "below its minimum"),
        (["--set", "body.internalStepSize=-1"], "internalStepSize"),
        (["--set", "sach.d=-3"], "below its minimum"),
        (["--step", "1", "--stop", "0.05"], "larger than the run"),
    ],
)
def test_implausible_values_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture, extra: list[str], words: str
) -> None:
    argv = ["run", str(SYSTEMS / "amputee_right.ssd"), "--stop", "0.01", "--out", str(tmp_path / "r")]
    err = one_line_error(capsys, [*argv, "--no-figures", *extra])
    assert words in err
    assert not (tmp_path / "r").exists()


def test_unexpected_failure_is_one_line_unless_debug(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyorchestrate.running.cli as run_cli

    def broken(args: object) -> int:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(run_cli, "_run", broken)
    err = one_line_error(capsys, run_args(SYSTEMS / "normal.ssd", tmp_path), rc=1)
    assert "ZeroDivisionError: float division by zero" in err and "--debug" in err
    assert main(["--debug", *run_args(SYSTEMS / "normal.ssd", tmp_path)]) == 1
    assert "Traceback (most recent call last)" in capsys.readouterr().err


def test_planted_stepper_library_is_not_loaded(tmp_path: Path) -> None:
    """A library someone put in the stepper cache (its constructor would run at dlopen) is rebuilt."""
    from pyorchestrate.cosim import native

    env = {**os.environ, "PYTHONPATH": str(ROOT), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    marker = tmp_path / "constructor-ran"
    src = tmp_path / "evil.c"
    src.write_text(
        "#include <stdio.h>\n__attribute__((constructor)) static void evil(void) "
        f'{{ FILE *f = fopen("{marker}", "w"); if (f) fclose(f); }}\nint run_program(void) {{ return 0; }}\n'
    )
    old_name = f"stepper-{__import__('hashlib').sha256(native._SRC.read_bytes()).hexdigest()[:16]}.so"
    probe = "from pyorchestrate.cosim import native; print(native.library_path())"
    so = Path(
        subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True).stdout.strip()
    )
    for target in (so, tmp_path / "cache" / "pyorchestrate" / old_name):
        target.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["gcc", "-shared", "-fPIC", str(src), "-o", str(target)], check=True)
    target = so.with_name(so.name + ".sha256")
    target.write_text("0" * 64 + "\n")
    code = "from pyorchestrate.cosim import native; native.library(); print('loaded')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "loaded", out.stderr
    assert not marker.exists()


def test_failure_in_the_first_step_names_unit_variable_and_time(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    argv = ["run", str(SYSTEMS / "amputee_right.ssd"), "--stop", "0.05", "--out", str(tmp_path / "r")]
    err = one_line_error(capsys, [*argv, "--no-figures", "--set", "sach.acoef=1e308"], rc=1)
    assert "unit '" in err and "at t=0" in err and "non-finite value for" in err, err
    assert "(from sach.k = inf)" in err, err  # the unit whose output it was
