"""`pyorchestrate optimize` / `sweep` on the command line: outputs, --resume, one-line errors (exit 2)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from pyorchestrate.cli import main
from pyorchestrate.optimize.cli import expand_params

SCEN = """
name = "cli"
[objective]
name = "quadratic"
options = { optimum = { "p.a" = 0.5, "p.b" = -0.5 } }
[variables]
"p.a" = { lower = -1, upper = 1, start = 0.0 }
"p.b" = { lower = -1, upper = 1, start = 0.0 }
[algorithm]
method = "ga+pattern"
pop_size = 8
n_gen = 3
seed = 4
workers = 0
pattern_max_evals = 20
"""


def test_optimize_writes_outputs_and_refuses_to_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(SCEN)
    out = tmp_path / "out"
    assert main(["optimize", str(path), "--out", str(out), "--quiet", "--seed", "7"]) == 0
    for name in (
        "result.json",
        "log.csv",
        "evaluations.jsonl",
        "checkpoint.pkl",
        "cache.sqlite",
        "scenario.toml",
    ):
        assert (out / name).is_file(), name
    doc = json.loads((out / "result.json").read_text())
    assert doc["seed"] == 7 and doc["best"]["status"] == "ok"
    rows = list(csv.DictReader((out / "log.csv").open()))
    assert [r["iteration"] for r in rows[:3]] == ["1", "2", "3"] and rows[3]["stage"] == "pattern"
    n_lines = len((out / "evaluations.jsonl").read_text().splitlines())
    assert n_lines == doc["counts"]["evaluations"]

    capsys.readouterr()
    assert main(["optimize", str(path), "--out", str(out), "--quiet", "--seed", "7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pass --resume" in err
    # resuming a finished run changes nothing
    assert main(["optimize", str(path), "--out", str(out), "--quiet", "--seed", "7", "--resume"]) == 0
    assert json.loads((out / "result.json").read_text())["best"] == doc["best"]


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (("pop_size = 8", "pop_size = 0"), "algorithm.pop_size: expected an integer >= 2"),
        (('name = "quadratic"', 'name = "nope"'), "objective.name: 'nope' is not a registered objective"),
        (('"p.a" = { lower = -1', '"p.a" = { lower = 3'), 'variables."p.a".upper'),
    ],
)
def test_bad_scenario_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, edit, words
) -> None:  # noqa: ANN001
    path = tmp_path / "bad.toml"
    path.write_text(SCEN.replace(*edit))
    assert main(["optimize", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}") and err.count("\n") == 1 and words in err, err


def test_sweep_cli(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.toml"
    path.write_text(SCEN)
    out = tmp_path / "sw"
    assert (
        main(
            [
                "sweep",
                str(path),
                "--out",
                str(out),
                "--params",
                "p.a,b",
                "--factors",
                "0.8,1.0,1.2",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 5 and lines[0].startswith("sweep: 3 runs") and lines[1].split()[0] == "x0.8"
    assert lines[4].startswith("3 runs completed")
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["factor"]) for r in rows] == [0.8, 1.0, 1.2]
    assert all(float(r["p.a"]) == 0.0 and r["status"] == "ok" for r in rows)  # 0 x factor
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2  # no [sweep] and no --params
    assert "sweep.parameters" in capsys.readouterr().err


def test_expand_params() -> None:
    assert expand_params("sach.acoef,bcoef,ccoef") == ["sach.acoef", "sach.bcoef", "sach.ccoef"]
    assert expand_params("controller.K[1],C[1],lock.E") == ["controller.K[1]", "controller.C[1]", "lock.E"]


def test_help_lists_both_commands(capsys: pytest.CaptureFixture) -> None:
    for cmd in ("optimize", "sweep"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0
        assert "--out" in capsys.readouterr().out
