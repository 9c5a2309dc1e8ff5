"""Stride OCP benchmark: solve time, iterations, residuals, tracking and vGRF vs data for several subjects/speeds.

    OMP_NUM_THREADS=1 .venv/bin/python bench/ocp_bench.py                 # the table of docs/ocp.md
    OMP_NUM_THREADS=1 .venv/bin/python bench/ocp_bench.py --case 3.0:70:1.75:male --n 100
Cases are speed:mass:height:sex[:amputee|:amputee-cold] (amputee: first the same body's free-ankle stride,
included in wall_s; cold: from the data guess directly). wall_s also includes retried guesses.
Writes one JSON line per case to --out (default: stdout only).
"""

from __future__ import annotations

import argparse
import json
import sys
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--case", action="append", help="speed:mass:height:sex[:amputee|:amputee-cold] (repeatable)"
    )
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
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
