"""Scenario TOML: the shipped scenarios parse with the interface names; bad input gives one-line errors."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pyorchestrate.errors import UserError
from pyorchestrate.optimize import load_scenario, make_task, parse_scenario

ROOT = Path(__file__).resolve().parents[1]

GOOD = """
name = "t"
stop_time = 2.0
step_size = 0.01
[objective]
name = "quadratic"
[parameters]
"lock.E" = 5.0e4
[variables]
"controller.K[1]" = { lower = 50, upper = 800, start = 300, tie = "controller.K[4]" }
"controller.C[1]" = { lower = 1, upper = 50 }
[algorithm]
method = "ga"
pop_size = 10
"""


def test_shipped_scenarios_use_interface_names() -> None:
    normal = load_scenario(ROOT / "scenarios" / "normal_gains.toml")
    assert normal.objective == "summary" and "eq4_integral_rad2s" in normal.weights
    set_names = {n for v in normal.variables for n in (v.name, *v.tied)}
    assert set_names == {f"controller.{g}[{j}]" for g in "KC" for j in range(1, 7)}
    # left leg tied to right leg: joint j+3 follows joint j
    for v in normal.variables:
        j = int(re.search(r"\[(\d)\]", v.name).group(1))
        assert v.tied == (v.name.replace(f"[{j}]", f"[{j + 3}]"),)
    assert normal.system == (ROOT / "systems" / "normal.ssd").resolve()
    x = normal.start_vector()
    over = normal.overrides(x)
    assert over["controller.K[4]"] == over["controller.K[1]"] == 400.0 and len(over) == 12

    sach = load_scenario(ROOT / "scenarios" / "sach.toml")
    # the paper's a, b, c are acoef, bcoef, ccoef in SACHSpring.fmu (`b` is its damping output)
    assert sach.names == ["sach.acoef", "sach.bcoef", "sach.ccoef"] and "lock.E" in sach.parameters
    assert sach.system == (ROOT / "systems" / "amputee_right.ssd").resolve()
    sens = load_scenario(ROOT / "scenarios" / "sensitivity.toml")
    assert sens.sweep is not None and sens.sweep.parameters == ("sach.acoef", "sach.bcoef", "sach.ccoef")
    assert sens.sweep.factors == (0.8, 1.0, 1.2)
    assert sens.sweep.base == (ROOT / "results" / "sach" / "result.json").resolve()


def test_overrides_and_hash(tmp_path: Path) -> None:
    s = parse_scenario(GOOD, tmp_path / "t.toml")
    assert s.names == ["controller.K[1]", "controller.C[1]"]
    np.testing.assert_array_equal(s.lower, [50, 1])
    assert s.start_vector() is None  # C[1] has no start
    over = s.overrides([123.5, 7.0])
    assert over == {
        "lock.E": 5.0e4,
        "controller.K[1]": 123.5,
        "controller.K[4]": 123.5,
        "controller.C[1]": 7.0,
    }
    # algorithm settings do not change what an evaluation returns; weights do
    assert s.with_algorithm(seed=99, workers=4).evaluation_hash() == s.evaluation_hash()
    assert s.replace(weights={"fall": 1.0}).evaluation_hash() != s.evaluation_hash()
    with pytest.raises(ValueError):
        s.overrides([1.0])


BAD = [
    # (edit: old -> new, words the message must contain)
    ('name = "t"', 'name = "t"\nbogus = 1', "bogus"),
    ("pop_size = 10", "pop_sise = 10", "algorithm.pop_sise"),
    ("pop_size = 10", "pop_size = 1", "algorithm.pop_size"),
    ("pop_size = 10", "pop_size = 10.5", "algorithm.pop_size"),
    ('method = "ga"', 'method = "annealing"', "algorithm.method"),
    ("lower = 50, upper = 800", "lower = 800, upper = 50", 'variables."controller.K[1]".upper'),
    ("start = 300", "start = 900", 'variables."controller.K[1]".start'),
    ("start = 300", "start = true", 'variables."controller.K[1]".start'),
    ("start = 300", 'start = "300"', 'variables."controller.K[1]".start'),
    ('tie = "controller.K[4]"', 'tie = "controller.K[1]"', "tied to itself"),
    ('tie = "controller.K[4]"', 'tie = "lock.E"', "also fixed"),
    ('tie = "controller.K[4]"', 'tie = "controller.C[1]"', "already set"),
    (
        '"controller.C[1]" = { lower = 1, upper = 50 }',
        '"controller C1" = { lower = 1, upper = 50 }',
        "unit.parameter",
    ),
    ('"controller.C[1]" = { lower = 1, upper = 50 }', '"controller.C[1]" = { lower = 1 }', "upper"),
    (
        '"controller.C[1]" = { lower = 1, upper = 50 }',
        '"controller.C[1]" = { lower = 1, upper = 50, step = 2 }',
        "step",
    ),
    ('"controller.C[1]" = { lower = 1, upper = 50 }', '"controller.C[1]" = 5', "inline table"),
    ("step_size = 0.01", "step_size = 5.0", "step_size"),
    ("stop_time = 2.0", "stop_time = -1.0", "stop_time"),
    ('name = "quadratic"', 'name = "quadratic"\npenalti = 3', "objective.penalti"),
    ('"lock.E" = 5.0e4', '"lock.E" = nan', 'parameters."lock.E"'),
    ('method = "ga"', 'method = "pattern"', 'variables."controller.C[1]".start'),
    ("[variables]", "[variables\n", "not valid TOML"),
]


@pytest.mark.parametrize(("old", "new", "words"), BAD)
def test_bad_input_is_one_line_naming_file_and_key(tmp_path: Path, old: str, new: str, words: str) -> None:
    assert old in GOOD
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(UserError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(str(path)), msg
    assert words in msg, msg


def test_missing_file_and_unknown_objective(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_scenario(tmp_path / "nope.toml")
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace('name = "quadratic"', 'name = "no_such_objective"'))
    with pytest.raises(UserError, match=r"objective.name: 'no_such_objective' is not a registered objective"):
        make_task(load_scenario(path))


def test_objective_options_are_checked(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace('name = "quadratic"', 'name = "quadratic"\noptions = { optimun = 3 }'))
    with pytest.raises(UserError, match=r"objective.options.optimun: unknown option"):
        make_task(load_scenario(path))
