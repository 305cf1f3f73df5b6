"""modelDescription quality of every FMU: author, version,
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
    assert cs["canGetAndSetFMUstate"] == "true"  # tests/fmus/test_interop_state.py shows it works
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


def _variables(root):
    out = []
    for sv in root.iter("ScalarVariable"):
        (typed,) = list(sv)
        out.append((sv.get("name"), sv.get("valueReference"), typed.tag, sv.get("causality"),
                    sv.get("variability"), typed.get("unit"), typed.get("start")))
    return out


@pytest.mark.parametrize("script", SCRIPTS)
def test_model_description_is_the_shared_generators(fmu_dir, script):
    """One generator (quadfmu.model_description) for both flavours: the pythonfmu FMU
    has a DefaultExperiment, output dependencies per FEEDTHROUGH, discrete variability for the
    outputs of sampled models, the start values' types; where a native twin is built, its
    variables are the same, attribute for attribute."""
    from quadfmu.build import _model_class, fmu_scripts
    from quadfmu.model_description import describe

    path = fmu_path(fmu_dir, script)
    root = _md(path)
    info = describe(_model_class(next(p for p in fmu_scripts() if p.stem == script)))
    exp = root.find("DefaultExperiment")
    assert exp is not None and float(exp.get("stepSize")) > 0, path.name
    outputs = [v for v in info.variables if v.causality == "output"]
    unknowns = root.find("ModelStructure").find("Outputs").findall("Unknown")
    assert [int(u.get("index")) for u in unknowns] == [v.vr + 1 for v in outputs]
    inputs = " ".join(str(v.vr + 1) for v in info.variables if v.causality == "input")
    assert {u.get("dependencies") for u in unknowns} == {inputs if info.feedthrough else ""}, path.name
    sampled = bool(getattr(_model_class(next(p for p in fmu_scripts() if p.stem == script)), "SAMPLED"))
    assert {v[4] for v in _variables(root) if v[3] == "output"} == {"discrete" if sampled else "continuous"}
    assert [(v[0], int(v[1]), v[2]) for v in _variables(root)] == [(v.name, v.vr, v.type) for v in info.variables]
    native = fmu_dir / "native" / path.name
    if native.exists():
        assert _variables(_md(native)) == _variables(root), f"{path.name}: the flavours' variables differ"


def test_integer_and_boolean_starts_register_integer_and_boolean_variables():
    """A table row's FMI type follows its start value (int -> Integer, bool -> Boolean) in the
    adapter base as in quadfmu.model_description, so a switch, seed or code declared with an
    integer start is an Integer variable in both flavours (the build checks the agreement)."""
    sys.path.insert(0, str(build.FMU_SOURCES))
    from quadfmu_slave import ModelSlave

    from quadfmu.model_description import describe

    class Typed(ModelSlave):
        SAMPLED = True
        PARAMETERS = (("seed", "1", "an integer", 7), ("on", "1", "a switch", True), ("gain", "1", "a real", 0.5))
        INPUTS = (("u", "m", "input", 0.0),)
        OUTPUTS = (("y", "m", "output", 0.0), ("code", "1", "an integer output", 0))

        def step(self, t, dt):
            self.y = self.gain * self.u
            self.code = self.seed + int(self.on)

    s = Typed(instance_name="typed")
    registered = [(v.name, type(v).__name__, v.variability.name) for v in s.vars.values()]
    assert registered == [(v.name, v.type, v.variability) for v in describe(Typed).variables]
    assert [r[1] for r in registered] == ["Integer", "Boolean", "Real", "Real", "Real", "Integer"]
    s.set_integer([0], [11])
    s.set_boolean([1], [False])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1)
    assert s.get_integer([5]) == [11] and s.get_boolean([1]) == [False] and s.get_real([2]) == [0.5]


def test_a_rebuild_replaces_each_fmu_in_one_step(tmp_path, monkeypatch):
    """`quadfmu build` never leaves a half-written FMU where a running process may open it: each
    pythonfmu FMU is made and post-processed in a staging folder beside it and moved into place
    with one os.replace (the native ones are written to a temporary file and replaced too).
    A reader opening the FMUs all through a forced rebuild always finds a complete archive."""
    import threading

    monkeypatch.setattr(build, "fmu_scripts", lambda: [build.FMU_SOURCES / "faults_fmu.py"])
    out = tmp_path / "fmus"
    build.build_all(out, verbose=False)
    targets = [out / "Faults.fmu", out / "native" / "Faults.fmu", out / "native" / "fmi3" / "Faults.fmu"]
    old = targets[0].read_bytes()
    untouched = []
    install = build._install_wrapper

    def last_step(fmu, *args):   # the final rewrite of the pythonfmu FMU: the old file still in place
        install(fmu, *args)
        untouched.append(fmu.parent != out and targets[0].read_bytes() == old)

    monkeypatch.setattr(build, "_install_wrapper", last_step)
    stop, bad, reads = threading.Event(), [], []

    def reader():
        while not stop.is_set():
            for p in targets:
                try:
                    with zipfile.ZipFile(p) as z:
                        assert z.testzip() is None and z.read("modelDescription.xml")
                    reads.append(p)
                except Exception as err:  # noqa: BLE001 - what a concurrent host would hit
                    bad.append(f"{p.name}: {err!r}")

    th = threading.Thread(target=reader)
    th.start()
    try:
        build.build_all(out, force=True, verbose=False)
    finally:
        stop.set()
        th.join()
    assert untouched == [True] and not bad and reads, (untouched, bad[:3])
    leftovers = [p.name for p in out.rglob("*") if p.name.startswith(".building-") or p.suffix == ".tmp"]
    assert not leftovers, leftovers
