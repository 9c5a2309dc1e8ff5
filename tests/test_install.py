"""The installed package, away from the checkout: `pip install .` into a throwaway venv, then every command
of the README's "Using it" from an empty folder (no modelica/, systems/, fmus/ there).

Slow (a venv, a wheel build, the FMU build): deselected by default, run by `make install-test` (CI runs it
once, after `make test`). Dependencies come from pip's cache when it has them (constraints.txt pins them).
"""

from __future__ import annotations

import os
import subprocess
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.install

README_SNIPPET = """
from pyorchestrate.running import Simulation
sim = Simulation("systems/amputee_right.ssd")
res = sim.run(0.3, 1e-3)
print("snippet", res.summary["status"], len(res["body.q[2]"]))
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("install")
    env_dir = base / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, "-c", str(ROOT / "constraints.txt"), str(ROOT)], check=True, timeout=900)
    work = base / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYORCHESTRATE_FMU_DIR")}
    env["XDG_CACHE_HOME"] = str(base / "cache")

    def run(*args: str, check: bool = True) -> subprocess.CompletedProcess:
        proc = subprocess.run(
            [str(env_dir / "bin" / args[0]), *args[1:]], cwd=work, env=env, capture_output=True, text=True
        )
        if check and proc.returncode != 0:
            raise AssertionError(f"{args} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
        return proc

    return run, work, py


def test_installed_package_runs_from_an_empty_folder(installed):
    run, work, _ = installed
    version = run("pyorchestrate", "--version").stdout.strip()
    assert version == "pyorchestrate 0.1.0"
    # the package is not imported from the checkout
    where = run(
        "python",
        "-c",
        "import pyorchestrate, pyorchestrate.resources as r; "
        "print(pyorchestrate.__file__); print(r.checkout_root())",
    ).stdout.split()
    assert str(ROOT) not in where[0] and where[1] == "None"
    out = run("pyorchestrate", "build", "Body", "-q").stdout
    assert "1 built" in out
    fmu_dir = Path(
        run("python", "-c", "import pyorchestrate.resources as r; print(r.fmu_dir())").stdout.strip()
    )
    assert (fmu_dir / "Body.fmu").is_file() and not (work / "fmus").exists()
    # into the user cache, never into site-packages (so `pip uninstall` leaves no FMU behind)
    pkg = Path(run("python", "-c", "import pyorchestrate.resources as r; print(r.PACKAGE)").stdout.strip())
    assert fmu_dir.is_relative_to(work.parent / "cache") and not list((pkg / "fmus").glob("*.fmu"))
    # demo builds the units it still lacks, then runs both systems
    demo = run("pyorchestrate", "demo", "--out", "d", "--stop", "0.5")
    assert (work / "d" / "normal" / "result.csv").is_file()
    assert (work / "d" / "amputee" / "summary.json").is_file(), demo.stdout
    run("pyorchestrate", "run", "systems/normal.ssd", "--stop", "0.2", "--no-figures", "--out", "r")
    assert (work / "r" / "result.csv").is_file()
    # .ssp out and in
    run("pyorchestrate", "export", "normal", "--out", "exp")
    run("pyorchestrate", "run", "exp/normal.ssp", "--stop", "0.2", "--no-figures", "--out", "r_ssp")
    assert (work / "r_ssp" / "summary.json").is_file()
    # the README's Python snippet, as written
    snippet = run("python", "-c", README_SNIPPET).stdout
    assert "snippet completed" in snippet
    # a shipped scenario by its checkout path, and its system
    sc = run(
        "python",
        "-c",
        "from pyorchestrate.optimize.scenario import load_scenario; "
        "s = load_scenario('scenarios/sach.toml'); print(s.system.is_file())",
    ).stdout
    assert sc.strip() == "True"
    missing = run("pyorchestrate", "run", "systems/nope.ssd", "--out", "x", check=False)
    assert missing.returncode == 2 and "nope.ssd" in missing.stderr
    # `build --clean` empties the cache of what the build wrote
    assert "removed" in run("pyorchestrate", "build", "--clean").stdout
    assert not list(fmu_dir.glob("*.fmu"))
