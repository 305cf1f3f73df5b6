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
import sys
from pathlib import Path

from .spec import TuningError, parse_tuning

STUDY_DB = "study.db"
FINGERPRINT_ATTR = "tuning_fingerprint"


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


def _ship_fmus(service, runs, flavour) -> bool:
    """Every worker's environment checked and the runs' FMUs sent by content (README 'Sweeps');
    False (the problems printed) for a worker that differs."""
    from quadfmu.sweep import SweepError
    from quadfmu.sweep.cluster import prepare_workers

    try:
        fmus = prepare_workers(service.client, [r.spec["overrides"] for r in runs], flavour)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return False
    for r in runs:
        r.spec["fmus"] = fmus
    return True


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
    from quadfmu.execution import open_service

    stats = {"runs": 0, "complete": 0, "pruned": 0, "failed": 0, "wall_s": 0.0}
    hold, best = None, None
    try:
        with open_service(scheduler, workers) as service:
            if not _ship_fmus(service, [*train, *(held or [])], flavour):
                return 2
            stats = {**run_trials(tu, study, train, n, service, progress=progress), "flavour": flavour}
            try:
                best = study.best_trial
            except ValueError:
                best = None
            if best is not None and held:
                print(f"held-out: {len(held)} runs with the hand-chosen and the tuned gains", file=sys.stderr)
                hand = {g.name: tu.hand_chosen[g.name] for g in tu.gains if g.name in tu.hand_chosen}
                hold = (evaluate(tu, held, hand, service), evaluate(tu, held, tu.values(best.params), service))
    except KeyboardInterrupt as e:   # the service's Interrupted (130 / 143), or Ctrl-C outside it
        code = getattr(e, "exit_code", 130)
        how = "terminated (SIGTERM)" if code == 143 else "interrupted"
        print(f"\n{how}; the study is in {out / STUDY_DB} (rerun the same command to resume)", file=sys.stderr)
        return code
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
