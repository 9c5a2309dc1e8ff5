"""SSP systems: the shipped .ssd/.ssv files, round trips, FMPy's reader, unit swapping and parameter checks."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from pyorchestrate.cosim import Jacobi
from pyorchestrate.cosim.ssp import (
    Ssd,
    SsdBinding,
    SsdComponent,
    SsdConnection,
    SsdConnector,
    pack_ssp,
    read_ssd,
    read_ssv,
    validate,
    write_ssd,
)
from pyorchestrate.cosim.system import System
from pyorchestrate.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
FMUS = ROOT / "fmus"
SHIPPED = ["normal", "amputee_right"]
UNIT_FMUS = (
    "Body",
    "JointController",
    "ResidualUnit",
    "SACHSpring",
    "LockUnit",
    "ChannelSum2",
    "LinearSpring",
)
needs_fmus = pytest.mark.skipif(
    not all((FMUS / f"{n}.fmu").is_file() for n in UNIT_FMUS), reason="fmus/*.fmu not built (make fmus)"
)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_files_validate_against_the_ssp_schema(name):
    files = [SYSTEMS / f"{name}.ssd", *sorted(SYSTEMS.glob(f"{name}_*.ssv"))]
    assert len(files) >= 2
    for f in files:
        assert validate(f) == [], f


@pytest.mark.parametrize("name", SHIPPED)
def test_fmpy_ssp_reader_opens_our_systems(name, tmp_path):
    from fmpy.ssp.ssd import find_components, get_connections
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    ssp = tmp_path / f"{name}.ssp"
    pack_ssp(SYSTEMS / f"{name}.ssd", ssp, include_fmus=False)
    ssd = fmpy_read_ssd(str(ssp))  # validates against the XSD too
    ours = System.load(SYSTEMS / f"{name}.ssd")
    comps = {c.name: c for c in find_components(ssd.system)}
    assert set(comps) == set(ours.components)
    assert len(ssd.system.connections) == len(ours.connections)
    assert len(get_connections(ssd.system)) == len(ours.connections)  # every input connector resolves
    bound = {
        p.name: float(p.value)
        for b in comps["body"].parameterBindings
        for ps in b.parameterValues
        for p in ps.parameters
    }
    assert bound == ours.components["body"].parameters


def test_normal_and_amputee_wiring():
    normal, amp = System.load(SYSTEMS / "normal.ssd"), System.load(SYSTEMS / "amputee_right.ssd")
    assert set(normal.components) == {"body", "controller", "residual"}
    assert set(amp.components) == {"body", "controller", "residual", "sach", "lock", "ankle_sum"}
    for s in (normal, amp):
        conns = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in s.connections}
        for i in range(1, 10):  # the body's latch is explicit
            assert ("body", f"q[{i}]", "body", f"q0[{i}]") in conns and (
                "body",
                f"qd[{i}]",
                "body",
                f"qd0[{i}]",
            ) in conns
        for c in s.components.values():
            assert c.source.startswith("../fmus/") and c.source.endswith(".fmu")
        ends = [(c.end_element, c.end_connector) for c in s.connections]
        assert len(ends) == len(set(ends))
        body_inputs = {e for u, e in ends if u == "body"}
        expected = {f"{ch}[{j}]" for ch in ("tau0", "k", "b") for j in range(1, 7)}
        expected |= {f"{ch}[{j}]" for ch in ("res0", "kres", "bres") for j in (1, 2, 3)}
        expected |= {f"{ch}[{i}]" for ch in ("q0", "qd0") for i in range(1, 10)}
        assert body_inputs == expected  # no body input left floating
    src = {(c.end_connector): c.start_element for c in amp.connections if c.end_element == "body"}
    assert src["tau0[3]"] == src["k[3]"] == src["b[3]"] == "ankle_sum" and src["tau0[1]"] == "controller"
    assert amp.components["controller"].parameters["enable[3]"] == 0.0
    assert amp.components["body"].parameters["mFoot[1]"] < normal.components["body"].parameters.get(
        "mFoot[1]", 0.959
    )


def test_round_trip_keeps_components_connections_and_parameters(tmp_path):
    for name in SHIPPED:
        a = System.load(SYSTEMS / f"{name}.ssd")
        a.components["controller"].overrides["K[2]"] = 321.0
        sub = tmp_path / "sub"
        sub.mkdir(exist_ok=True)
        a.save(sub / f"{name}_copy.ssd")
        assert validate(sub / f"{name}_copy.ssd") == []
        b = System.load(sub / f"{name}_copy.ssd")
        assert list(b.components) == list(a.components)
        assert b.connections == a.connections
        for unit in a.components:
            assert b.components[unit].parameters == a.components[unit].parameters
            assert (
                b.components[unit].path == a.components[unit].path
            )  # sources rewritten relative to the copy
        assert b.components["controller"].parameters["K[2]"] == 321.0


def test_ssd_inline_bindings_and_exact_values_round_trip(tmp_path):
    ssd = Ssd(
        "tiny",
        [
            SsdComponent(
                "a",
                "a.fmu",
                connectors=[SsdConnector("y", "output")],
                bindings=[SsdBinding(values={"k": 0.1 + 0.2, "n[1]": -1e-300})],
            ),
            SsdComponent("b", "b.fmu", connectors=[SsdConnector("u", "input")]),
        ],
        [SsdConnection("a", "y", "b", "u")],
        start_time=0.0,
        stop_time=2.5,
    )
    write_ssd(ssd, tmp_path / "tiny.ssd")
    assert validate(tmp_path / "tiny.ssd") == []
    back = read_ssd(tmp_path / "tiny.ssd")
    assert back.components[0].bindings[0].values == {"k": 0.1 + 0.2, "n[1]": -1e-300}  # repr: exact floats
    assert back.connections == ssd.connections and back.stop_time == 2.5


@pytest.mark.parametrize(
    "text,match",
    [
        ("<not xml", "malformed XML"),
        ("<root/>", "expected an ssd:SystemStructureDescription"),
        (
            '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'version="1.0" name="x"><ssd:System name="x"><ssd:Elements><ssd:Component name="a" source="a.fmu"/>'
            '</ssd:Elements><ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="zz" '
            'endConnector="u"/></ssd:Connections></ssd:System></ssd:SystemStructureDescription>',
            "unknown component 'zz'",
        ),
        (
            '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'version="1.0" name="x"><ssd:System name="x"><ssd:Elements><ssd:Component name="a"/>'
            "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>",
            "needs a 'source' attribute",
        ),
    ],
)
def test_malformed_ssd_is_a_one_line_user_error(tmp_path, text, match):
    p = tmp_path / "bad.ssd"
    p.write_text(text)
    with pytest.raises(UserError, match=match) as err:
        System.load(p)
    assert "\n" not in str(err.value) and str(p) in str(err.value)


def test_ssv_errors(tmp_path):
    p = tmp_path / "p.ssv"
    p.write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" '
        'name="p"><ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="nan"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>"
    )
    with pytest.raises(UserError, match="parameter 'k'.*finite"):
        read_ssv(p)


@needs_fmus
def test_set_checks_unit_variable_causality_and_value():
    s = System.load(SYSTEMS / "normal.ssd")
    s.set("controller.K[1]", "300")
    s.set("body.q[2]", 0.95)  # a state's start value
    assert s.parameters_by_unit()["controller"]["K[1]"] == 300.0
    cases = [
        ("nobody.K[1]", 1.0, "unknown unit 'nobody'"),
        ("controller.K[9]", 1.0, "has no variable 'K\\[9\\]'"),
        ("controller.K[1]", "inf", "not finite"),
        ("controller.K[1]", math.nan, "finite"),
        ("controller.K[1]", "abc", "not a number"),
        ("body.theta[1]", 0.1, "is output"),
        ("controllerK", 1.0, "expected unit.variable"),
    ]
    for name, value, match in cases:
        with pytest.raises(UserError, match=match) as err:
            s.set(name, value)
        assert "\n" not in str(err.value)


BAD_ANKLE = """
model BadAnkle "same names as a prosthetic ankle unit, wrong unit on theta, no omega, no b"
  parameter Real kk(unit = "N.m/rad") = 100;
  input Real theta(start = 0, unit = "deg");
  output Real tau0(unit = "N.m");
  output Real k(unit = "N.m/rad");
equation
  tau0 = -kk * theta;
  k = kk;
end BadAnkle;
"""


@needs_fmus
def test_replace_lists_every_mismatch_and_changes_nothing(tmp_path):
    build = pytest.importorskip("pyorchestrate.build.fmu")
    (tmp_path / "BadAnkle.mo").write_text(BAD_ANKLE)
    bad = tmp_path / "BadAnkle.fmu"
    build.build_fmu([tmp_path / "BadAnkle.mo"], "BadAnkle", bad)
    s = System.load(SYSTEMS / "amputee_right.ssd")
    s.set("sach.ccoef", 400.0)
    before = s.components["sach"].path
    with pytest.raises(UserError) as err:
        s.replace("sach", bad)
    msg = str(err.value)
    assert "4 interface mismatch(es)" in msg and "\n" not in msg
    for part in ("'theta' has unit 'deg', expected 'rad'", "missing input 'omega'", "missing output 'b'"):
        assert part in msg
    assert "parameter 'ccoef' (set in the system) does not exist" in msg
    assert s.components["sach"].path == before
    with pytest.raises(UserError, match="unknown unit 'heel'"):
        s.replace("heel", bad)


@needs_fmus
def test_replace_with_a_compatible_unit_runs(tmp_path):
    from pyorchestrate.running import Simulation

    s = System.load(SYSTEMS / "amputee_right.ssd")
    ssv = set(s.components["sach"].parameters)
    s.replace("sach", FMUS / "LinearSpring.fmu")
    # the SACH parameter set does not apply to the linear spring: dropped, listed, never sent to the FMU
    assert set(s.dropped_parameters["sach"]) == ssv - set(s.interface("sach").variables)
    assert not set(s.components["sach"].parameters) & set(s.dropped_parameters["sach"])
    s.set("sach.stiffness", 300.0)
    s.check()
    with Simulation(s, record=["sach.tau0", "body.theta[3]"]) as sim:
        res = sim.run(0.3, 1e-3)
    assert res.summary["status"] == "completed"
    assert res.summary["fmus"]["sach"]["source"].endswith("LinearSpring.fmu")
    # the linear spring's torque at the communication points: -stiffness·(θ − θ_rest), θ_rest default 0
    rest = s.interface("sach").variables["thetaRest"].start
    assert res["sach.tau0"] == pytest.approx(-300.0 * (res["body.theta[3]"] - rest), abs=1e-9)


@needs_fmus
def test_missing_fmu_is_reported(tmp_path):
    for f in SYSTEMS.glob("normal*"):
        shutil.copy(f, tmp_path / f.name)
    text = (tmp_path / "normal.ssd").read_text().replace("../fmus/", f"{FMUS}/")
    text = text.replace("ResidualUnit.fmu", "NoSuchUnit.fmu")
    (tmp_path / "normal.ssd").write_text(text)
    s = System.load(tmp_path / "normal.ssd")
    with pytest.raises(UserError, match="component 'residual': FMU .*NoSuchUnit.fmu not found") as err:
        s.check()
    assert "body" not in str(err.value).split(":", 1)[1]  # only the missing one is reported


def _gait_system(name: str) -> System:
    """A shipped system: its .ssv parameter sets hold the synthesised gait."""
    return System.load(SYSTEMS / f"{name}.ssd")


@needs_fmus
def test_exported_ssp_is_self_contained_and_loads_back(tmp_path):
    """`export` writes the FMUs and one .ssv per unit (every effective value, --set included), referenced
    from the ParameterBindings; the archive validates; loading it back gives the same system, from an
    unpacked copy that is removed when the System goes away."""
    import gc
    import pickle
    import zipfile

    system = _gait_system("amputee_right")
    system.set("sach.acoef", 123.0)
    ssp = tmp_path / "amp.ssp"
    system.export_ssp(ssp)
    with zipfile.ZipFile(ssp) as zf:
        names = zf.namelist()
        assert names[0] == "SystemStructure.ssd"
        assert {f"resources/{p.path.name}" for p in system.components.values()} <= set(names)
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
        zf.extractall(tmp_path / "x")
    for f in [tmp_path / "x" / "SystemStructure.ssd", *sorted((tmp_path / "x" / "resources").glob("*.ssv"))]:
        assert validate(f) == [], f
    ssd = read_ssd(tmp_path / "x" / "SystemStructure.ssd")
    assert all(b.source.startswith("resources/") for c in ssd.components for b in c.bindings)
    loaded = System.load(ssp)
    for unit, comp in system.components.items():
        assert loaded.components[unit].parameters == comp.parameters
        assert loaded.components[unit].path.read_bytes() == comp.path.read_bytes()
    assert loaded.components["sach"].parameters["acoef"] == 123.0
    assert loaded.connections == system.connections
    unpacked = loaded.components["body"].path.parent
    assert unpacked.is_dir() and ssp not in unpacked.parents
    clone = pickle.loads(pickle.dumps(loaded))  # what a GA worker gets: does not own the folder
    del clone
    gc.collect()
    assert unpacked.is_dir()
    del loaded
    gc.collect()
    assert not unpacked.parent.exists()
    with pytest.raises(UserError, match="no SystemStructure.ssd"):
        zipfile.ZipFile(tmp_path / "bad.ssp", "w").close()
        System.load(tmp_path / "bad.ssp")


@needs_fmus
def test_fmpys_ssp_simulator_runs_our_exported_ssp_like_our_jacobi_mode(tmp_path):
    """The exported .ssp run by fmpy.ssp.simulation.simulate_ssp (a Jacobi loop). FMPy ignores the .ssd's
    ParameterBindings, so the parameters it gets are read back from the archive's .ssv files by FMPy's own
    SSP reader and passed as its `parameter_set` ("unit.variable"). FMPy starts every connection at 0 (our
    master exchanges the initialised outputs first), so the first step differs; over 1 s of the normal
    runner the body's segment angles then agree within 0.3 deg and the pelvis position within 1.2 mm
    (measured 0.240 deg, 0.96 mm)."""
    import types

    import numpy as np
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import find_components
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    from pyorchestrate.running import Simulation

    ssp = tmp_path / "normal.ssp"
    _gait_system("normal").export_ssp(ssp)
    params = [
        types.SimpleNamespace(name=f"{c.name}.{p.name}", value=float(p.value))
        for c in find_components(fmpy_read_ssd(str(ssp)).system)
        for b in c.parameterBindings
        for ps in b.parameterValues
        for p in ps.parameters
    ]
    assert len(params) > 200
    h, stop = 1e-3, 1.0
    theirs = simulate_ssp(
        str(ssp), stop_time=stop, step_size=h, parameter_set=types.SimpleNamespace(parameters=params)
    )
    q = [f"body.q[{i}]" for i in range(1, 10)]
    with Simulation(System.load(ssp), algorithm=Jacobi(), record=q, record_interval=h) as sim:
        ours = sim.run(stop, h)
    assert ours.summary["status"] == "completed"
    # FMPy labels row k with the time the step started and stores the values after it: ours at t_{k+1}
    k = min(len(theirs), len(ours.time) - 1)
    assert k >= 999
    after = theirs["time"][:k] + h >= 0.02
    diff = {n: np.abs(ours[n][1 : k + 1] - theirs[n][:k])[after].max() for n in q}
    assert max(np.degrees(diff[n]) for n in q[2:]) < 0.3
    assert max(diff["body.q[1]"], diff["body.q[2]"]) < 1.2e-3


def _foreign(fmu: Path, out: Path, edit) -> Path:
    """A copy of `fmu` whose modelDescription.xml went through edit(text) -> text (a 'foreign' FMU)."""
    import zipfile

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            dst.writestr(info, data)
    return out


@needs_fmus
def test_foreign_fmu_without_declared_units_is_accepted_with_a_warning(tmp_path, capsys):
    """A foreign FMU that declares no unit for a connected variable is taken with one warning line; a
    declared, different unit stays an interface mismatch."""
    no_units = _foreign(
        FMUS / "LinearSpring.fmu",
        tmp_path / "NoUnits.fmu",
        lambda t: t.replace(' unit="N.m"', "").replace(' unit="rad"', ""),
    )
    s = System.load(SYSTEMS / "amputee_right.ssd")
    s.replace("sach", no_units)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: sach: NoUnits.fmu declares no unit for")
    assert "'theta' (rad)" in err[0] and "'tau0' (N.m)" in err[0]
    assert s.components["sach"].path == no_units
    wrong = _foreign(
        FMUS / "LinearSpring.fmu", tmp_path / "KiloNewton.fmu", lambda t: t.replace('"N.m"', '"kN.m"')
    )
    with pytest.raises(UserError, match="'tau0' has unit 'kN.m', expected 'N.m'"):
        System.load(SYSTEMS / "amputee_right.ssd").replace("sach", wrong)


@needs_fmus
def test_unit_without_output_derivatives_warns_that_its_outputs_are_extrapolated_or_held(tmp_path, capsys):
    """A unit that exports no output derivatives but feeds an interpolating input gets one warning line
    naming it and what the master does with its outputs: extrapolated (default) or held (switched off)."""
    from pyorchestrate.running import Simulation

    foreign = _foreign(
        FMUS / "LinearSpring.fmu",
        tmp_path / "NoDerivatives.fmu",
        lambda t: t.replace('maxOutputDerivativeOrder="1"', 'maxOutputDerivativeOrder="0"'),
    )
    s = System.load(SYSTEMS / "amputee_right.ssd")
    s.replace("sach", foreign)
    assert s.outputs_without_derivatives() == ["sach"]
    with Simulation(s) as sim:
        res = sim.run(0.01, 1e-3)
        assert res.summary["status"] == "completed" and res.summary["extrapolate_inputs"] is True
    assert capsys.readouterr().err.strip().splitlines() == [
        "warning: sach: NoDerivatives.fmu exports no output derivatives; its outputs are extrapolated from "
        "their last two values over each step (first order: less accurate than the exact derivatives of the "
        "other units)"
    ]
    with Simulation(s, extrapolate_inputs=False) as sim:
        assert sim.run(0.01, 1e-3).summary["extrapolate_inputs"] is False
    assert capsys.readouterr().err.strip().splitlines() == [
        "warning: sach: NoDerivatives.fmu exports no output derivatives; its outputs are held constant over "
        "each step (extrapolation is off: less accurate than the other units' interpolated outputs)"
    ]
    with Simulation(s, algorithm=Jacobi()) as sim:  # no interpolation, nothing to warn about
        sim.run(0.01, 1e-3)
    assert capsys.readouterr().err == ""
    assert System.load(SYSTEMS / "amputee_right.ssd").outputs_without_derivatives() == []


@needs_fmus
def test_what_an_input_may_lack_is_declared_by_the_system_file_or_the_caller(tmp_path, monkeypatch):
    """The shipped amputee's foot-load connector carries the optional-input annotation (a replacement unit
    without `load` is accepted, its connection dropped); without the annotation the same swap is refused,
    unless the caller names the input; the annotation survives save, export and the gait writer."""
    import copy

    import pyorchestrate.cosim.system as cosys
    from pyorchestrate.cosim.ssp import OPTIONAL_INPUT
    from pyorchestrate.gait.system import runner_system

    real = cosys.read_interface

    def without_load(path):
        itf = copy.deepcopy(real(path))
        if Path(path).name == "LinearSpring.fmu":
            itf.variables.pop("load")
        return itf

    monkeypatch.setattr(cosys, "read_interface", without_load)
    shipped = System.load(SYSTEMS / "amputee_right.ssd")
    assert shipped.optional_inputs("sach") == {"load"} and shipped.optional_inputs("body") == set()
    saved = tmp_path / "saved.ssd"
    shipped.save(saved)
    assert validate(saved) == [] and System.load(saved).optional_inputs("sach") == {"load"}
    shipped.replace("sach", FMUS / "LinearSpring.fmu")
    assert shipped.dropped_connections["sach"] == ["body.grfR[2] -> sach.load"]

    plain = tmp_path / "plain.ssd"
    text = (SYSTEMS / "amputee_right.ssd").read_text()
    plain.write_text(text.replace(f'<ssc:Annotation type="{OPTIONAL_INPUT}"/>', ""))
    for f in SYSTEMS.glob("amputee_right_*.ssv"):
        shutil.copy(f, tmp_path / f.name)
    monkeypatch.chdir(tmp_path)
    s = System.load(plain)
    assert s.optional_inputs("sach") == set()
    with pytest.raises(UserError, match="missing input 'load'"):
        s.replace("sach", FMUS / "LinearSpring.fmu")
    s.replace("sach", FMUS / "LinearSpring.fmu", optional_inputs=["load"])
    assert s.dropped_connections["sach"] == ["body.grfR[2] -> sach.load"]

    written = runner_system("r", {}, "../fmus", amputation="right")
    sach = next(c for c in written.components if c.name == "sach")
    assert [c.name for c in sach.connectors if c.optional] == ["load"]


@needs_fmus
def test_the_runs_speed_is_the_gaits_own_value_not_a_model_parameter(tmp_path):
    """summary['speed'] is the speed the system's gait annotation declares (kept through save); the
    residual unit's vRef, a model parameter, is not read back as it; a bad annotation is one line."""
    from pyorchestrate.running import Simulation
    from pyorchestrate.running.simulation import GAIT_ANNOTATION, gait_speed

    s = System.load(SYSTEMS / "normal.ssd")
    assert s.annotations[GAIT_ANNOTATION] == {"speed": "3.0"} and gait_speed(s) == 3.0
    s.annotations[GAIT_ANNOTATION] = {"speed": "3.25"}
    s.set("residual.vRef", 2.0)
    s.save(tmp_path / "faster.ssd")
    assert validate(tmp_path / "faster.ssd") == []
    with Simulation(tmp_path / "faster.ssd", record=["body.q[1]"]) as sim:
        assert sim.run(0.05, 1e-3).summary["speed"] == 3.25
    del s.annotations[GAIT_ANNOTATION]
    with Simulation(s, record=["body.q[1]"]) as sim:
        assert sim.run(0.05, 1e-3).summary["speed"] is None  # no gait declared: vRef = 2 is not a speed
    s.annotations[GAIT_ANNOTATION] = {"speed": "fast"}
    with pytest.raises(UserError, match="gait annotation speed='fast': expected a number of m/s > 0"):
        gait_speed(s)


def test_a_left_amputee_gets_its_prosthesis_on_the_left_ankle():
    """`runner_system(amputation="left")`: the foot unit and lock read the left ankle (theta[6], omega[6])
    and its load (grfL[2]), drive body channel 6, the controller leaves joint 6 alone and drives 1-5."""
    from pyorchestrate.gait.system import runner_system

    ssd = runner_system("amputee_left", {}, "../fmus", amputation="left")
    conns = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in ssd.connections}
    for unit in ("sach", "lock"):
        assert {("body", "theta[6]", unit, "theta"), ("body", "omega[6]", unit, "omega")} <= conns
    assert ("body", "grfL[2]", "sach", "load") in conns
    src = {c.end_connector: c.start_element for c in ssd.connections if c.end_element == "body"}
    assert src["tau0[6]"] == src["k[6]"] == src["b[6]"] == "ankle_sum"
    assert all(src[f"tau0[{j}]"] == "controller" for j in range(1, 6))
    controller = next(c for c in ssd.components if c.name == "controller")
    assert controller.bindings[0].values["enable[6]"] == 0.0
    assert "Left below-knee amputee" in ssd.description
