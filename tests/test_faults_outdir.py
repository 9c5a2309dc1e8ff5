"""Fault injection, outputs: one writer per --out, nothing existing is rewritten without --force, a failing
or interrupted writer publishes nothing, unwritable outputs are refused before any work, and temporary
folders do not outlive their process."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from pyorchestrate import outdir
from pyorchestrate.cli import main

ROOT = Path(__file__).resolve().parents[1]
NORMAL = ROOT / "systems" / "normal.ssd"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
needs_fmus = pytest.mark.skipif(not (ROOT / "fmus" / "Body.fmu").is_file(), reason="make fmus")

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
n_gen = 2
seed = 4
workers = 0
"""


@pytest.fixture(autouse=True)
def _fresh_signals(monkeypatch: pytest.MonkeyPatch):
    """No signal seen yet, and Python's own Ctrl-C handler, as a fresh CLI process has (main() installs its
    handler only over the default one; an earlier test in this process may have left another)."""
    monkeypatch.setattr(outdir, "_signal", [])
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCEN)
    return path


def holder(path: Path) -> subprocess.Popen:
    """Another process that claims `path` and keeps it until killed."""
    code = f"import sys, time; from pyorchestrate import outdir; outdir.claim({str(path)!r}); print('held', flush=True); time.sleep(60)"
    proc = subprocess.Popen([sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


@needs_fmus
def test_second_run_into_the_same_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "res"
    with outdir.claimed(out):  # a first writer of this process is still at work
        rc = main(["run", str(NORMAL), "--stop", "0.01", "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "is writing it" in err
    assert not out.exists()


def test_second_optimize_into_the_same_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    proc = holder(out)
    try:
        rc = main(["optimize", str(scenario(tmp_path)), "--out", str(out), "--quiet"])
    finally:
        proc.kill()
        proc.wait()
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and f"pid {proc.pid}" in err
    assert not out.exists()
    # the holder is gone: its stale lock is taken over
    assert main(["optimize", str(scenario(tmp_path)), "--out", str(out), "--quiet"]) == 0
    assert not list(tmp_path.glob(".o.lock"))


def test_optimize_keeps_a_non_empty_out_without_force(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "X"
    out.mkdir()
    (out / "evaluations.jsonl").write_text("keep\n")
    rc = main(["optimize", str(scenario(tmp_path)), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "not empty" in err and "--force" in err
    assert (out / "evaluations.jsonl").read_text() == "keep\n" and not (out / "result.json").exists()
    assert main(["optimize", str(scenario(tmp_path)), "--out", str(out), "--quiet", "--force"]) == 0
    assert (out / "evaluations.jsonl").read_text() != "keep\n"
    (aside,) = tmp_path.glob("X.previous-*")  # --force moved the old folder aside, nothing deleted
    assert (aside / "evaluations.jsonl").read_text() == "keep\n"


def test_resume_without_checkpoint_says_so(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert (
        main(["optimize", str(scenario(tmp_path)), "--out", str(tmp_path / "n"), "--quiet", "--resume"]) == 0
    )
    assert "no checkpoint to resume" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "optimize", "reference", "subject"])
def test_unwritable_out_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch, command: str
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")  # a regular file: nothing can be created below it, not even by root
    bad = blocker / "out"
    argv = {
        "run": ["run", str(NORMAL), "--stop", "0.01", "--out", str(bad)],
        "optimize": ["optimize", str(scenario(tmp_path)), "--out", str(bad), "--quiet"],
        "reference": ["reference", "--speed", "3.5", "--out", str(bad)],
        "subject": [
            "subject",
            "--mass",
            "70",
            "--height",
            "1.7",
            "--sex",
            "male",
            "--out",
            str(bad / "s"),
        ],
    }[command]
    import pyorchestrate.optimize.run as opt_run

    def no_work(*a: object, **k: object) -> None:
        raise AssertionError("work started before the output was checked")

    monkeypatch.setattr(opt_run, "make_task", no_work)
    monkeypatch.setattr("pyorchestrate.optimize.sweep.make_task", no_work)
    monkeypatch.setattr("pyorchestrate.cosim.simulation.Simulation.run", no_work)
    monkeypatch.setattr("pyorchestrate.data.reference.reference_for_speed", no_work)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "cannot write" in err and "Traceback" not in err, err


@needs_fmus
def test_full_disk_while_writing_publishes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyorchestrate.rundir as rundir

    class FullDisk:
        """The run's result, but its CSV writer hits a full disk half-way."""

        def __init__(self, result: object) -> None:
            self.result = result

        def __getattr__(self, name: str) -> object:
            return getattr(self.result, name)

        def to_csv(self, path: Path) -> None:
            Path(path).write_text("time,half a row")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    real = rundir.write_run_dir
    monkeypatch.setattr(rundir, "write_run_dir", lambda result, *a, **k: real(FullDisk(result), *a, **k))
    out = tmp_path / "res"
    rc = main(["run", str(NORMAL), "--stop", "0.01", "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no result, no hidden temporary folder, no lock


def test_full_disk_at_a_checkpoint_resumes_to_the_unbroken_end(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pyorchestrate.optimize import checkpoint

    real_save, calls = checkpoint.save, []

    def failing_save(path: Path, state: dict) -> None:
        calls.append(path)
        if len(calls) == 2:
            Path(path).with_name(".checkpoint.pkl.tmp-partial").write_bytes(b"half")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_save(path, state)

    path = scenario(tmp_path)
    monkeypatch.setattr(checkpoint, "save", failing_save)
    assert main(["optimize", str(path), "--out", str(tmp_path / "a"), "--quiet"]) == 1
    assert "No space left on device" in capsys.readouterr().err
    monkeypatch.setattr(checkpoint, "save", real_save)
    (tmp_path / "a" / ".checkpoint.pkl.tmp-partial").unlink()
    assert main(["optimize", str(path), "--out", str(tmp_path / "a"), "--quiet", "--resume"]) == 0
    assert main(["optimize", str(path), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    a, b = (json.loads((tmp_path / d / "result.json").read_text())["best"] for d in "ab")
    assert a == b


@needs_fmus
def test_interrupt_while_figures_are_drawn_publishes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyorchestrate.report.figures as figures

    def hook(tmp: Path, gif: bool = True) -> None:
        try:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C inside a figure library's import
            time.sleep(1)
        except KeyboardInterrupt:
            raise ImportError("partially initialized module 'matplotlib'") from None

    monkeypatch.setattr(figures, "run_figures", hook)
    out = tmp_path / "res"
    rc = main(["run", str(NORMAL), "--stop", "0.01", "--out", str(out)])
    assert rc == 130 and "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@needs_fmus
def test_run_dir_mode_follows_the_umask(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    old = os.umask(0o022)
    try:
        assert main(["run", str(NORMAL), "--stop", "0.01", "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    finally:
        os.umask(old)
    assert (tmp_path / "r").stat().st_mode & 0o777 == 0o755


@needs_fmus
def test_sigterm_mid_run_leaves_no_temporary_folders(tmp_path: Path) -> None:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "pyorchestrate", "run", str(NORMAL), "--stop", "30", "--out", str(out)]
    proc = subprocess.Popen(cmd, env={**ENV, "TMPDIR": str(tmp)}, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not list(tmp.glob("pyorch_*")) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert list(tmp.glob("pyorch_*")), "the run never extracted its FMUs"
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        err = proc.communicate(timeout=30)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0 and "Traceback" not in err, err
    assert list(tmp.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tmp"]  # no result, no .res.tmp-*, no lock


def test_startup_sweep_removes_folders_of_dead_processes(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    pid = int(dead.stdout)
    stale = tmp_path / f"pyorch_{pid}_body_abc"
    stale.mkdir()
    (stale / "binary.so").write_bytes(b"x" * 1000)
    alive = tmp_path / f"pyorch_{os.getppid()}_body_def"  # our parent is alive: kept
    alive.mkdir()
    unrelated = tmp_path / "pyorch_notes"
    unrelated.mkdir()
    main(["subject", "--mass", "70", "--height", "1.7", "--sex", "male", "--out", str(tmp_path / "s")])
    assert not stale.exists() and alive.exists() and unrelated.exists()


def test_reference_keeps_an_earlier_reference_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "ref"
    out.mkdir()
    (out / "reference.json").write_text('{"keep": true}')
    rc = main(["reference", "--speed", "3.5", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "--force" in err and (out / "reference.json").read_text() == '{"keep": true}'


@needs_fmus
def test_sigkilled_run_leaves_nothing_the_next_start_does_not_remove(tmp_path: Path) -> None:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "res"
    env = {**ENV, "TMPDIR": str(tmp)}
    cmd = [sys.executable, "-m", "pyorchestrate", "run", str(NORMAL), "--out", str(out), "--no-figures"]
    proc = subprocess.Popen([*cmd, "--stop", "30"], env=env, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not list(tmp.glob("pyorch_*")) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert list(tmp.glob("pyorch_*")) and (tmp_path / ".res.lock").exists()
        proc.kill()  # SIGKILL: no handler runs, its lock and FMU folders stay behind
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    (tmp_path / f".res.tmp-{proc.pid}-abcd").mkdir()  # as if it had been killed while publishing
    done = subprocess.run([*cmd, "--stop", "0.01"], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr  # the stale lock is taken over
    assert list(tmp.iterdir()) == []  # the dead run's FMU folders were swept at start-up
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tmp"]


@needs_fmus
def test_sigterm_while_figures_are_drawn_leaves_no_hidden_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyorchestrate.report.figures as figures

    def hook(tmp: Path, gif: bool = True) -> None:
        (tmp / "figures").mkdir()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)

    monkeypatch.setattr(figures, "run_figures", hook)
    with pytest.raises(SystemExit) as exc:
        main(["run", str(NORMAL), "--stop", "0.01", "--out", str(tmp_path / "res")])
    assert exc.value.code == 128 + signal.SIGTERM
    assert list(tmp_path.iterdir()) == []  # no .res.tmp-*, no result, no lock
