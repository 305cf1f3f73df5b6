"""``quadfmu export-ssp``: a scenario as an SSP 1.0 archive that other tools (libcosim) can load
and ``quadfmu run`` runs back identically.  The format work is generic and lives in
``orchestrator/ssp.py``; this is the command."""
from __future__ import annotations

import sys
import zipfile
from pathlib import Path


def export_command(scenario: str, out: str | None = None, overrides: list[str] | None = None,
                   flavour: str = "python") -> int:
    """Write SCENARIO (with ``--set`` overrides) to OUT (default: NAME.ssp here).  Exit code 0,
    or 2 for a bad scenario (every problem printed, nothing written).  What SSP cannot express
    is printed as a warning on stderr, naming what went into the project's own annotation."""
    from orchestrator.scenario import ScenarioError, parse_set_args
    from orchestrator.ssp import OWN_ANNOTATION, write_ssp

    target = Path(out) if out else Path(Path(scenario).stem + ".ssp")
    try:
        from quadfmu.flavours import flavour_overrides

        notes = write_ssp(scenario, target,
                          overrides=flavour_overrides(scenario, parse_set_args(overrides or []), flavour))
    except ScenarioError as e:
        e.report(sys.stderr, "nothing was written")
        return 2
    if notes:
        print(f"warning: SSP cannot express all of this scenario; kept in the annotation "
              f"type=\"{OWN_ANNOTATION}\" (read by quadfmu run, ignored by other tools):", file=sys.stderr)
        for n in notes:
            print(f"  - {n}", file=sys.stderr)
    with zipfile.ZipFile(target) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
    print(f"wrote {target}: SystemStructure.ssd and {len(fmus)} FMUs ({', '.join(Path(f).name for f in fmus)})")
    return 0
