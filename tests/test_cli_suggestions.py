"""A misspelt command, option, choice, unit or variable is refused in one line that names the closest
right one, with the command's own usage (not the top-level one), exit 2 and nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from pyorchestrate.cli import main
from pyorchestrate.errors import did_you_mean

ROOT = Path(__file__).resolve().parents[1]
FMUS = ROOT / "fmus"
needs_fmus = pytest.mark.skipif(
    not all((FMUS / f"{n}.fmu").is_file() for n in ("Body", "SACHSpring", "LinearSpring")),
    reason="fmus/*.fmu not built (make fmus)",
)


def _refused(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    """Run the CLI, expect argparse's refusal (exit 2), return stderr."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


def test_a_misspelt_command_names_the_right_one(capsys):
    err = _refused(["rn", "normal"], capsys)
    assert "invalid choice: 'rn'" in err and "(did you mean 'run'?)" in err


def test_a_misspelt_option_shows_the_commands_own_usage(capsys, tmp_path):
    err = _refused(["run", "normal", "--stpo", "5", "--out", str(tmp_path / "r")], capsys)
    assert "usage: pyorchestrate run " in err  # run's usage, with its options
    assert "pyorchestrate run: error: unrecognized arguments: --stpo 5 (did you mean '--stop'?)" in err
    assert "COMMAND ..." not in err  # not the top-level usage
    assert not (tmp_path / "r").exists()


def test_a_misspelt_option_of_another_command_gets_that_commands_usage(capsys, tmp_path):
    err = _refused(["batch", "normal", "--sets", "x.csv", "--out", str(tmp_path), "--wrokers", "2"], capsys)
    assert "usage: pyorchestrate batch " in err and "(did you mean '--workers'?)" in err


def test_an_option_given_with_equals_is_matched_by_its_name(capsys, tmp_path):
    err = _refused(["run", "normal", "--step=1e-3", "--stopp=2", "--out", str(tmp_path / "r")], capsys)
    assert "(did you mean '--stop'?)" in err


def test_a_misspelt_choice_names_the_right_one(capsys, tmp_path):
    err = _refused(["run", "normal", "--algorithm", "jacobbi", "--out", str(tmp_path / "r")], capsys)
    assert "usage: pyorchestrate run " in err and "(did you mean 'jacobi'?)" in err


def test_nothing_close_is_not_guessed():
    assert did_you_mean("zzzz", ["run", "batch"]) == ""
    assert did_you_mean("bach", ["run", "batch"]) == " (did you mean 'batch'?)"


@needs_fmus
def test_a_misspelt_variable_names_the_right_one(capsys, tmp_path):
    out = tmp_path / "r"
    argv = ["run", "amputee_right", "--replace", f"sach={FMUS / 'LinearSpring.fmu'}"]
    rc = main([*argv, "--set", "sach.stifness=300", "--stop", "0.01", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("error:") == 1 and "Traceback" not in err
    assert "no variable 'stifness' (did you mean 'stiffness'?)" in err
    assert not out.exists()


@needs_fmus
def test_a_misspelt_unit_names_the_right_one(capsys, tmp_path):
    for option in (["--set", "sahc.k=300"], ["--replace", f"sahc={FMUS / 'LinearSpring.fmu'}"]):
        rc = main(["run", "amputee_right", *option, "--stop", "0.01", "--out", str(tmp_path / "r")])
        err = capsys.readouterr().err
        assert rc == 2 and "unknown unit 'sahc' (did you mean 'sach'?)" in err, err


@needs_fmus
def test_a_misspelt_recorded_variable_names_the_right_one(capsys, tmp_path):
    rc = main(
        [
            "run",
            "normal",
            "--record",
            "body.q[1],contrller.phiHAT",
            "--stop",
            "0.01",
            "--out",
            str(tmp_path / "r"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "--record contrller.phiHAT" in err and "(did you mean 'controller.phiHAT'?)" in err


def test_a_renamed_option_is_refused_naming_the_new_one(capsys):
    assert main(["build", "--force"]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == "error: pyorchestrate build --force: renamed; use --rebuild to rebuild FMUs that are up to date\n"
    )
    with pytest.raises(SystemExit):
        main(["build", "--help"])
    assert "--force" not in capsys.readouterr().out  # hidden from the help
