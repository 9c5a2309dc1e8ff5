"""SSP systems: the shipped .ssd/.ssv files, round trips, FMPy's reader, unit swapping and parameter checks."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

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
