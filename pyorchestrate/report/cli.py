"""CLI commands `pyorchestrate report` (figures + HTML page of a result directory), `pyorchestrate
sensitivity-figure` (Fig. 9 from several result directories) and `pyorchestrate opensim` (a result directory
as OpenSim motion and external-load files)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pyorchestrate import outdir, progress
from pyorchestrate.errors import UserError
from pyorchestrate.options import add_force, add_out

#: the files `report` and `sensitivity-figure` write into --out
REPORT_FILE = "report.html"
FIG9_FILE = "fig9_sensitivity.png"


def cmd_report(args: argparse.Namespace) -> int:
    """Regenerate result_dir/figures/ and write the run's HTML report into --out (default RESULT_DIR); for
    a folder written by `optimize`: its convergence and best values."""
    from pyorchestrate.report.figures import read_index
    from pyorchestrate.report.html import run_report
    from pyorchestrate.report.optreport import is_optimisation_dir, optimisation_report
    from pyorchestrate.report.results import load_run

    same = args.out is None or args.out.resolve() == args.result_dir.resolve()
    if same:  # the figures are drawn into the run folder; with another --out they can go there instead
        outdir.check_writable(args.result_dir, "report")
    if is_optimisation_dir(args.result_dir):
        if same:
            print(f"report: {optimisation_report(args.result_dir)}")
        else:
            with outdir.claimed(args.out, force=args.force) as held:
                held.make_way()
                args.out.mkdir(parents=True, exist_ok=True)
                print(f"report: {optimisation_report(args.result_dir, args.out / REPORT_FILE)}")
        return 0
    if same:
        out = run_report(args.result_dir, args.result_dir / REPORT_FILE, gif=not args.no_gif)
    else:
        with outdir.claimed(args.out, force=args.force) as held:
            load_run(args.result_dir)  # a missing or broken run folder fails before anything moves
            held.make_way()
            args.out.mkdir(parents=True, exist_ok=True)
            source = args.result_dir
            if not outdir.writable(source):  # a read-only run folder: its files are copied, drawn in --out
                _copy_run(source, args.out)
                source = args.out
            out = run_report(source, args.out / REPORT_FILE, gif=not args.no_gif)
            args.result_dir = source  # the figure list below is the one just written
    for entry in read_index(args.result_dir):
        state = "written" if entry["written"] else entry["note"]
        progress.say(f"  {entry['file']:<22} {state}")
    progress.result(f"report: {out}")
    return 0


def _copy_run(src: Path, dst: Path) -> None:
    """The files of a run folder (not its figures/, which are drawn again) copied into `dst`."""
    import shutil

    for p in src.iterdir():
        if p.is_file() and not p.name.startswith("."):
            shutil.copy2(p, dst / p.name)
    (dst / "figures").mkdir(exist_ok=True)


def _run_pair(text: str) -> tuple[str, Path]:
    label, sep, path = text.partition("=")
    if not sep or not label or not path:
        raise UserError(f"--run {text!r}: expected LABEL=RESULT_DIR (e.g. --run '-20 %=results/k0.8')")
    return label, Path(path)


def cmd_sensitivity(args: argparse.Namespace) -> int:
    """Fig. 9 from labelled result directories."""
    from pyorchestrate.report.opt_plots import sensitivity_figure

    runs = dict(_run_pair(r) for r in args.run)
    with outdir.claimed(args.out, force=args.force) as held:
        held.make_way()
        progress.result(str(sensitivity_figure(runs, args.out / FIG9_FILE)))
    return 0


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected X,Y in metres, e.g. -0.0707,-0.0661") from None
    return x, y


def cmd_opensim(args: argparse.Namespace) -> int:
    """kinematics.mot, grf.mot and external_loads.xml for OpenSim's gait10dof18musc."""
    from pyorchestrate.report.opensim import write_opensim
    from pyorchestrate.report.results import load_run

    with outdir.claimed(args.out, force=args.force) as held:
        load_run(args.result_dir)  # a missing or broken run folder fails before anything moves
        held.make_way()
        paths = write_opensim(
            args.result_dir, args.out, lumbar_share=args.lumbar_share, hip_in_pelvis=args.hip_in_pelvis
        )
    for p in paths:
        progress.say(f"  {p}")
    progress.result(f"opensim: {len(paths)} files -> {args.out}/")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `report` and `sensitivity-figure` to the pyorchestrate CLI."""
    p = sub.add_parser(
        "report",
        help="figures and a self-contained HTML report of a result directory",
        description="Write RESULT_DIR/figures/*.png, the stick-figure GIF, figures/index.json and "
        "report.html into RESULT_DIR (or --out DIR) from result.csv and summary.json. For a folder written by "
        "`pyorchestrate optimize`: figures/convergence.png and a report.html of the convergence and best values.",
    )
    p.add_argument(
        "result_dir",
        type=Path,
        help="a directory written by `pyorchestrate run`, `sweep` or `optimize`",
    )
    add_out(p, REPORT_FILE, required=False, help="folder for report.html (default: RESULT_DIR)")
    add_force(p)
    p.add_argument(
        "--no-gif", action="store_true", help="skip the animated stick figure (the slowest figure)"
    )
    p.set_defaults(func=cmd_report)

    s = sub.add_parser(
        "sensitivity-figure",
        help="prosthetic ankle angle of several runs against the normal reference (Fig. 9)",
        description="Fold the prosthetic ankle angle of each run over its strides and plot the stride means "
        "against the reference ± 1 SD.",
    )
    s.add_argument("--run", action="append", required=True, metavar="LABEL=DIR", help="one run (repeatable)")
    add_out(s, FIG9_FILE)
    add_force(s)
    s.set_defaults(func=cmd_sensitivity)

    o = sub.add_parser(
        "opensim",
        help="a result directory as OpenSim files: kinematics.mot, grf.mot, external_loads.xml",
        description="Write DIR/kinematics.mot (the coordinates of OpenSim's 2D gait model gait10dof18musc, "
        "degrees and metres), DIR/grf.mot (each foot's ground force, centre of pressure and torque) and "
        "DIR/external_loads.xml (applies them to calcn_r and calcn_l) from RESULT_DIR/result.csv.",
    )
    o.add_argument("result_dir", type=Path, help="a directory written by `pyorchestrate run`")
    add_out(o, "kinematics.mot, grf.mot and external_loads.xml")
    o.add_argument(
        "--lumbar-share",
        type=float,
        default=0.0,
        help="fraction of the rigid HAT's angle given to lumbar_extension, the rest to pelvis_tilt (default 0)",
    )
    o.add_argument(
        "--hip-in-pelvis",
        type=_pair,
        default=(-0.0707, -0.0661),
        metavar="X,Y",
        help="hip joint centre in the OpenSim pelvis frame, m (default -0.0707,-0.0661: the unscaled model)",
    )
    add_force(o)
    o.set_defaults(func=cmd_opensim)
