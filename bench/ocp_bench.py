"""Stride OCP benchmark: solve time, iterations, residuals, tracking and vGRF vs data for several subjects/speeds.

    OMP_NUM_THREADS=1 .venv/bin/python bench/ocp_bench.py                 # the table of docs/ocp.md
    OMP_NUM_THREADS=1 .venv/bin/python bench/ocp_bench.py --case 3.0:70:1.75:male --n 100
Cases are speed:mass:height:sex[:amputee|:amputee-cold] (amputee: first the same body's free-ankle stride,
included in wall_s; cold: from the data guess directly). wall_s also includes retried guesses.
Writes one JSON line per case to --out (default: stdout only).

    .venv/bin/python bench/ocp_bench.py --gait-ab /work/main --repeat 2   # `gait --speed 3` A/B
runs `pyorchestrate gait --speed 3 --out DIR` with another checkout's code (A) and this one's (B),
interleaved A B A B (on a loaded machine only the ratio holds), and prints each wall time, the IPOPT
attempts and iterations from gait.json, and the ratio of the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyorchestrate.data.anthropometry import subject_parameters  # noqa: E402
from pyorchestrate.data.reference import ExtrapolationWarning, interpolate_cycle  # noqa: E402
from pyorchestrate.gait.system import DEFAULT_PROSTHESIS as PROSTHESIS  # noqa: E402
from pyorchestrate.ocp import DEFAULT_CONTACT, OcpSolveError, default_settings, solve_stride, validate  # noqa: E402

DEFAULT_CASES = [
    "3.0:70:1.75:male",
    "2.5:70:1.75:male",
    "4.0:70:1.75:male",
    "5.0:70:1.75:male",
    "3.0:55:1.60:female",
    "3.0:90:1.90:male",
    "3.0:70:1.75:male:amputee",
    "3.0:70:1.75:male:amputee-cold",
]


def run_case(case: str, n: int) -> dict:
    """Solve and validate one case; returns the row of the table."""
    parts = case.split(":")
    speed, mass, height, sex = float(parts[0]), float(parts[1]), float(parts[2]), parts[3]
    amputee = len(parts) > 4 and parts[4].startswith("amputee")
    cold = len(parts) > 4 and parts[4] == "amputee-cold"  # from the data guess, no free-ankle stride first
    sub = subject_parameters(mass, height, sex, amputation="right" if amputee else None)
    body = dict(sub.parameters, **DEFAULT_CONTACT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        cycle = interpolate_cycle(speed)
    t0 = time.perf_counter()
    try:
        sol = solve_stride(
            body,
            cycle,
            n=n,
            amputation="right" if amputee else None,
            prosthesis=PROSTHESIS if amputee else None,
            settings=default_settings(amputee_warm_start=not cold),
        )
    except OcpSolveError as e:
        sol = e.solution
    wall = time.perf_counter() - t0
    v = validate(sol)
    rms = v.tracking_rms_deg
    return {
        "case": case,
        "n": n,
        "ok": v.ok,
        "status": v.status,
        "iterations": v.iterations,
        "solve_s": round(v.solve_s, 2),
        "wall_s": round(wall, 2),
        "res_peak_pct_bw": round(max(v.residual_peak_pct_bw), 5),
        "res_peak_Nm": round(v.residual_peak_moment_Nm, 5),
        "defect_max": max(v.max_defect_force_N, v.max_defect_moment_Nm),
        "interval_err_max_deg": round(v.interval_error_max_deg, 2),
        "interval_err_median_deg": round(v.interval_error_median_deg, 3),
        "rms_deg_hip_knee_ankle_trunk": [round(rms[k], 2) for k in ("hipR", "kneeR", "ankleR", "HAT")],
        "rms_deg_left_hip_knee_ankle": [round(rms[k], 2) for k in ("hipL", "kneeL", "ankleL")],
        "vgrf_peak_bw": [round(x, 2) for x in v.vgrf_peak_bw],
        "data_vgrf_peak_bw": round(v.data_vgrf_peak_bw, 2),
        "vgrf_peaks": list(v.vgrf_peak_count),
        "toe_off_pct": round(v.right_toe_off_pct, 1),
        "strike_pct": round(v.right_strike_pct, 1),
        "data_toe_off_pct": round(v.data_toe_off_pct, 1),
        "vgrf_rms_bw": round(v.vgrf_rms_bw, 3),
        "torque_peak_Nm_per_kg": {k: round(x, 2) for k, x in v.torque_peak_Nm_per_kg.items()},
    }


def gait_once(root: Path, args: list[str], keep: Path | None = None) -> dict:
    """One `pyorchestrate gait` with the code of checkout `root`; wall time and gait.json's solve record."""
    with tempfile.TemporaryDirectory(prefix="pyorch_gait_ab_") as tmp:
        out = Path(tmp) / "g3"
        env = dict(os.environ, PYTHONPATH=str(root))
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pyorchestrate", "gait", *args, "--out", str(out), "-q"],
            env=env, cwd=tmp, capture_output=True, text=True, check=False,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        doc = json.loads((out / "gait.json").read_text()) if (out / "gait.json").exists() else {}
        if keep is not None and doc:
            keep.mkdir(parents=True, exist_ok=True)
            (keep / f"gait_{root.name}_{time.strftime('%H%M%S')}.json").write_text(json.dumps(doc, indent=1))
    oc = doc.get("optimal_control", {})
    return {
        "code": str(root),
        "rc": proc.returncode,
        "wall_s": round(wall, 1),
        "iterations": oc.get("iterations"),
        "attempts": [
            (a.get("guess", a.get("guess_harmonics")), a["status"], a["iterations"])
            for a in oc.get("attempts", [])
        ],
        "timing_s": {k: round(v, 1) for k, v in doc.get("timing_s", {}).items()},
    }


def gait_ab(baseline: Path, repeat: int, args: list[str], keep: Path | None = None) -> int:
    """Interleaved A/B wall times of `gait` (module docstring)."""
    walls: dict[str, list[float]] = {"A": [], "B": []}
    for _ in range(repeat):
        for label, root in (("A", baseline), ("B", ROOT)):
            row = gait_once(root, args, keep)
            walls[label].append(row["wall_s"])
            print(json.dumps({"run": label, **row}), flush=True)
    a, b = statistics.median(walls["A"]), statistics.median(walls["B"])
    print(f"gait {' '.join(args)}: A {a:.1f} s, B {b:.1f} s (medians of {repeat}); B / A = {b / a:.2f}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--case", action="append", help="speed:mass:height:sex[:amputee|:amputee-cold] (repeatable)"
    )
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--out", type=Path)
    ap.add_argument(
        "--gait-ab", type=Path, metavar="CHECKOUT", help="A/B `gait` against that checkout's code"
    )
    ap.add_argument("--repeat", type=int, default=2, help="A/B pairs (--gait-ab)")
    ap.add_argument("--gait-args", default="--speed 3", help="the gait command's arguments (--gait-ab)")
    ap.add_argument("--keep", type=Path, help="a folder for each A/B run's gait.json")
    args = ap.parse_args()
    if args.gait_ab:
        return gait_ab(args.gait_ab.resolve(), args.repeat, args.gait_args.split(), args.keep)
    rows = []
    for case in args.case or DEFAULT_CASES:
        row = run_case(case, args.n)
        print(json.dumps(row), flush=True)
        rows.append(row)
    if args.out:
        args.out.write_text("\n".join(json.dumps(r) for r in rows) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
