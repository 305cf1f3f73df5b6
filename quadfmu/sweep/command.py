"""`quadfmu sweep`: the command (exit codes 0 / 1 / 2)."""
from __future__ import annotations

import sys
from pathlib import Path

from .execution import execute
from .resolve import resolve
from .spec import SweepError, parse_sweep
from .summary import report


def sweep_command(path, out: Path | None = None, scheduler: str | None = None, workers: int | None = None,
                  keep_runs: bool = False, flavour: str = "python") -> int:
    """`quadfmu sweep`: 0 all runs ended (completed / stopped / crashed), 1 some failed, 2 bad input."""
    try:
        sw = parse_sweep(path)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    from quadfmu.build import DEFAULT_OUT, build_all

    if workers is not None and workers < 1:
        print("--workers: must be >= 1", file=sys.stderr)
        return 2
    build_all(DEFAULT_OUT, verbose=False)  # FMUs reach the workers as files: built before submission
    out = Path(out) if out else Path("out") / "sweeps" / sw.name
    try:
        resolve(sw, fmu_store=out / "fmus", flavour=flavour)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    print(f"sweep {sw.name}: {len(sw.runs)} runs -> {out}", file=sys.stderr)
    try:
        stats = execute(sw, out, scheduler=scheduler, workers=workers, keep_runs=keep_runs)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted; finished runs are in {out / 'results.csv'} (rerun to resume)", file=sys.stderr)
        return 130
    files = report(sw, out)
    print(f"{stats['completed']} ran, {stats['failed']} failed, {stats['skipped']} already done "
          f"({stats['wall_s']:.0f} s); wrote {out / 'results.csv'}, " + ", ".join(str(f) for f in files))
    return 1 if stats["failed"] else 0
