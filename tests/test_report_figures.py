"""Figures from result directories: the expected files for normal and amputee runs, a readable GIF, skipped
figures for missing columns, folding consistent with the reference, Fig. 9, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pyorchestrate.errors import UserError
from pyorchestrate.report.figures import FIGURES, read_index, run_figures
from pyorchestrate.report.opt_plots import sensitivity_figure
from pyorchestrate.report.plotting import Folder
from pyorchestrate.report.results import load_run, reference_curves
from pyorchestrate.report.synthetic import synthetic_result

ROOT = Path(__file__).resolve().parent.parent
ALL = {f[0] for f in FIGURES}
NORMAL_SET = ALL - {"prosthetic_ankle.png"}


@pytest.fixture(scope="module")
def normal_dir(tmp_path_factory) -> Path:
    d = synthetic_result(tmp_path_factory.mktemp("normal"), duration=3.0, seed=1)
    run_figures(d)
    return d


@pytest.fixture(scope="module")
def amputee_dir(tmp_path_factory) -> Path:
    d = synthetic_result(tmp_path_factory.mktemp("amputee"), duration=3.0, amputation="right", seed=2)
    run_figures(d)
    return d


def _written(d: Path) -> set[str]:
    return {p.name for p in (d / "figures").iterdir() if p.suffix in (".png", ".gif")}


def test_normal_run_gets_every_figure_but_the_prosthesis(normal_dir):
    assert _written(normal_dir) == NORMAL_SET
    index = {e["file"]: e for e in read_index(normal_dir)}
    assert set(index) == ALL
    assert not index["prosthetic_ankle.png"]["written"]
    assert "not an amputee" in index["prosthetic_ankle.png"]["note"]
    for name in NORMAL_SET:
        size = (normal_dir / "figures" / name).stat().st_size
        assert size > 20_000, f"{name} is only {size} bytes"


def test_amputee_run_gets_the_prosthetic_ankle_figure(amputee_dir):
    assert _written(amputee_dir) == ALL
    assert all(e["written"] for e in read_index(amputee_dir))
    with Image.open(amputee_dir / "figures" / "prosthetic_ankle.png") as im:
        assert im.size[0] > 800 and im.size[1] > 300


def test_gif_is_an_animation_of_the_run(normal_dir):
    """3 s at 25 fps = 76 frames of 40 ms each, well under 5 MB."""
    path = normal_dir / "figures" / "stick_animation.gif"
    assert path.stat().st_size < 5_000_000
    with Image.open(path) as im:
        assert im.n_frames > 10
        assert im.n_frames == pytest.approx(3.0 / 0.04 + 1, abs=1)
        assert im.info["duration"] == pytest.approx(40, abs=1)


def test_pngs_are_not_blank(normal_dir):
    """Every PNG has drawn content: many distinct colours, not a white page."""
    for name in NORMAL_SET - {"stick_animation.gif"}:
        with Image.open(normal_dir / "figures" / name) as im:
            a = np.asarray(im.convert("RGB"))[::3, ::3].astype(np.int32)
        assert (a < 200).any(axis=2).mean() > 0.01, name
        assert len(np.unique(a[..., 0] * 65536 + a[..., 1] * 256 + a[..., 2])) > 50, name


def test_folded_synthetic_run_matches_its_reference(normal_dir):
    """The synthetic run follows the reference angles, so folding on each foot's strikes must land on the
    reference mean within 3 deg RMS (a phase or sign slip in folding or conventions gives tens of degrees)."""
    run = load_run(normal_dir)
    ref = reference_curves(run.speed)
    folder = Folder(run)
    pct = np.linspace(0, 100, 101)
    for side, col in ((0, "body.q[4]"), (1, "body.q[7]")):
        rows = folder.fold(np.degrees(run.col(col)), side)
        assert rows.shape[0] >= 2
        rms = np.sqrt(np.mean((rows.mean(0) - np.interp(pct, ref.pct, ref.mean["thigh_angle"])) ** 2))
        assert rms < 3.0, (col, rms)
    knee = folder.fold(np.degrees(run.col("body.jointAngle[2]")), 0).mean(0)
    assert np.sqrt(np.mean((knee - np.interp(pct, ref.pct, ref.mean["knee_flex"])) ** 2)) < 3.0


def test_missing_columns_skip_their_figures_only(tmp_path):
    drop = tuple(f"body.resApplied[{i}]" for i in (1, 2, 3)) + tuple(
        f"body.tauApplied[{j}]" for j in range(1, 7)
    )
    d = synthetic_result(tmp_path / "partial", duration=2.2, drop=drop)
    written = {p.name for p in run_figures(d, gif=False)}
    assert written == NORMAL_SET - {"residuals.png", "joint_torques.png", "stick_animation.gif"}
    index = {e["file"]: e for e in read_index(d)}
    assert "body.resApplied[1]" in index["residuals.png"]["note"]
    assert "body.tauApplied[1]" in index["joint_torques.png"]["note"]


def test_qd_and_joint_angles_missing_are_derived_with_a_note(tmp_path):
    drop = tuple(f"body.qd[{i}]" for i in range(1, 10)) + tuple(f"body.jointAngle[{j}]" for j in range(1, 7))
    d = synthetic_result(tmp_path / "derived", duration=2.2, drop=drop)
    written = {p.name for p in run_figures(d, gif=False)}
    assert {"segment_angles.png", "joint_angles.png"} <= written
    notes = {e["file"]: " ".join(e["notes"]) for e in read_index(d)}
    assert "differentiated" in notes["segment_angles.png"]
    assert "computed from q" in notes["joint_angles.png"]


def test_stale_figure_of_a_skipped_kind_is_removed(tmp_path):
    d = synthetic_result(tmp_path / "r", duration=2.2)
    (d / "figures").mkdir()
    (d / "figures" / "prosthetic_ankle.png").write_bytes(b"old")
    run_figures(d, gif=False)
    assert not (d / "figures" / "prosthetic_ankle.png").exists()


def test_sensitivity_figure(tmp_path):
    runs = {
        label: synthetic_result(tmp_path / label, duration=2.2, amputation="right", seed=i)
        for i, label in enumerate(("-20 %", "0 %", "+20 %"))
    }
    out = sensitivity_figure(runs, tmp_path / "fig9" / "sensitivity.png")
    assert out.is_file() and out.stat().st_size > 20_000
    with pytest.raises(UserError, match="no runs"):
        sensitivity_figure({}, tmp_path / "x.png")


def test_bad_result_directories_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="not a result directory"):
        run_figures(tmp_path / "nope")
    d = tmp_path / "bad"
    d.mkdir()
    (d / "result.csv").write_text("t,body.q[1]\n0,1\n1,2\n")
    with pytest.raises(UserError, match="no 'time' column"):
        run_figures(d)
    (d / "result.csv").write_text("time,body.q[1]\n0,1\n0.1,abc\n")
    with pytest.raises(UserError, match=r"body.q\[1\]', line 3: 'abc'"):
        run_figures(d)
    (d / "result.csv").write_text("time,body.q[1]\n0,1\n0.1,2\n")
    (d / "summary.json").write_text("{not json")
    with pytest.raises(UserError, match="summary.json: not valid JSON"):
        run_figures(d)


def test_run_with_almost_nothing_recorded_writes_an_index_and_no_crash(tmp_path):
    d = tmp_path / "tiny"
    d.mkdir()
    t = np.arange(0, 1.0, 0.01)
    np.savetxt(d / "result.csv", np.c_[t, np.sin(t)], delimiter=",", header="time,body.energy", comments="")
    assert run_figures(d, gif=False) == []
    index = read_index(d)
    assert len(index) == len(FIGURES) and not any(e["written"] for e in index)
    doc = json.loads((d / "figures" / "index.json").read_text())
    assert any("summary.json missing" in n for n in doc["run_notes"])


FMU = ROOT / "fmus" / "MonolithicAmputee.fmu"


@pytest.mark.skipif(not FMU.is_file(), reason="fmus/MonolithicAmputee.fmu not built (make fmus)")
def test_figures_from_a_simulated_amputee(tmp_path):
    """A real trajectory (the monolithic amputee FMU, 3 s): every figure is drawn, strides found on both feet."""
    import fmpy
    from fmpy import read_model_description

    md = read_model_description(str(FMU))
    outs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    r = fmpy.simulate_fmu(str(FMU), stop_time=3.0, output_interval=1e-3, output=outs)
    names = [("controller." if n.startswith(("thetaRef", "omegaRef")) else "body.") + n for n in outs]
    d = tmp_path / "fmu"
    d.mkdir()
    np.savetxt(
        d / "result.csv",
        np.stack([r["time"], *(r[n] for n in outs)], -1),
        delimiter=",",
        header=",".join(["time", *names]),
        comments="",
    )
    params = {
        v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"
    }
    (d / "summary.json").write_text(
        json.dumps({"system": str(FMU), "amputation": "right", "parameters": params})
    )
    written = {p.name for p in run_figures(d, gif=False)}
    assert written == ALL - {"stick_animation.gif"}
    run = load_run(d)
    assert run.geometry.l_shank[0] == pytest.approx(params["body.lShank[1]"])
    for side in (0, 1):
        s = run.strikes(side)
        assert len(s) >= 3
        # the FMU's default gait bounces (a lift > 30 ms is a contact of its own): the strides between
        # its landings are regular
        dt = np.diff(s)
        long = dt[dt > 0.5 * dt.max()]
        assert long == pytest.approx(np.full(len(long), np.median(long)), rel=0.35)


def test_run_without_a_complete_stride_skips_the_stride_figures(tmp_path):
    """A run that ends (falls) before either foot strikes twice: stick figure yes, stride averages no."""
    d = synthetic_result(tmp_path / "short", duration=0.5)
    summary = json.loads((d / "summary.json").read_text())
    summary.update(fell=True, fall_time=0.5, fall_reason="hip height 0.5 m below 0.56 m")
    (d / "summary.json").write_text(json.dumps(summary))
    written = {p.name for p in run_figures(d, gif=False)}
    assert "stick_figure.png" in written and "residuals.png" in written
    index = {e["file"]: e for e in read_index(d)}
    for name in ("segment_angles.png", "joint_angles.png", "joint_torques.png"):
        assert not index[name]["written"] and "no complete stride" in index[name]["note"]
        assert "fell at 0.50 s" in index[name]["note"]
