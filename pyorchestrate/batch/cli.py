"""`pyorchestrate batch`: one run per row of a CSV of parameter sets, on worker processes or Dask.

    pyorchestrate batch systems/amputee_right.ssd --sets stiffness.csv --out results/stiffness \\
        --stop 16 --replace sach=fmus/LinearSpring.fmu --workers 2

SETS.csv has one column per unit.parameter and one row per set. Writes --out/run_NNN/ (result.csv,
summary.json) per set and --out/batch.csv (parameters, status, gait verdict, metrics); --out must be new
or empty. Exit 0 when every run ran, 1 when one failed, timed out or crashed (batch.csv says which).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pyorchestrate import progress
from pyorchestrate.errors import UserError
from pyorchestrate.options import (
    DEFAULT_WORKERS,
    add_dask,
    add_force,
    add_out,
    add_replace,
    add_step,
    add_stop,
    add_workers,
    replace_pairs,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "batch",
        help="run an SSP system once per row of a CSV of parameter sets (worker pool or Dask)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("system", help="SSP system: an .ssd file, an .ssp archive or a shipped system's name")
    p.add_argument(
        "--sets", type=Path, required=True, metavar="SETS.csv", help="one column per unit.parameter"
    )
    add_out(p, "batch.csv and one run folder per set")
    add_force(p)
    add_stop(p)
    add_step(p)
    add_replace(p)
    add_workers(p, f"{DEFAULT_WORKERS}", minimum=1)
    add_dask(p)
    p.add_argument(
        "--timeout", type=float, default=600.0, help="seconds per run before it is killed (default 600)"
    )
    p.add_argument("--figures", action="store_true", help="also draw each run's figures (slower)")
    p.set_defaults(func=batch)


def batch(args: argparse.Namespace) -> int:
    from pyorchestrate.batch.run import check_out, run_batch
    from pyorchestrate.batch.sets import read_sets
    from pyorchestrate.cosim.system import System

    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UserError(f"--timeout {args.timeout}: expected a finite number of seconds > 0")
    if not args.force:
        check_out(args.out, "--out")  # early; with --force the old --out is moved aside once it is locked
    replace = dict(replace_pairs(args.replace))
    system = System.load(args.system)
    for unit, path in replace.items():
        system.replace(unit, path)
    sets = read_sets(args.sets, system)
    stop = args.stop if args.stop is not None else (system.stop_time or 5.0)

    def report(done: int, total: int, r) -> None:  # noqa: ANN001
        verdict = r.summary.get("gait_verdict")
        failures = "; ".join(r.summary.get("gait_failures") or [])
        tail = (
            r.reason if not r.ok else f"gait FAILED: {failures}" if verdict == "failed" else f"gait {verdict}"
        )
        beat.count(done, total)
        progress.say(f"[{done}/{total}] run {r.index + 1}: {r.status}" + (f" ({tail})" if tail else ""))

    with progress.working(f"batch: {len(sets)} runs of {stop:g} s") as beat:
        beat.count(0, len(sets))
        results = run_batch(
            args.system,
            sets,
            stop=stop,
            step=args.step,
            replace=replace,
            runner="dask" if args.dask else "pool",
            workers=DEFAULT_WORKERS if args.workers is None else args.workers,
            timeout=args.timeout,
            out=args.out,
            dask_address=args.dask,
            figures=args.figures,
            progress=report,
            force=args.force,
        )
    bad = [r for r in results if not r.ok]
    progress.result(f"{len(results) - len(bad)} of {len(results)} runs ran -> {args.out}/batch.csv")
    if bad:
        print(f"error: {len(bad)} of {len(results)} runs did not run to the end (see {args.out}/batch.csv)",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0
