"""The data reference (Hamner & Delp via pyorchestrate.data), cached per speed."""

from __future__ import annotations

import functools
import warnings

from pyorchestrate.data.reference import Reference, reference_for_speed


@functools.lru_cache(maxsize=16)
def data_reference(speed: float) -> Reference:
    """reference_for_speed(speed) once per process (extrapolation warnings are kept in ref.warnings)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return reference_for_speed(float(speed))
