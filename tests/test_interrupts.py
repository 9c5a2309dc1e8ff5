"""SIGINT / SIGTERM stop a running GA (`optimize`), `sweep` and `batch` within seconds: exit 130 / 143 with
one line ("interrupted" / "terminated"), what is complete is kept (the GA's checkpoint, finished run
folders and a batch.csv that says which sets did not run), nothing half-written is published (no
result.json, no sweep.csv, no temporary folder)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, project_fmu

SIGNALS = [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")]

SCEN = """
name = "intr"
[objective]
name = "temp_holder"
module = "{module}"
options = {{ optimum = {{ "p.a" = 0.3, "p.b" = -0.2 }}, fault = "slow" }}
[variables]
"p.a" = {{ lower = -1, upper = 1, start = 0.1 }}
"p.b" = {{ lower = -1, upper = 1, start = 0.1 }}
[algorithm]
method = "ga"
pop_size = 10
n_gen = 500
seed = 2
workers = 2
eval_timeout = 100.0
[sweep]
parameters = ["p.a", "p.b"]
factors = [{factors}]
"""


def _as_from_a_terminal() -> None:
    """Ctrl-C reaches the command as from a terminal, even under a background test run."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(
    cmd: list[str], cwd: Path, tmp: Path, started: str, sig: int, after: float = 1.0
) -> tuple[int, str, float]:
    """Run cmd, send `sig` `after` seconds after a stdout line containing `started`; (exit, stderr,
    seconds from the signal to the exit)."""
    env = dict(
        os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'tests'}", PYTHONUNBUFFERED="1", TMPDIR=str(tmp)
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "pyorchestrate", *cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=env, cwd=cwd, preexec_fn=_as_from_a_terminal,
    )  # fmt: skip
    seen = []
    try:
        for line in proc.stdout:
            seen.append(line)
            if started in line:
                break
        else:
            pytest.fail(f"ended before {started!r}: " + "".join(seen) + proc.stderr.read())
        time.sleep(after)
        t0 = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err, time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()


def _scenario(tmp_path: Path, factors: str = "0.9, 1.1") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCEN.format(module=ROOT / "tests" / "fault_objective.py", factors=factors))
    return path


@pytest.fixture
def tmp(tmp_path: Path) -> Path:
    d = tmp_path / "tmp"
    d.mkdir()
    return d


@pytest.mark.parametrize("sig, code, word", SIGNALS)
def test_a_signal_stops_the_ga_and_keeps_its_checkpoint(tmp_path: Path, tmp: Path, sig, code, word) -> None:
    out = tmp_path / "o"
    rc, err, took = _interrupt(
        ["optimize", str(_scenario(tmp_path)), "--out", str(out)], tmp_path, tmp, " ga ", sig
    )
    assert rc == code and err.strip().splitlines()[-1] == word, err
    assert took < 10.0
    assert (out / "checkpoint.pkl").is_file() and (out / "log.csv").is_file()  # --resume goes on from here
    assert not (out / "result.json").exists()  # an interrupted GA publishes no result
    assert list(tmp.iterdir()) == []  # the workers' temporary folders are gone


def test_sigterm_stops_a_sweep_and_publishes_no_table(tmp_path: Path, tmp: Path) -> None:
    out = tmp_path / "sw"
    factors = ", ".join(f"{0.5 + 0.01 * i:.2f}" for i in range(100))
    cmd = ["sweep", str(_scenario(tmp_path, factors)), "--out", str(out), "--workers", "2"]
    rc, err, took = _interrupt(cmd, tmp_path, tmp, "sweep: 100 runs", signal.SIGTERM, after=4.0)
    assert rc == 143 and err.strip().splitlines()[-1] == "terminated", err
    assert took < 10.0
    assert not (out / "sweep.csv").exists() and not (out / "sweep.json").exists()
    assert list(tmp.iterdir()) == []


@pytest.mark.parametrize("sig, code, word", SIGNALS)
def test_a_signal_stops_a_batch_and_keeps_the_finished_runs(
    tmp_path: Path, tmp: Path, sig, code, word
) -> None:
    for name in ("Body", "JointController", "ResidualUnit", "LinearSpring"):
        project_fmu(name)
    sets = tmp_path / "sets.csv"
    sets.write_text("sach.stiffness\n" + "\n".join(str(300 + 50 * i) for i in range(8)) + "\n")
    out = tmp_path / "b"
    cmd = ["batch", str(ROOT / "systems" / "amputee_right.ssd"), "--sets", str(sets), "--stop", "12",
           "--replace", f"sach={ROOT / 'fmus' / 'LinearSpring.fmu'}", "--workers", "2", "--out", str(out)]  # fmt: skip
    rc, err, took = _interrupt(cmd, tmp_path, tmp, "[1/8]", sig)
    assert rc == code and err.strip().splitlines()[-1] == word, err
    assert took < 10.0
    rows = (out / "batch.csv").read_text().splitlines()[1:]
    finished = [r for r in rows if ",ok," in r or ",failed," in r]
    assert finished and any(",not run," in r for r in rows)  # says which sets did not run
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(r.split(",")[1] for r in finished)
    for d in (p for p in out.iterdir() if p.is_dir()):
        assert (d / "summary.json").is_file() and (d / "result.csv").is_file()  # only whole run folders
    assert list(tmp.iterdir()) == []
