"""`pyorchestrate demo` and `pyorchestrate reproduce`: the main job and the whole study (pyorchestrate.study)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pyorchestrate import outdir, progress
from pyorchestrate.errors import UserError
from pyorchestrate.options import DEFAULT_WORKERS, add_force, add_out, add_stop, add_workers
from pyorchestrate.resources import ensure_fmus, system_fmus

#: exit status of `reproduce` when the study ran but at least one of its targets was not met
#: (1 is a failure, 2 a user error: docs/orchestrator.md)
EXIT_TARGET_NOT_MET = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the normal runner and the right-leg amputee; print their summaries")
    add_out(
        p,
        "the normal/ and amputee/ run folders",
        required=False,
        default=Path("results/demo"),
        help="output folder for the normal/ and amputee/ run folders (default results/demo)",
    )
    add_stop(p, default=10.0, what=" of each run")
    add_force(p)
    p.set_defaults(func=_demo)
    p = sub.add_parser(
        "reproduce",
        help="the whole study: both GAs, validity gates, sensitivity sweep, open loop, figures, report.html",
    )
    add_out(p, "report.html and the study's folders (runs/, sensitivity/, ...)")
    p.add_argument("--quick", action="store_true", help="small population, few generations, short runs (CI)")
    p.add_argument("--seed", type=int, default=1, help="GA seed (default 1)")
    add_workers(p, f"{DEFAULT_WORKERS}")
    add_force(p)
    p.set_defaults(func=_reproduce)


def _demo(args: argparse.Namespace) -> int:
    from pyorchestrate.study import demo

    if not (args.stop > 0):
        raise UserError(f"--stop {args.stop}: expected a number of seconds > 0")
    with outdir.claimed(args.out, force=args.force) as held:
        ensure_fmus(system_fmus("normal", "amputee_right"))
        held.make_way()
        summaries = demo(args.out, args.stop)
    progress.result(f"results, figures and summaries in {args.out}/normal and {args.out}/amputee")
    return 0 if all(s["status"] != "failed" for s in summaries) else 1


def _reproduce(args: argparse.Namespace) -> int:
    from pyorchestrate.study import reproduce

    with outdir.claimed(args.out, force=args.force) as held:
        ensure_fmus()
        held.make_way()
        study = reproduce(args.out, quick=args.quick, seed=args.seed, workers=args.workers)
    return report_targets(study["targets"], quick=args.quick)


def report_targets(targets: dict, *, quick: bool = False) -> int:
    """Print one line per study target; 0 when every one is met, else EXIT_TARGET_NOT_MET. A --quick
    study (tiny GAs, 2-3 s horizons) is a check that every stage runs: its targets are printed but not
    judged, and it exits 0 when it ran to the end (a stage that fails is an error, exit != 0)."""
    for key, t in targets.items():
        v = t["value"]
        shown = f"{v:.4g}" if isinstance(v, float) else v
        progress.result(f"  {t.get('label', key)}: {'met' if t['met'] else 'NOT met'} ({shown})")
    missed = [key for key, t in targets.items() if not t["met"]]
    if quick:
        progress.result(
            f"quick study ran every stage; {len(targets) - len(missed)} of {len(targets)} targets met "
            "(a quick run's targets are not judged: only a full run's exit says whether they are met)"
        )
        return 0
    if missed:
        progress.result(
            f"{len(missed)} of {len(targets)} targets not met: {', '.join(missed)} (exit {EXIT_TARGET_NOT_MET})"
        )
        return EXIT_TARGET_NOT_MET
    return 0
