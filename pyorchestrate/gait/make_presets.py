"""Regenerate the shipped gait presets: `python -m pyorchestrate.gait.make_presets [NAME_PREFIX ...]` (≈ 40 s).

With arguments only the presets whose file stem starts with one of them are rewritten (e.g. `amputee`).

Each preset holds the learned parameters, the inputs, the FMU hashes it was learned on and the learning
history, so a changed model is noticed (tests compare the hash) and the numbers can be traced.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import sys

from pyorchestrate.gait.evaluate import default_step, evaluate, fmu_path
from pyorchestrate.gait.params import PRESET_DIR, preset_name, start_parameters
from pyorchestrate.gait.tune import tune

PRESETS = [(3.0, 70.0, 1.75, "male", None), (3.0, 70.0, 1.75, "male", "right")]


def sha256(path: os.PathLike) -> str:
    """Hex SHA-256 of a file."""
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def main(only: list[str] | None = None) -> None:
    """Learn and write every preset in PRESETS (or those whose name starts with an entry of `only`)."""
    PRESET_DIR.mkdir(exist_ok=True)
    for speed, mass, height, sex, amp in PRESETS:
        name = preset_name(speed, mass, height, sex, amp)
        if only and not any(name.startswith(o) for o in only):
            continue
        p, hist = tune(start_parameters(speed, mass, height, sex, amp), amp, log=print)
        check = evaluate(p, 15.0, amp)
        doc = {
            "name": name,
            "inputs": {"speed": speed, "mass": mass, "height": height, "sex": sex, "amputation": amp},
            "provenance": (
                "pyorchestrate.gait.tune.tune (learn, then soften_vertical and free_vertical for the normal "
                "runner, soften_vertical for the amputee) from "
                "pyorchestrate.gait.params.start_parameters "
                "(Hamner & Delp 2013 3.0 m/s reference, de Leva subject); regenerate with "
                "python -m pyorchestrate.gait.make_presets"
            ),
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "fmu": fmu_path(amp).name,
            "fmu_sha256": sha256(fmu_path(amp)),
            "internal_step_s": default_step(
                amp
            ),  # learned and checked at this RK4 step (evaluate.DEFAULT_STEP)
            "learning": [
                {k: h[k] for k in ("fell", "tracking_rms_deg", "residual", "grf_peak_bw")} for h in hist
            ],
            "check_15s": {k: v for k, v in check.items() if k != "strikes_right"},
            "parameters": p,
        }
        tmp = PRESET_DIR / f".{name}.json.tmp"
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        tmp.replace(PRESET_DIR / f"{name}.json")
        print(name, json.dumps(doc["check_15s"]))


if __name__ == "__main__":
    main(sys.argv[1:])
