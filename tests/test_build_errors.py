"""Build errors name the file, line and construct; a failed build leaves earlier FMUs untouched;
the manifest build is incremental."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, TEST_MODELS

from pyorchestrate.build import build_all, build_fmu
from pyorchestrate.errors import BuildError

GOOD = """within;
model Ok "fine"
  parameter Real k = 1 "rate";
  Real x(start = 1, fixed = true) "state";
equation
  der(x) = -k*x;
end Ok;
"""


def _write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "body, line, construct",
    [
        ("  der(x) = -x +;\n", 5, "syntax error"),
        ("  der(x) = -x;\n  when x < 0.5 then\n    reinit(x, 1);\n  end when;\n", 6, "'when'"),
        ("  der(x) = -pre(x);\n", 5, "'pre()'"),
        ("  der(x) = -x;\nalgorithm\n  y := x;\n", 6, "'algorithm'"),
        (
            "  for i in 1:2 loop\n    for j in 1:2 loop\n      A[i, j] = i*j;\n    end for;\n  end for;\n  der(x) = -x;\n",
            6,
            "'nested for'",
        ),
        ("  for i in 2:-1:1 loop\n    A[i, 1] = i;\n  end for;\n  der(x) = -x;\n", 5, "reverse"),
        ("  der(x) = -sum(A[i, 1] for i in 1:2);\n", 5, "reduction"),
    ],
)
def test_bad_model_names_file_line_and_construct(tmp_path, body, line, construct):
    src = (
        'model Bad "bad"\n  Real x(start = 1, fixed = true) "state";\n  Real y "alg";\n'
        "equation\n" + body + "end Bad;\n"
    )
    mo = _write(tmp_path, "Bad.mo", src)
    with pytest.raises(BuildError) as exc:
        build_fmu([mo], "Bad", tmp_path / "Bad.fmu")
    msg = str(exc.value)
    assert f"{mo}:{line}:" in msg and construct in msg, msg
    assert "\n" not in msg
    assert not (tmp_path / "Bad.fmu").exists()


def test_component_arrays_are_reported(tmp_path):
    _write(tmp_path, "Ok.mo", GOOD)
    mo = _write(tmp_path, "Arr.mo", 'model Arr "arr"\n  Ok parts[2] "two";\nend Arr;\n')
    with pytest.raises(BuildError, match=rf"{mo}:2: unsupported construct 'Ok parts\[...\]'"):
        build_fmu([tmp_path / "Ok.mo", mo], "Arr", tmp_path / "Arr.fmu")


def test_unbalanced_model_is_reported(tmp_path):
    mo = _write(
        tmp_path,
        "U.mo",
        'model U "u"\n  Real x(start = 1, fixed = true);\n  Real y;\nequation\n  der(x) = -x;\nend U;\n',
    )
    with pytest.raises(BuildError, match="U.mo: model U: pymoca could not translate it|unbalanced"):
        build_fmu([mo], "U", tmp_path / "U.fmu")


def _project(tmp_path: Path) -> tuple[Path, Path, Path]:
    """A scratch project: a copy of the converter's test models and a manifest with three FMUs."""
    mdir = tmp_path / "modelica"
    shutil.copytree(TEST_MODELS, mdir)
    manifest = _write(
        tmp_path,
        "manifest.toml",
        '[[fmu]]\nname = "Pendulum"\nmodel = "BuildTests.Pendulum"\n\n'
        '[[fmu]]\nname = "Decay"\nmodel = "BuildTests.Features.Decay"\nstep = 1e-3\n\n'
        '[[fmu]]\nname = "Oscillator"\nmodel = "BuildTests.Features.Oscillator"\n',
    )
    return mdir, manifest, tmp_path / "fmus"


def test_manifest_build_is_incremental(tmp_path):
    mdir, manifest, out = _project(tmp_path)
    first = build_all(manifest, mdir, out, verbose=False)
    assert set(first.values()) == {"built"}
    assert build_all(manifest, mdir, out, verbose=False) == dict.fromkeys(first, "up to date")
    # touching a component of the oscillator rebuilds it alone
    spring = mdir / "BuildTests" / "Features" / "Spring.mo"
    spring.write_text(spring.read_text().replace('= 1.0 "stiffness"', '= 1.5 "stiffness"'))
    third = build_all(manifest, mdir, out, verbose=False)
    assert third == {"Pendulum": "up to date", "Decay": "up to date", "Oscillator": "built"}
    # an FMU replaced by hand (stale or foreign) is rebuilt
    shutil.copy(out / "Decay.fmu", out / "Pendulum.fmu")
    fourth = build_all(manifest, mdir, out, verbose=False)
    assert fourth == {"Pendulum": "built", "Decay": "up to date", "Oscillator": "up to date"}


def test_failed_build_leaves_previous_fmus_untouched(tmp_path):
    mdir, manifest, out = _project(tmp_path)
    build_all(manifest, mdir, out, verbose=False)
    before = {p.name: p.read_bytes() for p in out.glob("*.fmu")}
    decay = mdir / "BuildTests" / "Features" / "Decay.mo"
    decay.write_text(decay.read_text().replace("der(x[i]) = -x[i]/tauc[i];", "der(x[i]) = -x[i]/;"))
    with pytest.raises(BuildError, match=r"Decay.mo:\d+: Modelica syntax error"):
        build_all(manifest, mdir, out, verbose=False)
    assert {p.name: p.read_bytes() for p in out.glob("*.fmu")} == before


def test_cli_reports_one_line_and_exit_code(tmp_path):
    mdir, manifest, out = _project(tmp_path)
    chain = mdir / "BuildTests" / "Chain.mo"
    chain.write_text(
        chain.read_text().replace("der(phi) = w;", "when phi[1] > 1 then\n  end when;\n  der(phi) = w;")
    )
    manifest.write_text(manifest.read_text() + '\n[[fmu]]\nname = "Chain"\nmodel = "BuildTests.Chain"\n')
    cmd = [
        sys.executable,
        "-m",
        "pyorchestrate",
        "build",
        "--manifest",
        str(manifest),
        "--modelica",
        str(mdir),
        "--out",
        str(out),
        "-q",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "Chain.mo:" in err[0] and "'when'" in err[0], proc.stderr
    # the others were built before the failure and are kept
    assert (out / "Pendulum.fmu").exists()


def test_manifest_errors(tmp_path):
    bad = _write(tmp_path, "m.toml", '[[fmu]]\nname = "X"\nmodel = "A.B"\nstep = -1\n')
    with pytest.raises(BuildError, match=r"m.toml: \[\[fmu\]\] #1 \(X\): 'step' must be a number > 0"):
        build_all(bad, TEST_MODELS, tmp_path / "o", verbose=False)
    missing = _write(tmp_path, "n.toml", '[[fmu]]\nname = "X"\nmodel = "BuildTests.Nope"\n')
    with pytest.raises(BuildError, match="model 'BuildTests.Nope' is not defined"):
        build_all(missing, TEST_MODELS, tmp_path / "o", verbose=False)
