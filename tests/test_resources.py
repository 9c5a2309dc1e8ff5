"""pyorchestrate.resources: one place that finds the shipped files (checkout or installed) and the FMUs,
and the names users give for shipped systems and scenarios."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pyorchestrate import resources
from pyorchestrate.cosim.system import System
from pyorchestrate.optimize.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_in_a_checkout_the_top_level_folders_are_used():
    assert resources.checkout_root() == ROOT
    for kind in resources.KINDS:
        assert resources.shipped(kind) == ROOT / kind
    assert resources.manifest() == ROOT / "fmus" / "manifest.toml"
    assert resources.reference_dir().is_dir()


def test_fmu_dir_env_checkout_package_and_user_cache(monkeypatch, tmp_path):
    monkeypatch.delenv(resources.FMU_DIR_ENV, raising=False)
    assert resources.fmu_dir() == ROOT / "fmus"
    monkeypatch.setenv(resources.FMU_DIR_ENV, str(tmp_path / "mine"))
    assert resources.fmu_dir() == tmp_path / "mine"
    monkeypatch.delenv(resources.FMU_DIR_ENV)
    # installed: the user cache, never site-packages (even a writable one)
    monkeypatch.setattr(resources, "checkout_root", lambda: None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert resources.fmu_dir() == tmp_path / "cache" / "pyorchestrate" / "fmus"
    # a prebuilt FMU the package ships is found when the cache has none of that name
    monkeypatch.setattr(resources, "PACKAGE", tmp_path / "pkg")
    (tmp_path / "pkg" / "fmus").mkdir(parents=True)
    (tmp_path / "pkg" / "fmus" / "Body.fmu").write_bytes(b"prebuilt")
    assert resources.fmu("Body") == tmp_path / "pkg" / "fmus" / "Body.fmu"
    (tmp_path / "cache" / "pyorchestrate" / "fmus").mkdir(parents=True)
    (tmp_path / "cache" / "pyorchestrate" / "fmus" / "Body.fmu").write_bytes(b"built")
    assert resources.fmu("Body") == tmp_path / "cache" / "pyorchestrate" / "fmus" / "Body.fmu"
    assert resources.fmu("LockUnit") == tmp_path / "cache" / "pyorchestrate" / "fmus" / "LockUnit.fmu"


def test_build_clean_empties_the_fmu_folder_of_what_the_build_wrote_only(tmp_path, capsys):
    from pyorchestrate.cli import main

    folder = tmp_path / "fmus"
    folder.mkdir()
    for name in ("Body", "LockUnit"):
        (folder / f"{name}.fmu").write_bytes(b"x")
    (folder / ".stamps.json").write_text('{"Body": [1, 2], "LockUnit": [3, 4]}')
    (folder / "mine.fmu").write_bytes(b"keep")  # not the manifest's: stays
    assert main(["build", "--clean", "LockUnit", "--out", str(folder)]) == 0
    assert not (folder / "LockUnit.fmu").exists() and (folder / "Body.fmu").is_file()
    assert "LockUnit" not in (folder / ".stamps.json").read_text()
    assert main(["build", "--clean", "--out", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["mine.fmu"]
    assert "1 FMU(s) removed" in capsys.readouterr().out
    assert main(["build", "--clean", "Bdy", "--out", str(folder)]) == 2
    assert "no FMU named 'Bdy'" in capsys.readouterr().err


@pytest.mark.parametrize("given", ["systems/normal.ssd", "normal.ssd", "normal"])
def test_a_shipped_system_is_found_from_any_folder(given, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resources.find_system(given) == ROOT / "systems" / "normal.ssd"
    assert System.load(given).path == ROOT / "systems" / "normal.ssd"


def test_a_local_file_wins_and_an_unknown_name_is_reported_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "systems").mkdir()
    local = tmp_path / "systems" / "normal.ssd"
    shutil.copy(ROOT / "systems" / "normal.ssd", local)
    assert resources.find_system("systems/normal.ssd") == Path("systems/normal.ssd")
    assert resources.find_system("systems/nope.ssd") == Path("systems/nope.ssd")
    assert resources.find_scenario("sach") == ROOT / "scenarios" / "sach.toml"
    assert load_scenario("scenarios/sach.toml").system == ROOT / "systems" / "amputee_right.ssd"


def test_ssd_fmu_sources_resolve_to_wherever_the_fmus_were_built(tmp_path, monkeypatch):
    """A shipped .ssd says ../fmus/Body.fmu; copied elsewhere (or installed with FMUs in the user cache) the
    component still means the project's Body FMU in fmu_dir()."""
    built = tmp_path / "built"
    monkeypatch.setenv(resources.FMU_DIR_ENV, str(built))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for f in (ROOT / "systems").glob("normal*"):
        shutil.copy(f, elsewhere / f.name)
    system = System.load(elsewhere / "normal.ssd")
    assert system.components["body"].path == built / "Body.fmu"
    # a source that exists relative to the .ssd is used as it is
    (elsewhere.parent / "fmus").mkdir()
    (elsewhere.parent / "fmus" / "Body.fmu").write_bytes(b"")
    assert (
        System.load(elsewhere / "normal.ssd").components["body"].path
        == elsewhere.parent / "fmus" / "Body.fmu"
    )


def test_the_shipped_folders_are_mapped_into_the_package():
    """setup.py maps exactly the folders resources knows into pyorchestrate.<folder> (the wheel's content
    is checked by tests/test_install.py)."""
    import ast

    tree = ast.parse((ROOT / "setup.py").read_text())
    folders = next(
        ast.literal_eval(n.value)
        for n in ast.walk(tree)
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "DATA_FOLDERS"
    )
    assert tuple(folders) == resources.KINDS
    assert all((ROOT / k).is_dir() for k in folders)


def test_the_core_takes_paths_literally_unless_resources_registers(tmp_path, monkeypatch):
    """pyorchestrate.cosim knows nothing of the project's folders: without the resolvers that
    pyorchestrate.resources registers, a shipped name is just a missing file."""
    from pyorchestrate.cosim import paths
    from pyorchestrate.errors import UserError

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(paths, "_find_system", None)
    monkeypatch.setattr(paths, "_locate_fmu", None)
    with pytest.raises(UserError, match="normal.ssd"):
        System.load("systems/normal.ssd")
    monkeypatch.undo()
    monkeypatch.chdir(tmp_path)
    assert System.load("systems/normal.ssd").path == ROOT / "systems" / "normal.ssd"
