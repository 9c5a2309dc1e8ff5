"""User gait-cycle CSVs: valid files load like the shipped ones; malformed files give one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.data.gaitdata import load_cycle
from pyorchestrate.data.reference import reference_for_speed
from pyorchestrate.errors import UserError


def _shipped_columns() -> dict[str, np.ndarray]:
    from pyorchestrate.data.gaitdata import hamner_cycle

    c = hamner_cycle(3.0)
    return {
        "pct_gait_cycle": c.pct,
        **{f"{k}": v for k, v in c.mean.items()},
        **{f"{k}_sd": v for k, v in c.sd.items()},
    }


COLS = {
    "pct_gait_cycle": "pct_gait_cycle",
    "trunk_lean": "trunk_lean_deg",
    "hip_flex": "hip_flex_deg",
    "knee_flex": "knee_flex_deg",
    "ankle_dorsi": "ankle_dorsi_deg",
    "vgrf": "vgrf_bw",
}


def write_user_file(
    path: Path, header: str = "# speed_ms: 3.0\n# stride_time_s: 0.7155\n", mutate=None
) -> Path:
    """A joint-angle user file made from the shipped 3.0 m/s cycle (hip taken relative to the trunk)."""
    src = _shipped_columns()
    data = {
        "pct_gait_cycle": src["pct_gait_cycle"].copy(),
        "trunk_lean_deg": src["trunk_lean"].copy(),
        "hip_flex_deg": src["thigh_angle"] + src["trunk_lean"],
        "knee_flex_deg": src["knee_flex"].copy(),
        "knee_flex_deg_sd": src["knee_flex_sd"].copy(),
        "ankle_dorsi_deg": src["ankle_dorsi"].copy(),
        "vgrf_bw": src["vgrf"].copy(),
    }
    cells = {k: [f"{x:.6f}" for x in v] for k, v in data.items()}
    if mutate:
        mutate(cells)
    names = list(cells)
    lines = [",".join(names)] + [",".join(cells[n][i] for n in names) for i in range(len(cells[names[0]]))]
    path.write_text(header + "\n".join(lines) + "\n")
    return path


def test_valid_user_file_gives_the_shipped_model_angles(tmp_path: Path) -> None:
    user = reference_for_speed(data=write_user_file(tmp_path / "lab.csv"))
    shipped = reference_for_speed(3.0)
    assert not user.cycle.uses_segments
    for name in ("phi_HAT", "phi_thigh", "phi_shank", "phi_foot", "theta_knee"):
        a, b = user.model_series(name), shipped.model_series(name)
        assert abs(a.a0 - b.a0) < 1e-5 and np.max(np.abs(a.a - b.a)) < 1e-5, name  # file has 6 decimals
    assert user.speed == 3.0 and user.stride_time == 0.7155
    assert "knee_flex" in user.cycle.sd


def test_missing_stride_time_comes_from_table(tmp_path: Path) -> None:
    ref = reference_for_speed(data=write_user_file(tmp_path / "a.csv", header="# speed_ms: 3.0\n"))
    assert ref.stride_time == pytest.approx(0.7155)
    assert any("spatiotemporal table" in n for n in ref.notes)


def _drop(col: str):
    return lambda cells: cells.pop(col)


def _drop_all(*cols: str):
    def f(cells):
        for c in cols:
            cells.pop(c)

    return f


def _set(col: str, i: int, value: str):
    def f(cells):
        cells[col][i] = value

    return f


def _radians(cells):
    for col in ("hip_flex_deg", "knee_flex_deg", "ankle_dorsi_deg"):
        cells[col] = [f"{np.deg2rad(float(x)):.6f}" for x in cells[col]]


def _newtons(cells):
    cells["vgrf_bw"] = [f"{float(x) * 700:.3f}" for x in cells["vgrf_bw"]]


@pytest.mark.parametrize(
    "mutate,header,must",
    [
        (_drop_all("knee_flex_deg", "knee_flex_deg_sd"), None, ["knee_flex_deg", "missing"]),
        (_drop("knee_flex_deg"), None, ["knee_flex_deg_sd", "no mean column"]),
        (_drop("trunk_lean_deg"), None, ["trunk_lean_deg", "missing"]),
        (_radians, None, ["hip_flex_deg", "radians"]),
        (_set("pct_gait_cycle", 10, "8"), None, ["pct_gait_cycle", "line 14", "increase"]),
        (_set("knee_flex_deg", 20, "nan"), None, ["knee_flex_deg", "line 24", "finite"]),
        (_set("ankle_dorsi_deg", 5, ""), None, ["ankle_dorsi_deg", "line 9", "empty"]),
        (_set("knee_flex_deg", 7, "abc"), None, ["knee_flex_deg", "line 11", "not a number"]),
        (_set("knee_flex_deg", 30, "250"), None, ["knee_flex_deg", "line 34", "plausible"]),
        (_set("knee_flex_deg_sd", 3, "-1"), None, ["knee_flex_deg_sd", "line 7", "negative"]),
        (_newtons, None, ["vgrf_bw", "newtons"]),
        (lambda c: c.update(knee_flx_deg=c.pop("knee_flex_deg")), None, ["knee_flx_deg", "unknown"]),
        (None, "# stride_time_s: 0.7\n", ["speed_ms", "missing"]),
        (None, "# speed_ms: fast\n", ["speed_ms", "not a number"]),
        (None, "# speed_ms: 3\n# stride_time_s: 7\n", ["stride_time_s", "0.3-2"]),
    ],
)
def test_malformed_files_rejected_with_one_line(tmp_path: Path, mutate, header, must) -> None:
    kwargs = {"mutate": mutate}
    if header is not None:
        kwargs["header"] = header
    path = write_user_file(tmp_path / "bad.csv", **kwargs)
    with pytest.raises(UserError) as exc:
        load_cycle(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(path) in msg
    for word in must:
        assert word in msg, (word, msg)


def test_missing_file_and_speed_mismatch(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_cycle(tmp_path / "nope.csv")
    with pytest.raises(UserError, match="3.5 was requested"):
        load_cycle(write_user_file(tmp_path / "a.csv"), speed=3.5)


def test_shipped_files_read_by_the_same_loader() -> None:
    from pyorchestrate.data.gaitdata import SHIPPED_CYCLES, dataset_path

    for speed, name in SHIPPED_CYCLES.items():
        c = load_cycle(dataset_path(name), speed=speed, stride_time=0.7)
        assert c.uses_segments and len(c.pct) == 101 and set(c.sd) == set(c.mean)


def test_inconsistent_joint_and_segment_columns_rejected(tmp_path: Path) -> None:
    src = _shipped_columns()
    names = ["pct_gait_cycle", "trunk_lean", "thigh_angle", "shank_angle", "foot_angle", "ankle_dorsi"]
    cols = {n: src[n].copy() for n in names}
    cols["ankle_dorsi"] = -cols["ankle_dorsi"]  # plantarflexion-positive export: sign convention flipped
    header = ",".join(n if n == "pct_gait_cycle" else n + "_deg" for n in names)
    rows = [",".join(f"{cols[n][i]:.4f}" for n in names) for i in range(101)]
    p = tmp_path / "flip.csv"
    p.write_text("# speed_ms: 3\n# stride_time_s: 0.7\n" + header + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(UserError, match="ankle_dorsi_deg.*sign conventions"):
        load_cycle(p)


def test_file_without_grf_uses_shipped_shape_for_hip(tmp_path: Path) -> None:
    path = write_user_file(tmp_path / "nogrf.csv", mutate=_drop("vgrf_bw"))
    cycle = load_cycle(path)
    ref = reference_for_speed(data=cycle)
    assert "vgrf" not in cycle.mean  # the caller's cycle is left as it was
    assert ref.hip is not None and any("no vgrf_bw" in n for n in ref.notes)
    assert ref.residual_parameters()["vRef"] == 3.0
