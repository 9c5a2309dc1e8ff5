"""`pyorchestrate build`: Modelica -> FMUs for every manifest entry (incremental)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pyorchestrate import progress, resources
from pyorchestrate.options import add_out, add_renamed


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="build the FMUs listed in the manifest from the Modelica sources")
    p.add_argument("names", nargs="*", help="only these FMUs (default: all)")
    p.add_argument(
        "--manifest", type=Path, default=None, help="build manifest (default: the shipped fmus/manifest.toml)"
    )
    p.add_argument(
        "--modelica",
        type=Path,
        default=None,
        help="folder with the .mo sources (default: the shipped modelica/)",
    )
    add_out(
        p,
        "the .fmu files",
        required=False,
        help=f"folder for the .fmu files (default: ${resources.FMU_DIR_ENV}, else the checkout's fmus/, else, "
        "installed, the user cache ~/.cache/pyorchestrate/fmus); other commands find the "
        f"FMUs there when ${resources.FMU_DIR_ENV} names the same folder",
    )
    p.add_argument("--rebuild", action="store_true", help="rebuild even if up to date")
    p.add_argument(
        "--clean",
        action="store_true",
        help="remove the built FMUs (the manifest's .fmu files and the build stamps) from the FMU folder "
        "(the user cache when installed) instead of building; nothing else there is touched",
    )
    p.add_argument(
        "--dense-jacobian",
        action="store_true",
        help="integrate every model with the dense Jacobian of its solved ODE (the Body before its mass-matrix "
        "path; for comparisons, e.g. with --out into another folder)",
    )
    add_renamed(p, "--force", "--rebuild to rebuild FMUs that are up to date")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pyorchestrate.build.manifest import build_all  # the compiler, only when building

    t0 = time.perf_counter()
    manifest = args.manifest or resources.manifest()
    modelica = args.modelica or resources.shipped("modelica")
    out = args.out or resources.fmu_dir()
    if args.clean:
        return clean(manifest, out, args.names or None)
    status = build_all(
        manifest, modelica, out, args.names or None, args.rebuild, not progress.quiet(), args.dense_jacobian
    )
    built = sum(v == "built" for v in status.values())
    progress.result(
        f"{built} built, {len(status) - built} up to date, {time.perf_counter() - t0:.1f} s -> {out}"
    )
    return 0


def clean(manifest: Path, folder: Path, names: list[str] | None = None) -> int:
    """Remove the manifest's built FMUs (or only `names`) and the build stamps from `folder`; a file there
    that the build does not write stays. Prints what went."""
    from pyorchestrate.build.manifest import read_manifest
    from pyorchestrate.errors import UserError

    entries = [e.name for e in read_manifest(manifest)]
    unknown = sorted(set(names or ()) - set(entries))
    if unknown:
        raise UserError(
            f"build --clean: no FMU named {unknown[0]!r} in {manifest} (known: {', '.join(entries)})"
        )
    gone = []
    for name in names or entries:
        path = folder / f"{name}.fmu"
        if path.is_file():
            path.unlink()
            gone.append(path.name)
    stamps = folder / ".stamps.json"
    if stamps.is_file() and not names:
        stamps.unlink()
    elif stamps.is_file():  # only the named FMUs' stamps
        import json

        doc = {k: v for k, v in json.loads(stamps.read_text()).items() if k not in names}
        stamps.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    progress.result(
        f"build --clean: {len(gone)} FMU(s) removed from {folder}" + (f": {', '.join(gone)}" if gone else "")
    )
    return 0
