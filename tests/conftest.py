"""Shared test helpers: build the converter's test models once per session; run a CS FMU through FMPy."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parent.parent
TEST_MODELS = Path(__file__).resolve().parent / "models"
FMU_DIR = ROOT / "fmus"


class CSRun:
    """One FMU extracted once, instantiated once; `simulate` resets between runs (as the master does)."""

    def __init__(self, fmu: Path, name: str = "inst"):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(fmu))
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate()
        self.fresh = True

    def start(self, params: dict[str, float] | None = None) -> None:
        if not self.fresh:
            self.slave.reset()
        self.fresh = False
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        if params:
            self.slave.setReal([self.vr[k] for k in params], list(params.values()))
        self.slave.exitInitializationMode()

    def get(self, names: list[str]) -> np.ndarray:
        return np.array(self.slave.getReal([self.vr[n] for n in names]))

    def set(self, values: dict[str, float]) -> None:
        self.slave.setReal([self.vr[k] for k in values], list(values.values()))

    def simulate(
        self,
        stop: float,
        step: float,
        outputs: list[str],
        params: dict[str, float] | None = None,
        inputs: Callable[[float], dict[str, float]] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fixed communication step; returns (time, outputs[n_steps + 1, n_outputs])."""
        self.start(params)
        n = int(round(stop / step))
        t = np.arange(n + 1) * step
        y = np.empty((n + 1, len(outputs)))
        out_vr = [self.vr[o] for o in outputs]
        for i in range(n):
            if inputs:
                self.set(inputs(t[i]))
            y[i] = self.slave.getReal(out_vr)
            self.slave.doStep(t[i], step)
        y[n] = self.slave.getReal(out_vr)
        return t, y

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory) -> Callable[[str], Path]:
    """Build a model from tests/models on first use; returns the FMU path."""
    from pyorchestrate.build import build_fmu
    from pyorchestrate.build.frontend import dependencies, find_sources

    out = tmp_path_factory.mktemp("test_fmus")
    sources = find_sources(TEST_MODELS)
    cache: dict[str, Path] = {}

    def get(model: str, step: float = 1e-4) -> Path:
        key = f"{model}@{step}"
        if key not in cache:
            ident = model.split(".")[-1]
            path = out / f"{ident}_{len(cache)}.fmu"
            build_fmu(dependencies(sources, model), model, path, ident=ident, step=step)
            cache[key] = path
        return cache[key]

    return get


def project_fmu(name: str) -> Path:
    """A project FMU built by `make fmus`; skip with the reason when it is missing."""
    path = FMU_DIR / f"{name}.fmu"
    if not path.exists():
        pytest.skip(f"{path} not built (run `make fmus`)")
    return path


def copy_system(tmp_path: Path, name: str = "normal") -> Path:
    """systems/NAME.ssd and its .ssv files in tmp_path/systems, the FMUs reached as ../fmus."""
    sysdir = tmp_path / "systems"
    sysdir.mkdir()
    for f in (ROOT / "systems").glob(f"{name}*"):
        shutil.copy(f, sysdir / f.name)
    (tmp_path / "fmus").symlink_to(FMU_DIR)
    return sysdir / f"{name}.ssd"


def one_line_error(capsys: pytest.CaptureFixture, argv: list[str], rc: int = 2) -> str:
    """Run the CLI: it must exit `rc` with exactly one `error: ` line (notes aside) and no traceback;
    returns that line with its newline (the stderr shown on failure clipped: errors can quote huge input)."""
    from pyorchestrate.cli import main

    got = main(argv)
    err = capsys.readouterr().err
    assert got == rc, err[:2000]
    lines = [ln for ln in err.splitlines() if not ln.startswith("note: ")]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err[:2000]
    return lines[0] + "\n"
