"""`pyorchestrate gait`: the shipped subject's runner passes every gate on its own; the gates catch a
propped-up gait, a stutter and a fall; a user's CSV runs end to end with one `gait` and one `run`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import ROOT, project_fmu

from pyorchestrate.cli import main
from pyorchestrate.running import Simulation
from pyorchestrate.running.gates import all_gates, verdict


@pytest.fixture(scope="module")
def normal_gait(tmp_path_factory) -> Path:
    """`pyorchestrate gait` for the 70 kg, 1.75 m male at 3 m/s (the shipped subject)."""
    for name in ("Body", "JointController", "ResidualUnit"):
        project_fmu(name)
    out = tmp_path_factory.mktemp("gait") / "g"
    rc = main(["gait", "--speed", "3", "--out", str(out), "--no-figures"])
    assert rc == 0  # every gate passed
    return out


@pytest.mark.slow
def test_the_runner_runs_on_its_own_and_passes_every_gate(normal_gait: Path) -> None:
    doc = json.loads((normal_gait / "gait.json").read_text())
    assert doc["passed"] and all(g["pass"] for g in doc["gates"] if g["gating"])
    names = {g["name"] for g in doc["gates"]}
    for must in ("HAT residual moment peak [N.m]", "tracking RMS, strike-aligned [deg]", "double contacts",
                 "vGRF inside the stance data's ±2 SD, right [fraction of stance]",
                 "optimal control: dynamics defect [N, N.m]"):  # fmt: skip
        assert must in names
    c = doc["check_run"]
    assert c["strides"] >= 20 and c["double_contacts"] == 0 and not c["fell"]
    assert (
        c["residual"]["mz"]["peak"] == 0.0 and c["residual"]["fx"]["peak"] == 0.0
    )  # no external help at all
    assert doc["optimal_control"]["max_defect_force_N"] <= 1e-6


@pytest.mark.slow
def test_the_written_gait_is_run_perturbed_and_each_run_judged(normal_gait: Path) -> None:
    """The gait's one end-to-end check of its perturbed runs (the other gait tests skip them): 14 runs,
    each with every gate's verdict, counted in gait.json."""
    rb = json.loads((normal_gait / "gait.json").read_text())["perturbed_runs"]
    assert rb["runs"] == len(rb["cases"]) == 14
    assert rb["passed"] == sum(c["passed"] for c in rb["cases"])
    assert all(c["passed"] != bool(c["failed_gates"]) for c in rb["cases"])
    assert {c["kind"] for c in rb["cases"]} >= {"push", "start speed", "masses", "contact stiffness"}


def test_gait_json_counts_every_ipopt_attempt(normal_gait: Path) -> None:
    """The solve time and iteration count include every attempt, failed ones too, and the first converges."""
    doc = json.loads((normal_gait / "gait.json").read_text())
    attempts = doc["optimal_control"]["attempts"]
    assert attempts[0]["status"] == "Solve_Succeeded" and len(attempts) == 1
    assert doc["timing_s"]["solve"] == pytest.approx(sum(a["solve_s"] for a in attempts))
    assert doc["optimal_control"]["iterations"] == sum(a["iterations"] for a in attempts) > 0


@pytest.mark.slow
def test_the_written_system_runs_like_any_system(normal_gait: Path, tmp_path: Path, capsys) -> None:
    rc = main(
        ["run", str(normal_gait / "normal.ssd"), "--stop", "4", "--out", str(tmp_path / "r"), "--no-figures"]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "gait passed" in out
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["gait_verdict"] == "passed" and s["residual"]["mz"]["peak"] == 0.0
    assert s["speed"] == 3.0  # the gait's own speed, from the written system's gait annotation


@pytest.mark.slow
def test_a_propped_up_gait_fails(normal_gait: Path) -> None:
    """Trunk law off, the residual unit holding the trunk: it runs, but needs external help."""
    over = {"controller.trunkEnable": 0.0, "residual.kphi": 2000.0, "residual.bphi": 200.0}
    with Simulation(normal_gait / "normal.ssd", over) as sim:
        s = sim.run(6.0, 1e-3).summary
    assert not s["fell"]
    assert s["gait_verdict"] == "failed" and any("HAT residual moment" in f for f in s["gait_failures"])
    assert s["residual"]["mz"]["peak"] > 10.0


@pytest.mark.slow
def test_a_fall_fails(normal_gait: Path) -> None:
    """Without the trunk law and without help the runner falls (within a few strides)."""
    with Simulation(normal_gait / "normal.ssd", {"controller.trunkEnable": 0.0}) as sim:
        s = sim.run(8.0, 1e-3).summary
    assert s["fell"] and s["status"] == "fell" and s["gait_verdict"] == "failed"
    assert not next(g for g in all_gates(s) if g.name == "no fall").passed


def test_a_stutter_fails() -> None:
    s = {"fell": False, "double_contacts": 12, "gait_lost": False, "strides": 40}
    v = verdict(s)
    assert v["gait_verdict"] == "failed" and "double contacts" in v["gait_failures"][0]


def test_bad_input_is_one_line(tmp_path: Path, capsys) -> None:
    rc = main(["gait", "--speed", "-3", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "--speed -3" in err and err.count("\n") == 1 and not (tmp_path / "x").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("pct_gait_cycle,trunk_lean_deg\n0,1\n")
    rc = main(["gait", "--data", str(bad), "--speed", "3", "--out", str(tmp_path / "y")])
    err = capsys.readouterr().err
    assert rc == 2 and "bad.csv" in err and err.count("\n") == 1 and not (tmp_path / "y").exists()


def test_a_non_empty_out_is_kept(tmp_path: Path, capsys) -> None:
    out = tmp_path / "keep"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    rc = main(["gait", "--speed", "3", "--out", str(out)])
    assert rc == 2 and "not empty" in capsys.readouterr().err and (out / "mine.txt").read_text() == "keep"


@pytest.mark.slow
def test_a_user_csv_runs_end_to_end(tmp_path: Path, capsys) -> None:
    """The docs' example CSV (joint angles only, 3.5 m/s in its header): one `gait`, one `run`."""
    for name in ("Body", "JointController", "ResidualUnit"):
        project_fmu(name)
    csv = ROOT / "docs" / "examples" / "lab_cycle_3p5ms.csv"
    out = tmp_path / "lab"
    rc = main(["gait", "--data", str(csv), "--out", str(out), "--no-figures", "--allow-failed-gates",
               "--no-perturbed-runs"])  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "gait.json").read_text())
    assert doc["speed_ms"] == 3.5 and doc["data"]["file"].endswith("lab_cycle_3p5ms.csv")
    assert doc["check_run"]["strides"] >= 20 and not doc["check_run"]["fell"]
    rc = main(["run", str(out / "normal.ssd"), "--stop", "2", "--out", str(tmp_path / "r"), "--no-figures"])
    assert rc == 0
