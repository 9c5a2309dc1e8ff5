"""A long command is never silent: `progress.working` prints the stage (and done/total with an ETA) when
nothing else was printed for HEARTBEAT_S, nothing at --quiet, and stops with its block."""

from __future__ import annotations

import time

import pytest

from pyorchestrate import progress


@pytest.fixture(autouse=True)
def _normal_level():
    before = progress.level()
    progress.set_level(progress.NORMAL)
    yield
    progress.set_level(before)


def test_a_silent_stage_gets_a_line_with_its_name_and_eta(capsys: pytest.CaptureFixture) -> None:
    with progress.working("batch", every=0.3) as beat:
        beat.count(1, 4)
        time.sleep(1.5)
        progress.stage("drawing the figures of run_1")
        time.sleep(1.5)
    time.sleep(0.5)
    lines = capsys.readouterr().out.splitlines()
    assert any("batch: working" in x and "1 of 4 done, ETA" in x for x in lines)
    assert any("drawing the figures of run_1: working" in x for x in lines)
    n = len(lines)
    time.sleep(0.8)
    assert len(capsys.readouterr().out.splitlines()) == 0 and n > 0  # stopped with its block


def test_printed_lines_hold_the_heartbeat_back_and_quiet_silences_it(capsys: pytest.CaptureFixture) -> None:
    with progress.working("sweep", every=0.6):
        for _ in range(8):
            progress.say("x0.8 done")
            time.sleep(0.2)
    assert "working" not in capsys.readouterr().out
    progress.set_level(progress.QUIET)
    with progress.working("sweep", every=0.2):
        time.sleep(1.0)
    assert capsys.readouterr().out == ""
