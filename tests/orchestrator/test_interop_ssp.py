"""SSP export and run: `quadfmu export-ssp` writes an SSP 1.0 archive, `quadfmu run system.ssp`
runs it; scenario -> SSP -> run gives the scenario's CSVs byte for byte; bad archives fail
before instantiation with exit code 2 and a message naming the element."""
from __future__ import annotations

import filecmp
import json
import re
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from orchestrator import load_scenario, run_scenario
from orchestrator.ssp import LEGACY_ANNOTATIONS, NS, OSP_ANNOTATION, OWN_ANNOTATION, read_ssp, write_ssp
from orchestrator.ssp_format import SSC_TYPE
from quadfmu.cli import main

ROOT = Path(__file__).resolve().parents[2]
# mixed rates (250 / 150 / 200 Hz), a continuous plant, a delayed link with seeded jitter,
# stop conditions, a record list: everything the project's annotation has to carry
FLIGHT = ROOT / "scenarios" / "flight_test_smc.toml"
SHORT = {"stop": 1.5}


def q(tag: str) -> str:
    p, local = tag.split(":")
    return f"{{{NS[p]}}}{local}"


def rewrite(src: Path, dst: Path, replace: dict) -> Path:
    """Copy an archive, replacing members ({name: bytes}, None removes it)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if item.filename in replace:
                if replace[item.filename] is not None:
                    zout.writestr(item.filename, replace[item.filename])
            else:
                zout.writestr(item, zin.read(item.filename))
    return dst


@pytest.fixture(scope="module")
def flight_ssp(fmu_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ssp") / "flight.ssp"
    assert main(["export-ssp", str(FLIGHT), "-o", str(out), "--set", "stop=1.5"]) == 0
    return out


def test_export_warns_and_names_what_went_into_the_project_annotation(fmu_dir, tmp_path, capsys):
    out = tmp_path / "system.ssp"
    assert main(["export-ssp", str(FLIGHT), "-o", str(out), "--set", "stop=1.5"]) == 0
    err = capsys.readouterr().err
    assert f'type="{OWN_ANNOTATION}"' in err
    for what in ("mixed rates (traj 200 Hz, mocap 250 Hz, attitude 150 Hz", "continuous instance plant",
                 "delay 1/50 s and jitter 1/100 s on connections[2] (mocap -> ctrl, 6 variables)",
                 "seed 1", "stop condition 'plant.z > -0.01'", "algorithm gauss-seidel",
                 "record list of plant", "not a whole number of nanoseconds (attitude"):
        assert what in err, what
    # a scenario SSP expresses exactly: no warning
    toml = tmp_path / "plain.toml"
    toml.write_text(f'stop = 1.0\nalgorithm = "jacobi"\n[instances.traj]\nfmu = "{fmu_dir}/Trajectory.fmu"\n'
                    'rate = 200\nparameters = { hover_altitude = 2.0 }\n')
    assert main(["export-ssp", str(toml), "-o", str(tmp_path / "plain.ssp")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_the_system_structure(flight_ssp):
    scen = load_scenario(FLIGHT, SHORT)
    with zipfile.ZipFile(flight_ssp) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        raw_ssd = z.read("SystemStructure.ssd").decode()
    assert root.tag == q("ssd:SystemStructureDescription") and root.get("version") == "1.0"
    # libcosim's parser matches the literal prefixes
    for prefix in ("ssd:System ", "ssd:Component ", "ssc:Real", "ssv:Real", "osp:StepSizeHint",
                   "osp:FixedStepAlgorithm"):
        assert f"<{prefix}" in raw_ssd, prefix
    comps = {c.get("name"): c for c in root.find(q("ssd:System")).find(q("ssd:Elements"))}
    assert set(comps) == set(scen.instances)
    units = {u.get("name") for u in root.find(q("ssd:Units"))}
    for name, inst in scen.instances.items():
        c = comps[name]
        assert c.get("type") == "application/x-fmu-sharedlibrary"
        assert c.get("source") == f"resources/{inst.fmu.path.name}" and c.get("source") in names
        conns = {k.get("name"): k for k in c.find(q("ssd:Connectors"))}
        ios = {v.name: v for v in inst.fmu.variables.values() if v.causality in ("input", "output")}
        assert set(conns) == set(ios)
        for vname, k in conns.items():
            assert k.get("kind") == ios[vname].causality
            typed = k.find(q(f"ssc:{SSC_TYPE[ios[vname].type]}"))   # the sensor's valid: ssc:Boolean
            assert typed is not None and len(k) == 1, vname
            if ios[vname].type == "Real":
                assert typed.get("unit") == ios[vname].unit
                assert typed.get("unit") is None or typed.get("unit") in units
        params = {}
        pb = c.find(q("ssd:ParameterBindings"))
        if pb is not None:
            for p in pb.iter(q("ssv:Parameter")):
                params[p.get("name")] = p[0].get("value")
        assert params == {k: repr(float(v)) if inst.fmu.variables[k].type == "Real" else str(v).lower()
                          for k, v in inst.parameters.items()}
        hint = c.find(f"{q('ssd:Annotations')}/{q('ssc:Annotation')}[@type='{OSP_ANNOTATION}']/"
                      f"{q('osp:StepSizeHint')}")
        assert float(hint.get("value")) == float(inst.period if not inst.continuous else 1 / 3000)
    assert len(root.find(q("ssd:System")).find(q("ssd:Connections"))) == len(scen.connections)
    exp = root.find(q("ssd:DefaultExperiment"))
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 1.5)
    base = exp.find(f".//{q('osp:Algorithm')}/{q('osp:FixedStepAlgorithm')}")
    assert float(base.get("baseStepSize")) == 1 / 3000      # gcd of 1/200, 1/250, 1/150 s
    own = root.find(f"{q('ssd:Annotations')}/{q('ssc:Annotation')}[@type='{OWN_ANNOTATION}']")
    d = json.loads(own[0].text)
    assert d["connections"][2]["delay"] == 0.02 and d["instances"]["plant"]["continuous"] is True
    assert d["instances"]["plant"]["fmu"] == "resources/QuadrotorPlant.fmu"


def test_scenario_to_ssp_to_run_is_bit_identical(fmu_dir, flight_ssp, tmp_path, capsys):
    direct = run_scenario(FLIGHT, overrides=SHORT, out_dir=tmp_path / "toml")
    assert main(["run", str(flight_ssp), "--quiet", "--out", str(tmp_path / "ssp")]) == 0
    assert "Run 'flight_test_smc'" in capsys.readouterr().out
    csvs = sorted(p.name for p in (tmp_path / "toml").glob("*.csv"))
    assert csvs == sorted(p.name for p in (tmp_path / "ssp").glob("*.csv")) and len(csvs) == 6
    for name in csvs:
        assert filecmp.cmp(tmp_path / "toml" / name, tmp_path / "ssp" / name, shallow=False), name
    info = json.loads((tmp_path / "ssp" / "run.json").read_text())
    assert info["status"]["state"] == direct.status == "completed"


def test_an_ssp_without_the_project_annotation_runs_as_a_fixed_step_master(fmu_dir, flight_ssp, tmp_path):
    with zipfile.ZipFile(flight_ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    foreign = re.sub(r"<ssd:Annotations>\s*<ssc:Annotation type=\"" + re.escape(OWN_ANNOTATION)
                     + r"\">.*?</ssd:Annotations>", "", ssd, flags=re.S)
    assert OWN_ANNOTATION not in foreign
    p = rewrite(flight_ssp, tmp_path / "foreign.ssp", {"SystemStructure.ssd": foreign.encode()})
    scen = load_scenario(p)
    assert scen.algorithm == "jacobi" and not scen.stop_when
    assert {n: float(i.period) for n, i in scen.instances.items()} == {
        "traj": 0.005, "mocap": 0.004, "attitude": 1 / 150, "ctrl": 0.005, "faults": 0.005,
        "plant": 1 / 3000}
    assert not any(c.delay for c in scen.connections)


def test_an_archive_with_the_earlier_annotation_name_reads_the_same(fmu_dir, flight_ssp, tmp_path):
    """Archives written before the annotation was renamed (type org.quadfmu.scenario, its
    Scenario element in urn:org.quadfmu:scenario) still give the exported scenario."""
    (old_type, old_ns), = LEGACY_ANNOTATIONS.items()
    with zipfile.ZipFile(flight_ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert f'type="{OWN_ANNOTATION}"' in ssd and NS["sc"] in ssd
    legacy = ssd.replace(f'type="{OWN_ANNOTATION}"', f'type="{old_type}"').replace(NS["sc"], old_ns)
    p = rewrite(flight_ssp, tmp_path / "legacy.ssp", {"SystemStructure.ssd": legacy.encode()})
    new, old = read_ssp(flight_ssp), read_ssp(p)
    for d in (new, old):   # each archive content is unzipped into its own folder
        base = d.pop("_base_dir")
        d.pop("_path")
        for inst in d["instances"].values():
            inst["fmu"] = inst["fmu"].replace(base, "")
    assert old == new
    scen = load_scenario(p)
    assert scen.algorithm == "gauss-seidel" and scen.stop_when and any(c.delay for c in scen.connections)


def _fails(path: Path, tmp_path: Path, capsys, *needles):
    out = tmp_path / "never"
    assert main(["run", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for n in needles:
        assert n in err, f"{n!r} not in:\n{err}"
    assert "nothing was run" in err and not out.exists()
    return err


def test_bad_archives_fail_before_instantiation_naming_the_element(fmu_dir, flight_ssp, tmp_path, capsys):
    with zipfile.ZipFile(flight_ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    # a missing FMU
    p = rewrite(flight_ssp, tmp_path / "missing.ssp", {"resources/SMC.fmu": None})
    _fails(p, tmp_path, capsys, "ssd:Component name='ctrl'", "'resources/SMC.fmu' is not in the archive")
    # a corrupt FMU
    p = rewrite(flight_ssp, tmp_path / "corrupt.ssp", {"resources/Sensor.fmu": b"not a zip"})
    _fails(p, tmp_path, capsys, "ssd:Component name='mocap'", "is not a readable co-simulation FMU")
    # a connector the FMU lacks (and a connection to it)
    bad = ssd.replace('<ssd:Connector name="x_ref" kind="output"', '<ssd:Connector name="x_reff" kind="output"', 1)
    p = rewrite(flight_ssp, tmp_path / "connector.ssp", {"SystemStructure.ssd": bad.encode()})
    _fails(p, tmp_path, capsys, "ssd:Component name='traj'/ssd:Connector name='x_reff'",
           "has no variable 'x_reff'", "startConnector='x_ref'", "has no connector 'x_ref'")
    # a parameter the FMU lacks
    bad = ssd.replace('<ssv:Parameter name="mass_hat"', '<ssv:Parameter name="mass_hatt"', 1)
    assert bad != ssd
    p = rewrite(flight_ssp, tmp_path / "param.ssp", {"SystemStructure.ssd": bad.encode()})
    _fails(p, tmp_path, capsys, "ssv:Parameter name='mass_hatt'", "has no variable 'mass_hatt'")
    # a malformed SSD
    p = rewrite(flight_ssp, tmp_path / "malformed.ssp",
                {"SystemStructure.ssd": ssd.replace("</ssd:Elements>", "</ssd:Element>", 1).encode()})
    _fails(p, tmp_path, capsys, "SystemStructure.ssd: malformed XML (mismatched tag: line")
    # no SSD, not a zip
    p = rewrite(flight_ssp, tmp_path / "nossd.ssp", {"SystemStructure.ssd": None})
    _fails(p, tmp_path, capsys, "no SystemStructure.ssd in the archive")
    (tmp_path / "junk.ssp").write_bytes(b"junk")
    _fails(tmp_path / "junk.ssp", tmp_path, capsys, "not an SSP archive")


def test_read_ssp_gives_a_plain_scenario_dict(fmu_dir, flight_ssp):
    d = read_ssp(flight_ssp)
    assert d["algorithm"] == "gauss-seidel" and d["seed"] == 1
    assert Path(d["instances"]["ctrl"]["fmu"]).read_bytes() == (fmu_dir / "SMC.fmu").read_bytes()
    assert d["instances"]["ctrl"]["parameters"]["mass_hat"] == 0.91
    # overrides apply to an archive as to a TOML file
    scen = load_scenario(flight_ssp, {"stop": 0.5, "ctrl.mass_hat": 1.0})
    assert float(scen.stop) == 0.5 and scen.instances["ctrl"].parameters["mass_hat"] == 1.0


def test_the_ssd_is_valid_ssp_1_0(flight_ssp):
    """Against the normative SSP 1.0 schemas (tests/ssp_schema/), the inline parameter sets
    included; the annotations' contents are free-form in SSP (libcosim's element names are
    checked above and by libcosim itself, tests/orchestrator/test_interop_libcosim_loop.py)."""
    from lxml import etree

    here = Path(__file__).parents[1] / "ssp_schema"
    wrapper = (f'<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">'
               f'<xs:import namespace="{NS["ssd"]}" schemaLocation="SystemStructureDescription.xsd"/>'
               f'<xs:import namespace="{NS["ssv"]}" schemaLocation="SystemStructureParameterValues.xsd"/>'
               '</xs:schema>')
    schema = etree.XMLSchema(etree.fromstring(wrapper.encode(), base_url=(here / "all.xsd").as_uri()))
    with zipfile.ZipFile(flight_ssp) as z:
        ssd = z.read("SystemStructure.ssd")
    assert schema.validate(etree.fromstring(ssd)), [e.message for e in schema.error_log][:5]
    broken = ssd.replace(b'kind="output"', b'kind="outpt"', 1)   # the check does check
    assert not schema.validate(etree.fromstring(broken))


def test_typed_values_and_an_edited_ssd(tmp_path):
    """Integer connectors and values survive the round trip; connections edited in the SSD
    (another tool) win over the project's annotation, with a warning."""
    import warnings

    from orchestrator.ssp import SspWarning
    from orchestrator_support import generic_fmus

    f = generic_fmus()
    toml = tmp_path / "typed.toml"
    toml.write_text(f'stop = 0.2\nseed = 3\n\n[instances.src]\nfmu = "{f["ClockSource"]}"\nrate = 100\n'
                    'parameters = { offset = 0.25 }\n\n'
                    f'[instances.t]\nfmu = "{f["TypedIO"]}"\nrate = 50\nparameters = {{ k_in = 3, gain = 2 }}\n\n'
                    f'[instances.c]\nfmu = "{f["ClockConsumer"]}"\nrate = 100\n\n'
                    '[[connections]]\nfrom = "src.time"\nto = "t.in_s"\ndelay = 0.01\n\n'
                    '[[connections]]\nfrom = "t.pos"\nto = "c.u"\n')
    ssp = tmp_path / "typed.ssp"
    write_ssp(toml, ssp)
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert '<ssd:Connector name="k_in" kind="input"' in ssd and "<ssc:Integer" in ssd
    assert '<ssv:Integer value="3"' in ssd and '<ssv:Real value="2.0"' in ssd
    assert '<ssc:Real unit="s"' in ssd                       # TypedIO.in_s declares a unit
    d = read_ssp(ssp)
    assert d["instances"]["t"]["parameters"] == {"k_in": 3, "gain": 2.0}
    a = run_scenario(toml, out_dir=tmp_path / "a")
    b = run_scenario(ssp, out_dir=tmp_path / "b")
    for name in ("src.csv", "t.csv", "c.csv"):
        assert filecmp.cmp(tmp_path / "a" / name, tmp_path / "b" / name, shallow=False), name
    # another tool removed a connection: the SSD's connections are used, without the delays
    edited = re.sub(r'<ssd:Connection startElement="t"[^>]*/>', "", ssd)
    p = rewrite(ssp, tmp_path / "edited.ssp", {"SystemStructure.ssd": edited.encode()})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        scen = load_scenario(p)
    assert any(issubclass(x.category, SspWarning) and "differ" in str(x.message) for x in w)
    assert [(c.src, c.dst, c.delay) for c in scen.connections] == [("src", "t", 0)]
