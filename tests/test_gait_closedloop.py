"""The closed-loop check runs give the same records on the worker pool as in this process."""

from __future__ import annotations

import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.data.reference import interpolate_cycle
from pyorchestrate.gait.closedloop import CheckGates, check_workers, run_settings
from pyorchestrate.gait.synthesis import data_targets
from pyorchestrate.running import Simulation


def test_pool_and_serial_check_runs_agree() -> None:
    for name in ("Body", "JointController", "ResidualUnit"):
        project_fmu(name)
    cycle = interpolate_cycle(3.0)
    data, _ = data_targets(cycle, 3.0, 1.75)
    check = CheckGates([], data, cycle, None, 1.5, 1e-3)
    ssd = ROOT / "systems" / "normal.ssd"
    settings = [{"controller.kPhase": k} for k in (0.05, 0.4, 5.0)]
    with Simulation(ssd) as sim:
        serial = run_settings(sim, ssd, check, settings, 1, lambda msg: None)
        pooled = run_settings(sim, ssd, check, settings, 2, lambda msg: None)
    assert pooled == serial
    assert serial[0]["failed_gates"] != serial[2]["failed_gates"] or serial[0]["score"] != serial[2]["score"]


@pytest.mark.parametrize("requested, runs, expect", [(1, 12, 1), (4, 12, 4), (20, 12, 12), (3, 0, 1)])
def test_worker_count(requested: int, runs: int, expect: int) -> None:
    assert check_workers(requested, runs) == expect
