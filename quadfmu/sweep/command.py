"""`quadfmu sweep`: the command (exit codes 0 / 1 / 2)."""
from __future__ import annotations

import sys
from pathlib import Path

from .execution import execute
from .resolve import resolve
from .spec import Sweep, SweepError, parse_sweep
from .summary import report


# what other commands leave in their folders (the tuning study's file is quadfmu.tune.command's
# STUDY_DB, not imported: tune imports sweep): a sweep refuses such a folder, as they refuse one
FOREIGN = {"study.db": "a tuning study", "run.json": "a run"}


def run_in_folder(sw: Sweep, out: Path, *, scheduler: str | None = None, workers: int | None = None,
                  keep_runs: bool = False, progress: bool = True, build: bool = True,
                  flavour: str = "python", announce: bool = False) -> tuple[dict, list[Path]]:
    """A parsed sweep into folder ``out``, as `quadfmu sweep`, ``quadfmu.run_sweep`` and the
    reproduce section do it: lock the folder (one sweep per folder: a second one stops here,
    before it builds or resolves anything), build the FMUs (``build``), resolve every run and
    snapshot its FMUs (of ``flavour``, see :func:`resolve`) into ``out/fmus``, run what is not
    done, write the summary and plots.
    Returns (the counts of :func:`execute`, the files of :func:`report`). Raises
    :class:`SweepError` for bad input or an unusable / busy folder (bad input leaves no folder
    that this call created)."""
    from orchestrator.folderlock import FolderBusy, FolderUnusable, lock_folder

    out = Path(out)
    created = not out.exists()
    try:
        lock = lock_folder(out, "sweep")
    except (FolderBusy, FolderUnusable) as e:
        raise SweepError([f"--out {e}"]) from None
    with lock:
        for name, what in FOREIGN.items():
            if (out / name).exists():
                raise SweepError([f"--out {out}: holds {what} ({name}), not a sweep's results; fix: use "
                                  "another --out"])
        if build:
            from quadfmu.build import DEFAULT_OUT, build_all

            build_all(DEFAULT_OUT, verbose=False)  # built before the snapshot the workers receive
        try:
            resolve(sw, fmu_store=out / "fmus", flavour=flavour)
        except SweepError:
            if created:
                _remove_empty(out)
            raise
        if announce:
            print(f"sweep {sw.name}: {len(sw.runs)} runs -> {out}", file=sys.stderr)
        stats = execute(sw, out, scheduler=scheduler, workers=workers, keep_runs=keep_runs, progress=progress,
                        flavour=flavour)
        return stats, report(sw, out)


def sweep_command(path, out: Path | None = None, scheduler: str | None = None, workers: int | None = None,
                  keep_runs: bool = False, flavour: str = "python") -> int:
    """`quadfmu sweep`: 0 all runs ended (completed / stopped / crashed), 1 some failed, 2 bad input
    (a busy or unusable --out included), 130 interrupted (SIGINT), 143 terminated (SIGTERM): the
    results received are stored either way and a rerun resumes."""
    out = Path(out) if out else None
    return _sweep_command(path, out, scheduler, workers, keep_runs, flavour)


def _sweep_command(path, out, scheduler, workers, keep_runs, flavour) -> int:
    try:
        sw = parse_sweep(path)
        if workers is not None and workers < 1:
            raise SweepError(["--workers: must be >= 1"])
        out = out or Path("out") / "sweeps" / sw.name
        stats, files = run_in_folder(sw, out, scheduler=scheduler, workers=workers, keep_runs=keep_runs,
                                     flavour=flavour, announce=True)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        code = getattr(e, "exit_code", 130)   # the service's Interrupted: 130 / 143
        where = f"; finished runs are in {out / 'results.sqlite'} and {out / 'results.csv'} (rerun to resume)"
        print(("\nterminated" if code == 143 else "\ninterrupted") + (where if out else ""), file=sys.stderr)
        return code
    print(f"{stats['completed']} ran, {stats['failed']} failed, {stats['skipped']} already done "
          f"({stats['wall_s']:.0f} s); wrote {out / 'results.csv'}, " + ", ".join(str(f) for f in files))
    return 1 if stats["failed"] else 0


def _remove_empty(out: Path) -> None:
    from orchestrator.folderlock import LOCK_NAME

    try:
        if [p.name for p in out.iterdir()] == [LOCK_NAME]:
            (out / LOCK_NAME).unlink()
            out.rmdir()
    except OSError:
        pass
