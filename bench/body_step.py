"""`make bench`: the cost of one Body step, the Body FMU against the previous Body. Prints a table (not a test).

Both FMUs alone (no master), from the Body's default start (standing just above the ground: it drops and
lands), ROS3 at the shipped 0.5 ms inside 10 ms doSteps (20 steps a call, so that the call itself does not count)
for 0.3 s; the previous Body is built with
`pyorchestrate build --dense-jacobian` (the dense 18 x 18 Jacobian of the solved ODE) into
build-cache/dense-jacobian/. The two alternate, REPEATS times; the ratio of each pair is printed with their
median, and the states of the two at the end.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from run import previous_body  # noqa: E402

STEPS, H, H_BODY, REPEATS = 30, 1e-2, 5e-4, 15


class Body:
    """One Body FMU instance (fmpy) stepped alone."""

    def __init__(self, path: Path, name: str):
        md = read_model_description(str(path))
        self.slave = FMU2Slave(
            guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Body", instanceName=name
        )
        self.slave.instantiate()
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def run(self) -> tuple[float, np.ndarray]:
        s = self.slave
        s.reset()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([self.vr["integrator"], self.vr["internalStepSize"]], [2.0, H_BODY])
        s.exitInitializationMode()
        t0 = time.perf_counter()
        for k in range(STEPS):
            s.doStep(k * H, H)
        return time.perf_counter() - t0, np.array(s.getReal(list(range(18))))


def main() -> None:
    new, old = Body(ROOT / "fmus" / "Body.fmu", "new"), Body(previous_body(), "old")
    pairs = []
    for _ in range(REPEATS):
        t_old, x_old = old.run()
        t_new, x_new = new.run()
        pairs.append((t_old, t_new))
    per_step = 1e6 / (STEPS * H / H_BODY)
    print(
        f"\nBody FMU alone, ROS3 at {H_BODY * 1e3:g} ms, {STEPS} doSteps of {H * 1e3:g} ms, {REPEATS} alternating repeats:"
    )
    print(f"previous Body (dense Jacobian): best {min(p[0] for p in pairs) * per_step:.1f} us per ROS3 step")
    print(f"Body (mass-matrix path):        best {min(p[1] for p in pairs) * per_step:.1f} us per ROS3 step")
    ratios = [a / b for a, b in pairs]
    print(
        f"previous / new, per repeat: {' '.join(f'{r:.2f}' for r in ratios)}; median {statistics.median(ratios):.2f}x (target >= 3x)"
    )
    print(f"largest state difference after {STEPS * H:g} s: {np.abs(x_old - x_new).max():.2g}")


if __name__ == "__main__":
    main()
