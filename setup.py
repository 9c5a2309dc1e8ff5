"""The package list for setuptools (everything else is in pyproject.toml): every pyorchestrate package, found,
plus the top-level folders modelica/, systems/, scenarios/ and fmus/, which stay where they are in the
checkout and ship inside the package as pyorchestrate.<folder> (pyorchestrate.resources finds them)."""

from setuptools import find_packages, setup

DATA_FOLDERS = ("modelica", "systems", "scenarios", "fmus")

setup(
    packages=find_packages(include=["pyorchestrate", "pyorchestrate.*"])
    + [f"pyorchestrate.{d}" for d in DATA_FOLDERS],
    package_dir={f"pyorchestrate.{d}": d for d in DATA_FOLDERS},
)
