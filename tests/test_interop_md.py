"""modelDescription quality of every FMU (issue 7): author, version,
generationTool, descriptions, units, capability flags; a GUID that is stable
across rebuilds of identical sources and changes when a source changes."""
from __future__ import annotations

import shutil
import sys
import zipfile
from xml.etree import ElementTree as ET

import pytest

import quadfmu.build as build
from interop_support import SCRIPTS, fmu_path


def _md(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("script", SCRIPTS)
def test_model_description_complete(fmu_dir, script):
    path = fmu_path(fmu_dir, script)
    root = _md(path)
    for attr in ("author", "version", "generationTool", "description", "guid"):
        assert root.get(attr), f"{path.name}: no {attr}"
    assert "quadfmu" in root.get("generationTool")
    cs = root.find("CoSimulation").attrib
    assert cs["canHandleVariableCommunicationStepSize"] == "true"
    assert cs["canGetAndSetFMUstate"] == "true"  # tests/test_interop_state.py shows it works
    assert cs.get("canSerializeFMUstate", "false") == "false"
    units = {u.get("name") for u in root.iter("Unit")}
    for sv in root.iter("ScalarVariable"):
        assert (sv.get("description") or "").strip(), f"{path.name}: {sv.get('name')} has no description"
        real = sv.find("Real")
        if real is not None and real.get("unit"):
            assert real.get("unit") in units, f"{path.name}: {sv.get('name')}: undefined unit"
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    mid = cs["modelIdentifier"]
    assert {f"binaries/linux64/{mid}.so", f"binaries/linux64/{build.CORE_BINARY}"} <= names


def _guid(out_dir):
    (fmu,) = out_dir.glob("*.fmu")
    return _md(fmu).get("guid")


def test_guid_stable_for_identical_sources_and_changes_with_a_source(tmp_path, monkeypatch):
    repo = tmp_path / "repo"
    for folder in ("fmus", *build.BUNDLED_PACKAGES):
        shutil.copytree(build.REPO / folder, repo / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(build, "REPO", repo)
    monkeypatch.setattr(build, "FMU_SOURCES", repo / "fmus")
    monkeypatch.setattr(build, "NATIVE_SOURCE", repo / "fmus" / "native" / "quadfmu_pyboot.c")
    monkeypatch.setattr(build, "fmu_scripts", lambda: [repo / "fmus" / "quadrotor_plant_fmu.py"])
    monkeypatch.setattr(sys, "path", list(sys.path))  # _model_class adds the copy's fmus/
    build.build_all(tmp_path / "a", force=True, verbose=False)
    build.build_all(tmp_path / "b", force=True, verbose=False)
    assert _guid(tmp_path / "a") == _guid(tmp_path / "b")
    with open(repo / "plant" / "quadrotor.py", "a") as f:
        f.write("\n# a changed model source\n")
    build.build_all(tmp_path / "c", force=True, verbose=False)
    assert _guid(tmp_path / "c") != _guid(tmp_path / "a")
