"""What input extrapolation buys for a unit without output derivatives: the shipped amputee with its SACH
unit replaced by a copy that declares maxOutputDerivativeOrder="0" (as a foreign FMU might), run with the
copy's outputs held over each step and extrapolated, each against the stock SACHSpring unit. Prints the
RMS difference of the prosthetic ankle angle (body.theta[3]) over the run.

    python bench/input_extrapolation.py [--stop 3] [--step 1e-3]
"""

from __future__ import annotations

import argparse
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from pyorchestrate.running import Simulation

ROOT = Path(__file__).resolve().parents[1]
ANKLE = "body.theta[3]"


def without_output_derivatives(fmu: Path, out: Path) -> Path:
    """A copy of `fmu` whose modelDescription.xml declares no output derivatives."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'maxOutputDerivativeOrder="1"', b'maxOutputDerivativeOrder="0"')
            dst.writestr(info, data)
    return out


def ankle(stop: float, step: float, sach: Path | None = None, extrapolate: bool = True) -> np.ndarray:
    """The prosthetic ankle angle (rad) at every communication point."""
    replace = {"sach": sach} if sach else None
    with Simulation(
        ROOT / "systems" / "amputee_right.ssd",
        replace=replace,
        record=[ANKLE],
        extrapolate_inputs=extrapolate,
    ) as sim:
        res = sim.run(stop, step)
    assert res.summary["status"] == "completed", res.summary["error"]
    return res[ANKLE]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=3.0)
    ap.add_argument("--step", type=float, default=1e-3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        copy = without_output_derivatives(
            ROOT / "fmus" / "SACHSpring.fmu", Path(tmp) / "SACHNoDerivatives.fmu"
        )
        stock = ankle(args.stop, args.step)
        for label, extrapolate in (("held", False), ("extrapolated", True)):
            d = ankle(args.stop, args.step, copy, extrapolate) - stock
            print(
                f"{label:>12}: prosthetic ankle RMS difference {np.degrees(np.sqrt(np.mean(d**2))):.4f} deg, "
                f"max {np.degrees(np.abs(d).max()):.4f} deg ({args.stop:g} s at {args.step:g} s)"
            )


if __name__ == "__main__":
    main()
