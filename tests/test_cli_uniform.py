"""The options every command shares: --out is a folder, --force moves aside (nothing is deleted),
--quiet / --verbose, `run --record` beside the positional system, and `sweep`'s run folders, gait
verdicts and Fig. 9."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from pyorchestrate.cli import main
from pyorchestrate.running.gates import run_verdict

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
FMUS = ROOT / "fmus"
needs_fmus = pytest.mark.skipif(
    not all(
        (FMUS / f"{n}.fmu").is_file()
        for n in ("Body", "JointController", "ResidualUnit", "SACHSpring", "LockUnit", "ChannelSum2")
    ),
    reason="fmus/*.fmu not built (make fmus)",
)

#: (command line with {d} for the test folder and a file-like --out, what the message says is written)
FILE_LIKE = {
    "build": (["build", "--out", "{d}/x.fmu"], "the .fmu files"),
    "reference": (["reference", "--speed", "3", "--out", "{d}/ref.json"], "reference.json"),
    "subject": (["subject", "--mass", "70", "--height", "1.7", "--sex", "male", "--out", "{d}/s.json"], "subject.json"),
    "run": (["run", "normal", "--stop", "0.1", "--out", "{d}/r.csv"], "result.csv"),
    "export": (["export", "normal", "--out", "{d}/normal.ssp"], "SYSTEM.ssp"),
    "gait": (["gait", "--out", "{d}/g.ssd"], "NAME.ssd"),
    "optimize": (["optimize", "sach", "--out", "{d}/o.json"], "result.json"),
    "sweep": (["sweep", "sensitivity", "--out", "{d}/s.csv"], "sweep.csv"),
    "report": (["report", "{d}", "--out", "{d}/page.html"], "report.html"),
    "sensitivity-figure": (["sensitivity-figure", "--run", "a={d}", "--out", "{d}/fig9.png"], "fig9_sensitivity.png"),
    "opensim": (["opensim", "{d}", "--out", "{d}/loads.xml"], "external_loads.xml"),
    "demo": (["demo", "--out", "{d}/demo.html"], "normal/ and amputee/"),
    "reproduce": (["reproduce", "--out", "{d}/study.html"], "report.html"),
}  # fmt: skip


@pytest.mark.parametrize("command", sorted(FILE_LIKE))
def test_a_file_like_out_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, command: str
) -> None:
    argv, writes = FILE_LIKE[command]
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected a folder" in err and writes in err and command in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written, not even a lock


def test_build_force_names_rebuild(capsys: pytest.CaptureFixture) -> None:
    assert main(["build", "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--rebuild" in err


def _subject(out: Path, mass: str, *extra: str) -> int:
    return main(["subject", "--mass", mass, "--height", "1.8", "--sex", "male", "--out", str(out), *extra])


def test_force_moves_the_old_out_aside_and_keeps_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "subj"
    assert _subject(out, "80") == 0
    (out / "mine.txt").write_text("keep")
    assert _subject(out, "60") == 2  # non-empty, no --force: refused, untouched
    assert "--force" in capsys.readouterr().err and (out / "mine.txt").read_text() == "keep"
    assert _subject(out, "60", "--force") == 0
    assert json.loads((out / "subject.json").read_text())["mass"] == 60 and not (out / "mine.txt").exists()
    (aside,) = tmp_path.glob("subj.previous-*")
    assert (aside / "mine.txt").read_text() == "keep"
    assert json.loads((aside / "subject.json").read_text())["mass"] == 80
    assert _subject(out, "70", "--force") == 0  # a second --force in the same second gets its own name
    assert len(list(tmp_path.glob("subj.previous-*"))) == 2


@needs_fmus
def test_export_force_moves_the_old_archive_aside(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    assert main(["export", "normal", "--out", str(out)]) == 0
    first = (out / "normal.ssp").read_bytes()
    assert main(["export", "normal", "--out", str(out), "--set", "controller.K[1]=300"]) == 2
    assert (out / "normal.ssp").read_bytes() == first
    assert main(["export", "normal", "--out", str(out), "--set", "controller.K[1]=300", "--force"]) == 0
    (aside,) = tmp_path.glob("exp.previous-*")
    assert (aside / "normal.ssp").read_bytes() == first != (out / "normal.ssp").read_bytes()


@needs_fmus
def test_quiet_run_prints_only_its_final_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "r"
    argv = ["run", str(SYSTEMS / "normal.ssd"), "--stop", "0.2", "--no-figures", "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    printed = capsys.readouterr()
    assert printed.err == "" and printed.out.count("\n") == 1
    assert "run completed at t=0.200 s" in printed.out and str(out) in printed.out
    assert main([*argv, "-q", "--force"]) == 0  # the move-aside note is hidden too
    printed = capsys.readouterr()
    assert printed.err == "" and printed.out.count("\n") == 1
    assert main([*argv, "--force"]) == 0  # default: the summary lines and the note
    printed = capsys.readouterr()
    assert printed.out.count("\n") > 3 and "moved the previous" in printed.err


@needs_fmus
def test_verbose_run_prints_progress_lines(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    argv = ["run", str(SYSTEMS / "normal.ssd"), "--stop", "4.1", "--no-figures", "--out", str(tmp_path / "r")]
    assert main([*argv, "--verbose"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.strip() for ln in lines if "simulated" in ln] == [
        "t = 2 of 4.1 s simulated",
        "t = 4 of 4.1 s simulated",
    ]


@needs_fmus
def test_record_leaves_the_system_argument_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # `systems/normal.ssd` means the shipped file from any folder
    assert main("run --record body.q[1] systems/normal.ssd --out D --stop 0.2".split()) == 0
    header = (tmp_path / "D" / "result.csv").read_text().splitlines()[0]
    assert header == "time,body.q[1]"
    argv = "run --record body.q[1],body.q[2] systems/normal.ssd --record body.q[3] --out E --stop 0.2 --no-figures"
    assert main(argv.split()) == 0
    assert (tmp_path / "E" / "result.csv").read_text().splitlines()[0] == "time,body.q[1],body.q[2],body.q[3]"
    assert main("run --record body.nope systems/normal.ssd --out F --stop 0.2".split()) == 2
    assert "--record body.nope" in capsys.readouterr().err and not (tmp_path / "F").exists()


SWEEP = """
name = "sens-short"
system = "{system}"
stop_time = 0.5
step_size = 0.001
[objective]
name = "summary"
penalty = 1.0e6
weights = {{ time_lost_s = 1.0 }}
[parameters]
"sach.acoef" = 1040.0
"sach.bcoef" = 407.0
"sach.ccoef" = 136.0
[sweep]
parameters = ["sach.acoef", "sach.bcoef", "sach.ccoef"]
factors = [0.8, 1.2]
[algorithm]
workers = 0
"""


@needs_fmus
def test_sweep_writes_run_folders_gait_verdicts_and_fig9(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    scen = tmp_path / "sens.toml"
    scen.write_text(SWEEP.format(system=SYSTEMS / "amputee_right.ssd"))
    out = tmp_path / "sens"
    assert main(["sweep", str(scen), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    # 0.5 s holds no whole stride: the gait verdict fails, so each run is listed as failed
    assert len(printed) == 4 and printed[0].startswith("sweep: 2 runs of sach.acoef")
    assert all("run failed (gait failed" in ln for ln in printed[1:3])
    assert printed[3].startswith("2 of 2 runs failed: x0.8, x1.2")
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [r["label"] for r in rows] == ["x0.8", "x1.2"]
    assert [r["run"] for r in rows] == ["failed", "failed"] and all(
        r["gait_verdict"] == "failed" for r in rows
    )
    assert "completed" not in (out / "sweep.csv").read_text() + (out / "sweep.json").read_text()
    doc = json.loads((out / "sweep.json").read_text())
    assert [r["run"] for r in doc["runs"]] == ["failed", "failed"] and doc["figure"] == "fig9_sensitivity.png"
    for r in rows:
        summary = json.loads((out / r["dir"] / "summary.json").read_text())
        assert summary["end_time"] == pytest.approx(0.5) and summary["sweep_point"] == r["label"]
    assert (out / "fig9_sensitivity.png").stat().st_size > 10_000
    # a sweep point is a run folder like any other
    assert main(["report", str(out / "x0.8"), "--out", str(tmp_path / "rep"), "--no-gif", "-q"]) == 0
    assert (tmp_path / "rep" / "report.html").is_file()


@pytest.mark.parametrize(
    ("status", "info", "verdict"),
    [
        ("ok", {"gait_verdict": "passed", "fell": False}, "ok"),
        (
            "ok",
            {"gait_verdict": "passed", "fell": True, "fall_reason": "HAT angle", "end_time": 3.2},
            "failed",
        ),
        ("ok", {"gait_verdict": "failed", "gait_failures": ["tracking"]}, "failed"),
        ("error", {"error": "FMI error"}, "failed"),
        ("ok", {"distance": 0.1}, "ok"),  # an objective without a gait: judged by its evaluation
    ],
)
def test_run_verdict(status: str, info: dict, verdict: str) -> None:
    got, why = run_verdict(status, info)
    assert got == verdict and (why == "") == (verdict == "ok")


def test_every_command_has_quiet_verbose_and_the_one_force_text(capsys: pytest.CaptureFixture) -> None:
    from pyorchestrate.cli import make_parser
    from pyorchestrate.outdir import FORCE_HELP

    sub = next(a for a in make_parser()._actions if a.dest == "command")
    for name, p in sub.choices.items():
        opts = {o: a for a in p._actions for o in a.option_strings}
        assert "--quiet" in opts and "--verbose" in opts, name
        if "--out" in opts and name != "build":  # build writes into its FMU folder: --rebuild instead
            assert opts["--force"].help == FORCE_HELP, name
