"""Soak test of the worker pool: 5,000 evaluations of a cheap FMU objective (LinearSpring: set the
stiffness, one doStep, read the torque) through PoolRunner with 2 workers recycled every 500 evaluations,
in generations of 100. Prints the parent's and the workers' RSS growth (from the first generation to the
last), worker crashes, and temporary folders left behind; targets < 10 %, 0, 0.

    .venv/bin/python bench/soak.py [--evals 5000] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from pyorchestrate.cosim.fmi import FmuSlave  # noqa: E402
from pyorchestrate.optimize import make_task, parse_scenario  # noqa: E402
from pyorchestrate.optimize.objectives import ScenarioTask, register_objective  # noqa: E402
from pyorchestrate.optimize.runners import PoolRunner  # noqa: E402

FMU = ROOT / "fmus" / "LinearSpring.fmu"
SCENARIO = f"""
name = "soak"
system = "none"
[objective]
name = "soak_spring"
module = "soak"
options = {{ fmu = "{FMU}" }}
[variables]
"spring.stiffness" = {{ lower = 10, upper = 1000 }}
"spring.thetaRest" = {{ lower = -0.2, upper = 0.2 }}
"""


class SpringTask(ScenarioTask):
    """F = (tau0 - 5)^2 after one doStep at theta = 0.1 rad; one FMU per worker, reset between runs."""

    transient = ("slave",)

    def setup(self) -> None:
        self.slave = FmuSlave(Path(self.scenario.options["fmu"]), "spring")

    def close(self) -> None:
        slave = getattr(self, "slave", None)
        if slave is not None:
            slave.close()
            self.slave = None

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        params = {k.split(".", 1)[1]: v for k, v in overrides.items()}
        self.slave.setup(0.0, params)
        self.slave.set(["theta", "omega"], [0.1, 0.0])
        self.slave.do_step(0.0, 1e-3)
        tau = float(self.slave.get(["tau0"])[0])
        self.slave.terminate()
        return (tau - 5.0) ** 2, {"tau0": tau}


register_objective("soak_spring", SpringTask, "LinearSpring FMU probe (bench/soak.py)", replace=True)


def rss_kib(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=5000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument(
        "--kill-every", type=int, default=0, help="SIGKILL a worker every N generations (leak check)"
    )
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="soak-tmp-"))
    os.environ["TMPDIR"] = str(tmp)  # the workers' FMU folders go here, counted at the end
    tempfile.tempdir = str(tmp)
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # workers import this file as `soak`
    task = make_task(parse_scenario(SCENARIO))
    rng = np.random.default_rng(0)
    runner = PoolRunner(task, workers=args.workers, timeout=60.0, recycle_after=500)
    first_parent = first_workers = last_workers = 0
    bad = killed = 0
    t0 = time.perf_counter()
    n_batches = max(1, args.evals // args.batch)
    with runner:
        for b in range(n_batches):
            X = np.column_stack([rng.uniform(10, 1000, args.batch), rng.uniform(-0.2, 0.2, args.batch)])
            results = runner.map(X)
            bad += sum(not r.ok for r in results)
            parent = rss_kib(os.getpid())
            pids = runner.worker_pids()
            if all(pids):  # not while a recycled worker is starting
                workers = sum(rss_kib(p) for p in pids)
                first_workers = first_workers or workers
                last_workers = workers
            if b == 0:
                first_parent = parent
            if args.kill_every and b % args.kill_every == args.kill_every - 1 and any(pids):
                os.kill(
                    next(p for p in pids if p), signal.SIGKILL
                )  # as the OOM killer would; its FMU folder must not stay
                killed += 1
        last_parent = parent
    wall = time.perf_counter() - t0
    leaked = sorted(p.name for p in tmp.iterdir())
    crashes = runner.stats["crash"] + runner.stats["timeout"]
    g_parent = 100.0 * (last_parent - first_parent) / max(first_parent, 1)
    g_workers = 100.0 * (last_workers - first_workers) / max(first_workers, 1)
    n = n_batches * args.batch
    print(f"{n} evaluations, {args.workers} workers, {wall:.1f} s ({n / wall:.0f}/s), workers started "
          f"{runner.stats['workers_started']}")  # fmt: skip
    print(f"RSS growth: parent {g_parent:+.1f} % ({first_parent} -> {last_parent} KiB), workers "
          f"{g_workers:+.1f} % ({first_workers} -> {last_workers} KiB)  (target < 10 %)")  # fmt: skip
    print(f"crashes: {crashes}, failed evaluations: {bad}  (target 0); workers killed from outside: "
          f"{killed}, evaluations retried: {runner.stats.get('retried', 0)}")  # fmt: skip
    print(f"leaked temporary files: {len(leaked)}{' ' + ', '.join(leaked[:5]) if leaked else ''}  (target 0)")
    shutil.rmtree(tmp, ignore_errors=True)
    ok = g_parent < 10 and g_workers < 10 and crashes == 0 and bad == 0 and not leaked
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
