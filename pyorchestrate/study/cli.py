"""`pyorchestrate demo` and `pyorchestrate reproduce`: the main job and the whole study (pyorchestrate.study)."""

from __future__ import annotations

import argparse
import datetime
import os
from pathlib import Path

from pyorchestrate import outdir
from pyorchestrate.errors import UserError
from pyorchestrate.resources import ensure_fmus, system_fmus

#: exit status of `reproduce` when the study ran but at least one of its targets was not met
#: (1 is a failure, 2 a user error: docs/orchestrator.md)
EXIT_TARGET_NOT_MET = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the normal runner and the right-leg amputee; print their summaries")
    p.add_argument(
        "--out", type=Path, default=Path("results/demo"), help="output folder (default results/demo)"
    )
    p.add_argument("--stop", type=float, default=10.0, help="simulated seconds per run (default 10)")
    p.add_argument("--force", action="store_true", help="replace the runs of an earlier demo in --out")
    p.set_defaults(func=_demo)
    p = sub.add_parser(
        "reproduce",
        help="the whole study: both GAs, validity gates, sensitivity sweep, open loop, figures, report.html",
    )
    p.add_argument("--out", type=Path, required=True, help="output folder (must be new or empty)")
    p.add_argument("--quick", action="store_true", help="small population, few generations, short runs (CI)")
    p.add_argument("--seed", type=int, default=1, help="GA seed (default 1)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default 2)")
    p.add_argument(
        "--force",
        action="store_true",
        help="if --out exists, move it aside to OUT.old-<time> first (nothing is deleted)",
    )
    p.set_defaults(func=_reproduce)


def _demo(args: argparse.Namespace) -> int:
    from pyorchestrate.study import demo

    if not (args.stop > 0):
        raise UserError(f"--stop {args.stop}: expected a number of seconds > 0")
    existing = [n for n in ("normal", "amputee") if (args.out / n).exists()]
    if existing and not args.force:
        raise UserError(
            f"--out {args.out}: holds {', '.join(existing)} from an earlier demo; pass --force to replace them"
        )
    ensure_fmus(system_fmus("normal", "amputee_right"))
    with outdir.claimed(args.out, force=True):  # one writer; the runs are replaced whole only with --force
        summaries = demo(args.out, args.stop)
    print(f"results, figures and summaries in {args.out}/normal and {args.out}/amputee")
    return 0 if all(s["status"] != "failed" for s in summaries) else 1


def _reproduce(args: argparse.Namespace) -> int:
    from pyorchestrate.study import reproduce

    if args.workers is not None and args.workers < 0:
        raise UserError(f"--workers {args.workers}: expected 0 (in process) or more")
    with outdir.claimed(args.out, force=True):  # one writer; the contents are checked below
        return _reproduce_claimed(args, reproduce)


def _reproduce_claimed(args: argparse.Namespace, reproduce) -> int:  # noqa: ANN001 - study.reproduce
    out = args.out
    if out.exists() and any(out.iterdir()):
        if not args.force:
            raise UserError(f"--out {out}: exists and is not empty; choose a new folder or pass --force")
        aside = out.with_name(f"{out.name}.old-{datetime.datetime.now():%Y%m%d-%H%M%S}")
        os.replace(out, aside)
        print(f"moved the previous {out} to {aside}")
    ensure_fmus()
    study = reproduce(out, quick=args.quick, seed=args.seed, workers=args.workers)
    return report_targets(study["targets"])


def report_targets(targets: dict) -> int:
    """Print one line per study target; 0 when every one is met, else EXIT_TARGET_NOT_MET."""
    for key, t in targets.items():
        v = t["value"]
        shown = f"{v:.3g}" if isinstance(v, float) else v
        print(f"  {t.get('label', key)}: {'met' if t['met'] else 'NOT met'} ({shown})")
    missed = [key for key, t in targets.items() if not t["met"]]
    if missed:
        print(
            f"{len(missed)} of {len(targets)} targets not met: {', '.join(missed)} (exit {EXIT_TARGET_NOT_MET})"
        )
        return EXIT_TARGET_NOT_MET
    return 0
