"""Compile the generated C with the generic wrapper and zip an FMU; the target file is replaced atomically,
so a failed build leaves a previously built FMU untouched."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from importlib import resources
from pathlib import Path

import casadi
import pymoca

from pyorchestrate.build import causalize, emit, frontend, second_order
from pyorchestrate.errors import BuildError

# -Wno-type-limits: with NX == 0 the generic value-reference range checks compare against 0
CFLAGS = [
    "-O2",
    "-std=c99",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wno-type-limits",
]
# CasADi's generated code has unused-parameter patterns; everything else stays an error
MODEL_CFLAGS = [
    "-Wno-unused-parameter",
    "-Wno-unused-function",
    "-Wno-unused-variable",
    "-Wno-unused-but-set-variable",
]
RESIDUAL_LIMIT = 1e-9


#: the generic wrapper: FMI glue (fmi2cs.c) and the integrators it calls (solvers.c, solvers.h)
WRAPPER_FILES = ("fmi2cs.c", "solvers.c", "solvers.h")


def wrapper_source(name: str = "fmi2cs.c") -> Path:
    return Path(str(resources.files("pyorchestrate.build") / "c" / name))


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_shared(srcdir: Path, sources: list[str], out_so: Path, cc: str = "gcc") -> list[str]:
    # run in srcdir with relative source names: the temporary folder's name must not end up in the binary
    # (the symbol table records each source file as given), so the same sources give the same .so
    cmd = [cc, *CFLAGS, *MODEL_CFLAGS, "-I", str(fmi_headers()), "-I", "."]
    cmd += list(sources) + ["-o", str(Path(out_so).resolve()), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=srcdir)
    if proc.returncode != 0:
        first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr.strip()[:300])
        raise BuildError(f"{out_so.name}: C compilation failed: {first}")
    return cmd


def converter_hash() -> str:
    """sha256 of the converter: its Python files, the C wrapper and the pymoca/casadi versions."""
    h = hashlib.sha256()
    here = Path(__file__).parent
    for p in sorted(here.glob("*.py")) + sorted((here / "c").glob("*.[ch]")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(f"pymoca {pymoca.__version__} casadi {casadi.__version__}".encode())
    return h.hexdigest()


#: fixed timestamp of every member of a built FMU (the earliest a zip can store), so the archive is a
#: function of its contents
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def model_guid(
    sources: list[frontend.SourceFile],
    model_name: str,
    ident: str,
    step: float,
    stop_time: float,
    dense_jacobian: bool = False,
) -> str:
    """A GUID that is a function of what the FMU is built from: the Modelica sources, the model, the build
    settings and the converter (its Python files, C wrapper, pymoca/casadi versions). The same inputs give
    the same GUID, hence the same FMU file and the same evaluation-cache key."""
    h = hashlib.sha256(converter_hash().encode())
    h.update(repr((model_name, ident, float(step), float(stop_time))).encode())
    if dense_jacobian:
        h.update(b"dense Jacobian")
    for src in sorted(sources, key=lambda s: s.path.name):
        h.update(src.path.name.encode() + b"\0" + src.text.encode() + b"\0")
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pyorchestrate:" + h.hexdigest())) + "}"


def write_zip(work: Path, target: Path) -> None:
    """Zip the folder `work` into `target`: members sorted by path, fixed timestamps and permissions."""
    members = sorted(p for p in work.rglob("*") if p.is_file())
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
        for full in members:
            info = zipfile.ZipInfo(full.relative_to(work).as_posix(), date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if full.suffix == ".so" else 0o644) << 16
            zf.writestr(info, full.read_bytes())


def build_fmu(
    mo_files: list[Path | str] | list[frontend.SourceFile],
    model_name: str,
    fmu_path: Path | str,
    ident: str | None = None,
    step: float = 1e-4,
    stop_time: float = 1.0,
    verbose: bool = False,
    dense_jacobian: bool = False,
) -> causalize.Ode:
    """Modelica model -> FMI 2.0 CS/ME FMU at fmu_path. Raises BuildError (file, line, construct).

    A second-order model (build.second_order) gets the wrapper's mass-matrix path for its Rosenbrock steps
    unless dense_jacobian (the dense Jacobian of the solved ODE, as every other model has)."""
    ident = ident or model_name.split(".")[-1]
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", ident) or "__" in ident:
        raise BuildError(f"model identifier must be a C identifier without '__': {ident!r}")
    if not step > 0:
        raise BuildError(f"{model_name}: internal step must be > 0, got {step}")
    sources = [s if isinstance(s, frontend.SourceFile) else frontend.read_source(Path(s)) for s in mo_files]
    flat = frontend.load_model(sources, model_name)
    ode = causalize.to_ode(flat)
    err = causalize.self_check(ode)
    so = None if dense_jacobian else second_order.detect(ode)
    if verbose:
        print(
            f"  {model_name}: {ode.x.numel()} states, {ode.u.numel()} inputs, "
            f"{ode.y.numel() + len(ode.state_outputs)} outputs, {ode.p.numel()} parameters, "
            f"largest BTF block {max(ode.blocks, default=0)}, relative DAE residual {err:.2g}"
            + (f", second order ({len(so.v_idx)} x {len(so.v_idx)} mass matrix)" if so else "")
        )
    if err > RESIDUAL_LIMIT:
        raise BuildError(
            f"{model_name}: causalised ODE does not satisfy the DAE (relative residual {err:.3g})"
        )
    fmu_path = Path(fmu_path)
    guid = model_guid(sources, model_name, ident, step, stop_time, dense_jacobian)
    with tempfile.TemporaryDirectory(prefix=f"pyorch_{os.getpid()}_build_") as tmp:  # swept after kill -9
        work = Path(tmp)
        srcdir = work / "sources"
        bindir = work / "binaries" / "linux64"
        srcdir.mkdir(parents=True)
        bindir.mkdir(parents=True)
        for name in WRAPPER_FILES:
            shutil.copy(wrapper_source(name), srcdir / name)
        c_files = emit.write_c(ode, ident, srcdir, guid, step, so)
        sources_listed = c_files
        (work / "modelDescription.xml").write_text(
            emit.model_description(ode, ident, guid, step, sources_listed, stop_time), encoding="utf-8"
        )
        compile_shared(srcdir, c_files, bindir / f"{ident}.so")
        fmu_path.parent.mkdir(parents=True, exist_ok=True)
        part = fmu_path.with_name(fmu_path.name + ".part")
        write_zip(work, part)
        os.replace(part, fmu_path)
    return ode
