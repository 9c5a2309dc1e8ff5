"""The Python API says what the CLI says: dropped parameter values warn, results convert to pandas with
units, and `reproduce` exits 3 when a study target is not met."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest
from conftest import FMU_DIR, ROOT, project_fmu

from pyorchestrate.cosim.simulation import RunResult
from pyorchestrate.errors import UserError


def test_replace_warns_once_naming_the_unit_and_its_dropped_values():
    from pyorchestrate.running import Simulation

    project_fmu("LinearSpring")
    project_fmu("SACHSpring")
    with pytest.warns(UserWarning) as caught:
        sim = Simulation(
            ROOT / "systems" / "amputee_right.ssd",
            {"sach.stiffness": 300.0},
            replace={"sach": FMU_DIR / "LinearSpring.fmu"},
            record=["body.theta[3]", "body.grfR[2]", "sach.tau0"],
        )
    msgs = [str(w.message) for w in caught if "belong to the replaced FMU" in str(w.message)]
    assert len(msgs) == 1 and "\n" not in msgs[0]
    dropped = sim.system.dropped_parameters["sach"]
    assert dropped and msgs[0].startswith("sach: ") and all(name in msgs[0] for name in dropped)
    assert "LinearSpring.fmu" in msgs[0]
    # the units the FMUs declare come with the result (rad for angles, N for forces)
    with sim:
        res = sim.run(0.02, 1e-3)
    assert res.units["body.theta[3]"] == "rad" and res.units["body.grfR[2]"] == "N"
    assert res.summary["dropped_parameters"]["sach"] == dropped


def test_replace_without_stale_values_does_not_warn():
    from pyorchestrate.running import Simulation

    project_fmu("SACHSpring")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulation(
            ROOT / "systems" / "amputee_right.ssd", replace={"sach": FMU_DIR / "SACHSpring.fmu"}, record=[]
        )


def _result() -> RunResult:
    t = np.array([0.0, 0.002, 0.004])
    data = np.array([[0.1, 700.0], [0.2, 710.0], [0.3, 720.0]])
    return RunResult({}, t, ["body.q[3]", "body.grfR[2]"], data, {"body.q[3]": "rad", "body.grfR[2]": "N"})


def test_to_dataframe_indexes_by_time_with_units():
    pd = pytest.importorskip("pandas")
    df = _result().to_dataframe()
    assert isinstance(df, pd.DataFrame) and df.index.name == "time"
    np.testing.assert_array_equal(df.index.to_numpy(), [0.0, 0.002, 0.004])
    assert list(df.columns) == ["body.q[3]", "body.grfR[2]"]
    assert df["body.grfR[2]"].iloc[2] == 720.0
    assert df.attrs["units"] == {"time": "s", "body.q[3]": "rad", "body.grfR[2]": "N"}


def test_to_dataframe_without_pandas_says_pip_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas -> ImportError
    with pytest.raises(UserError, match="pip install pandas") as err:
        _result().to_dataframe()
    assert isinstance(err.value, ImportError)


def _stub_study(met: dict[str, bool]):
    def reproduce(out, quick, seed, workers):  # noqa: ARG001 - the CLI's call signature
        return {"targets": {k: {"value": 1.0, "met": m} for k, m in met.items()}}

    return reproduce


@pytest.mark.parametrize(("met", "code"), [({"a": True, "b": True}, 0), ({"a": True, "b": False}, 3)])
def test_reproduce_exit_code_says_whether_every_target_was_met(monkeypatch, tmp_path, capsys, met, code):
    """The quick study takes minutes here, so the study is a stub: only the exit-code logic is tested."""
    import pyorchestrate.study
    import pyorchestrate.study.cli as study_cli
    from pyorchestrate.cli import main

    monkeypatch.setattr(pyorchestrate.study, "reproduce", _stub_study(met))
    monkeypatch.setattr(study_cli, "ensure_fmus", lambda *a, **k: None)
    assert main(["reproduce", "--out", str(tmp_path / "study")]) == code
    out = capsys.readouterr().out
    assert ("NOT met" in out) == (code == 3)
    if code:
        assert "1 of 2 targets not met: b (exit 3)" in out
