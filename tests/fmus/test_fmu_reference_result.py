"""The reference result inside every FMU: the FMI-LS-REF manifest and
``<id>_out.csv`` are there, rerunning the FMU's DefaultExperiment (fmpy, default parameters)
gives exactly the shipped rows, and the three flavours of a component (pythonfmu, native FMI 2.0
and FMI 3.0: twins doing the same operations in the same order) ship the same result."""
from __future__ import annotations

import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description

from quadfmu import reference_result as rr
from quadfmu.build import adapter_classes
from quadfmu.linkfmu import LINKS_DIR
from quadfmu.linkfmu import adapters as link_adapters

NAMES = sorted(cls.__name__ for _, cls in adapter_classes())
LINK_NAMES = sorted(cls.__name__ for _, cls in link_adapters())   # native only, in build/fmus/links
FLAVOURS = {"python": "", "native": "native", "native-fmi3": "native/fmi3"}


def shipped(path):
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        mid = read_model_description(str(path)).coSimulation.modelIdentifier
        assert rr.MANIFEST in names and rr.csv_member(mid) in names, (
            f"{path}: no FMI-LS-REF reference result; fix: quadfmu build")
        manifest = ET.fromstring(z.read(rr.MANIFEST))
        return manifest, rr.parse_csv(z.read(rr.csv_member(mid)).decode())


@pytest.mark.parametrize("name", NAMES + LINK_NAMES)
def test_rerunning_the_default_experiment_gives_the_shipped_result(fmu_dir, name):
    results = {}
    link = name in LINK_NAMES
    for flavour, sub in FLAVOURS.items():
        if link and flavour == "python":
            continue
        path = (fmu_dir / LINKS_DIR if link else fmu_dir) / sub / f"{name}.fmu"
        manifest, (cols, rows) = shipped(path)
        related = manifest.find("Related")
        assert related is not None and related.get("role") == "result"
        assert related.get("source") == f"{name}_out.csv"
        desc = read_model_description(str(path))
        exp = desc.defaultExperiment
        outputs = [v.name for v in desc.modelVariables if v.causality == "output"]
        assert cols == ["time", *outputs], f"{flavour} {name}: the CSV's columns are not time and the outputs"
        n = round((float(exp.stopTime) - float(exp.startTime)) / float(exp.stepSize)) + 1
        assert len(rows) == n and rows[0][0] == float(exp.startTime) and rows[-1][0] == float(exp.stopTime)
        again_cols, again = rr.simulate(path)
        again = [tuple(float(x) for x in r) for r in again]
        assert again_cols == cols
        diff = [(r[0], i) for r, s in zip(rows, again) for i, (a, b) in enumerate(zip(r, s)) if a != b]
        assert not diff, (f"{flavour} {name}: rerunning the default experiment differs from the shipped "
                          f"reference result at (time, column) {diff[:5]}; fix: quadfmu build (an FMU older "
                          "than its sources), or find the non-determinism")
        results[flavour] = rows
    if not link:
        assert results["native"] == results["python"], f"{name}: the native twin's reference differs from pythonfmu's"
    assert results["native-fmi3"] == results["native"], f"{name}: FMI 3.0 and FMI 2.0 references differ"
