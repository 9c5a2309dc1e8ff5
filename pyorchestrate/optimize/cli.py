"""`pyorchestrate optimize` and `pyorchestrate sweep`: the command-line faces of optimize.run and optimize.sweep."""

from __future__ import annotations

import argparse
from pathlib import Path

from pyorchestrate import progress
from pyorchestrate.errors import UserError
from pyorchestrate.options import add_dask, add_force, add_out, add_workers, int_at_least


def _floats(text: str) -> list[float]:
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def expand_params(text: str) -> list[str]:
    """'sach.a,b,c' -> ['sach.a', 'sach.b', 'sach.c']: a bare name takes the previous name's unit."""
    out: list[str] = []
    unit = None
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        if "." in item.split("[")[0]:
            unit = item.split(".", 1)[0]
            out.append(item)
        elif unit is None:
            raise UserError(f"--params: {item!r} has no unit; write it as unit.parameter (e.g. sach.a)")
        else:
            out.append(f"{unit}.{item}")
    return out


def _add_run_options(p: argparse.ArgumentParser, writes: str) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file (see docs/optimize.md)")
    add_out(p, writes)
    add_workers(p, "the scenario's")
    add_dask(p)
    p.add_argument(
        "--system",
        default=None,
        help="run the scenario on this system instead of its own: an .ssd, an .ssp archive or a shipped name",
    )
    add_force(p)


def _scenario(args: argparse.Namespace):
    """The scenario file, with --system swapped in when given."""
    if args.system is None:
        return args.scenario
    from pyorchestrate.optimize.scenario import load_scenario
    from pyorchestrate.resources import find_system

    return load_scenario(args.scenario).replace(system=find_system(args.system).resolve())


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `optimize` and `sweep` to the pyorchestrate CLI."""
    p = subparsers.add_parser(
        "optimize",
        help="GA / pattern search over FMU parameters of a scenario",
        description="Optimise the scenario's [variables] with its [algorithm] (ga | pattern | ga+pattern). "
        "Writes a signed checkpoint.pkl after every generation, log.csv, evaluations.jsonl, result.json and an "
        "evaluation cache into --out. A killed run continues with --resume and ends where an unbroken "
        "run would.",
    )
    _add_run_options(p, "result.json, log.csv, evaluations.jsonl, checkpoint.pkl and cache.sqlite")
    p.add_argument(
        "--seed", type=int_at_least(0, "--seed"), default=None, help="random seed; default: the scenario's"
    )
    p.add_argument("--resume", action="store_true", help="continue the run whose checkpoint is in --out")
    p.set_defaults(func=_optimize)

    s = subparsers.add_parser(
        "sweep",
        help="scale-factor sweep of parameters (e.g. SACH stiffness x 0.8, 1.0, 1.2), summaries collected",
        description="Run the scenario with PARAMS scaled by each factor (all together, or --each alone) "
        "around a base (--base result.json of an optimisation, else [parameters] / variable starts). "
        "Writes sweep.csv and sweep.json into --out and, for a system, one run folder per point "
        "(OUT/<label>: result.csv, summary.json; `pyorchestrate report OUT/<label>` draws its figures) with "
        "its gait verdict, and Fig. 9 (OUT/fig9_sensitivity.png) when the system has a prosthetic ankle.",
    )
    _add_run_options(s, "sweep.csv, sweep.json, one run folder per point and fig9_sensitivity.png")
    s.add_argument(
        "--params",
        type=str,
        default=None,
        help="comma-separated parameters, e.g. sach.acoef,bcoef,ccoef; default: the scenario's [sweep]",
    )
    s.add_argument("--factors", type=_floats, default=None, help="comma-separated factors, e.g. 0.8,1.0,1.2")
    s.add_argument(
        "--each", action="store_true", help="scale one parameter at a time instead of all together"
    )
    s.add_argument("--base", type=Path, default=None, help="result.json whose best parameters are the base")
    s.set_defaults(func=_sweep)


def _optimize(args: argparse.Namespace) -> int:
    from pyorchestrate.optimize.run import best_line, optimize
    from pyorchestrate.optimize.scenario import Scenario, load_scenario

    scenario = _scenario(args)
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    result = optimize(
        scenario,
        args.out,
        workers=args.workers,
        seed=args.seed,
        resume=args.resume,
        force=args.force,
        dask=args.dask,
        progress=not progress.quiet(),
        echo=None if progress.quiet() else progress.result,
    )
    if progress.quiet():
        progress.result(best_line(result, scenario.penalty))
    return 1 if result.f >= scenario.penalty else 0  # nothing met the objective's requirements


def _sweep(args: argparse.Namespace) -> int:
    from pyorchestrate.optimize.sweep import sweep
    from pyorchestrate.study.sensitivity import sweep_figure

    params = expand_params(args.params) if args.params else None
    records = sweep(
        _scenario(args),
        args.out,
        parameters=params,
        factors=args.factors,
        mode="each" if args.each else None,
        base=args.base,
        workers=args.workers,
        dask=args.dask,
        echo=progress.say,
        force=args.force,
        figure=sweep_figure,
    )
    failed = [r for r in records if r["run"] == "failed"]
    if failed:
        progress.result(
            f"{len(failed)} of {len(records)} runs failed: {', '.join(r['label'] for r in failed)} -> {args.out}/"
        )
    else:
        progress.result(f"{len(records)} runs completed -> {args.out}/")
    return 0
