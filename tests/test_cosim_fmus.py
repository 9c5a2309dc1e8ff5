"""FmuSlave and the co-simulation (cosim.Execution) on real FMUs: small ones built here with the project builder, and the shipped
systems against their monolithic oracles."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.cosim import Execution, GaussSeidel, Jacobi, Recorder
from pyorchestrate.cosim.fmi import FMIError, FmuSlave, read_interface, sha256_file
from pyorchestrate.errors import UserError
from pyorchestrate.running import Simulation

ROOT = Path(__file__).resolve().parents[1]
FMUS = ROOT / "fmus"

TEST_MO = """
package CosimTest
  model Osc "x'' = -w^2 x + f"
    parameter Real w(unit = "rad/s") = 6.0 "angular frequency";
    input Real f(start = 0.0, unit = "m/s2") "forcing";
    output Real x(start = 1.0, fixed = true, unit = "m") "position";
    output Real v(start = 0.0, fixed = true, unit = "m/s") "velocity";
  equation
    der(x) = v;
    der(v) = -w * w * x + f;
  end Osc;
  model Gain "y = k u"
    parameter Real k = 2.0 "gain";
    input Real u(start = 0.0) "input";
    output Real y "output";
  equation
    y = k * u;
  end Gain;
  model Clock "y = time"
    output Real y(unit = "s") "time";
  equation
    y = time;
  end Clock;
end CosimTest;
"""


@pytest.fixture(scope="module")
def test_fmus(tmp_path_factory) -> dict[str, Path]:
    build = pytest.importorskip("pyorchestrate.build.fmu")
    d = tmp_path_factory.mktemp("fmus")
    mo = d / "CosimTest.mo"
    mo.write_text(TEST_MO)
    out = {}
    for name in ("Osc", "Gain", "Clock"):
        out[name] = d / f"{name}.fmu"
        build.build_fmu([mo], f"CosimTest.{name}", out[name], ident=f"CT{name}", step=1e-3)
    return out


def test_fmu_slave_interface_reset_parameters_and_hash(test_fmus):
    itf = read_interface(test_fmus["Osc"])
    assert (itf.variables["x"].causality, itf.variables["x"].unit) == ("output", "m")
    assert itf.depends_on_inputs("x") == ()  # a state: no direct feedthrough
    s = FmuSlave(test_fmus["Osc"], "osc")
    try:
        assert s.sha256 == sha256_file(test_fmus["Osc"]) and len(s.sha256) == 64
        out = np.zeros(2)
        rd = s.reader(["x", "v"], out)
        runs = []
        for w in (6.0, 3.0, 6.0):
            s.setup(0.0, {"w": w})
            for n in range(1000):
                s.do_step(n * 1e-3, 1e-3)
            rd()
            runs.append(out.copy())
            s.terminate()
        # RK4 at 1 ms: cos(w t) to 1e-9; parameters take effect; reset reproduces the first run bit for bit
        assert runs[0][0] == pytest.approx(math.cos(6.0), abs=1e-9)
        assert runs[1][0] == pytest.approx(math.cos(3.0), abs=1e-9)
        np.testing.assert_array_equal(runs[0], runs[2])
    finally:
        s.close()


def test_fmu_errors_name_unit_function_time_and_message(test_fmus):
    s = FmuSlave(test_fmus["Osc"], "osc")
    try:
        s.setup(0.0, {})
        s.do_step(0.0, 0.5)
        with pytest.raises(FMIError) as err:
            s.set(["f"], [math.inf])
        e = err.value
        assert (e.unit, e.function, e.time) == ("osc", "fmi2SetReal", 0.5)
        assert "f" in e.message and "unit 'osc'" in str(e) and "t=0.5" in str(e)
    finally:
        s.close()
    g = FmuSlave(test_fmus["Gain"], "g")
    try:
        with pytest.raises(UserError, match="'g.y' is an output and cannot be set"):
            g.writer(["y"], np.zeros(1))
        with pytest.raises(UserError, match="has no variable 'nope'"):
            g.reader(["nope"], np.zeros(1))
    finally:
        g.close()
    with pytest.raises(UserError, match="not found"):
        FmuSlave(test_fmus["Osc"].with_name("missing.fmu"), "x")


def test_cosim_on_fmus_gauss_seidel_is_consistent_and_jacobi_lags(test_fmus):
    def run(alg):
        slaves = {"g": FmuSlave(test_fmus["Gain"], "g"), "c": FmuSlave(test_fmus["Clock"], "c")}
        rec = Recorder(["c.y", "g.y"])
        try:
            Execution(slaves, [("c", "y", "g", "u")], algorithm=alg).run(1.0, 0.1, observers=[rec])
        finally:
            for sl in slaves.values():
                sl.close()
        return rec

    gs, jac = run(GaussSeidel()), run(Jacobi())
    np.testing.assert_allclose(gs.data[:, 1], 2 * gs.time, atol=1e-12)
    np.testing.assert_allclose(jac.data[:, 1], 2 * np.maximum(jac.time - 0.1, 0), atol=1e-12)


def _have(*names: str) -> bool:
    return all((FMUS / f"{n}.fmu").is_file() for n in names)


needs_system_fmus = pytest.mark.skipif(
    not _have(
        "Body", "JointController", "ResidualUnit", "SACHSpring", "LockUnit", "ChannelSum2", "MonolithicNormal"
    ),
    reason="fmus/*.fmu not built (make fmus)",
)


def _monolithic_q(mono: str, stop: float, h: float, params: dict[str, float] | None = None) -> np.ndarray:
    m = FmuSlave(FMUS / f"{mono}.fmu", "mono")
    try:
        m.setup(0.0, params or {})
        out = np.zeros(9)
        rd = m.reader([f"q[{i}]" for i in range(1, 10)], out)
        rd()
        rows = [out.copy()]
        for n in range(round(stop / h)):
            m.do_step(n * h, h)
            rd()
            rows.append(out.copy())
    finally:
        m.close()
    return np.array(rows)


def _segment_rms_against_monolithic(system: str, mono: str, h: float, derivatives: bool) -> float:
    """Worst segment-angle RMS [deg] of the co-simulation against the monolithic FMU (the same equations
    as one FMU, the same parameters) over five strides at macro step h."""
    stop = 4.4  # five strides after the first foot strike (~0.75 s)
    record = [f"body.q[{i}]" for i in range(1, 10)]
    with Simulation(ROOT / "systems" / f"{system}.ssd", record=record, input_derivatives=derivatives) as sim:
        res = sim.run(stop, h)
    assert res.summary["status"] == "completed", res.summary
    assert res.summary["strides"] >= 4
    # the same parameters on the oracle: its components carry the units' names (ankle_sum has none to set)
    params = {f"{u}.{k}": v for u, p in sim.system.parameters_by_unit().items() for k, v in p.items()}
    for name in ("internalStepSize", "integrator"):  # the oracle integrates with the Body's settings
        if f"body.{name}" in params:
            params[name] = params.pop(f"body.{name}")
    mono_q = _monolithic_q(mono, stop, h, params)
    assert res.data.shape == mono_q.shape
    rms = np.degrees(np.sqrt(np.mean((res.data[:, 2:] - mono_q[:, 2:]) ** 2, axis=0)))
    print(system, h, derivatives, f"worst segment RMS {rms.max():.3f} deg")
    return float(rms.max())


SYSTEMS = pytest.mark.parametrize(
    "system,mono", [("normal", "MonolithicNormal"), ("amputee_right", "MonolithicAmputee")]
)


@needs_system_fmus
@SYSTEMS
def test_cosimulation_with_input_interpolation_matches_monolithic(system, mono):
    """The `run` default (impedance channels with input interpolation) at 1 ms: every segment angle within
    0.05 deg RMS of the monolithic FMU over five strides (measured with the shipped systems: 0.002 / 0.013
    deg, normal / amputee)."""
    assert _segment_rms_against_monolithic(system, mono, 1e-3, True) < 0.05


@needs_system_fmus
@SYSTEMS
@pytest.mark.parametrize(
    "h,derivatives,min_ratio",
    # halving the macro step must shrink the difference to the monolithic FMU: held inputs (zero-order hold)
    # at first order (ratio 2, allowed 1.5), interpolated ones faster than first order (allowed 2). Measured
    # with the shipped systems, normal / amputee: held 0.36 -> 0.19 / 0.74 -> 0.37 deg (2 -> 1 ms, ratio
    # 1.95 / 2.0), interpolated 0.081 -> 0.014 / 0.20 -> 0.08 deg (5 -> 2.5 ms, ratio 5.8 / 2.5); the normal
    # runner `gait` writes today (order-24 feed-forward, which changes faster) 0.97 -> 0.58 and 0.43 -> 0.10
    [(2e-3, False, 1.5), (5e-3, True, 2.0)],
)
def test_cosimulation_converges_to_monolithic(system, mono, h, derivatives, min_ratio):
    """The coupling error (not a tolerance tuned to one gait): it falls with the macro step, faster with
    input interpolation than with held inputs, and is small at the finer step."""
    coarse = _segment_rms_against_monolithic(system, mono, h, derivatives)
    fine = _segment_rms_against_monolithic(system, mono, h / 2, derivatives)
    assert coarse / fine >= min_ratio, (coarse, fine)
    assert fine < (1.0 if not derivatives else 0.2)  # within a degree held, a fifth interpolated


@needs_system_fmus
def test_simulation_reruns_with_overrides_and_pickles_without_fmu_handles():
    import pickle

    sim = Simulation(ROOT / "systems" / "normal.ssd", record=["body.q[2]"])
    a = sim.run(0.5, 1e-3)
    b = sim.run(0.5, 1e-3, overrides={"controller.K[1]": 500.0})
    c = sim.run(0.5, 1e-3)
    np.testing.assert_array_equal(a["body.q[2]"], c["body.q[2]"])  # reset() restores everything
    assert b.summary["parameters"]["controller.K[1]"] == 500.0
    assert np.abs(a["body.q[2]"] - b["body.q[2]"]).max() > 0
    clone = pickle.loads(pickle.dumps(sim))  # the FMU instances stay behind
    assert clone._slaves is None
    d = clone.run(0.5, 1e-3)
    np.testing.assert_array_equal(a["body.q[2]"], d["body.q[2]"])
    sim.close()
    clone.close()
    with pytest.raises(TypeError):
        pickle.dumps(FmuSlave(FMUS / "ChannelSum2.fmu", "x"))


def test_jacobi_agrees_with_fmpys_own_ssp_simulator(test_fmus, tmp_path):
    """The same .ssd run by fmpy.ssp.simulation.simulate_ssp (a Jacobi loop) and by our Jacobi mode."""
    from fmpy.ssp.simulation import simulate_ssp

    from pyorchestrate.cosim.ssp import Ssd, SsdComponent, SsdConnection, SsdConnector, pack_ssp, write_ssd
    from pyorchestrate.cosim.system import System

    for name in ("Clock", "Gain", "Osc"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    comps = [
        SsdComponent("clock", "Clock.fmu", connectors=[SsdConnector("y", "output")]),
        SsdComponent(
            "gain", "Gain.fmu", connectors=[SsdConnector("u", "input"), SsdConnector("y", "output")]
        ),
        SsdComponent("osc", "Osc.fmu", connectors=[SsdConnector("f", "input"), SsdConnector("x", "output")]),
    ]
    conns = [SsdConnection("clock", "y", "gain", "u"), SsdConnection("gain", "y", "osc", "f")]
    write_ssd(Ssd("chain", comps, conns), tmp_path / "chain.ssd")
    pack_ssp(tmp_path / "chain.ssd", tmp_path / "chain.ssp")
    h, stop = 0.01, 1.0
    theirs = simulate_ssp(str(tmp_path / "chain.ssp"), stop_time=stop, step_size=h)
    with Simulation(
        System.load(tmp_path / "chain.ssd"), algorithm=Jacobi(), record=["gain.y", "osc.x"]
    ) as sim:
        ours = sim.run(stop, h)
    # FMPy labels row k with the time the step started and stores the values after it: ours at t_{k+1}
    k = min(len(theirs), len(ours.time) - 1)
    assert k >= 99
    np.testing.assert_allclose(ours["gain.y"][1 : k + 1], theirs["gain.y"][:k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["osc.x"][1 : k + 1], theirs["osc.x"][:k], rtol=0, atol=1e-12)


def test_a_fallback_from_the_compiled_loop_is_said_and_changes_no_result(monkeypatch, capsys):
    """When the compiled loop cannot be built or loaded the run goes on in Python with the same result,
    and says so on stderr once (not silently slower)."""
    import pyorchestrate.cosim.execution as execution
    import pyorchestrate.cosim.native as native

    system = ROOT / "systems" / "normal.ssd"
    with Simulation(system, record=["body.q[1]", "body.q[3]"]) as sim:
        compiled = sim.run(0.3, 1e-3)
    assert capsys.readouterr().err == ""

    def no_compiler(*args, **kwargs):
        raise OSError("cc: command not found")

    monkeypatch.setattr(native, "NativeLoop", no_compiler)
    monkeypatch.setattr(execution, "_SAID", set())
    with Simulation(system, record=["body.q[1]", "body.q[3]"]) as sim:
        python = sim.run(0.3, 1e-3)
        again = sim.run(0.3, 1e-3)
    err = capsys.readouterr().err
    assert err.count("warning:") == 1, err  # said once, not on every run
    assert "compiled loop could not be built or loaded (OSError: cc: command not found)" in err
    assert "running the Python loop instead" in err
    np.testing.assert_array_equal(python.data, compiled.data)
    np.testing.assert_array_equal(again.data, compiled.data)
