"""What a study leaves in DIR: trials.csv, history.png, importance.png, the best gains file and
summary.md (best against hand-chosen on the training objective and on the held-out runs)."""
from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from .spec import Tuning


def _f(v, nd=4) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{nd}g}"


def write_trials(tu: Tuning, study, out: Path) -> Path:
    path = out / "trials.csv"
    names = [g.name for g in tu.gains]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["number", "state", "J", *names, "mean_rms_m", "mean_chattering_N_per_s", "runs_done",
                    "wall_s", "hand_chosen", "reason"])
        for t in study.trials:
            ua = t.user_attrs
            vals = tu.values(t.params) if all(g.same_as is None or g.same_as in t.params for g in tu.gains) else t.params
            w.writerow([t.number, t.state.name, _f(t.value, 6), *[_f(vals.get(n), 6) for n in names],
                        _f(ua.get("mean_rms_m"), 6), _f(ua.get("mean_chattering_N_per_s"), 6),
                        ua.get("runs_done", ""), _f(ua.get("wall_s"), 4), int(bool(ua.get("hand_chosen"))),
                        ua.get("reason", "")])
    return path


def importances(study) -> dict:
    import optuna
    from optuna.trial import TrialState

    done = [t for t in study.trials if t.state == TrialState.COMPLETE]
    if len(done) < 3 or len(study.best_trial.params) < 2:
        return {}
    try:
        return optuna.importance.get_param_importances(study)
    except (RuntimeError, ValueError):
        return {}


def plots(tu: Tuning, study, out: Path, imp: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.trial import TrialState

    files = []
    fig, ax = plt.subplots(figsize=(7, 4))
    done = [t for t in study.trials if t.state == TrialState.COMPLETE]
    if done:
        xs = [t.number for t in done]
        ys = [t.value for t in done]
        best, b = [], math.inf
        for y in ys:
            b = min(b, y)
            best.append(b)
        ax.plot(xs, ys, "o", ms=3, alpha=0.6, label="complete trial")
        ax.step(xs, best, where="post", color="C3", label="best so far")
        for st, mk, lab in ((TrialState.PRUNED, "x", "pruned"), (TrialState.FAIL, "v", "failed")):
            tt = [t for t in study.trials if t.state == st]
            if tt:
                ax.plot([t.number for t in tt], [max(ys)] * len(tt), mk, color="gray", label=f"{lab} (at top)")
        if max(ys) / max(min(ys), 1e-12) > 30:
            ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective J")
    ax.set_title(f"{tu.name}: objective history")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / "history.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    if imp:
        fig, ax = plt.subplots(figsize=(7, 0.4 * len(imp) + 1.2))
        names = list(imp)[::-1]
        ax.barh(names, [imp[n] for n in names])
        ax.set_xlabel("importance (fANOVA, Optuna)")
        ax.set_title(f"{tu.name}: parameter importance")
        fig.tight_layout()
        files.append(out / "importance.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def gains_file_text(tu: Tuning, best: dict) -> str:
    """The controller's gains file with the tuned values in place (comments kept, one line added per
    tuned gain): the format of controllers/gains/, which a scenario's [instances.ctrl.parameters] or
    controllers/gains/<controller>.toml can take as it is."""
    from controllers.common import GAINS_DIR

    src = (GAINS_DIR / f"{tu.controller}.toml").read_text(encoding="utf-8")
    lines = src.splitlines()
    ranges = {g.name: g for g in tu.gains}
    out = [f"# Tuned by `quadfmu tune {tu.path.name}` (study {tu.name!r}): the gains marked 'tuned' replace "
           f"the hand-chosen set; the rest is controllers/gains/{tu.controller}.toml unchanged."]
    for ln in lines:
        m = re.match(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)([^#]*?)(\s*)(#.*)?$", ln)
        if m and m.group(2) in best:
            g = ranges[m.group(2)]
            v = best[m.group(2)]
            out.append(f"# tuned: {g.describe()}, hand-chosen {m.group(4).strip()}")
            out.append(f"{m.group(1)}{m.group(2)}{m.group(3)}{float(v)!r}" + (f"{m.group(5)}{m.group(6)}"
                                                                             if m.group(6) else ""))
        else:
            out.append(ln)
    return "\n".join(out) + "\n"


def _runs_table(rows_a: list[dict], rows_b: list[dict]) -> list[str]:
    md = ["| run | hand-chosen: status / RMS m / chattering N/s / J | tuned: status / RMS m / chattering N/s / J |",
          "|---|---|---|"]
    for a, b in zip(rows_a, rows_b):
        def cell(r):
            return (f"{r.get('status')} / {_f(r.get('rms_error_m'), 3)} / {_f(r.get('chattering_N_per_s'), 3)}"
                    f" / {_f(r.get('J'), 4)}")
        md.append(f"| {a['label']} | {cell(a)} | {cell(b)} |")

    def mean(rows, k):
        v = [r.get(k) for r in rows if r.get(k) is not None and math.isfinite(r.get(k))]
        return sum(v) / len(v) if v else float("nan")
    for lab, k in (("mean RMS m", "rms_error_m"), ("mean chattering N/s", "chattering_N_per_s"), ("mean J", "J")):
        md.append(f"| **{lab}** | {_f(mean(rows_a, k), 4)} | {_f(mean(rows_b, k), 4)} |")
    md.append(f"| **runs completed** | {sum(r.get('status') == 'completed' for r in rows_a)}/{len(rows_a)} | "
              f"{sum(r.get('status') == 'completed' for r in rows_b)}/{len(rows_b)} |")
    return md


ADOPTION_RULE = ("a study's best set is adopted when, on the held-out runs, its mean J is lower than the "
                 "hand-chosen set's and no run the hand-chosen set completes crashes with it")


def adoption(hand: list[dict], tuned: list[dict]) -> tuple[bool, str]:
    """The adoption rule (``ADOPTION_RULE``, the one place it is written; the README and the
    reproduction's tuning section apply it): (adopt?, why) from the held-out rows of both sets
    (dicts with ``status`` and ``J``, in the same order)."""
    def mean_j(rows):
        v = [r["J"] for r in rows if r.get("J") is not None and math.isfinite(r["J"])]
        return sum(v) / len(v) if v else float("nan")
    if not hand or len(hand) != len(tuned):
        return False, "no held-out comparison"
    lost = [a.get("label", str(i)) for i, (a, b) in enumerate(zip(hand, tuned))
            if a.get("status") == "completed" and b.get("status") != "completed"]
    jh, jt = mean_j(hand), mean_j(tuned)
    if lost:
        return False, f"the tuned set crashes held-out runs the hand-chosen set completes ({', '.join(lost)})"
    if not jt < jh:
        return False, f"held-out mean J not lower ({_f(jt, 4)} against {_f(jh, 4)})"
    return True, f"held-out mean J {_f(jt, 4)} < {_f(jh, 4)}, no run lost"


def read_holdout(summary_md: str) -> tuple[list[dict], list[dict]]:
    """The held-out rows (hand-chosen, tuned) of a summary.md written by :func:`summary` (label,
    status, J per run): the table :func:`_runs_table` writes, read back."""
    hand, tuned = [], []
    lines = summary_md.splitlines()
    try:
        start = lines.index("## Held-out runs (not seen by the optimiser)")
    except ValueError:
        return [], []
    for ln in lines[start + 1:]:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        if len(cells) != 3 or cells[0].startswith(("run", "---", "**")):
            continue
        for cell, rows in ((cells[1], hand), (cells[2], tuned)):
            parts = [x.strip() for x in cell.split("/")]
            rows.append({"label": cells[0], "status": parts[0], "J": float(parts[-1]) if parts[-1] != "-" else math.nan})
    return hand, tuned


def summary(tu: Tuning, study, out: Path, n_train: int, stats: dict, holdout: tuple | None,
            imp: dict, files: list[Path]) -> Path:
    from optuna.trial import TrialState

    states = [t.state for t in study.trials]
    md = [f"# Tuning study `{tu.name}` ({tu.controller})", ""]
    if tu.description:
        md += [tu.description, ""]
    md += [f"{len(study.trials)} trials: {states.count(TrialState.COMPLETE)} complete, "
           f"{states.count(TrialState.PRUNED)} pruned, {states.count(TrialState.FAIL)} failed; "
           f"{n_train} training runs per trial; sampler {tu.sampler} (seed {tu.sampler_seed}), "
           f"pruning {'on' if tu.pruning else 'off'}.",
           f"Objective J per run: RMS tracking error (m) + {tu.chattering_weight:g} x chattering (N/s); a run "
           f"that did not complete: {tu.incomplete_penalty:g} + the fraction it did not fly; J of a trial: "
           "the mean over its runs.", ""]
    if stats.get("wall_s"):
        md += [f"This invocation: {stats['runs']} runs ({stats.get('flavour', 'python')} FMUs) in {stats['wall_s']:.0f} s "
               f"({stats['runs'] / stats['wall_s']:.2f} runs/s), {stats['complete']} trials complete, "
               f"{stats['pruned']} pruned, {stats['failed']} failed.", ""]
    try:
        best = study.best_trial
    except ValueError:
        md += ["No trial completed."]
        (out / "summary.md").write_text("\n".join(md) + "\n")
        return out / "summary.md"
    hand = [t for t in study.trials if t.user_attrs.get("hand_chosen")]
    md += ["| gain | range | hand-chosen | best (trial %d) | importance |" % best.number, "|---|---|---|---|---|"]
    bv = tu.values(best.params)
    for g in tu.gains:
        md.append(f"| {g.name} | {g.describe()} | {_f(tu.hand_chosen.get(g.name), 4)} | "
                  f"{_f(bv.get(g.name), 4)} | {_f(imp.get(g.name), 2)} |")
    md += ["", f"Training J: best {_f(best.value, 4)} (mean RMS {_f(best.user_attrs.get('mean_rms_m'), 3)} m, "
           f"chattering {_f(best.user_attrs.get('mean_chattering_N_per_s'), 3)} N/s)"]
    if hand:
        h = hand[0]
        md[-1] += (f"; hand-chosen (trial {h.number}) {h.state.name.lower()} {_f(h.value, 4)} "
                   f"(mean RMS {_f(h.user_attrs.get('mean_rms_m'), 3)} m, chattering "
                   f"{_f(h.user_attrs.get('mean_chattering_N_per_s'), 3)} N/s)")
    md[-1] += "."
    if holdout:
        a, b = holdout
        ok, why = adoption(a, b)
        md += ["", "## Held-out runs (not seen by the optimiser)", ""] + _runs_table(a, b)
        md += ["", f"Adoption rule ({ADOPTION_RULE}): {'adopt' if ok else 'do not adopt'}: {why}."]
    md += ["", "Files: " + ", ".join(f"[{f.name}]({f.name})" for f in files)]
    (out / "summary.md").write_text("\n".join(md) + "\n")
    return out / "summary.md"
