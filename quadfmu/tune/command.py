"""`quadfmu tune`: the command (exit codes 0 / 1 / 2 / 130)."""
from __future__ import annotations

import sys
from pathlib import Path

from .spec import TuningError, parse_tuning


def tune_command(path, trials: int | None = None, out: Path | None = None, scheduler: str | None = None,
                 workers: int | None = None, progress: bool = True) -> int:
    """0 the study holds the trials asked for (and at least one completed), 1 none completed,
    2 bad input (nothing ran), 130 interrupted (rerun to resume)."""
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
        return _study(tu, out, trials, scheduler, workers, progress)


def _study(tu, out: Path, trials, scheduler, workers, progress) -> int:
    from quadfmu.build import DEFAULT_OUT, build_all

    from .report import gains_file_text, importances, plots, summary, write_trials
    from .study import evaluate, finished, open_study, resolve_runs, run_trials

    build_all(DEFAULT_OUT, verbose=False)   # before the snapshot the workers receive
    try:
        train, held = resolve_runs(tu, out / "fmus")
    except TuningError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    n = trials or tu.trials
    study = open_study(tu, out)
    print(f"tune {tu.name}: {len(tu.gains)} gains, {len(train)} training runs per trial, "
          f"{finished(study)}/{n} trials done -> {out}", file=sys.stderr)
    from quadfmu.sweep import open_client

    client, cluster = open_client(scheduler, workers)
    stats = {"runs": 0, "complete": 0, "pruned": 0, "failed": 0, "wall_s": 0.0}
    try:
        from quadfmu.sweep import SweepError
        from quadfmu.sweep.cluster import prepare_workers

        try:  # every worker's environment checked, the FMUs by content (README 'Sweeps')
            fmus = prepare_workers(client, [r.spec["overrides"] for r in [*train, *(held or [])]])
        except SweepError as e:
            for pr in e.problems:
                print(pr, file=sys.stderr)
            return 2
        for r in [*train, *(held or [])]:
            r.spec["fmus"] = fmus
        try:
            stats = run_trials(tu, study, train, n, client, progress=progress)
        except KeyboardInterrupt:
            print(f"\ninterrupted; the study is in {out / 'study.db'} (rerun to resume)", file=sys.stderr)
            return 130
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
