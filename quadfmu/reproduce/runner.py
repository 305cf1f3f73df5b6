"""Running the reproduction's scenarios (with seeds) and the helpers experiments format
their results with: mean ± 95 % interval, status, the error overlay figure."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from quadfmu.analysis import _plt, flight_metrics, fmt, save_figure, thin, tracking
from quadfmu.seeds import seed_overrides

REPO = Path(__file__).resolve().parents[2]
SCEN = REPO / "scenarios"


def ci95(values: list[float]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and not math.isnan(x)], float)
    if len(v) == 0:
        return float("nan"), float("nan")
    if len(v) == 1:
        return float(v[0]), float("nan")
    from scipy.stats import t as student

    return float(v.mean()), float(student.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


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
        # how run_many runs its jobs: None here, one after the other; .schedule sets a function
        # spreading them over its worker processes (jobs, costs) -> [(runs, calls entry)]
        self.spread = None

    def _progress(self, label: str) -> None:
        if not self.progress:
            return
        el = time.time() - self.t0
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        sys.stderr.write(f"\r[{self.done}/{self.total}] {label:<40.40} {el:6.0f} s elapsed, "
                         f"~{eta:4.0f} s left ")
        sys.stderr.flush()

    def run(self, scenario: str, overrides: dict | None = None, tag: str | None = None) -> list[dict]:
        from orchestrator import run_scenario

        from quadfmu.flavours import flavour_overrides

        tag = tag or scenario
        self.calls[tag] = (scenario, dict(overrides or {}))
        runs = []
        for k in range(self.seeds):
            ov = dict(overrides or {})
            if k:
                ov.update(seed_overrides(SCEN / f"{scenario}.toml", 1 + k))
            if self.stop is not None:
                ov["stop"] = self.stop
            self._progress(f"{tag} seed {k + 1}")
            ov = flavour_overrides(SCEN / f"{scenario}.toml", ov, self.flavour)
            res = run_scenario(SCEN / f"{scenario}.toml", overrides=ov,
                               out_dir=self.out / "runs" / f"{tag}-seed{k + 1}", backend=self.backend,
                               force=True,   # the report's own run folders: a rerun replaces them
                               recording="both")   # the CSVs, and the values without reading them back
            data = res.load()
            meta = res.info.get("scenario", {}).get("meta", {}) if isinstance(res.info, dict) else {}
            m = flight_metrics(data, drop_time=meta.get("drop_time"), hold_end=meta.get("hold_end"))
            runs.append({"status": res.status, "t_end": res.t_end, "message": res.message,
                         "wall_time": res.wall_time, "metrics": m, "dir": str(res.out_dir), "data": data})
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
    st = [r["status"] if r["status"] != "crashed" else f"crashed at {r['t_end']:.1f} s" for r in runs]
    return st[0] if len(set(st)) == 1 else ", ".join(st)


def all_completed(runs) -> bool:
    return all(r["status"] == "completed" for r in runs)


def mean(runs, key) -> float:
    return ci95([r["metrics"].get(key, float("nan")) for r in runs])[0]


def overlay_error(runner: Runner, tags: list[str], labels: list[str], path: Path, title: str) -> None:
    from controllers.metrics import position_error_norm

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for tag, lab in zip(tags, labels):
        tr = tracking(runner.results[tag][0]["data"])
        if tr is not None:
            ax.plot(*thin(tr[0], position_error_norm(tr[1], tr[2])), lw=1.0, label=lab)
    ax.set_xlabel("time (s)"), ax.set_ylabel("||r - r_ref|| (m)"), ax.set_title(title)
    ax.grid(alpha=0.3), ax.legend()
    save_figure(plt, fig, path, dict(left=0.10, right=0.97, bottom=0.14, top=0.91))
