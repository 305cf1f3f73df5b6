"""Running the reproduction's scenarios (with seeds) and the helpers experiments format
their results with: mean ± 95 % interval, status, the error overlay figure."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from quadfmu.analysis import flight_metrics, fmt, tracking
from quadfmu.figures import pyplot, save_figure, thin
from quadfmu.seeds import seed_overrides

REPO = Path(__file__).resolve().parents[2]
SCEN = REPO / "scenarios"
# the report's noise seeds are FIRST_SEED, FIRST_SEED + 1, ...: none of them chose a gain (the hand-chosen
# gains were checked on seeds 1-10 (controllers/README.md), the tuning studies train on 101-102 and hold
# out 201-202)
FIRST_SEED = 301
# the metrics also computed after the take-off transient (Runner.run(after=...))
AFTER_METRICS = ("path_error_pct", "path_distance_m", "rms_error_m", "max_error_m")


def ci95(values: list[float]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and not math.isnan(x)], float)
    if len(v) == 0:
        return float("nan"), float("nan")
    if len(v) == 1:
        return float(v[0]), float("nan")
    from quadfmu.stats import t_quantile

    return float(v.mean()), float(t_quantile(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


class Runner:
    """Runs scenarios (with seeds), keeps results, shows progress."""

    def __init__(self, out: Path, seeds: int, backend: str, total: int, stop: float | None = None,
                 flavour: str = "python"):
        self.out, self.seeds, self.backend, self.stop, self.flavour = out, seeds, backend, stop, flavour
        self.figures = out / "figures"
        self.total, self.done, self.t0 = total * seeds, 0, time.time()
        self.results: dict[str, list[dict]] = {}
        self.calls: dict[str, tuple[str, dict]] = {}   # tag -> (scenario stem, overrides) as run
        self.progress = True   # the progress line (off in the workers of .schedule)
        self.bar = None        # its orchestrator.progress.Progress, made at the first report
        # how run_many runs its jobs: None here, one after the other; .schedule sets a function
        # spreading them over its worker processes (jobs, costs) -> [(runs, calls entry)]
        self.spread = None

    def _progress(self, label: str) -> None:
        self.report(self.done, self.total, label)

    def report(self, done: int, total: int, label: str) -> None:
        """The reproduction's progress line (orchestrator.progress: whole lines off a terminal)."""
        if not self.progress:
            return
        if self.bar is None:
            from orchestrator.progress import Progress

            self.bar = Progress(total, desc="reproduce", unit="run")
        self.bar.set(done, postfix=label, total=total)

    def end_progress(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def run(self, scenario: str, overrides: dict | None = None, tag: str | None = None,
            after: float | None = None) -> list[dict]:
        """``scenario`` on each of the report's seeds (:data:`FIRST_SEED` on), its results kept as
        ``results[tag]``. The first seed's run folder has its CSVs (the figures, a reader); the others
        record in memory only, and only the first keeps its recorded arrays (``"data"``). ``after``: the metrics also from that time on (keys ``<metric>_after``)."""
        from orchestrator import run_scenario

        from quadfmu.flavours import flavour_overrides

        tag = tag or scenario
        self.calls[tag] = (scenario, dict(overrides or {}))
        runs = []
        for k in range(self.seeds):
            ov = dict(overrides or {})
            ov.update(seed_overrides(SCEN / f"{scenario}.toml", FIRST_SEED + k))
            if self.stop is not None:
                ov["stop"] = self.stop
            self._progress(f"{tag} seed {k + 1}")
            ov = flavour_overrides(SCEN / f"{scenario}.toml", ov, self.flavour)
            res = run_scenario(SCEN / f"{scenario}.toml", overrides=ov,
                               out_dir=self.out / "runs" / f"{tag}-seed{k + 1}", backend=self.backend,
                               force=True,   # the report's own run folders: a rerun replaces them
                               # the first seed: the CSVs too; every seed: the values without reading them back
                               recording="both" if k == 0 else "memory")
            data = res.load()
            meta = res.info.get("scenario", {}).get("meta", {}) if isinstance(res.info, dict) else {}
            m = flight_metrics(data, drop_time=meta.get("drop_time"), hold_end=meta.get("hold_end"))
            if after is not None:
                m.update({f"{key}_after": v for key, v in flight_metrics(data, t_from=after).items()
                          if key in AFTER_METRICS})
            runs.append({"status": res.status, "t_end": res.t_end, "message": res.message,
                         "wall_time": res.wall_time, "metrics": m, "dir": str(res.out_dir), "seed": FIRST_SEED + k,
                         **({"data": data} if k == 0 else {})})   # the figures draw the first seed
            self.done += 1
        self.results[tag] = runs
        return runs

    def run_many(self, jobs: list[tuple[str, dict, str]], costs: list[float] | None = None) -> list[list[dict]]:
        """``run(scenario, overrides, tag)`` for each job, results kept in job order as ``run`` keeps
        them; the runs without their recorded arrays (no "data": they may have run in another
        process). ``costs`` (one per job, any unit): the longest are started first when spread."""
        if self.spread is None:
            out = [[{k: v for k, v in r.items() if k != "data"} for r in self.run(*job)] for job in jobs]
            for (_, _, tag), runs in zip(jobs, out):
                self.results[tag] = runs
            return out
        out = []
        for (scenario, overrides, tag), (runs, call) in zip(jobs, self.spread(jobs, costs)):
            self.calls[tag], self.results[tag] = call, runs
            self.done += len(runs)
            out.append(runs)
        return out


def stat(runs: list[dict], key: str, nd: int = 2) -> str:
    mean, ci = ci95([r["metrics"].get(key, float("nan")) for r in runs])
    if math.isnan(ci):
        return fmt(mean, nd)
    return f"{fmt(mean, nd)} ± {fmt(ci, nd)}"


def status(runs: list[dict]) -> str:
    """"completed" (every seed), else the count and where they crashed: "7/10 completed; crashed at 10.2-10.3 s"."""
    if not runs:
        return "-"
    done = sum(r["status"] == "completed" for r in runs)
    if done == len(runs):
        return "completed" if len(runs) == 1 else f"{done}/{len(runs)} completed"
    ends = sorted(r["t_end"] for r in runs if r["status"] == "crashed")
    other = sorted({r["status"] for r in runs} - {"completed", "crashed"})
    lo, hi = (f"{ends[0]:.1f}", f"{ends[-1]:.1f}") if ends else ("", "")
    span = (f"{lo} s" if lo == hi else f"{lo}-{hi} s") if ends else ""
    return (f"{done}/{len(runs)} completed" + (f"; crashed at {span}" if span else "")
            + (f"; {', '.join(other)}" if other else ""))


def completes(runs: list[dict]) -> list[float]:
    """Per seed: 1.0 if the run completed, else 0.0 (a rule's value)."""
    return [1.0 if r["status"] == "completed" else 0.0 for r in runs]


def values(runs: list[dict], key: str, never: float | None = None) -> list[float]:
    """Per seed: the metric ``key`` (NaN where missing). ``never``: the value of a completed run whose
    metric is NaN (a recovery that never came: +inf, so that "recovers later than" holds)."""
    out = []
    for r in runs:
        v = r["metrics"].get(key, float("nan"))
        if never is not None and math.isnan(v) and r["status"] == "completed":
            v = never
        out.append(v if r["status"] == "completed" or never is None else float("nan"))
    return out


def ratios(a: list[dict], b: list[dict], key: str) -> list[float]:
    """Per seed (paired by seed): a's metric over b's; NaN where either did not complete."""
    out = []
    for x, y in zip(a, b):
        vx, vy = x["metrics"].get(key, float("nan")), y["metrics"].get(key, float("nan"))
        ok = x["status"] == y["status"] == "completed" and vy and not math.isnan(vx)
        out.append(vx / vy if ok else float("nan"))
    return out


def interval(vals: list[float], nd: int = 2) -> str:
    """mean ± 95 % interval of finite values ("n/a" if none; the count when some are missing)."""
    finite = [v for v in vals if v is not None and math.isfinite(v)]
    mean_, ci = ci95(finite)
    if not finite:
        return "n/a"
    txt = fmt(mean_, nd) if math.isnan(ci) else f"{fmt(mean_, nd)} ± {fmt(ci, nd)}"
    return txt + (f" ({len(finite)} of {len(vals)})" if len(finite) < len(vals) else "")


def all_completed(runs) -> bool:
    return all(r["status"] == "completed" for r in runs)


def mean(runs, key) -> float:
    return ci95([r["metrics"].get(key, float("nan")) for r in runs])[0]


def overlay_error(runner: Runner, tags: list[str], labels: list[str], path: Path, title: str) -> None:
    from controllers.metrics import position_error_norm

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for tag, lab in zip(tags, labels):
        tr = tracking(runner.results[tag][0]["data"])
        if tr is not None:
            ax.plot(*thin(tr[0], position_error_norm(tr[1], tr[2])), lw=1.0, label=lab)
    ax.set_xlabel("time (s)"), ax.set_ylabel("||r - r_ref|| (m)"), ax.set_title(title)
    ax.grid(alpha=0.3), ax.legend()
    save_figure(plt, fig, path, dict(left=0.10, right=0.97, bottom=0.14, top=0.91))
