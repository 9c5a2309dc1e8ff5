"""Fault injection, what the commands write: one CSV line ending (batch's run folders byte-identical to
`run`), a read-only run folder reported into a writable --out, and a report interrupted or out of disk
leaving no temporary file and naming the path."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import tempfile
from pathlib import Path

import pytest

from pyorchestrate import outdir
from pyorchestrate.cli import main

ROOT = Path(__file__).resolve().parents[1]
NORMAL = ROOT / "systems" / "normal.ssd"
pytestmark = pytest.mark.skipif(not (ROOT / "fmus" / "Body.fmu").is_file(), reason="make fmus")


@pytest.fixture(autouse=True)
def _fresh_signals(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(outdir, "_signal", [])
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "res"
    assert main(["run", str(NORMAL), "--stop", "0.3", "--no-figures", "--out", str(out), "-q"]) == 0
    return out


def fresh(run_dir: Path, tmp_path: Path) -> Path:
    res = tmp_path / "res"
    shutil.copytree(run_dir, res)
    return res


def test_batch_writes_result_csv_byte_for_byte_as_run(run_dir: Path, tmp_path: Path) -> None:
    sets = tmp_path / "sets.csv"
    sets.write_text("residual.kx\n0.0\n")  # the system's own value: the same run as `run`'s
    out = tmp_path / "b"
    assert main(["batch", str(NORMAL), "--sets", str(sets), "--stop", "0.3", "--out", str(out), "-q"]) == 0
    batch_csv = (out / "run_001" / "result.csv").read_bytes()
    assert b"\r\n" in batch_csv and b"\n" not in batch_csv.replace(b"\r\n", b"")  # CRLF rows only
    assert batch_csv == (run_dir / "result.csv").read_bytes()
    table = (out / "batch.csv").read_bytes()
    assert b"\n" not in table.replace(b"\r\n", b"")  # and the batch's own table too


def test_report_of_a_read_only_run_folder_goes_to_a_writable_out(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    res = fresh(run_dir, tmp_path)
    before = sorted(p.name for p in res.iterdir())
    real = tempfile.mkstemp

    def read_only(*a: object, dir: object = None, **k: object):  # noqa: ANN202 - as tempfile.mkstemp
        if dir is not None and Path(str(dir)).resolve() == res.resolve():
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(dir))
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(tempfile, "mkstemp", read_only)  # root ignores mode bits: the folder says no
    page = tmp_path / "page"
    assert main(["report", str(res), "--out", str(page), "--no-gif", "-q"]) == 0
    assert (page / "report.html").is_file() and list((page / "figures").glob("*.png"))
    assert sorted(p.name for p in res.iterdir()) == before  # nothing written into the read-only folder


def _savefig_fails(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    from matplotlib.figure import Figure

    def savefig(self: Figure, fname: object, *a: object, **k: object) -> None:
        Path(str(fname)).write_bytes(b"half a png")
        raise exc

    monkeypatch.setattr(Figure, "savefig", savefig)


def _temporaries(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if ".tmp" in p.name]


def test_ctrl_c_while_report_draws_leaves_no_temporary_file(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    res = fresh(run_dir, tmp_path)
    _savefig_fails(monkeypatch, KeyboardInterrupt())
    assert main(["report", str(res), "--no-gif"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _temporaries(res) == []


def test_full_disk_while_report_draws_names_the_path(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    res = fresh(run_dir, tmp_path)
    _savefig_fails(monkeypatch, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))  # no file name in it
    rc = main(["report", str(res), "--no-gif"])
    err = capsys.readouterr().err
    assert rc != 0 and err.count("\n") == 1 and str(res / "figures") in err and "no space left" in err, err
    assert "unexpected" not in err and _temporaries(res) == []
