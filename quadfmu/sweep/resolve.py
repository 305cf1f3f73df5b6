"""Resolving a parsed sweep: every run through ``orchestrator.load_scenario`` (all problems
at once), its key (the resolved scenario's fingerprint) and the FMU snapshot the runs read."""
from __future__ import annotations

import os
import tomllib
from pathlib import Path

from orchestrator import ScenarioError

from .spec import Run, Sweep, SweepError, _base_label, parse_sweep, points


def _snapshot(src: Path, store: Path, cache: dict) -> Path:
    """Copy an FMU into ``store/<sha256 prefix>/NAME.fmu`` (once): the runs read that copy, so
    rebuilding build/fmus while a sweep runs changes nothing, and DIR holds what it ran."""
    from orchestrator.backends import sha256_file

    if src not in cache:
        import shutil
        import tempfile

        store.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=store, suffix=".fmu.tmp")
        os.close(fd)
        shutil.copyfile(src, tmp)  # hash the copy: the source may be rewritten meanwhile
        dst = store / sha256_file(Path(tmp))[:16] / src.name
        dst.parent.mkdir(exist_ok=True)
        if dst.exists():
            os.unlink(tmp)
        else:
            os.replace(tmp, dst)
        cache[src] = dst
    return cache[src]


def resolve(sw: Sweep, fmu_store: Path | None = None, flavour: str = "python") -> Sweep:
    """Resolve and validate every run with ``load_scenario`` (the FMUs must be built);
    raises :class:`SweepError` with every distinct problem. With ``fmu_store``, once
    everything is valid, each run's FMUs are snapshotted there (see :func:`_snapshot`)
    and the runs point at the copies. ``flavour``: every FMU of build/fmus swapped for its
    twin (``quadfmu.flavours.flavour_overrides``)."""
    from orchestrator import load_scenario

    from quadfmu.flavours import flavour_overrides

    problems: list[str] = []
    runs, keys = [], {}
    labels = {b: _base_label(b) for b in sw.bases}
    resolved = []
    for base, vals in points(sw):
        ov = {**sw.fixed, **vals}
        try:  # from the file: messages with its line numbers
            ov = flavour_overrides(base, ov, flavour)
            resolved.append((base, vals, ov, load_scenario(base, overrides=ov)))
        except ScenarioError as e:
            for pr in e.problems:
                msg = f"{sw.path}: {pr}"
                if msg not in problems:
                    problems.append(msg)
    fingerprints = []
    for base, vals, ov, scen in resolved:
        key = scen.fingerprint()
        if key in keys:
            problems.append(f"{sw.path}: two points give the same scenario ({keys[key]} and {vals}); "
                            "remove the duplicate value")
        keys[key] = vals
        fingerprints.append(key)
    if problems:
        raise SweepError(problems)
    # the workers get the base as parsed (a dict), so they need no scenario files
    raws = {b: {**tomllib.loads(b.read_text(encoding="utf-8")), "_path": str(b)} for b in sw.bases}
    cache: dict = {}
    fmu_store = Path(fmu_store).resolve() if fmu_store is not None else None
    for key, (base, vals, ov, scen) in zip(fingerprints, resolved):
        if fmu_store is not None:
            ov = {**ov, **{f"{n}.fmu": str(_snapshot(i.fmu.path, fmu_store, cache))
                           for n, i in scen.instances.items()}}
            scen = load_scenario(raws[base], overrides=ov)
        shown = ({"base": base.stem} if len(sw.bases) > 1 else {}) | vals
        runs.append(Run(key=key, base=str(base), controller=labels[base], values=shown, overrides=ov,
                        scenario=raws[base], check=scen.fingerprint()))
    sw.runs = runs
    return sw


def load_sweep(path, fmu_store: Path | None = None) -> Sweep:
    """parse + resolve: the complete check of a sweep file."""
    return resolve(parse_sweep(path), fmu_store)

