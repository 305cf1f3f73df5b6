"""Bounded work on zip archives (FMUs, SSP archives): every entry read or extracted here is
checked against a size limit twice, on its declared size before a byte is read and on the
bytes actually inflated while it is streamed (a forged header cannot get past the second),
and an archive's whole extraction is bounded too.  Names are checked before anything is
written: no absolute path, no drive letter, no backslash, no ``..`` (zip-slip), and the
resolved target must lie inside the destination folder.

The limits (bytes) are module constants, each overridable by an environment variable of
the same name (``ORCHESTRATOR_MAX_ENTRY_BYTES=4e9``), read when a check runs:

* ``MAX_ENTRY_BYTES`` (256 MiB): one extracted entry (an FMU's binary, an FMU inside an SSP);
* ``MAX_XML_BYTES`` (64 MiB): one XML document read into memory (modelDescription.xml, an SSD,
  an SSV parameter set);
* ``MAX_TOTAL_BYTES`` (1 GiB): everything extracted from one archive.

A violation raises :class:`ArchiveError` (a ``ValueError``), one line naming the archive, the
entry and the limit's variable; whatever was partly written is removed.
"""
from __future__ import annotations

import os
import shutil
import zipfile
import zlib
from pathlib import Path, PurePosixPath

LIMITS = {"MAX_ENTRY_BYTES": 256 << 20, "MAX_XML_BYTES": 64 << 20, "MAX_TOTAL_BYTES": 1 << 30}
_CHUNK = 1 << 20


class ArchiveError(ValueError):
    """An archive that cannot be read within the limits (one line)."""


def limit(name: str) -> int:
    """The limit ``name`` (a key of LIMITS), from ``ORCHESTRATOR_<name>`` if set."""
    text = os.environ.get(f"ORCHESTRATOR_{name}")
    if text:
        try:
            return int(float(text))
        except ValueError:
            raise ArchiveError(f"environment variable ORCHESTRATOR_{name}={text!r} is not a number of "
                               "bytes; fix: set it to e.g. 4e9 or unset it") from None
    return LIMITS[name]


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.0f} MiB"


def check_name(archive: str, name: str) -> PurePosixPath:
    """The entry name as a relative path; ArchiveError for one that could escape."""
    p = PurePosixPath(name)
    if "\\" in name or ":" in name or name.startswith("/") or ".." in p.parts:
        raise ArchiveError(f"{archive}: entry {name!r} points outside the archive's folder (zip-slip); "
                           "fix: rebuild the archive with relative entry names")
    return p


def _too_big(archive: str, name: str, size: int, lim: str) -> ArchiveError:
    return ArchiveError(f"{archive}: entry {name!r} is {'larger than' if size < 0 else _mib(size) + ', above'} "
                        f"the limit of {_mib(limit(lim))} ({lim}); fix: check the archive, or raise "
                        f"ORCHESTRATOR_{lim} if the entry is genuine")


def _copy(archive: str, z: zipfile.ZipFile, info: zipfile.ZipInfo, out, cap: int, lim: str) -> int:
    """Stream one entry into ``out`` (a file object or a list of chunks); stops past ``cap``."""
    n = 0
    try:
        with z.open(info) as src:
            while True:
                chunk = src.read(_CHUNK)
                if not chunk:
                    return n
                n += len(chunk)
                if n > cap:
                    raise _too_big(archive, info.filename, -1, lim)
                if isinstance(out, list):
                    out.append(chunk)
                else:
                    out.write(chunk)
    except (zipfile.BadZipFile, EOFError, zlib.error, NotImplementedError) as e:
        raise ArchiveError(f"{archive}: entry {info.filename!r} cannot be read ({e}); fix: export or "
                           "build the archive again") from None


def read_member(z: zipfile.ZipFile, name: str, archive: str, lim: str = "MAX_XML_BYTES") -> bytes:
    """The content of entry ``name``, within the limit ``lim`` (declared and actual size)."""
    info = z.getinfo(name)
    cap = limit(lim)
    if info.file_size > cap:
        raise _too_big(archive, name, info.file_size, lim)
    chunks: list[bytes] = []
    _copy(archive, z, info, chunks, cap, lim)
    return b"".join(chunks)


def extract_member(z: zipfile.ZipFile, name: str, target: Path, archive: str) -> Path:
    """Entry ``name`` streamed into the file ``target`` (written as a temporary file and renamed,
    removed on any error), within MAX_ENTRY_BYTES."""
    info = z.getinfo(name)
    cap = limit("MAX_ENTRY_BYTES")
    if info.file_size > cap:
        raise _too_big(archive, name, info.file_size, "MAX_ENTRY_BYTES")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            _copy(archive, z, info, f, cap, "MAX_ENTRY_BYTES")
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def check_archive(z: zipfile.ZipFile, archive: str) -> None:
    """Every entry's name (no zip-slip) and declared size, and their total, within the limits:
    what :func:`extract_all` checks before it writes anything (ArchiveError)."""
    entry_cap, total_cap = limit("MAX_ENTRY_BYTES"), limit("MAX_TOTAL_BYTES")
    declared = 0
    for info in z.infolist():
        check_name(archive, info.filename)
        if info.file_size > entry_cap:
            raise _too_big(archive, info.filename, info.file_size, "MAX_ENTRY_BYTES")
        declared += info.file_size
    if declared > total_cap:
        raise ArchiveError(f"{archive}: its entries add up to {_mib(declared)}, above the limit of "
                           f"{_mib(total_cap)} (MAX_TOTAL_BYTES); fix: check the archive, or raise "
                           "ORCHESTRATOR_MAX_TOTAL_BYTES if it is genuine")


def extract_all(path, dest: str | Path | None = None, include=None) -> str:
    """The whole archive ``path`` into ``dest`` (default: a new temporary folder), every name and
    size checked first, each entry streamed within MAX_ENTRY_BYTES, the total within
    MAX_TOTAL_BYTES; on any error the folder is removed (when created here) and ArchiveError
    raised.  ``include(name) -> bool``: only the entries it accepts are written (every name is
    still checked).  Returns the folder (str), as ``fmpy.extract`` does."""
    import tempfile

    archive = str(path)
    made = dest is None
    dest = Path(tempfile.mkdtemp(prefix="orchestrator-fmu-") if made else dest)
    root = dest.resolve()
    entry_cap, total_cap = limit("MAX_ENTRY_BYTES"), limit("MAX_TOTAL_BYTES")
    try:
        try:
            z = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, OSError) as e:
            raise ArchiveError(f"{archive}: not a readable zip archive ({e}); fix: build it again") from None
        with z:
            check_archive(z, archive)
            total = 0
            for info in z.infolist():
                if include is not None and not include(info.filename):
                    continue
                target = (root / info.filename).resolve()
                if target != root and root not in target.parents:   # a name check_name let through
                    raise ArchiveError(f"{archive}: entry {info.filename!r} resolves outside the folder "
                                       "it is extracted to; fix: rebuild the archive with plain names")
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                left = total_cap - total
                cap, lim = (entry_cap, "MAX_ENTRY_BYTES") if entry_cap <= left else (left, "MAX_TOTAL_BYTES")
                with open(target, "wb") as f:
                    total += _copy(archive, z, info, f, cap, lim)
        return str(dest)
    except BaseException:
        if made:
            shutil.rmtree(dest, ignore_errors=True)
        raise
