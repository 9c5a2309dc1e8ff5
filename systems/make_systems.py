"""Write the shipped SSP systems (normal.ssd, amputee_right.ssd, their .ssv parameter sets and the gates of
each in <name>_gait.json): `pyorchestrate gait` for a 70 kg, 1.75 m male at 3.0 m/s, without and with a
right below-knee prosthesis.

    .venv/bin/python systems/make_systems.py

The same as `pyorchestrate gait --speed 3 [--amputation right] --out DIR`, written here with the FMUs
referenced as ../fmus/. Rerun it whenever the models or the gait synthesis change.

The shipped systems were written by the version before the order-24 controller (README, "Results", says
why they were not rewritten with it).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

from pyorchestrate.cosim.system import System
from pyorchestrate.gait.synthesis import GaitSpec, print_gates, synthesize
from pyorchestrate.gait.system import write_runner_system
from pyorchestrate.running.pace import gait_stride_length

HERE = Path(__file__).resolve().parent


def make(amputation: str | None) -> bool:
    spec = GaitSpec(speed=3.0, mass=70.0, height=1.75, sex="male", amputation=amputation)
    name = spec.system_name()
    with tempfile.TemporaryDirectory(prefix="pyorch_systems_") as tmp:
        res = synthesize(spec, Path(tmp) / name, figures=False)
        written = System.load(res.system)
        per_unit = written.parameters_by_unit()
        params = {f"{u}.{k}": v for u, p in per_unit.items() for k, v in p.items()}
        fmus = HERE.parent / "fmus"  # referenced as ../fmus/, as shipped
        write_runner_system(
            HERE, name, params, fmus, amputation, speed=spec.speed, stride_length=gait_stride_length(written)
        )
        report = json.loads((Path(tmp) / name / "gait.json").read_text())
        report["command"] = "python systems/make_systems.py"
        (HERE / f"{name}_gait.json").write_text(json.dumps(report, indent=2) + "\n")
        shutil.rmtree(Path(tmp) / name, ignore_errors=True)
    print(f"wrote {HERE / (name + '.ssd')}: {'every gate passed' if res.passed else 'gates FAILED'}")
    print_gates(res.gates)
    return res.passed


def main() -> int:
    ok = [make(a) for a in (None, "right")]
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
