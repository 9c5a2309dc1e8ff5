"""`gait` refuses implausible subjects and speeds in one line before any work, by the same rule as
`reference` (the speeds the data and their spatiotemporal table cover)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pyorchestrate.cli import main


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
