"""``quadfmu export-fmu``: a scenario as one co-simulation FMU (the closed loop in any FMI
tool).  The container is built by the generic ``orchestrator.container``; this is the command:
the flavour (native by default: the C twins), the messages."""
from __future__ import annotations

import sys
from pathlib import Path


def export_fmu_command(scenario: str, out: str | None = None, overrides: list[str] | None = None,
                       fmi: int = 2, expose: list[str] | None = None, flavour: str = "native") -> int:
    """Write SCENARIO (``--set`` overrides applied) as the container FMU OUT (default NAME.fmu).
    Exit 0, or 2 for bad input (every problem printed, nothing written)."""
    from orchestrator.container import export_container
    from orchestrator.overrides import parse_set_args
    from orchestrator.problems import ScenarioError

    from quadfmu.flavours import flavour_overrides

    target = Path(out) if out else Path(Path(scenario).stem + ".fmu")
    if target.suffix.lower() != ".fmu":
        print(f"quadfmu export-fmu: -o {target}: the file name must end in .fmu; fix: -o "
              f"{target.with_suffix('.fmu').name}", file=sys.stderr)
        return 2
    if not target.parent.is_dir():
        print(f"quadfmu export-fmu: -o {target}: the folder {target.parent} does not exist; fix: create it or "
              "write the FMU elsewhere", file=sys.stderr)
        return 2
    refs = [r.strip() for item in (expose or []) for r in item.split(",") if r.strip()]
    try:
        ov = flavour_overrides(scenario, parse_set_args(overrides or []), flavour)
        rep = export_container(scenario, target, fmi=fmi, overrides=ov, expose=refs,
                               pythonfmu_fix="export the native FMUs (--fmus native, the default), "
                                             "whose C twins a container can drive")
    except ScenarioError as e:
        e.report(sys.stderr, "nothing was written")
        return 2
    except OSError as e:
        print(f"quadfmu export-fmu: cannot write {target}: {e.strerror or e}; fix: choose a writable place "
              "with room for it (nothing was written)", file=sys.stderr)
        return 2
    for n in rep.notes:
        print(f"note: {n}", file=sys.stderr)
    itf = rep.interface
    print(f"wrote {target}: FMI {fmi}.0 co-simulation, {len(rep.instances)} FMUs inside "
          f"({', '.join(rep.instances)}); {len(itf.of_kind('output'))} outputs, "
          f"{len(itf.of_kind('parameter'))} parameters, {len(itf.of_kind('link')) // 2} links, "
          f"{len(itf.of_kind('input'))} inputs")
    return 0
