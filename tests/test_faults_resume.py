"""Fault injection, checkpoints: --resume never runs code from a file. A crafted, tampered, truncated or
foreign checkpoint is refused with one line and the marker its payload would create never appears;
a genuine one still resumes (see test_optimize_driver.py for resume == unbroken run)."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import pytest

from pyorchestrate.cli import main
from pyorchestrate.optimize import checkpoint

SCEN = """
name = "cli"
[objective]
name = "quadratic"
options = { optimum = { "p.a" = 0.5, "p.b" = -0.5 } }
[variables]
"p.a" = { lower = -1, upper = 1, start = 0.0 }
"p.b" = { lower = -1, upper = 1, start = 0.0 }
[algorithm]
method = "ga"
pop_size = 6
n_gen = 3
seed = 4
workers = 0
"""


class Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture
def finished(tmp_path: Path) -> tuple[Path, Path]:
    path = tmp_path / "s.toml"
    path.write_text(SCEN)
    out = tmp_path / "o"
    assert main(["optimize", str(path), "--out", str(out), "--quiet"]) == 0
    return path, out


def resume(capsys: pytest.CaptureFixture, path: Path, out: Path) -> str:
    rc = main(["optimize", str(path), "--out", str(out), "--quiet", "--resume"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_crafted_pickle_checkpoint_is_not_executed(
    tmp_path: Path, capsys: pytest.CaptureFixture, finished: tuple[Path, Path]
) -> None:
    path, out = finished
    marker = tmp_path / "pwned"
    (out / "checkpoint.pkl").write_bytes(pickle.dumps({"format": 1, "x": Payload(marker)}))
    assert "refusing to unpickle" in resume(capsys, path, out)
    assert not marker.exists()


def test_crafted_checkpoint_with_a_copied_header_is_not_executed(
    tmp_path: Path, capsys: pytest.CaptureFixture, finished: tuple[Path, Path]
) -> None:
    path, out = finished
    marker = tmp_path / "pwned"
    good = (out / "checkpoint.pkl").read_bytes()
    header = good[: good.index(b"\n", len(checkpoint.MAGIC)) + 1]  # a genuine signature, another body
    (out / "checkpoint.pkl").write_bytes(header + pickle.dumps(Payload(marker)))
    assert "signature mismatch" in resume(capsys, path, out)
    assert not marker.exists()


def test_signed_checkpoint_naming_a_function_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture, finished: tuple[Path, Path]
) -> None:
    """Even a correctly signed file (e.g. the key leaked) cannot name os.system."""
    path, out = finished
    marker = tmp_path / "pwned"
    blob = pickle.dumps({"format": 1, "x": Payload(marker)})
    (out / "checkpoint.pkl").write_bytes(checkpoint.MAGIC + checkpoint._mac(blob) + b"\n" + blob)
    assert "never holds" in resume(capsys, path, out)
    assert not marker.exists()


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_damaged_checkpoint_is_refused(
    capsys: pytest.CaptureFixture, finished: tuple[Path, Path], damage: str
) -> None:
    path, out = finished
    data = bytearray((out / "checkpoint.pkl").read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[-10] ^= 0xFF
    (out / "checkpoint.pkl").write_bytes(bytes(data))
    assert "checkpoint.pkl" in resume(capsys, path, out)


def test_genuine_checkpoint_resumes(capsys: pytest.CaptureFixture, finished: tuple[Path, Path]) -> None:
    path, out = finished
    assert main(["optimize", str(path), "--out", str(out), "--quiet", "--resume"]) == 0
    assert not [p for p in out.iterdir() if ".tmp" in p.name]  # no temporary files left in --out


def _signed(out: Path, obj: object) -> None:
    blob = pickle.dumps({"format": 1, "x": obj})
    (out / "checkpoint.pkl").write_bytes(checkpoint.MAGIC + checkpoint._mac(blob) + b"\n" + blob)


class Call:
    """Pickles as a call of `fn(*args)`, as a crafted checkpoint would."""

    def __init__(self, fn: object, *args: object) -> None:
        self.fn, self.args = fn, args

    def __reduce__(self) -> tuple:
        return (self.fn, self.args)


def test_signed_checkpoint_cannot_truncate_a_file_through_numpy_memmap(
    tmp_path: Path, capsys: pytest.CaptureFixture, finished: tuple[Path, Path]
) -> None:
    import numpy as np

    path, out = finished
    victim = tmp_path / "victim.bin"
    victim.write_bytes(b"precious data")
    _signed(out, Call(np.memmap, str(victim), np.uint8, "w+", 0, (1,)))
    assert "never holds" in resume(capsys, path, out)
    assert victim.read_bytes() == b"precious data"


def test_signed_checkpoint_cannot_load_a_library(
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
    finished: tuple[Path, Path],
) -> None:
    """Neither through ctypes nor through a class of the co-simulation core that loads an FMU's library."""
    import ctypes

    from pyorchestrate.cosim.fmi import FmuSlave

    loaded: list[object] = []
    monkeypatch.setattr(FmuSlave, "__init__", lambda self, *a, **k: loaded.append(a))
    path, out = finished
    for obj in (Call(ctypes.CDLL, "libc.so.6"), Call(FmuSlave, str(tmp_path / "crafted.fmu"), "x")):
        _signed(out, obj)
        assert "never holds" in resume(capsys, path, out)
    assert loaded == []


def test_resume_warns_when_the_evaluation_log_lost_rows(
    capsys: pytest.CaptureFixture, finished: tuple[Path, Path]
) -> None:
    path, out = finished
    log = out / "evaluations.jsonl"
    rows = log.read_text().splitlines(keepends=True)
    log.write_text("".join(rows[: len(rows) // 2]))
    assert main(["optimize", str(path), "--out", str(out), "--quiet", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and str(log) in err and "incomplete" in err, err
