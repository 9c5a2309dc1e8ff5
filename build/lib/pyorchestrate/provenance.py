"""Versions of Python and of the packages results depend on: one function for every file that records them
(run summaries, optimisation results, reports)."""

from __future__ import annotations

import importlib.metadata
import platform

VERSION_PACKAGES = ("pyorchestrate", "fmpy", "pymoca", "casadi", "pymoo", "numpy", "scipy", "matplotlib")


def versions() -> dict[str, str]:
    """Python, the platform and the installed versions of VERSION_PACKAGES."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in VERSION_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
