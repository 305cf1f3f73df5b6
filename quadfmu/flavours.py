"""The FMU flavours a scenario runs with: ``python`` (the pythonfmu FMUs of ``build/fmus``),
``native`` and ``native-fmi3`` (their C twins, FMI 2.0 and 3.0).  One function swaps a scenario's
FMUs for a flavour (:func:`flavour_overrides`); run, sweep, tune, reproduce and export-ssp call it.
Run-time logic only: building the twins is :mod:`quadfmu.native`'s.
"""
from __future__ import annotations

from pathlib import Path

from quadfmu.build import DEFAULT_OUT
from quadfmu.native import out_dir_of

FLAVOURS = {"native": 2, "native-fmi3": 3}   # flavour -> FMI major version of its FMUs
FLAVOUR_CHOICES = ("python",) + tuple(FLAVOURS)
FLAVOUR_HELP = ("python: the pythonfmu FMUs (default); native: their C twins, FMI 2.0 "
                "(build/fmus/native/); native-fmi3: the same as FMI 3.0 (build/fmus/native/fmi3/)")


def flavour_overrides(source, overrides: dict | None, flavour: str, fmus_dir: Path | None = None) -> dict:
    """``overrides`` plus ``{"INST.fmu": twin}`` for every instance whose FMU (after the
    overrides) is one of ``fmus_dir``'s (build/fmus): the one place where ``--flavour`` is
    implemented (run, reproduce, sweep, export-ssp call it).  FMUs elsewhere (a scenario may
    name native FMUs directly) stay.  ``flavour="python"``: the overrides unchanged.  Raises
    ScenarioError for a bad scenario and for a missing twin, naming the instance."""
    from orchestrator import load_scenario
    from orchestrator.problems import ScenarioError

    overrides = dict(overrides or {})
    if flavour == "python":
        return overrides
    if flavour not in FLAVOURS:
        raise ScenarioError([f"--flavour {flavour}: unknown flavour; fix: use one of {', '.join(FLAVOUR_CHOICES)}"])
    if isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".ssp":
        raise ScenarioError([f"{source}: --flavour {flavour}: the FMUs of an SSP archive are inside it; fix: "
                             f"choose the flavour when exporting (quadfmu export-ssp --flavour {flavour})"])
    fmus_dir = Path(fmus_dir or DEFAULT_OUT).resolve()
    scen = load_scenario(source, overrides=overrides)
    swaps, missing = {}, []
    for name, inst in scen.instances.items():
        path = Path(inst.fmu.path).resolve()
        if path.parent != fmus_dir:
            continue
        twin = out_dir_of(fmus_dir, FLAVOURS[flavour]) / path.name
        if twin.exists():
            swaps[f"{name}.fmu"] = str(twin)
        else:
            missing.append(f"instances.{name}.fmu: {path.name} has no {flavour} twin ({twin} does not exist); "
                           f"fix: write its C twin (fmus/c/README.md) and run quadfmu build, or run with "
                           f"--flavour python")
    if missing:
        raise ScenarioError(missing)
    return {**overrides, **swaps}
