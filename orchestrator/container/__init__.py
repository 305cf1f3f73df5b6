"""A scenario as one co-simulation FMU (a *container*): its FMUs nested, its schedule run by the
orchestrator's C executor inside the container's binary (``orchestrator/cexec``).

``export_container(scenario, "loop.fmu", fmi=2)`` writes an FMI 2.0 (or 3.0) co-simulation FMU
that any FMI host can run; the interface, the timing rule and the layout are in
orchestrator/README.md, "Container FMUs".  Generic: any FMI 2.0 / 3.0 co-simulation FMU with a
binary for this platform can be nested; an FMU that needs Python (pythonfmu) cannot.
"""
from __future__ import annotations

import hashlib
import re
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from ..problems import ScenarioError
from . import modeldesc, package
from .. import fmubuild
from .interface import Interface, build_interface

__all__ = ["export_container", "ContainerReport"]


@dataclass
class ContainerReport:
    path: Path
    model_identifier: str
    fmi: int
    interface: Interface
    instances: list[str]
    notes: list[str] = field(default_factory=list)


def model_identifier_of(target: Path) -> str:
    """The container's modelIdentifier: the file's stem as a C identifier."""
    ident = re.sub(r"\W", "_", target.stem, flags=re.ASCII) or "container"
    return ident if not ident[0].isdigit() else "_" + ident


def _refuse(scen, pythonfmu_fix: str) -> list[str]:
    problems = []
    for name, inst in scen.instances.items():
        if inst.fmu.is_pythonfmu:
            problems.append(f"instances.{name}.fmu: {Path(inst.fmu.path).name} is a pythonfmu FMU (its binary "
                            f"runs Python): a container drives its FMUs from C; fix: {pythonfmu_fix}")
    return problems


def export_container(source, target, *, fmi: int = 2, overrides: dict | None = None, expose=(),
                     pythonfmu_fix: str = "use an FMU with a C binary (no Python inside) for it") -> ContainerReport:
    """Write ``source`` (a scenario path or dict, ``overrides`` applied) as a container FMU at
    ``target``.  Raises ScenarioError (every problem, one line each, nothing written) for a bad
    scenario, an FMU that cannot be nested, an ``expose`` entry that is no free input, or a
    schedule the executor cannot run."""
    from ..scenario import load_scenario
    from . import plan as cplan

    if fmi not in (2, 3):
        raise ScenarioError([f"--fmi {fmi}: a container is FMI 2.0 or 3.0; fix: use --fmi 2 or --fmi 3"])
    target = Path(target)
    scen = load_scenario(source, overrides=overrides or {})
    names = list(scen.instances)
    problems = _refuse(scen, pythonfmu_fix) or package.check_binaries(scen, names)
    if problems:
        raise ScenarioError(problems)
    itf = build_interface(scen, list(expose))
    plan_text, exec_sources = cplan.plan_text(scen)
    folders = package.nest_fmus(scen, names)
    mid = model_identifier_of(target)
    draft = package.config_text(scen, itf, folders, "", plan_text)
    token = "{" + str(uuid.UUID(hashlib.sha256(draft.encode() + str(fmi).encode()).hexdigest()[:32])) + "}"
    cfg = package.config_text(scen, itf, folders, token, plan_text)
    units, state, serialize = {}, True, True
    for name in names:
        import zipfile

        from fmpy import read_model_description

        from ..archives import read_member

        path = scen.instances[name].fmu.path
        with zipfile.ZipFile(path) as z:
            for u, el in modeldesc.unit_elements(read_member(z, "modelDescription.xml", str(path))).items():
                units.setdefault(u, el)
        cs = read_model_description(str(path), validate=False).coSimulation
        state, serialize = state and cs.canGetAndSetFMUstate, serialize and cs.canSerializeFMUstate
    experiment = {"startTime": scen.start, "stopTime": scen.stop, "stepSize": _step_size(scen)}
    description = scen.description or f"the scenario {scen.name} as one FMU"
    if fmi == 2:
        sources = package.source_files(2, exec_sources)[1]
        md = modeldesc.fmi2_xml(itf, model_identifier=mid, guid=token, description=description, units=units,
                                experiment=experiment, source_files=sources, state=state, serialize=serialize)
    else:
        md = modeldesc.fmi3_xml(itf, model_identifier=mid, token=token, description=description, units=units,
                                experiment=experiment, state=state, serialize=serialize)
    package.write_fmu(target, md, cfg, scen, folders, fmi, mid, exec_sources,
                      lambda c_files: fmubuild.build_description_xml(mid, c_files, include_dirs=["."], libraries=("m", "dl")))
    return ContainerReport(target, mid, fmi, itf, names, list(itf.notes))


def _step_size(scen):
    """The DefaultExperiment's step: the shortest period of the scenario's discrete instances (the
    stop time for a scenario without one)."""
    periods = [i.period for i in scen.instances.values() if i.period is not None]
    return min(periods) if periods else scen.stop - scen.start
