"""`gait` refuses implausible subjects and speeds in one line before any work, by the same rule as
`reference` (the speeds the data and their spatiotemporal table cover)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.cli import main
from pyorchestrate.errors import UserError


@pytest.mark.parametrize(
    "args, says",
    [
        (["--speed", "30"], "--speed 30: the spatiotemporal table covers 2-5 m/s"),
        (["--speed", "1.5"], "--speed 1.5: the spatiotemporal table covers 2-5 m/s"),
        (["--speed", "3", "--mass", "500"], "--mass 500"),
        (["--speed", "3", "--height", "3"], "--height 3"),
        (["--speed", "3", "--workers", "0"], "--workers 0"),
    ],
)
def test_implausible_input_is_one_line_and_writes_nothing(tmp_path: Path, capsys, args, says) -> None:
    rc = main(["gait", *args, "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err
    assert rc == 2 and says in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_gait_and_reference_share_the_speed_rule(tmp_path: Path, capsys) -> None:
    main(["reference", "--speed", "30", "--out", str(tmp_path / "r")])
    ref = capsys.readouterr().err
    main(["gait", "--speed", "30", "--out", str(tmp_path / "g")])
    assert capsys.readouterr().err == ref


EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "lab_cycle_3p5ms.csv"


def _without_stride_time(tmp_path: Path) -> Path:
    """The example lab cycle with its '# stride_time_s' header line removed (as other labs' files come)."""
    lines = EXAMPLE.read_text(encoding="utf-8").splitlines(keepends=True)
    f = tmp_path / "lab.csv"
    f.write_text("".join(ln for ln in lines if not ln.startswith("# stride_time_s")), encoding="utf-8")
    return f


def test_a_file_without_a_stride_time_gets_the_table_one_and_says_so(tmp_path: Path) -> None:
    from pyorchestrate.data.reference import stride_time_at
    from pyorchestrate.gait.synthesis import GaitSpec, reference_cycle

    cycle = reference_cycle(GaitSpec(data=str(_without_stride_time(tmp_path))), 1.75)
    assert cycle.stride_time == pytest.approx(stride_time_at(3.5))
    assert any("spatiotemporal table" in n for n in cycle.notes)
    given = reference_cycle(GaitSpec(data=str(_without_stride_time(tmp_path)), stride_time=0.7), 1.75)
    assert given.stride_time == pytest.approx(0.7) and not any("spatiotemporal" in n for n in given.notes)


@pytest.mark.parametrize(
    "args, says",
    [
        (["--speed", "3", "--stride-time", "0.7"], "--stride-time: only with --data"),
        (["--speed", "3", "--stride-time", "-1"], "--stride-time -1.0: expected a finite number > 0"),
    ],
)
def test_stride_time_refused_where_it_means_nothing(tmp_path: Path, capsys, args, says) -> None:
    rc = main(["gait", *args, "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err
    assert rc == 2 and says in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_a_hip_knee_ankle_file_without_trunk_takes_the_shipped_trunk_and_says_so(tmp_path):
    """Another lab's joint angles without a trunk column: `gait` takes the trunk lean (mean and SD) from the
    shipped data at the file's speed, with a note; the loader alone still refuses it in one line."""
    from test_data_userdata import write_user_file

    from pyorchestrate.data.gaitdata import load_cycle
    from pyorchestrate.gait.synthesis import GaitSpec, reference_cycle, shipped_trunk

    def drop_trunk(cells):
        del cells["trunk_lean_deg"]

    path = write_user_file(
        tmp_path / "lab.csv", header="# speed_ms: 3.3\n# stride_time_s: 0.70\n", mutate=drop_trunk
    )
    with pytest.raises(UserError, match="missing column 'trunk_lean_deg'") as e:
        load_cycle(path)
    assert "\n" not in str(e.value)
    cycle = reference_cycle(GaitSpec(speed=None, data=str(path)), 1.75)
    donor = shipped_trunk(3.3)
    expected = np.interp(cycle.pct, donor.pct, donor.mean["trunk_lean"], period=100.0)
    np.testing.assert_allclose(cycle.mean["trunk_lean"], expected)
    assert "trunk_lean" in cycle.sd
    assert any(n.startswith("trunk lean (mean and SD) taken from Hamner & Delp") for n in cycle.notes)
    assert "hip_flex" in cycle.mean and not cycle.uses_segments


def _as_left_leg(tmp_path: Path, leg_line: str = "# leg: left\n") -> Path:
    """The example (right-leg) cycle written as a left-leg lab would: the same limb curves from the left
    strike, the trunk read from the left strike (half a cycle on), and a '# leg: left' header line."""
    from pyorchestrate.data.gaitdata import half_cycle

    lines = EXAMPLE.read_text(encoding="utf-8").splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    header = next(ln for ln in lines if ln.startswith("pct_gait_cycle")).split(",")
    rows = np.array([[float(x) for x in ln.split(",")] for ln in lines if ln and ln[0].isdigit()])
    for col in ("trunk_lean_deg", "trunk_lean_deg_sd"):
        j = header.index(col)
        rows[:, j] = half_cycle(rows[:, 0], rows[:, j])
    body = "\n".join(",".join(f"{v:.6g}" for v in r) for r in rows)
    f = tmp_path / "left.csv"
    f.write_text("\n".join(head) + "\n" + leg_line + ",".join(header) + "\n" + body + "\n", encoding="utf-8")
    return f


def test_a_left_leg_file_is_the_same_cycle_as_the_right_legs(tmp_path: Path) -> None:
    """A left-leg file of the same runner gives the model the same cycle (limb curves as they are, the
    trunk moved back to the right strike), the same segment angles, and says so."""
    from pyorchestrate.data.gaitdata import load_cycle

    right = load_cycle(EXAMPLE)
    left = load_cycle(_as_left_leg(tmp_path))
    assert left.leg == "left" and any("left-leg file" in n for n in left.notes)
    for k in right.mean:
        assert np.allclose(left.mean[k], right.mean[k], atol=1e-2), k  # its 0 % and 100 % rows: 0.006° apart
    # the model's trunk is the same; the left leg's hip is relative to the trunk at the left leg's own
    # instants, so its segments differ from the right file's by the trunk's asymmetry (0.3° here)
    from pyorchestrate.data.gaitdata import half_cycle

    seg_r, seg_l = right.model_segments_deg(), left.model_segments_deg()
    assert np.allclose(seg_l["phi_HAT"], seg_r["phi_HAT"], atol=1e-2)
    lean = right.mean["trunk_lean"]
    for k in ("phi_thigh", "phi_shank", "phi_foot"):
        assert np.allclose(seg_l[k] - seg_r[k], -(half_cycle(right.pct, lean) - lean), atol=2e-2), k


@pytest.mark.parametrize(
    ("line", "says"),
    [("# leg: middle\n", "header leg = 'middle': expected right or left"),
     ("# leg: left\n# leg: right\n", "header 'leg' is given twice")],
)  # fmt: skip
def test_a_bad_leg_header_is_one_line(tmp_path: Path, line: str, says: str) -> None:
    from pyorchestrate.data.gaitdata import load_cycle

    with pytest.raises(UserError, match=says):
        load_cycle(_as_left_leg(tmp_path, line))


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (
            ["--set-foot", "sach.hist=0.3", "--amputation", "right"],
            "has no parameter 'hist' (did you mean 'hyst'?)",
        ),
        (["--set-foot", "sach.hyst=x", "--amputation", "right"], "expected a finite number after '='"),
        (
            ["--set-foot", "body.m=3", "--amputation", "right"],
            "expected sach.PARAM=VALUE or lock.PARAM=VALUE",
        ),
        (["--set-foot", "sach.hyst=0.3"], "a prosthesis needs --amputation right or left"),
    ],
)
def test_a_bad_foot_setting_is_one_line_before_any_work(tmp_path: Path, capsys, args, says) -> None:
    rc = main(["gait", "--speed", "3", *args, "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err
    assert rc == 2 and says in err and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_the_foot_settings_reach_the_gaits_prosthesis(tmp_path: Path, monkeypatch) -> None:
    """`--set-foot sach.hyst=0.35`: the gait is made with the foam-heel SACH (the optimal control and every
    check run read GaitSpec.prosthesis), the other shipped SACH values kept."""
    from pyorchestrate.gait import synthesis
    from pyorchestrate.gait.system import DEFAULT_PROSTHESIS

    seen = {}

    def fake(spec, out, **kw):
        seen["spec"] = spec
        raise UserError("stopped by the test")  # before any work

    monkeypatch.setattr(synthesis, "synthesize", fake)
    rc = main(["gait", "--speed", "3", "--amputation", "right", "--set-foot", "sach.hyst=0.35",
               "--set-foot", "lock.E=30000", "--out", str(tmp_path / "g")])  # fmt: skip
    assert rc == 2
    assert seen["spec"].prosthesis == {**DEFAULT_PROSTHESIS, "sach.hyst": 0.35, "lock.E": 30000.0}
