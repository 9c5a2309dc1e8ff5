"""Fault injection, claiming --out: one lock for every command (gait included), taken atomically before
anything is moved; a lock held by no live process never blocks, a held one always does; --force moves the
old folder aside only once the lock is held and the input accepted; --resume never overwrites what it did
not write; a name that becomes a file is a plain name inside --out."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pyorchestrate import outdir
from pyorchestrate.cli import main

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
AMPUTEE = ROOT / "systems" / "amputee_right.ssd"
needs_fmus = pytest.mark.skipif(not (ROOT / "fmus" / "Body.fmu").is_file(), reason="make fmus")

SCEN = """
name = "claims"
[objective]
name = "quadratic"
{module}
options = {{ optimum = {{ "p.a" = 0.5, "p.b" = -0.5 }} }}
[variables]
"p.a" = {{ lower = -1, upper = 1, start = 0.0 }}
"p.b" = {{ lower = -1, upper = 1, start = 0.0 }}
[parameters]
"p.c" = 1.0
[sweep]
parameters = ["p.a"]
factors = [1.0]
[algorithm]
method = "ga"
pop_size = 6
n_gen = 2
seed = 4
workers = 0
"""


def scenario(tmp_path: Path, module: str = "") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCEN.format(module=module))
    return path


def holder(path: Path) -> subprocess.Popen:
    """Another process that claims `path` and keeps it until killed."""
    code = (
        f"import time; from pyorchestrate import outdir; outdir.claim({str(path)!r}, force=True); "
        "print('held', flush=True); time.sleep(120)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def kept(out: Path) -> None:
    """The old --out is where it was, with its file, and nothing was moved aside."""
    assert (out / "mine.txt").read_text() == "keep"
    assert not list(out.parent.glob(f"{out.name}.previous-*"))


@pytest.fixture
def full_out(tmp_path: Path) -> Path:
    out = tmp_path / "O"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    return out


# ----------------------------------------------------------------------------------------------- the lock
def test_a_lock_being_created_is_never_taken_as_stale(tmp_path: Path) -> None:
    """The moment between creating the lock file and writing it: its holder already holds it."""
    out = tmp_path / "O"
    lock = tmp_path / ".O.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)  # created, still empty, held by "another writer"
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        code = f"from pyorchestrate import outdir; outdir.claim({str(out)!r})"
        proc = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True)
    finally:
        os.close(fd)
    assert proc.returncode != 0 and "is writing it" in proc.stderr


def test_eight_simultaneous_claims_get_exactly_one_writer(tmp_path: Path) -> None:
    code = (
        "import sys, time; from pyorchestrate import outdir; from pyorchestrate.errors import UserError\n"
        "t = float(sys.argv[2])\n"
        "while time.time() < t: pass\n"
        "try:\n    outdir.claim(sys.argv[1]); print('got', flush=True); time.sleep(1.5)\n"
        "except UserError:\n    print('refused', flush=True)\n"
    )
    for trial in range(4):
        out = tmp_path / f"O{trial}"
        start = time.time() + 1.5
        procs = [
            subprocess.Popen([sys.executable, "-c", code, str(out), str(start)], env=ENV, stdout=subprocess.PIPE, text=True)
            for _ in range(8)
        ]  # fmt: skip
        answers = [p.communicate(timeout=60)[0].strip() for p in procs]
        assert answers.count("got") == 1, answers


def test_a_lock_naming_a_live_but_unrelated_pid_does_not_block(tmp_path: Path) -> None:
    out = tmp_path / "O"
    (tmp_path / ".O.lock").write_text("1\n")  # pid 1 is alive, but holds nothing
    with outdir.claimed(out):
        pass
    (tmp_path / ".O.lock").write_text(f"{os.getppid()} 1\n")  # a live pid with another start time
    with outdir.claimed(out):
        pass


def test_the_lock_names_its_pid_and_start_time(tmp_path: Path) -> None:
    with outdir.claimed(tmp_path / "O"):
        pid, started = (tmp_path / ".O.lock").read_text().split()
    assert int(pid) == os.getpid() and started == outdir.start_time(os.getpid()) and started
    assert not (tmp_path / ".O.lock").exists()  # released: removed


# ----------------------------------------------------------------------------------------------- --force
@needs_fmus
def test_batch_force_waits_for_the_lock(
    full_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    sets = tmp_path / "sets.csv"
    sets.write_text("sach.acoef\n1.0\n")
    proc = holder(full_out)
    try:
        rc = main(
            ["batch", str(AMPUTEE), "--sets", str(sets), "--out", str(full_out), "--force", "--stop", "0.01"]
        )
    finally:
        proc.kill()
        proc.wait()
    err = capsys.readouterr().err
    assert rc == 2 and "is writing it" in err, err
    kept(full_out)


@needs_fmus
def test_batch_force_with_refused_sets_keeps_out(
    full_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    sets = tmp_path / "nan.csv"
    sets.write_text("sach.acoef\nnan\n")
    rc = main(
        ["batch", str(AMPUTEE), "--sets", str(sets), "--out", str(full_out), "--force", "--stop", "0.01"]
    )
    assert rc == 2 and str(sets) in capsys.readouterr().err
    kept(full_out)


def test_sweep_force_with_a_nan_factor_keeps_out(
    full_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    rc = main(["sweep", str(scenario(tmp_path)), "--factors=1,nan", "--out", str(full_out), "--force", "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "finite" in err, err
    kept(full_out)


def test_force_resume_without_a_checkpoint_moves_the_old_files_aside(tmp_path: Path) -> None:
    out = tmp_path / "O"
    out.mkdir()
    (out / "result.json").write_text("theirs")
    (out / "evaluations.jsonl").write_text("theirs\n")
    assert main(["optimize", str(scenario(tmp_path)), "--out", str(out), "--force", "--resume", "-q"]) == 0
    (aside,) = tmp_path.glob("O.previous-*")
    assert (aside / "result.json").read_text() == "theirs"
    assert (aside / "evaluations.jsonl").read_text() == "theirs\n"
    assert (out / "result.json").read_text() != "theirs"


# ----------------------------------------------------------------------------------------------- objective
def test_objective_module_is_not_any_installed_module(
    full_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    rc = main(
        ["optimize", str(scenario(tmp_path, 'module = "this"')), "--out", str(full_out), "--force", "-q"]
    )
    captured = capsys.readouterr()
    assert rc == 2 and "Zen of Python" not in captured.out and "objective.module" in captured.err
    kept(full_out)
    new = tmp_path / "new"
    rc = main(["optimize", str(scenario(tmp_path, 'module = "this"')), "--out", str(new), "-q"])
    assert rc == 2 and not new.exists()  # no empty --out left behind


def test_objective_module_beside_the_scenario_is_imported(tmp_path: Path) -> None:
    (tmp_path / "my_objectives.py").write_text(
        "from pyorchestrate.optimize.builtin import QuadraticTask\n"
        "from pyorchestrate.optimize.objectives import register_objective\n"
        "register_objective('mine', QuadraticTask, replace=True)\n"
    )
    path = scenario(tmp_path, 'module = "my_objectives.py"')
    path.write_text(path.read_text().replace('name = "quadratic"', 'name = "mine"'))
    assert main(["optimize", str(path), "--out", str(tmp_path / "o"), "-q"]) == 0


# ----------------------------------------------------------------------------------------------- key file
@pytest.mark.parametrize("fault", ["mode 0644", "symlink", "uncreatable folder"])
def test_a_bad_key_file_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, fault: str
) -> None:
    keys = tmp_path / "keys"
    keys.mkdir(mode=0o700)
    if fault == "mode 0644":
        (keys / "checkpoint.key").write_bytes(os.urandom(32))
        os.chmod(keys / "checkpoint.key", 0o644)
    elif fault == "symlink":
        (tmp_path / "real.key").write_bytes(os.urandom(32))
        os.chmod(tmp_path / "real.key", 0o600)
        (keys / "checkpoint.key").symlink_to(tmp_path / "real.key")
    else:
        (tmp_path / "blocker").write_text("")
        keys = tmp_path / "blocker" / "keys"
    monkeypatch.setenv("PYORCHESTRATE_KEY_DIR", str(keys))
    out = tmp_path / "o"
    rc = main(["optimize", str(scenario(tmp_path)), "--out", str(out), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "checkpoint key" in err, err
    assert not out.exists()  # nothing half-written


# ----------------------------------------------------------------------------------------------- gait
GAIT = [
    "gait",
    "--speed",
    "3",
    "--nodes",
    "20",
    "--check-time",
    "0.5",
    "--allow-failed-gates",
    "--no-figures",
    "--no-perturbed-runs",
    "-q",
]


@needs_fmus
@pytest.mark.parametrize("name", ["../victim", "ABSOLUTE", "a/b", ".hidden"])
def test_gait_name_is_a_plain_name_inside_out(
    tmp_path: Path, capsys: pytest.CaptureFixture, name: str
) -> None:
    victim = tmp_path / "victim.ssd"
    victim.write_text("theirs")
    if name == "ABSOLUTE":
        name = str(tmp_path / "victim")
    rc = main([*GAIT, "--name", name, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "plain file name" in err, err
    assert victim.read_text() == "theirs" and not list(tmp_path.glob("victim_*.ssv"))
    assert not (tmp_path / "out").exists()


@needs_fmus
def test_gait_takes_the_lock(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "O"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    proc = holder(out)  # e.g. a `run` writing it
    try:
        rc = main([*GAIT, "--out", str(out), "--force"])
    finally:
        proc.kill()
        proc.wait()
    err = capsys.readouterr().err
    assert rc == 2 and "is writing it" in err, err
    kept(out)


@needs_fmus
def test_gait_publishes_like_the_others_and_leaves_no_staging(tmp_path: Path) -> None:
    """A whole (small) synthesis: the published folder has a plain mkdir's mode, its lock is gone, and the
    staging folder it was written in is named with the pid (so a kill -9 leaves nothing unswept)."""
    from pyorchestrate.gait import synthesis

    seen: list[Path] = []
    real = outdir.publish_tempdir

    def spy(out: Path) -> Path:
        seen.append(real(out))
        return seen[-1]

    out = tmp_path / "g"
    umask = os.umask(0o022)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(synthesis.outdir, "publish_tempdir", spy)
            assert main([*GAIT, "--out", str(out)]) == 0
    finally:
        os.umask(umask)
    assert (out.stat().st_mode & 0o777) == 0o755
    assert (out / "normal.ssd").is_file()
    assert seen[0].name.startswith(f".g.tmp-{os.getpid()}-")
    assert all(f".tmp-{os.getpid()}-" in p.name for p in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g"]  # no lock, no staging left
