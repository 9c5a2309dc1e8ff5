"""`pyorchestrate build`: Modelica -> FMUs for every manifest entry (incremental)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pyorchestrate.build.manifest import build_all


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="build the FMUs listed in the manifest from the Modelica sources")
    p.add_argument("names", nargs="*", help="only these FMUs (default: all)")
    p.add_argument("--manifest", type=Path, default=Path("fmus/manifest.toml"), help="build manifest")
    p.add_argument("--modelica", type=Path, default=Path("modelica"), help="folder with the .mo sources")
    p.add_argument("--out", type=Path, default=Path("fmus"), help="where the .fmu files go")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    status = build_all(args.manifest, args.modelica, args.out, args.names or None, args.force, not args.quiet)
    built = sum(v == "built" for v in status.values())
    print(f"{built} built, {len(status) - built} up to date, {time.perf_counter() - t0:.1f} s")
    return 0
