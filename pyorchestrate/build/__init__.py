"""Modelica -> FMI 2.0 FMU builder: pymoca front end, causalisation, C emitter, generic FMI wrapper, gcc.

`build_fmu` and `build_all` are loaded on first use: the command line registers `build` on every start,
and importing the compiler (pymoca, CasADi) there would cost every other command a fifth of a second."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pyorchestrate.build.fmu import build_fmu
    from pyorchestrate.build.manifest import build_all

__all__ = ["build_fmu", "build_all"]


def __getattr__(name: str):  # noqa: ANN202 - the two public functions, imported when first asked for
    if name == "build_fmu":
        from pyorchestrate.build.fmu import build_fmu

        return build_fmu
    if name == "build_all":
        from pyorchestrate.build.manifest import build_all

        return build_all
    raise AttributeError(f"module 'pyorchestrate.build' has no attribute {name!r}")
