"""The package list for setuptools (everything else is in pyproject.toml): every pyorchestrate package, found,
plus the top-level folders modelica/, systems/, scenarios/ and fmus/, which stay where they are in the
checkout and ship inside the package as pyorchestrate.<folder> (pyorchestrate.resources finds them).
Their sub-folders (modelica/ProstheticRunning/..., fmus/reference) and the package's own data folders
(build/c, data/datasets) are listed as packages too: setuptools
warns about every data folder it would ship without it being a listed package."""

from pathlib import Path

from setuptools import find_namespace_packages, setup

HERE = Path(__file__).resolve().parent
DATA_FOLDERS = ("modelica", "systems", "scenarios", "fmus")
#: folders never shipped (build trees, caches)
SKIP = {"__pycache__", "build", "work"}


def data_packages(folder: str) -> list[str]:
    """pyorchestrate.<folder> and one dotted package per sub-folder of it that holds files."""
    root = HERE / folder
    names = [f"pyorchestrate.{folder}"]
    for sub in sorted(p for p in root.rglob("*") if p.is_dir()):
        rel = sub.relative_to(root)
        if SKIP.isdisjoint(rel.parts) and all(part.isidentifier() for part in rel.parts):
            names.append(".".join(("pyorchestrate", folder, *rel.parts)))
    return names


setup(
    packages=find_namespace_packages(include=["pyorchestrate", "pyorchestrate.*"], exclude=["*.__pycache__"])
    + [name for d in DATA_FOLDERS for name in data_packages(d)],
    package_dir={f"pyorchestrate.{d}": d for d in DATA_FOLDERS},
)
