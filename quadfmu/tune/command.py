"""`quadfmu tune`: the command (exit codes 0 / 1 / 2 / 130 / 143).

The study's folder (``--out``) is locked for the whole command (``orchestrator.folderlock``, as a
run's and a sweep's folder): a second ``quadfmu tune`` into it fails at once, naming the holder.
A folder that holds this study (``study.db`` with the tuning file's fingerprint,
:meth:`Tuning.fingerprint`) is resumed; one that holds a study of another tuning file, or of
another name, is refused; ``--force`` removes the earlier study's files, whichever it is, and
starts over (as ``quadfmu run --force`` replaces an earlier run); a non-empty folder without
``study.db`` is refused either way (``--force`` never deletes what is not a study).
SIGINT (Ctrl-C) and SIGTERM stop the study alike: the trials in flight are recorded failed
("interrupted"), the cluster is closed, the folder's lock released; exit 130 / 143, and the same
command resumes.
"""
from __future__ import annotations

import shutil
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

from .spec import TuningError, parse_tuning

STUDY_DB = "study.db"
FINGERPRINT_ATTR = "tuning_fingerprint"


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the client's main thread (no FMU runs there): the Ctrl-C path."""


@contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises :class:`Terminated` and SIGINT KeyboardInterrupt in the main thread while the study
    runs (no-op elsewhere).  The handler only records the signal; the trial loop raises it at its next
    poll (every 50 ms), between two results, so no trial is left half-told and no exception is raised
    where Python drops it (a destructor such as a Dask future's ``__del__``)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    from .study import RAISED

    def handler(signum, frame):   # flag only: the trial loop raises it between two runs' results
        RAISED.append(Terminated() if signum == signal.SIGTERM else KeyboardInterrupt())

    old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        RAISED.clear()


def _check_folder(tu, out: Path, force: bool) -> list[str]:
    """Problems of ``out`` for this study (module docstring); with ``force`` an earlier study there
    is removed instead."""
    from orchestrator.folderlock import LOCK_NAME

    entries = [p for p in out.iterdir() if p.name != LOCK_NAME] if out.is_dir() else []
    if not [p for p in entries if p.name != "fmus"]:   # new, or only the FMU snapshot of a refused start
        return []
    db = out / STUDY_DB
    if not db.is_file():
        return [f"--out {out}: the folder is not empty and holds no study ({STUDY_DB}); fix: choose a new or "
                "empty folder"]
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        names = {s.study_name: s.user_attrs.get(FINGERPRINT_ATTR)
                 for s in optuna.get_all_study_summaries(f"sqlite:///{db}")}
    except Exception as e:  # noqa: BLE001 - not an Optuna database
        names, why = None, f"{type(e).__name__}: {e}"
    if force:
        for p in entries:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        return []
    if names is not None and tu.name in names and names[tu.name] in (tu.fingerprint(), None):
        return []   # this study (None: written before fingerprints were recorded): resume
    if names is None:
        what = f"{STUDY_DB} is not a study database ({why[:120]})"
    elif tu.name not in names:
        what = f"it holds the study {', '.join(sorted(names))!s}, not {tu.name!r}"
    else:
        what = f"its study {tu.name!r} was made with another version of {tu.path.name} (other gains, " \
               "ranges, training runs, objective or sampler)"
    return [f"--out {out}: {what}; fix: use --force to replace it, or another --out"]


def tune_command(path, trials: int | None = None, out: Path | None = None, scheduler: str | None = None,
                 workers: int | None = None, progress: bool = True, flavour: str | None = None,
                 force: bool = False) -> int:
    """0 the study holds the trials asked for (and at least one completed), 1 none completed,
    2 bad input (nothing ran), 130 interrupted (SIGINT), 143 terminated (SIGTERM); rerun to resume."""
    try:
        tu = parse_tuning(path)
    except TuningError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    if trials is not None and trials < 1:
        print("--trials: must be >= 1", file=sys.stderr)
        return 2
    if workers is not None and workers < 1:
        print("--workers: must be >= 1", file=sys.stderr)
        return 2
    from orchestrator.folderlock import FolderBusy, FolderUnusable, lock_folder

    out = Path(out) if out else Path("out") / "tune" / tu.name
    try:   # one study per folder, as one sweep per folder
        lock = lock_folder(out, "tune")
    except (FolderBusy, FolderUnusable) as e:
        print(f"--out {e}", file=sys.stderr)
        return 2
    with lock:
        problems = _check_folder(tu, out, force)
        if problems:
            for pr in problems:
                print(pr, file=sys.stderr)
            return 2
        return _study(tu, out, trials, scheduler, workers, progress, flavour)


def _study(tu, out: Path, trials, scheduler, workers, progress, flavour) -> int:
    from quadfmu.build import DEFAULT_OUT, build_all

    from .report import gains_file_text, importances, plots, summary, write_trials
    from .study import DEFAULT_FLAVOUR, evaluate, finished, open_study, resolve_runs, run_trials

    flavour = flavour or DEFAULT_FLAVOUR
    build_all(DEFAULT_OUT, verbose=False)   # before the snapshot the workers receive
    try:
        train, held = resolve_runs(tu, out / "fmus", flavour)
    except TuningError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    n = trials or tu.trials
    study = open_study(tu, out)
    study.set_user_attr(FINGERPRINT_ATTR, tu.fingerprint())
    print(f"tune {tu.name}: {len(tu.gains)} gains, {len(train)} training runs per trial ({flavour} FMUs), "
          f"{finished(study)}/{n} trials done -> {out}", file=sys.stderr)
    from quadfmu.sweep import open_client

    client, cluster = open_client(scheduler, workers)
    stats = {"runs": 0, "complete": 0, "pruned": 0, "failed": 0, "wall_s": 0.0}
    try:
        from quadfmu.sweep import SweepError
        from quadfmu.sweep.cluster import prepare_workers

        try:  # every worker's environment checked, the FMUs by content (README 'Sweeps')
            fmus = prepare_workers(client, [r.spec["overrides"] for r in [*train, *(held or [])]], flavour)
        except SweepError as e:
            for pr in e.problems:
                print(pr, file=sys.stderr)
            return 2
        for r in [*train, *(held or [])]:
            r.spec["fmus"] = fmus
        try:
            with _sigterm_as_interrupt():
                stats = run_trials(tu, study, train, n, client, progress=progress)
            stats["flavour"] = flavour
        except KeyboardInterrupt as e:
            how, code = ("terminated (SIGTERM)", 143) if isinstance(e, Terminated) else ("interrupted", 130)
            print(f"\n{how}; the study is in {out / STUDY_DB} (rerun the same command to resume)",
                  file=sys.stderr)
            return code
        try:
            best = study.best_trial
        except ValueError:
            best = None
        hold = None
        if best is not None and held:
            print(f"held-out: {len(held)} runs with the hand-chosen and the tuned gains", file=sys.stderr)
            hand = {g.name: tu.hand_chosen[g.name] for g in tu.gains if g.name in tu.hand_chosen}
            hold = (evaluate(tu, held, hand, client), evaluate(tu, held, tu.values(best.params), client))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    files = [write_trials(tu, study, out)]
    imp = importances(study) if best is not None else {}
    files += plots(tu, study, out, imp)
    if best is not None:
        g = out / f"{tu.controller}.toml"
        g.write_text(gains_file_text(tu, tu.values(best.params)))
        files.append(g)
    s = summary(tu, study, out, len(train), stats, hold, imp, files)
    if best is None:
        print(f"no trial completed; see {out / 'trials.csv'}", file=sys.stderr)
        return 1
    print(f"best J {best.value:.4g} (trial {best.number}): " + ", ".join(f"{k} = {v:.4g}" for k, v in tu.values(best.params).items()))
    print(f"wrote {s}, " + ", ".join(str(f) for f in files))
    return 0
