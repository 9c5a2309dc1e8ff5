"""`make bench`: how much of a `run` is simulation. Prints a table (not a test).

`pyorchestrate run systems/amputee_right.ssd --stop 16 --no-figures` end to end (a fresh process: interpreter
start, imports, loading the system, the stepping loop, the metrics, writing result.csv and summary.json)
against its stepping loop (summary.json's wall_time_s, measured inside the same process). Each repeat is one
ratio from one process, so the load of the machine cancels; the median of the repeats is printed. The
processes keep compiled bytecode (in a private PYTHONPYCACHEPREFIX, after one warm-up run) as an installed
package does, even where PYTHONDONTWRITEBYTECODE is set.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SYSTEM = "systems/amputee_right.ssd"
REPEATS = 5
TARGET = 1.5


def one_run(out: Path, pycache: Path) -> tuple[float, float]:
    """(end-to-end seconds, stepping-loop seconds) of one `run` in a fresh process."""
    cmd = [sys.executable, "-m", "pyorchestrate", "run", SYSTEM, "--stop", "16", "--no-figures"]
    cmd += ["--out", str(out), "--force", "-q"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(PYTHONPATH=str(ROOT), PYTHONPYCACHEPREFIX=str(pycache))
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    total = time.perf_counter() - t0
    return total, float(json.loads((out / "summary.json").read_text())["wall_time_s"])


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="pyorch_bench_") as tmp:
        one_run(Path(tmp) / "warm-up", Path(tmp) / "pycache")
        runs = [one_run(Path(tmp) / f"r{i}", Path(tmp) / "pycache") for i in range(REPEATS)]
    ratios = [total / loop for total, loop in runs]
    print(f"\n`pyorchestrate run {SYSTEM} --stop 16 --no-figures`, {REPEATS} fresh processes:")
    print(f"{'repeat':>6s} {'end to end [s]':>15s} {'stepping loop [s]':>18s} {'ratio':>6s}")
    for i, ((total, loop), r) in enumerate(zip(runs, ratios, strict=True)):
        print(f"{i + 1:6d} {total:15.2f} {loop:18.2f} {r:6.2f}")
    print(f"end to end / stepping loop: median {statistics.median(ratios):.2f}x  (target <= {TARGET}x)")


if __name__ == "__main__":
    main()
