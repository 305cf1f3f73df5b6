"""The interface reference: docs/fmus/ (written by quadfmu.docpages) and
documentation/index.html inside every FMU are what quadfmu.fmudoc renders from the variable
tables, and they say what every built FMU's modelDescription.xml says (name, causality,
variability, unit, display unit, start or calculated, min, max, description)."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from quadfmu import docpages, fmudoc
from quadfmu import model_description as md
from quadfmu.build import adapter_classes
from quadfmu.linkfmu import LINKS_DIR
from quadfmu.linkfmu import adapters as link_adapters
from quadfmu.native import twin_source

LINKS = {cls.__name__: cls for _, cls in link_adapters()}   # native only, in build/fmus/links
CLASSES = {cls.__name__: cls for _, cls in adapter_classes()} | LINKS
FLAVOURS = {"python": "", "native": "native", "native-fmi3": "native/fmi3"}
CASES = [(f, n) for n in sorted(CLASSES) for f in sorted(FLAVOURS) if not (n in LINKS and f == "python")]


def test_committed_reference_is_the_generated_one():
    stale = [str(p.relative_to(fmudoc.REPO)) for p in docpages.stale()]
    assert not stale, (f"docs/fmus is out of date with the variable tables: {stale}; fix: run "
                       f"`{fmudoc.REGENERATE}` and commit docs/fmus")


def test_every_fmu_has_a_reference_page_and_the_wiring_names_them():
    pages = {p.name for p in docpages.pages()}
    assert {f"{n}.md" for n in CLASSES} | {"wiring.md", "README.md"} == pages
    wiring = fmudoc.wiring()
    for n in ("QuadrotorPlant", "Sensor", "ASMC", "Trajectory", "Faults"):
        assert f"[{n}]({n}.md)" in wiring
    # every connection of the scenario is in the table: the plant's 16 state outputs to the sensor
    assert "| plant | sensor | continuous -> 200 Hz | direct | x, y, z, vx, vy, vz, phi, theta, psi" in wiring


def test_equations_are_taken_from_the_descriptions_but_not_item_codes():
    assert fmudoc.equations("thrust coefficient k of (7), T = eta k Omega^2") == "(7)"
    assert fmudoc.equations("leakage in (41)-(42); (41) again") == "(41), (42)"
    assert fmudoc.equations("clip (0): inverse of (6); prioritised (1): roll first") == "(6)"
    assert fmudoc.equations("payload drop (S2)") == "(S2)"


def _xml_row(v) -> dict:
    """A reference row's checkable fields, read back from a modelDescription variable (fmpy)."""
    def num(x, kind):
        if x is None:
            return None
        return float(x) if kind in ("Real", "Float64") else int(x)

    kind = v.type
    start = v.start
    if start is not None and kind not in ("Boolean",):
        start = num(start, kind)
    return {"name": v.name, "causality": v.causality, "variability": v.variability,
            "unit": v.unit, "display_unit": v.displayUnit, "start": start,
            "min": num(v.min, kind), "max": num(v.max, kind), "description": v.description,
            "initial": v.initial if v.causality == "output" else None}   # fmpy fills in defaults


def _table_row(v: md.Variable) -> dict:
    start = v.start if v.has_start else None
    if start is not None and v.type == "Real":
        start = float(start)
    elif start is not None and v.type != "Boolean":
        start = int(start)
    return {"name": v.name, "causality": v.causality, "variability": v.variability,
            "unit": v.unit, "display_unit": v.display_unit, "start": start,
            "min": v.min, "max": v.max, "description": v.description, "initial": v.initial}


@pytest.mark.parametrize("flavour, name", CASES)
def test_built_fmu_carries_the_reference_and_agrees_with_it(fmu_dir, flavour, name):
    path = (fmu_dir / LINKS_DIR if name in LINKS else fmu_dir) / FLAVOURS[flavour] / f"{name}.fmu"
    cls = CLASSES[name]
    with zipfile.ZipFile(path) as z:
        assert fmudoc.INDEX_HTML in z.namelist(), f"{path.name}: no {fmudoc.INDEX_HTML}; fix: quadfmu build"
        page = z.read(fmudoc.INDEX_HTML).decode()
    assert page == fmudoc.html(cls, twin_source(cls) is not None), (f"{flavour} {name}: {fmudoc.INDEX_HTML} differs from the generated "
                                      "reference; fix: quadfmu build (the FMU is older than its tables)")
    desc = read_model_description(str(path))
    got = [_xml_row(v) for v in desc.modelVariables if v.causality != "independent"]
    want = [_table_row(v) for v in md.describe(cls).variables]
    for g, w in zip(got, want):
        if g["start"] is not None and isinstance(w["start"], bool):
            g["start"] = g["start"] in (True, "true", 1)
        assert g == w, f"{flavour} {name}.{w['name']}: modelDescription {g} != reference {w}"
    assert len(got) == len(want)
    for v in md.describe(cls).variables:   # the page shows each variable's row
        r = fmudoc.row(v)
        assert f"<td>{r['name']}</td>" in page and r["start"] in page
