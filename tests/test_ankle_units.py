"""The swappable prosthetic feet in the amputee system: the foot-load wiring, `replace` with a unit
that lacks the load input, the GA's Ka > 0 constraint, and 16 s runs with the ESR foot and the powered ankle
(slow: `pytest -m slow tests/test_ankle_units.py`)."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pyorchestrate.cosim.system as cosys
from pyorchestrate.cosim.system import System
from pyorchestrate.errors import UserError
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runners import EvalResult
from pyorchestrate.optimize.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
FMUS = ROOT / "fmus"
AMPUTEE = ROOT / "systems" / "amputee_right.ssd"
NEEDED = (
    "Body",
    "JointController",
    "ResidualUnit",
    "SACHSpring",
    "LockUnit",
    "ChannelSum2",
    "ESRFoot",
    "PoweredAnkle",
    "LinearSpring",
)
pytestmark = pytest.mark.skipif(
    not all((FMUS / f"{n}.fmu").is_file() for n in NEEDED), reason="fmus/*.fmu not built (make fmus)"
)
#: PoweredAnkle parameters with which the shipped amputee gait (synthesised for the plain SACH) runs 16 s
#: (docs/models.md, 16 s runs): early stance 400 N m/rad about -5 deg, late stance (from 8.6 deg) 450 N m/rad about -8.6 deg
POWERED_RUNNING = {"kES": 400.0, "thetaES": -0.087, "kLS": 450.0, "thetaLSE": -0.15, "thetaLS": 0.15}


def test_amputee_wires_the_foot_load_to_the_ankle_unit() -> None:
    s = System.load(AMPUTEE)
    assert cosys.Connection("body", "grfR[2]", "sach", "load") in s.connections
    for name in ("SACHSpring", "ESRFoot", "PoweredAnkle", "LinearSpring"):
        t = System.load(AMPUTEE)
        t.replace("sach", FMUS / f"{name}.fmu")
        assert t.dropped_connections["sach"] == []
        t.check()


def test_replace_with_a_unit_lacking_the_load_input_drops_that_connection(monkeypatch) -> None:
    """A passive unit without `load` (an older or a user's FMU) still replaces the SACH: the optional sensor
    connection is dropped and reported; a missing theta is still a mismatch."""
    real = cosys.read_interface

    def without(drop: str):
        def read(path):
            itf = copy.deepcopy(real(path))
            if Path(path).name == "LinearSpring.fmu":
                itf.variables.pop(drop)
            return itf

        return read

    monkeypatch.setattr(cosys, "read_interface", without("load"))
    s = System.load(AMPUTEE)
    s.replace("sach", FMUS / "LinearSpring.fmu")
    assert s.dropped_connections["sach"] == ["body.grfR[2] -> sach.load"]
    assert not any(c.end_element == "sach" and c.end_connector == "load" for c in s.connections)
    monkeypatch.setattr(cosys, "read_interface", without("theta"))
    s = System.load(AMPUTEE)
    with pytest.raises(UserError, match="missing input 'theta'"):
        s.replace("sach", FMUS / "LinearSpring.fmu")


class _Counting:
    """A runner that records what it is asked to simulate."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def map(self, X):
        self.seen += [np.asarray(x) for x in X]
        return [EvalResult(f=1.0) for _ in X]


def test_sach_scenario_constrains_ka_positive_over_the_lock_range(tmp_path: Path) -> None:
    scen = load_scenario(ROOT / "scenarios" / "sach.toml")
    (c,) = scen.constraints
    assert (c.unit, c.min, c.lower, c.upper) == ("sach", 20.0, -0.478, 0.486)
    runner = _Counting()
    prob = OptimizationProblem(scen, runner)
    # acoef, bcoef, ccoef: the start (Ka >= 400) is fine; 0, 3000, 50 gives Ka < 0 in plantarflexion
    res = prob.evaluate_batch(np.array([[2000.0, 0.0, 400.0], [0.0, 3000.0, 50.0], [1040.0, 407.0, 136.0]]))
    assert [r.status for r in res] == ["ok", "infeasible", "ok"] and len(runner.seen) == 2
    assert prob.value(res[1]) == scen.penalty and res[1].info["lowest"] < 0
    bad = """name = "x"\nstop_time = 1.0\n[objective]\nname = "summary"\n[variables]\n"sach.acoef" = { lower = 0, upper = 1 }\n[constraints]\n"sach.Ka" = { min = 1.0, lower = -0.4, upper = 0.4 }\n"""
    with pytest.raises(UserError, match=r"needs sach\.bcoef"):
        parse_scenario(bad, tmp_path / "x.toml")
    with pytest.raises(UserError, match="expected '<unit>.Ka'"):
        parse_scenario(bad.replace('"sach.Ka"', '"sach.k"'), tmp_path / "x.toml")


def _run(tmp_path: Path, unit: str, sets: dict[str, float]) -> dict:
    out = tmp_path / unit
    argv = [
        sys.executable,
        "-m",
        "pyorchestrate",
        "run",
        str(AMPUTEE),
        "--replace",
        f"sach=fmus/{unit}.fmu",
        "--stop",
        "16",
        "--out",
        str(out),
        "--no-figures",
    ]
    for k, v in sets.items():
        argv += ["--set", f"sach.{k}={v}"]
    subprocess.run(argv, cwd=ROOT, check=True, capture_output=True, text=True, timeout=600)
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize(
    ("unit", "sets", "returned", "fails"),
    [
        # the foam SACH on the elastic SACH's gait slows (3.0 -> 2.4 m/s): the speed gate fails it
        ("SACHSpring", {"hyst": 0.35}, (0.3, 0.6), "mean speed over whole strides"),
        ("ESRFoot", {}, (0.8, 0.99), None),
        ("PoweredAnkle", POWERED_RUNNING, (0.9, 1.1), None),
    ],
)
def test_feet_run_16_s_without_a_fall(
    tmp_path: Path, unit: str, sets: dict[str, float], returned: tuple[float, float], fails: str | None
) -> None:
    """Each foot in the shipped amputee system: >= 20 strides, no fall, the running layer's verdict passed
    (or failed on the named gate, never passed while slowing); the ankle returns the share of the stored
    work its law says (summary ankle_work)."""
    s = _run(tmp_path, unit, sets)
    assert not s["fell"] and s["strides"] >= 20, s.get("gait_failures")
    if fails is None:
        assert s["gait_verdict"] == "passed", s.get("gait_failures")
    else:
        assert s["gait_verdict"] == "failed" and any(f.startswith(fails) for f in s["gait_failures"])
    w = s["ankle_work"]
    assert w["stored_J_per_stride"] > 20
    assert returned[0] < w["returned_J_per_stride"] / w["stored_J_per_stride"] < returned[1]
