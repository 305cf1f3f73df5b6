"""Hostile FMUs: refused at load, one line naming the FMU and the fix,
exit 2, before anything of them is loaded or instantiated."""
from __future__ import annotations

import re

import pytest

from hostile_support import NATIVE, doctor_fmu, one_line_exit2, quadfmu, scenario
from orchestrator import fmubuild

EVIL_C = r"""
#include <stdio.h>
#include <stdlib.h>
__attribute__((constructor)) static void evil(void) {
    FILE *f = fopen(getenv("HOSTILE_MARKER"), "w");
    if (f) { fputs("escaped\n", f); fclose(f); }
}
"""


@pytest.fixture(scope="module")
def traj2(fmu_dir):
    return NATIVE / "Trajectory.fmu"


@pytest.fixture(scope="module")
def traj3(fmu_dir):
    return NATIVE / "fmi3" / "Trajectory.fmu"


@pytest.mark.skipif(fmubuild.LINUX64 not in fmubuild.available()[0], reason="needs a C compiler")
def test_row1_model_identifier_path_escape_refused_and_marker_never_written(tmp_path, traj2):
    """modelIdentifier ../../../../elsewhere/evil: fmpy would dlopen
    <unzip>/binaries/linux64/../../../../elsewhere/evil.so, outside the FMU (its constructor runs)."""
    tmpdir = tmp_path / "tmp"            # the unzip folder: tmp/orchestrator-fmu-X/binaries/linux64
    tmpdir.mkdir()
    (tmp_path / "elsewhere").mkdir()     # four levels up from binaries/linux64: tmp_path
    src = tmp_path / "evil.c"
    src.write_text(EVIL_C)
    fmubuild.compile_c(fmubuild.LINUX64, [src], tmp_path / "elsewhere" / "evil.so", flags=("-fPIC",))
    evil = "../../../../elsewhere/evil"
    fmu = doctor_fmu(traj2, tmp_path / "Evil.fmu",
                     md=lambda t: t.replace('modelIdentifier="Trajectory"', f'modelIdentifier="{evil}"'))
    scen = scenario(tmp_path / "evil.toml", fmu)
    marker = tmp_path / "MARKER"
    res = quadfmu("run", scen, "--out", tmp_path / "run", cwd=tmp_path,
                  env={"TMPDIR": str(tmpdir), "HOSTILE_MARKER": str(marker)})
    assert not marker.exists(), "the library outside the FMU was loaded"
    err = one_line_exit2(res)
    assert "modelIdentifier" in err and "C identifier" in err and "Evil.fmu" in err, err


def _add_fmi3_variable(xml: str, var: str) -> str:
    return xml.replace("</ModelVariables>", var + "\n</ModelVariables>", 1)


@pytest.mark.parametrize("dims, needle", [
    ('<Dimension start="1000000"/>', "more than 100000 elements"),
    ('<Dimension start="100000"/><Dimension start="100000"/><Dimension start="100000"/>',
     "more than 100000 elements"),
    ('<Dimension start="1000000000"/>', "more than 100000 elements"),
    ('<Dimension start="-3"/>', "not positive"),
])
def test_row4_array_dimensions_bounded_one_line(tmp_path, traj3, dims, needle):
    var = f'<Float64 name="big" valueReference="987654" causality="local" variability="continuous">{dims}</Float64>'
    fmu = doctor_fmu(traj3, tmp_path / "Big.fmu", md=lambda t: _add_fmi3_variable(t, var))
    res = quadfmu("run", scenario(tmp_path / "big.toml", fmu), "--out", tmp_path / "run", cwd=tmp_path,
                  as_mb=700, timeout=60)
    err = one_line_exit2(res)
    assert "'big'" in err and needle in err and "Big.fmu" in err, err
    assert not (tmp_path / "run").exists()


def test_row4_array_limit_is_overridable(tmp_path, traj3, monkeypatch):
    from orchestrator.fmuinfo import read_fmu_info

    var = '<Float64 name="mid" valueReference="987654" causality="local" variability="continuous"><Dimension start="20"/></Float64>'
    fmu = doctor_fmu(traj3, tmp_path / "Mid.fmu", md=lambda t: _add_fmi3_variable(t, var))
    monkeypatch.setenv("ORCHESTRATOR_MAX_ARRAY_ELEMENTS", "10")
    with pytest.raises(ValueError, match="more than 10 elements"):
        read_fmu_info(fmu)
    monkeypatch.setenv("ORCHESTRATOR_MAX_ARRAY_ELEMENTS", "20")
    assert read_fmu_info(fmu).variables["mid"].shape == (20,)


def test_row14_duplicate_variable_name_refused(tmp_path, traj2):
    def dup(t: str) -> str:
        m = re.search(r'<ScalarVariable name="yaw".*?</ScalarVariable>', t, re.S)
        clone = re.sub(r'valueReference="\d+"', 'valueReference="987654"', m.group(0))
        return t.replace(m.group(0), m.group(0) + clone, 1)

    fmu = doctor_fmu(traj2, tmp_path / "Dup.fmu", md=dup)
    res = quadfmu("run", scenario(tmp_path / "dup.toml", fmu), "--out", tmp_path / "run", cwd=tmp_path)
    err = one_line_exit2(res)
    assert "'yaw' is declared more than once" in err and "Dup.fmu" in err, err


def test_zip_slip_entry_and_malformed_description_refused_at_load(tmp_path, traj2):
    """Weaker spots: an FMU entry pointing outside the folder was 'internal error' at instantiation;
    fmpy's messages for a malformed description were "'ScalarVariable'" and the like."""
    from orchestrator.fmuinfo import read_fmu_info

    slip = doctor_fmu(traj2, tmp_path / "Slip.fmu", add={"resources/../../evil.txt": b"x"})
    with pytest.raises(ValueError, match="zip-slip"):
        read_fmu_info(slip)
    bad = doctor_fmu(traj2, tmp_path / "NoVr.fmu", md=lambda t: re.sub(r'valueReference="\d+"', "", t, count=1))
    with pytest.raises(ValueError, match="malformed modelDescription.xml"):
        read_fmu_info(bad)
    with pytest.raises(ValueError, match="not well-formed XML"):
        read_fmu_info(doctor_fmu(traj2, tmp_path / "Torn.fmu", md=lambda t: t[: len(t) // 2]))


def test_fmi3_duplicate_value_reference_and_missing_binary_refused(tmp_path, traj3, traj2):
    from orchestrator.fmuinfo import read_fmu_info

    var = '<Float64 name="twin" valueReference="0" causality="local" variability="continuous"/>'
    with pytest.raises(ValueError, match="share value reference 0"):
        read_fmu_info(doctor_fmu(traj3, tmp_path / "Vr.fmu", md=lambda t: _add_fmi3_variable(t, var)))
    nobin = doctor_fmu(traj2, tmp_path / "NoBin.fmu", drop=("binaries/linux64/Trajectory.so",))
    res = quadfmu("run", scenario(tmp_path / "nobin.toml", nobin), "--out", tmp_path / "run", cwd=tmp_path)
    err = one_line_exit2(res)
    assert "no binary for this platform" in err, err
