"""Every FMU of fmus/manifest.toml validates with FMPy and reproduces its shipped reference result.

fmus/reference/<Name>.csv holds a short standard simulation (scenarios in tests/make_reference_csvs.py).
A fresh run must match it within |difference| <= 1e-6 * (1 + max |column|) per column: tight enough to
catch any change of the physics, loose enough for round-off from another compiler or CasADi ordering.
Regenerate after an intended model change with `.venv/bin/python tests/make_reference_csvs.py`.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from make_reference_csvs import FMU_DIR, MODEL_NAMES, fmu_path, read_reference, reference_path, run_scenario

TOLERANCE = 1e-6


def test_manifest_lists_every_model_fmu() -> None:
    """The build manifest has exactly one entry per model FMU, with the default step of the contract."""
    data = tomllib.loads((FMU_DIR / "manifest.toml").read_text(encoding="utf-8"))
    entries = {e["name"]: e for e in data["fmu"]}
    assert set(MODEL_NAMES) <= set(entries)
    for name in MODEL_NAMES:
        assert entries[name]["model"].startswith("ProstheticRunning.")
        assert entries[name]["step"] == 1e-4


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_fmu_validates(name: str) -> None:
    """fmpy.validation.validate_fmu reports no problems."""
    if not fmu_path(name).exists():
        pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    assert validate_fmu(str(fmu_path(name))) == []


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_fmu_reproduces_reference_csv(name: str) -> None:
    """A fresh standard run equals fmus/reference/<name>.csv within the tolerance band."""
    if not fmu_path(name).exists():
        pytest.skip(f"fmus/{name}.fmu is missing: run `make fmus`")
    assert reference_path(name).exists(), f"{reference_path(name)} is missing"
    ref_cols, ref = read_reference(name)
    cols, data = run_scenario(name)
    assert cols == ref_cols
    assert data.shape == ref.shape
    for k, col in enumerate(cols):
        band = TOLERANCE * (1.0 + np.max(np.abs(ref[:, k])))
        err = np.max(np.abs(data[:, k] - ref[:, k]))
        assert err <= band, f"{name}: column {col} differs by {err:.3g} (band {band:.3g})"
