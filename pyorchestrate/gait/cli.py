"""`pyorchestrate gait`: a dynamically consistent runner for a subject, a speed and gait data."""

from __future__ import annotations

import argparse
import sys

from pyorchestrate import progress
from pyorchestrate.errors import UserError
from pyorchestrate.options import add_force, add_out, add_workers


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "gait",
        help="solve a running stride by optimal control and write a runnable system that runs on its own",
        description=(
            "Solve one periodic running stride for a subject and speed (tracking optimal control on the Body's "
            "equations), turn it into the controller's references and feed-forward, write DIR/<name>.ssd "
            "with its .ssv files, check it over 16 s of closed-loop co-simulation and report every gate in "
            "DIR/gait.json and DIR/gait.html. Exits 1 when a gate fails (unless --allow-failed-gates)."
        ),
    )
    p.add_argument("--speed", type=float, default=None, help="running speed [m/s] (default: the data file's)")
    p.add_argument("--mass", type=float, default=70.0, help="body mass [kg] (default 70)")
    p.add_argument("--height", type=float, default=1.75, help="stature [m] (default 1.75)")
    p.add_argument("--sex", choices=("male", "female"), default="male")
    p.add_argument(
        "--subject", metavar="FILE.json", help="a `pyorchestrate subject` file instead of mass/height/sex"
    )
    p.add_argument(
        "--data",
        metavar="CYCLE.csv|IK.mot",
        help="your gait-cycle CSV, or an OpenSim inverse-kinematics .mot with grf.mot beside it (docs/data.md), "
        "instead of the shipped data",
    )
    p.add_argument(
        "--stride-time",
        type=float,
        default=None,
        metavar="S",
        help="stride time [s] of the --data file when its header has none (default: the spatiotemporal "
        "table at the file's speed, said in gait.json and on the terminal)",
    )
    p.add_argument(
        "--amputation",
        choices=("right", "left"),
        default=None,
        help="below-knee amputee on that side (SACH + lock)",
    )
    p.add_argument(
        "--foot",
        choices=("SACHSpring", "ESRFoot"),
        default="SACHSpring",
        help="the amputee's passive foot unit, in the optimal control and in the system (default SACHSpring, "
        "with the shipped SACH; ESRFoot with its FMU defaults)",
    )
    p.add_argument("--name", default=None, help="system name (default: normal / amputee_right)")
    p.add_argument("--nodes", type=int, default=100, help="collocation nodes per stride (default 100)")
    p.add_argument("--check-time", type=float, default=16.0, help="closed-loop check run [s] (default 16)")
    add_workers(p, "the free cores; 1: in this process", minimum=1, what=" for the closed-loop check runs")
    add_out(p, "NAME.ssd with its .ssv files, stride.npz, check/, gait.json and gait.html")
    add_force(p)
    p.add_argument("--no-figures", action="store_true", help="skip the figures and gait.html")
    p.add_argument(
        "--no-perturbed-runs",
        action="store_true",
        help="skip the perturbed check runs (pushes, start speed, masses, ground stiffness)",
    )
    p.add_argument("--allow-failed-gates", action="store_true", help="exit 0 even when a gate fails")
    p.add_argument(
        "--set-foot",
        action="append",
        default=[],
        metavar="UNIT.PARAM=VALUE",
        help="a prosthesis parameter the gait is made with (repeatable; units sach and lock), e.g. "
        "sach.hyst=0.35 for the foam-heel SACH in the optimal control and in every check run",
    )
    p.set_defaults(func=cmd_gait)


def foot_settings(items: list[str], foot: str) -> dict[str, float]:
    """`--set-foot sach.hyst=0.35 ...` as {name: value}: units sach and lock only, each a parameter of its
    FMU (checked against the built FMU's interface), each value a finite number."""
    import math

    from pyorchestrate import resources
    from pyorchestrate.cosim.fmi import read_interface
    from pyorchestrate.errors import did_you_mean

    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        unit, dot, var = name.strip().partition(".")
        if not sep or not dot or unit not in ("sach", "lock") or not var:
            raise UserError(f"--set-foot {item}: expected sach.PARAM=VALUE or lock.PARAM=VALUE")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise UserError(f"--set-foot {item}: expected a finite number after '='")
        fmu = resources.fmu(foot if unit == "sach" else "LockUnit")
        if fmu.is_file():
            variables = read_interface(fmu).variables
            v = variables.get(var)
            if v is None or v.causality != "parameter":
                params = [n for n, x in variables.items() if x.causality == "parameter"]
                raise UserError(
                    f"--set-foot {item}: {fmu.name} has no parameter '{var}'{did_you_mean(var, params)}"
                )
        out[f"{unit}.{var}"] = value
    return out


def cmd_gait(args: argparse.Namespace) -> int:
    from pyorchestrate.gait.synthesis import GaitSpec, print_gates, synthesize
    from pyorchestrate.gait.system import foot_prosthesis

    if args.foot != "SACHSpring" and not args.amputation:
        raise UserError(f"--foot {args.foot}: a foot needs --amputation right")
    if args.set_foot and not args.amputation:
        raise UserError(f"--set-foot {args.set_foot[0]}: a prosthesis needs --amputation right or left")
    prosthesis = {**foot_prosthesis(args.foot), **foot_settings(args.set_foot, args.foot)}
    for name in ("speed", "mass", "height", "check_time", "stride_time"):
        v = getattr(args, name)
        if v is not None and not (v > 0 and v < float("inf")):
            raise UserError(f"--{name.replace('_', '-')} {v}: expected a finite number > 0")
    spec = GaitSpec(
        speed=args.speed, mass=args.mass, height=args.height, sex=args.sex, subject_file=args.subject,
        data=args.data, stride_time=args.stride_time, amputation=args.amputation, name=args.name, nodes=args.nodes, check_time=args.check_time,
        foot=args.foot, prosthesis=prosthesis, workers=args.workers,
        robustness=not args.no_perturbed_runs,
    )  # fmt: skip
    res = synthesize(spec, args.out, force=args.force, figures=not args.no_figures)
    t = res.report["timing_s"]
    if not progress.quiet():
        print_gates(res.gates)
        progress.say(f"run it: pyorchestrate run {res.system} --out <dir>")
    rb = res.report.get("perturbed_runs")
    robust = (
        ""
        if not rb
        else f"; perturbed runs: {rb['passed']} of {rb['runs']} pass every gate (reported, not gated)"
    )
    progress.result(f"{res.system}: {'every gate passed' if res.passed else 'gates FAILED'}{robust} "
                    f"(solve {t['solve']:.1f} s, closed-loop checks {t['check_runs']:.1f} s, total {t['total']:.1f} s)")  # fmt: skip
    if not res.passed and not args.allow_failed_gates:
        print(
            "error: a gate failed (see above and gait.json); --allow-failed-gates to accept it",
            file=sys.stderr,
        )
        return 1
    return 0
