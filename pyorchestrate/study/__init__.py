"""The paper's study, end to end (`pyorchestrate reproduce`), and the demo (`pyorchestrate demo`).

Stages of `reproduce`, each in its own folder under the output directory:
  1. normal_gains/   GA (+ pattern search) over the PD gains, Eq. 4 + fall penalty + residual + effort weights
                     (scenarios/normal_gains.toml), starting from the shipped gait (pyorchestrate.gait)
  2. normal_gate/    validity gate: the best gains re-run at half the internal step and a longer horizon
  3. sach/, esr/, powered/   one GA per prosthetic foot (scenarios/sach.toml, esr.toml, powered.toml: Eq. 7 +
                     intact vGRF above 3.2 BW + effort, the SACH also its stance range above 20°), healthy
                     joints under the gait synthesised with the prosthesis and the optimised gains; each
                     with its validity gate (*_gate); optima on a bound are flagged
  4. sensitivity/    the optimised SACH stiffness scaled by each factor of scenarios/sensitivity.toml (Fig. 9),
                     each run with its whole-body effects (intact vGRF, residuals, torques, gait verdict)
  5. runs/normal, runs/sach, runs/esr, runs/powered: the final runs with every figure
  6. runs/paper_mode the paper's mode (pyorchestrate.study.modes): the normal runner's feed-forward,
                     references and gains on the amputee's healthy joints; the torque beyond them measured
  7. open_loop/      the normal run's recorded torques replayed on the amputee's healthy joints
  8. comparison/     the feet side by side (comparison.md, feet.png)
and study.json (numbers, figure paths, provenance) plus one self-contained report.html.
`--quick` runs every stage with a small population, few generations and short horizons (for CI).
"""

from __future__ import annotations

from pyorchestrate.study.demo import demo
from pyorchestrate.study.reproduce import reproduce, write_study_report
from pyorchestrate.study.runs import FULL, QUICK, Settings, base_parameters, simulate, system_path
from pyorchestrate.study.stages import study_scenario

__all__ = [
    "FULL",
    "QUICK",
    "Settings",
    "base_parameters",
    "demo",
    "reproduce",
    "simulate",
    "study_scenario",
    "system_path",
    "write_study_report",
]
