"""A signal during the optimal-control solve stops `gait` within seconds: exit != 0 with one line, and
--out (and its parent) holds nothing, not even a staging folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, project_fmu


def _as_from_a_terminal() -> None:
    """Ctrl-C reaches the command as from a terminal even when the tests run as a background job (which
    starts its children with SIGINT ignored, and a command then rightly ignores it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize(
    "sig, code, word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")]
)
def test_a_signal_during_ipopt_stops_gait(tmp_path: Path, sig: int, code: int, word: str) -> None:
    for name in ("Body", "JointController", "ResidualUnit"):
        project_fmu(name)
    out = tmp_path / "g"
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "pyorchestrate", "gait", "--speed", "3", "--nodes", "100", "--out", str(out), "--no-figures"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
        preexec_fn=_as_from_a_terminal,
    )  # fmt: skip
    seen = []
    try:
        for line in proc.stdout:  # wait until IPOPT runs
            seen.append(line)
            if "IPOPT started" in line:
                break
        else:
            pytest.fail("gait ended before IPOPT started: " + "".join(seen) + proc.stderr.read())
        time.sleep(2.0)
        t0 = time.monotonic()
        proc.send_signal(sig)
        rest, err = proc.communicate(timeout=60)
        stopped_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "checking:" not in "".join(seen) + rest  # stopped in the solve, not after it
    assert proc.returncode == code, err
    assert stopped_s < 10.0
    assert err.strip().splitlines()[-1] == word
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no staging folder left beside it
