"""The simulation seam: the `summary` objective runs the real SSP system through the master, in worker
processes that keep their FMUs between runs, and reuse gives the same numbers as a fresh instance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.optimize import load_scenario, make_task, parse_scenario
from pyorchestrate.optimize.runners import PoolRunner, SerialRunner

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "systems" / "normal.ssd"
pytestmark = pytest.mark.skipif(
    not (ROOT / "fmus" / "Body.fmu").exists(), reason="FMUs not built (make fmus)"
)

SCEN = f"""
name = "short_normal"
system = "{SYSTEM}"
stop_time = 0.4
step_size = 0.001
[objective]
name = "summary"
penalty = 1.0e6
weights = {{ eq4_integral_rad2s = 1.0, time_lost_s = 1.0, "tracking_rms_deg.overall" = 0.001 }}
[variables]
"controller.K[1]" = {{ lower = 50, upper = 1500, start = 400, tie = "controller.K[4]" }}
"controller.C[1]" = {{ lower = 1, upper = 100, start = 20, tie = "controller.C[4]" }}
"""


def test_summary_objective_in_worker_matches_in_process_and_reset_is_clean() -> None:
    task = make_task(parse_scenario(SCEN, ROOT / "scenarios" / "t.toml"))
    X = np.array([[400.0, 20.0], [900.0, 60.0], [400.0, 20.0]])
    serial = SerialRunner(task).map(X)
    with PoolRunner(task, workers=1) as pool:
        pooled = pool.map(X)
    for r in serial + pooled:
        assert r.status == "ok", r.info
        s = r.info
        expected = s["eq4_integral_rad2s"] + s["time_lost_s"] + 0.001 * s["tracking_rms_deg"]["overall"]
        assert r.f == pytest.approx(expected, rel=1e-12)
        assert s["stop_time"] == 0.4 and "parameters" not in s
    # same FMU instances reset between runs: run 3 repeats run 1 exactly; a worker process agrees bit for bit
    assert serial[0].f == serial[2].f
    assert [r.f for r in serial] == [r.f for r in pooled]
    assert serial[0].f != serial[1].f  # the gains reach the controller


@pytest.mark.parametrize("name", ["normal_gains", "sach", "sach_pareto", "sensitivity"])
def test_shipped_scenarios_name_real_parameters_of_their_systems(name: str) -> None:
    task = make_task(load_scenario(ROOT / "scenarios" / f"{name}.toml"))  # checks every name against the .ssd
    assert len(task.fingerprint()) == 64


def test_bad_names_and_missing_system_fail_before_any_run(tmp_path: Path) -> None:
    bad = SCEN.replace('"controller.C[1]"', '"controller.Q[1]"')
    with pytest.raises(UserError, match=r"t\.toml: controller\.Q\[1\]") as err:
        make_task(parse_scenario(bad, tmp_path / "t.toml"))
    assert "\n" not in str(err.value)
    with pytest.raises(UserError, match="speed: unknown key"):
        make_task(
            parse_scenario(
                SCEN.replace("stop_time = 0.4", "stop_time = 0.4\nspeed = 3.0"), tmp_path / "t.toml"
            )
        )
    with pytest.raises(UserError, match="system: objective 'summary' needs a system"):
        make_task(parse_scenario(SCEN.replace(f'system = "{SYSTEM}"', ""), tmp_path / "t.toml"))


def test_unknown_summary_key_is_an_evaluation_error_naming_it() -> None:
    scen = parse_scenario(SCEN.replace("eq4_integral_rad2s = 1.0", "eq9_integral = 1.0"), ROOT / "t.toml")
    r = SerialRunner(make_task(scen)).map([[400.0, 20.0]])[0]
    assert r.status == "error" and math.isnan(r.f)
    assert "no 'eq9_integral'" in r.info["error"]


def test_a_scenario_may_name_an_ssp_archive_and_workers_run_it(tmp_path) -> None:
    """`system = "x.ssp"`: the archive is unpacked once (owned by the parent process), a worker process gets
    the same folder and gives the same objective as the .ssd it was exported from."""
    from pyorchestrate.cosim.system import System

    System.load(SYSTEM).export_ssp(tmp_path / "normal.ssp")
    scen = SCEN.replace(f'system = "{SYSTEM}"', 'system = "normal.ssp"')
    task = make_task(parse_scenario(scen, tmp_path / "t.toml"))
    X = np.array([[400.0, 20.0]])
    with PoolRunner(task, workers=1) as pool:
        pooled = pool.map(X)
    plain = SerialRunner(make_task(parse_scenario(SCEN, ROOT / "scenarios" / "t.toml"))).map(X)
    assert pooled[0].status == "ok", pooled[0].info
    assert pooled[0].f == plain[0].f


def test_optimize_cli_runs_a_scenario_on_an_ssp_given_with_system(tmp_path) -> None:
    import json

    from pyorchestrate.cli import main
    from pyorchestrate.cosim.system import System

    System.load(SYSTEM).export_ssp(tmp_path / "normal.ssp")
    scen = SCEN.replace("stop_time = 0.4", "stop_time = 0.1") + (
        '[algorithm]\nmethod = "ga"\npop_size = 2\nn_gen = 1\nseed = 1\nworkers = 0\n'
    )
    (tmp_path / "s.toml").write_text(scen)
    out = tmp_path / "out"
    args = ["optimize", str(tmp_path / "s.toml"), "--system", str(tmp_path / "normal.ssp")]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    result = json.loads((out / "result.json").read_text())
    assert "normal.ssp" in json.dumps(result)


def test_a_term_a_fallen_run_cannot_measure_counts_zero_and_a_misspelt_one_is_an_error() -> None:
    """A run that fell before two whole strides has no stance range at all (not even None): the fall's
    time_lost_s carries its penalty; the same key missing from a whole run is an evaluation error."""
    text = SCEN.replace('"tracking_rms_deg.overall" = 0.001', '"ankle_stance_range_deg>20" = 0.05')
    task = make_task(parse_scenario(text, ROOT / "scenarios" / "t.toml"))
    fell = {"eq4_integral_rad2s": 0.2, "time_lost_s": 6.9, "fell": True, "strides": 1}
    assert task.score(fell) == pytest.approx(7.1)
    with pytest.raises(KeyError, match="ankle_stance_range_deg"):
        task.score({**fell, "fell": False, "strides": 10})
