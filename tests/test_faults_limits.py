"""Fault injection, sizes and duplicates: an archive that unpacks too far or holds too many members, an input
CSV too large or with a huge cell, an XML entity pointing at /dev/zero, a header key or an .ssv parameter given
twice, and an error line quoting a huge value: each is one line naming the file (and the limit), found
before anything is unpacked, run or written."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

import pytest
from conftest import copy_system, one_line_error

from pyorchestrate import limits, outdir
from pyorchestrate.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
FMUS = ROOT / "fmus"
CYCLE = ROOT / "pyorchestrate" / "data" / "datasets" / "running_cycle_3p0ms.csv"
needs_fmus = pytest.mark.skipif(not (FMUS / "Body.fmu").is_file(), reason="fmus/*.fmu not built (make fmus)")


@pytest.fixture(autouse=True)
def _private_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setattr(outdir, "_signal", [])
    return tmp


def run_args(ssd: Path, tmp_path: Path) -> list[str]:
    return ["run", str(ssd), "--stop", "0.01", "--out", str(tmp_path / "res"), "--no-figures"]


# ----------------------------------------------------------------------------------------------- archives
def _ssp_with(tmp_path: Path, extra: dict[str, bytes]) -> Path:
    from pyorchestrate.cosim.ssp import pack_ssp

    ssp = tmp_path / "bomb.ssp"
    pack_ssp(copy_system(tmp_path), ssp)
    with zipfile.ZipFile(ssp, "a", zipfile.ZIP_DEFLATED) as zf:
        for name, data in extra.items():
            zf.writestr(name, data)
    return ssp


@needs_fmus
def test_ssp_that_unpacks_too_far_is_refused_before_unpacking(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch, _private_tmp: Path
) -> None:
    ssp = _ssp_with(tmp_path, {"resources/zeros.bin": bytes(8 << 20)})  # 8 MiB of zeros, ~8 KiB packed
    monkeypatch.setattr(limits, "MAX_UNPACKED_BYTES", 4 << 20)
    err = one_line_error(capsys, run_args(ssp, tmp_path))
    assert str(ssp) in err and "over the limit of 4.0 MiB" in err, err
    assert list(_private_tmp.iterdir()) == [] and not (tmp_path / "res").exists()


@needs_fmus
def test_ssp_with_too_many_members_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture, _private_tmp: Path
) -> None:
    ssp = _ssp_with(tmp_path, {f"resources/m{i}.txt": b"" for i in range(limits.MAX_MEMBERS + 1)})
    err = one_line_error(capsys, run_args(ssp, tmp_path))
    assert str(ssp) in err and f"over the limit of {limits.MAX_MEMBERS}" in err, err
    assert list(_private_tmp.iterdir()) == []


@needs_fmus
def test_fmu_that_unpacks_too_far_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from pyorchestrate.cosim.fmi import read_interface

    fmu = tmp_path / "Big.fmu"
    shutil.copy(FMUS / "LinearSpring.fmu", fmu)
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("resources/zeros.bin", bytes(8 << 20))
    monkeypatch.setattr(limits, "MAX_UNPACKED_BYTES", 4 << 20)
    with pytest.raises(
        UserError, match=re.escape(f"{fmu}: unpacks to 8.") + r"\d MiB, over the limit of 4\.0 MiB"
    ):
        read_interface(fmu)


# ----------------------------------------------------------------------------------------------- XML
def test_external_entity_is_not_read(tmp_path: Path) -> None:
    ssv = tmp_path / "zero.ssv"
    ssv.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE p [<!ENTITY z SYSTEM "file:///dev/zero">]>\n'
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'version="1.0" name="z"><ssv:Parameters>&z;</ssv:Parameters></ssv:ParameterSet>\n'
    )
    code = f"from pyorchestrate.cosim.ssp import read_ssv; print(read_ssv({str(ssv)!r}))"
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "{}", proc.stderr[-2000:]


def test_lxml_floor_does_not_resolve_entities_by_default() -> None:
    """lxml < 5 resolves external entities by default (FMPy parses modelDescription.xml with its defaults)."""
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    (lxml,) = [d for d in deps if d.startswith("lxml")]
    floor = re.search(r">=\s*([\d.]+)", lxml).group(1)
    assert tuple(int(p) for p in floor.split(".")[:2]) >= (5, 0), lxml
    lowest = (ROOT / "constraints-lowest.txt").read_text()
    assert re.search(r"^lxml==5\.", lowest, re.M), "constraints-lowest.txt pins the floor"


@needs_fmus
def test_duplicate_ssv_parameter_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    ssd = copy_system(tmp_path)
    ssv = ssd.parent / "normal_residual.ssv"
    text = ssv.read_text()
    ssv.write_text(
        text.replace(
            '<ssv:Parameter name="kx">',
            '<ssv:Parameter name="kx"><ssv:Real value="5.0"/></ssv:Parameter>\n    <ssv:Parameter name="kx">',
            1,
        )
    )
    err = one_line_error(capsys, run_args(ssd, tmp_path))
    assert str(ssv) in err and "'kx' is given twice" in err, err


@needs_fmus
@pytest.mark.parametrize("size", [9 << 20, 28 << 20])  # quoted by the value check / past libxml2's limit
def test_huge_value_in_an_ssv_gives_a_short_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, size: int
) -> None:
    ssd = copy_system(tmp_path)
    ssv = ssd.parent / "normal_residual.ssv"
    ssv.write_text(ssv.read_text().replace('<ssv:Real value="0.0"/>', f'<ssv:Real value="{"x" * size}"/>', 1))
    err = one_line_error(capsys, run_args(ssd, tmp_path))
    assert len(err) <= limits.MAX_ERROR_CHARS + 20 and str(ssv) in err, len(err)


# ----------------------------------------------------------------------------------------------- CSV
@needs_fmus
def test_huge_cell_in_the_sets_csv_names_file_line_and_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    sets = tmp_path / "sets.csv"
    sets.write_text("sach.acoef\n" + "1" * (200 << 10) + "\n")
    argv = ["batch", str(SYSTEMS / "amputee_right.ssd"), "--sets", str(sets), "--out", str(tmp_path / "b"), "--stop", "0.01"]  # fmt: skip
    err = one_line_error(capsys, argv)
    assert f"{sets}: line 2: a cell over the limit of {limits.MAX_CELL_CHARS} characters" in err, err
    assert not (tmp_path / "b").exists()


def test_huge_cell_in_a_time_series_csv_is_one_line(tmp_path: Path) -> None:
    from pyorchestrate.cosim.manipulators import TimeSeriesInput

    path = tmp_path / "u.csv"
    path.write_text("time,body.u\n0," + "1" * (200 << 10) + "\n")
    with pytest.raises(UserError, match=re.escape(f"{path}: line 2: a cell over the limit")):
        TimeSeriesInput.from_csv(path)


def test_gait_csv_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    from pyorchestrate.data.gaitdata import load_cycle

    path = tmp_path / "big.csv"
    text = CYCLE.read_text()
    with open(path, "w") as fh:
        fh.write("# speed_ms: 3.0\n# stride_time_s: 0.7\n" + text)
        while fh.tell() <= limits.MAX_CSV_BYTES:
            fh.write("# padding" + " " * 1000 + "\n")
    with pytest.raises(UserError, match=re.escape(f"{path}: ") + ".*over the limit of 32.0 MiB"):
        load_cycle(path)


def test_gait_csv_with_a_header_key_twice_is_refused(tmp_path: Path) -> None:
    from pyorchestrate.data.gaitdata import load_cycle

    path = tmp_path / "twice.csv"
    path.write_text("# speed_ms: 3.0\n# speed_ms: 4.0\n# stride_time_s: 0.7\n" + CYCLE.read_text())
    with pytest.raises(UserError, match=re.escape(f"{path}: header 'speed_ms' is given twice")):
        load_cycle(path)
