"""Hostile archives: an SSP of a few MB holding a huge entry (the SSD or an
FMU) costs bounded memory and disk and ends with one line, exit 2; an entry whose header lies
about its size reads no more than it declares (then fails its CRC: one line)."""
from __future__ import annotations

import struct
import zipfile

import pytest

from hostile_support import one_line_exit2, quadfmu

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="big"><ssd:System name="big"><ssd:Elements>
  <ssd:Component name="big" type="application/x-fmu-sharedlibrary" source="resources/Big.fmu"/>
  </ssd:Elements></ssd:System></ssd:SystemStructureDescription>"""

HUGE = 512 << 20   # above MAX_ENTRY_BYTES (256 MiB) and MAX_XML_BYTES (64 MiB)


def _zeros_entry(z: zipfile.ZipFile, name: str, size: int) -> None:
    buf = bytes(1 << 20)
    with z.open(name, "w", force_zip64=True) as f:
        for _ in range(size >> 20):
            f.write(buf)


@pytest.fixture(scope="module")
def huge_ssps(tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp")
    out = {}
    for which in ("fmu", "ssd"):
        p = out[which] = d / f"huge_{which}.ssp"
        with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
            if which == "ssd":
                _zeros_entry(z, "SystemStructure.ssd", HUGE)
            else:
                z.writestr("SystemStructure.ssd", SSD)
                _zeros_entry(z, "resources/Big.fmu", HUGE)
        assert p.stat().st_size < 8 << 20
    return out


@pytest.mark.parametrize("which", ["fmu", "ssd"])
def test_row3_huge_entry_in_small_ssp_bounded(tmp_path, huge_ssps, which):
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    res = quadfmu("run", huge_ssps[which], "--out", tmp_path / "run", cwd=tmp_path,
                  env={"TMPDIR": str(tmpdir)}, as_mb=700, timeout=60)
    err = one_line_exit2(res)
    assert "above the limit" in err and ("MAX_ENTRY_BYTES" if which == "fmu" else "MAX_XML_BYTES") in err, err
    left = sum(f.stat().st_size for f in tmpdir.rglob("*") if f.is_file())
    assert left < 1 << 20, f"{left} bytes left in the temporary folder"


def _forge_declared_size(path, name: str, size: int) -> None:
    """Rewrite the uncompressed size of entry ``name`` (local header and central directory)."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(name)
    struct.pack_into("<I", data, info.header_offset + 22, size)
    pos = 0   # the central directory record of ``name``: signature, then the name at offset 46
    while True:
        pos = data.find(b"PK\x01\x02", pos)
        if data[pos + 46:pos + 46 + len(name)] == name.encode():
            struct.pack_into("<I", data, pos + 24, size)
            break
        pos += 4
    path.write_bytes(bytes(data))


def test_forged_size_stopped_while_inflating(tmp_path, monkeypatch):
    from orchestrator.archives import ArchiveError, extract_all, read_member

    p = tmp_path / "lie.zip"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", b"<" * (3 << 20))
    _forge_declared_size(p, "modelDescription.xml", 100)
    monkeypatch.setenv("ORCHESTRATOR_MAX_XML_BYTES", str(1 << 20))
    monkeypatch.setenv("ORCHESTRATOR_MAX_ENTRY_BYTES", str(1 << 20))
    # zipfile stops at the declared size and then finds the CRC wrong: one line, nothing more read
    with zipfile.ZipFile(p) as z, pytest.raises(ArchiveError, match="cannot be read .*Bad CRC"):
        read_member(z, "modelDescription.xml", str(p))
    _forge_declared_size(p, "modelDescription.xml", 2 << 20)   # above the limit
    with zipfile.ZipFile(p) as z, pytest.raises(ArchiveError, match="2 MiB, above the limit of 1 MiB"):
        read_member(z, "modelDescription.xml", str(p))
    dest = tmp_path / "x"
    dest.mkdir()
    with pytest.raises(ArchiveError, match="MAX_ENTRY_BYTES"):
        extract_all(p, dest)
    assert not any(dest.iterdir())


def test_zip_slip_names_refused(tmp_path):
    from orchestrator.archives import ArchiveError, extract_all

    for bad in ("../evil.txt", "/abs.txt", "a\\..\\b.txt", "c:x.txt"):
        p = tmp_path / "slip.zip"
        with zipfile.ZipFile(p, "w") as z:
            z.writestr(bad, b"x")
        with pytest.raises(ArchiveError, match="zip-slip"):
            extract_all(p)
        assert not (tmp_path / "evil.txt").exists()
