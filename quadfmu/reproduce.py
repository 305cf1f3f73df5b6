"""`quadfmu reproduce`: the paper's experiments through the FMUs, side by side with the paper.

Every run is a shipped scenario in scenarios/ (see scenarios/generate.py for the
choices), run through the orchestrator's `fmi` backend with the one gain set of
each controller. The report states each of the paper's claims and whether it
reproduced, with the measured figure; nothing here is tuned to make a claim true.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from quadfmu.analysis import flight_metrics, fmt, plot_run, tracking

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "scenarios"
EFFICIENCIES = (0.7, 0.6, 0.5, 0.4, 0.3)
PAPER_TABLE1 = {"smc_sign": (18.15, 62.72), "mrac": (12.47, 13.11), "asmc": (3.18, 42.80)}


def _ci95(values: list[float]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and not math.isnan(x)], float)
    if len(v) == 0:
        return float("nan"), float("nan")
    if len(v) == 1:
        return float(v[0]), float("nan")
    from scipy.stats import t as student

    return float(v.mean()), float(student.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


class Runner:
    """Runs scenarios (with seeds), keeps results, shows progress."""

    def __init__(self, out: Path, seeds: int, backend: str, total: int, stop: float | None = None):
        self.out, self.seeds, self.backend, self.stop = out, seeds, backend, stop
        self.total, self.done, self.t0 = total * seeds, 0, time.time()
        self.results: dict[str, list[dict]] = {}

    def _progress(self, label: str) -> None:
        el = time.time() - self.t0
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        sys.stderr.write(f"\r[{self.done}/{self.total}] {label:<40.40} {el:6.0f} s elapsed, "
                         f"~{eta:4.0f} s left ")
        sys.stderr.flush()

    def run(self, scenario: str, overrides: dict | None = None, tag: str | None = None) -> list[dict]:
        from orchestrator import run_scenario

        tag = tag or scenario
        runs = []
        for k in range(self.seeds):
            ov = dict(overrides or {})
            if k:
                ov["seed"] = 1 + k
                for inst, base in (("sensor", 0), ("mocap", 0), ("attitude", 1000)):
                    if _has_instance(scenario, inst):
                        ov[f"{inst}.seed"] = 1 + k + base
            if self.stop is not None:
                ov["stop"] = self.stop
            self._progress(f"{tag} seed {k + 1}")
            res = run_scenario(SCEN / f"{scenario}.toml", overrides=ov,
                               out_dir=self.out / "runs" / f"{tag}-seed{k + 1}", backend=self.backend)
            data = res.load()
            meta = res.info.get("scenario", {}).get("meta", {}) if isinstance(res.info, dict) else {}
            m = flight_metrics(data, drop_time=meta.get("drop_time"), hold_end=meta.get("hold_end"))
            runs.append({"status": res.status, "t_end": res.t_end, "message": res.message,
                         "wall_time": res.wall_time, "metrics": m, "dir": str(res.out_dir), "data": data})
            self.done += 1
        self.results[tag] = runs
        return runs


def _has_instance(scenario: str, inst: str) -> bool:
    return f"[instances.{inst}]" in (SCEN / f"{scenario}.toml").read_text()


def _stat(runs: list[dict], key: str, nd: int = 2) -> str:
    mean, ci = _ci95([r["metrics"].get(key, float("nan")) for r in runs])
    if math.isnan(ci):
        return fmt(mean, nd)
    return f"{fmt(mean, nd)} ± {fmt(ci, nd)}"


def _status(runs: list[dict]) -> str:
    st = [r["status"] if r["status"] != "crashed" else f"crashed at {r['t_end']:.1f} s" for r in runs]
    return st[0] if len(set(st)) == 1 else ", ".join(st)


def _all_completed(runs) -> bool:
    return all(r["status"] == "completed" for r in runs)


def _mean(runs, key) -> float:
    return _ci95([r["metrics"].get(key, float("nan")) for r in runs])[0]


def _overlay_error(runner: Runner, tags: list[str], labels: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from controllers.metrics import position_error_norm

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for tag, lab in zip(tags, labels):
        tr = tracking(runner.results[tag][0]["data"])
        if tr is not None:
            ax.plot(tr[0], position_error_norm(tr[1], tr[2]), lw=1.0, label=lab)
    ax.set_xlabel("time (s)"), ax.set_ylabel("||r - r_ref|| (m)"), ax.set_title(title)
    ax.grid(alpha=0.3), ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# which experiments each claim of the paper is judged on (the fast-run test uses this)
CLAIM_SOURCES = {
    "SMC chatters; a boundary layer removes it": ("smc_spiral",),
    "SMC survives one propeller at 75 %": ("smc_spiral",),
    "SMC fails for lower efficiencies": ("smc_spiral", "smc_efficiency"),
    "SMC crashes under the roll fault": ("smc_roll_fault",),
    "MRAC and ASMC survive the roll fault and 50 %": ("mrac_faults", "asmc_faults"),
    "MRAC's inputs vary more than ASMC's": ("mrac_faults", "asmc_faults"),
    "ASMC has the smallest path-following error of SMC, MRAC, ASMC": ("table1",),
    "ASMC returns to the reference altitude about 8 s after the drop": ("flight_test",),
}

EXPERIMENTS = ("smc_spiral", "smc_efficiency", "smc_roll_fault", "mrac_faults", "asmc_faults", "table1",
               "flight_test")


def reproduce(out: Path, seeds: int = 1, only: str | None = None, backend: str = "fmi",
              stop: float | None = None, sweeps: bool = False) -> int:
    """Run the experiments (names containing ``only``), write out/report.md; 0 on success."""
    from quadfmu.build import DEFAULT_OUT

    if not (DEFAULT_OUT / "QuadrotorPlant.fmu").exists():
        print(f"FMUs missing in {DEFAULT_OUT}: run `quadfmu build` first", file=sys.stderr)
        return 2
    wanted = [w.strip() for w in only.split(",")] if only else []
    chosen = [e for e in EXPERIMENTS if not wanted or any(w in e for w in wanted)]
    if not chosen:
        print(f"--only {only!r} matches no experiment; names: {', '.join(EXPERIMENTS)}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    fig = out / "figures"
    fig.mkdir(exist_ok=True)
    sizes = {"smc_spiral": 4, "smc_efficiency": len(EFFICIENCIES), "smc_roll_fault": 2, "mrac_faults": 1,
             "asmc_faults": 1, "table1": 5, "flight_test": 4}
    R = Runner(out, seeds, backend, sum(sizes[e] for e in chosen), stop)
    md = ["# quadfmu reproduction of the paper's experiments", "",
          f"Backend `{backend}`, {seeds} noise seed(s) per experiment"
          + (" (mean ± 95 % interval)" if seeds > 1 else " (one run, as the paper)")
          + (f", missions cut at {stop} s (fast mode)" if stop else "") + ".",
          "Metrics (`controllers/metrics.py`): path-following error = 100 ∫||r − r_ref|| dt / ∫||r_ref|| dt "
          "on the true position; RMS and max of ||r − r_ref|| (m); chattering = total variation of the "
          "rotor thrust commands per second, mean over rotors (N/s); peak variation = largest change of a "
          "thrust command between two samples (N); recovery = time after the drop until the altitude "
          "error stays within 5 cm.", ""]
    claims: list[tuple[str, str, str]] = []

    if "smc_spiral" in chosen:
        a, b = R.run("spiral_smc_sign"), R.run("spiral_smc")
        quiet = {f"sensor.noise_{g}": 0.0 for g in ("position", "velocity", "attitude", "rates", "rotors")}
        a0 = R.run("spiral_smc_sign", quiet, tag="spiral_smc_sign_noise_free")
        b0 = R.run("spiral_smc", quiet, tag="spiral_smc_noise_free")
        plot_run(a[0]["data"], fig, "SMC (sign): spiral, 75 % from 17 s", prefix="fig3-5_smc_sign_")
        plot_run(b[0]["data"], fig, "SMC (boundary layer)", prefix="fig3-5_smc_bl_")
        md += ["## 1. SMC on the spiral (Figures 3-5)", "",
               "Rotor 1 at 75 % from 17 s (the text; Figure 3's caption says 20 s), noise at 200 Hz, "
               "biased estimates.", "",
               "| controller | status | path error % | RMS m | chattering N/s |", "|---|---|---|---|---|",
               f"| SMC sign | {_status(a)} | {_stat(a, 'path_error_pct')} | {_stat(a, 'rms_error_m', 3)} | "
               f"{_stat(a, 'chattering_N_per_s', 1)} |",
               f"| SMC boundary layer | {_status(b)} | {_stat(b, 'path_error_pct')} | "
               f"{_stat(b, 'rms_error_m', 3)} | {_stat(b, 'chattering_N_per_s', 1)} |",
               f"| SMC sign, noise-free feedback | {_status(a0)} | {_stat(a0, 'path_error_pct')} | "
               f"{_stat(a0, 'rms_error_m', 3)} | {_stat(a0, 'chattering_N_per_s', 1)} |",
               f"| SMC boundary layer, noise-free feedback | {_status(b0)} | {_stat(b0, 'path_error_pct')} | "
               f"{_stat(b0, 'rms_error_m', 3)} | {_stat(b0, 'chattering_N_per_s', 2)} |", "",
               "With noise-free feedback the sign law still switches at the sampling rate while the "
               "boundary layer is smooth; with the paper's noise both pass the noise through their "
               "high-gain loops.", "",
               "![](figures/fig3-5_smc_sign_trajectory3d.png) ![](figures/fig3-5_smc_sign_roll.png) "
               "![](figures/fig3-5_smc_sign_inputs.png) ![](figures/fig3-5_smc_bl_inputs.png)", ""]
        cs, cb = _mean(a, "chattering_N_per_s"), _mean(b, "chattering_N_per_s")
        claims.append(("SMC chatters; a boundary layer removes it",
                       "reproduced" if cs > 10 * cb else "not reproduced",
                       f"with noise: {fmt(cs, 1)} N/s (sign) vs {fmt(cb, 2)} N/s (boundary layer); "
                       f"noise-free: {fmt(_mean(a0, 'chattering_N_per_s'), 1)} vs "
                       f"{fmt(_mean(b0, 'chattering_N_per_s'), 2)} N/s"))
        claims.append(("SMC survives one propeller at 75 %",
                       "reproduced" if _all_completed(a) else "not reproduced", f"sign SMC: {_status(a)}"))

    if "smc_efficiency" in chosen:
        rows = []
        base = R.results.get("spiral_smc_sign")
        lowest = 0.75 if base and _all_completed(base) else None
        if base:
            rows.append(f"| 0.75 (experiment 1) | {_status(base)} | {_stat(base, 'rms_error_m', 3)} |")
        for eff in EFFICIENCIES:
            runs = R.run("spiral_smc_sign", {"faults.fault1_efficiency": eff}, tag=f"smc_eff_{eff}")
            rows.append(f"| {eff:.2f} | {_status(runs)} | {_stat(runs, 'rms_error_m', 3)} |")
            if _all_completed(runs) and (lowest is None or eff < lowest):
                lowest = eff
        md += ["## 2. SMC with lower propeller efficiency", "",
               "The paper: \"this control law fails for lower values of the motor's efficiency\".", "",
               "| efficiency of rotor 1 from 17 s | status | RMS m |", "|---|---|---|", *rows, "",
               f"Lowest efficiency at which the sign SMC still completes: **{fmt(lowest)}**"
               if lowest is not None else "The sign SMC completed at none of these efficiencies.", ""]
        failed_lower = any(not _all_completed(R.results[f"smc_eff_{e}"]) for e in EFFICIENCIES)
        claims.append(("SMC fails for lower efficiencies",
                       "reproduced" if failed_lower else "not reproduced",
                       f"lowest completing efficiency {fmt(lowest)} (tried 0.75 and {', '.join(map(str, EFFICIENCIES))})"))

    if "smc_roll_fault" in chosen:
        r = R.run("spiral_smc_sign_rollfault")
        rb = R.run("spiral_smc_rollfault")
        plot_run(r[0]["data"], fig, "SMC (sign), roll fed back = 0 on [5, 9.8] s", prefix="smc_roll_fault_")
        md += ["## 3. SMC with the roll fed back forced to zero on [5, 9.8] s", "",
               f"Sign SMC: {_status(r)}; RMS {_stat(r, 'rms_error_m', 3)} m, max {_stat(r, 'max_error_m', 3)} m. "
               f"Boundary-layer SMC: {_status(rb)}; RMS {_stat(rb, 'rms_error_m', 3)} m, max "
               f"{_stat(rb, 'max_error_m', 3)} m.",
               "", "![](figures/smc_roll_fault_trajectory3d.png) ![](figures/smc_roll_fault_roll.png)", ""]
        crashed = any(x["status"] == "crashed" for x in r)
        claims.append(("SMC crashes under the roll fault", "reproduced" if crashed else "not reproduced",
                       f"sign SMC: {_status(r)}, max error {_stat(r, 'max_error_m', 2)} m; boundary layer: "
                       f"{_status(rb)}"))

    for key, label, figs in (("mrac", "MRAC", "Figures 6-8"), ("asmc", "ASMC", "Figures 9-10")):
        if f"{key}_faults" not in chosen:
            continue
        r = R.run(f"spiral_{key}_faults")
        plot_run(r[0]["data"], fig, f"{label}: roll fault, 50 % from 20 s", prefix=f"{key}_faults_")
        md += [f"## {4 if key == 'mrac' else 5}. {label} on the spiral with the roll fault and 50 % ({figs})", "",
               f"Status: {_status(r)}; path error {_stat(r, 'path_error_pct')} %, RMS "
               f"{_stat(r, 'rms_error_m', 3)} m, max {_stat(r, 'max_error_m', 3)} m, chattering "
               f"{_stat(r, 'chattering_N_per_s', 1)} N/s, peak thrust variation "
               f"{_stat(r, 'peak_thrust_variation_N', 2)} N.", "",
               f"![](figures/{key}_faults_trajectory3d.png) ![](figures/{key}_faults_roll.png) "
               f"![](figures/{key}_faults_inputs.png)", ""]
    if "mrac_faults" in chosen and "asmc_faults" in chosen:
        m, a = R.results["spiral_mrac_faults"], R.results["spiral_asmc_faults"]
        claims.append(("MRAC and ASMC survive the roll fault and 50 %",
                       "reproduced" if _all_completed(m) and _all_completed(a) else "not reproduced",
                       f"MRAC {_status(m)}, ASMC {_status(a)}"))
        vm, va = _mean(m, "chattering_N_per_s"), _mean(a, "chattering_N_per_s")
        claims.append(("MRAC's inputs vary more than ASMC's", "reproduced" if vm > va else "not reproduced",
                       f"chattering MRAC {fmt(vm, 1)} vs ASMC {fmt(va, 1)} N/s"))

    if "table1" in chosen:
        keys = ("smc_sign", "smc", "mrac", "asmc", "pid")
        labels = ("SMC (sign)", "SMC (boundary layer)", "MRAC", "ASMC", "PID (not in the paper)")
        rows = []
        for key, lab in zip(keys, labels):
            r = R.run(f"table1_{key}")
            wall = _ci95([x["wall_time"] for x in r])[0]
            paper = PAPER_TABLE1.get(key)
            rows.append(f"| {lab} | {_status(r)} | {_stat(r, 'path_error_pct')} | "
                        f"{paper[0] if paper else '-'} | {_stat(r, 'rms_error_m', 3)} | "
                        f"{_stat(r, 'max_error_m', 3)} | {_stat(r, 'chattering_N_per_s', 1)} | "
                        f"{_stat(r, 'peak_thrust_variation_N', 2)} | {wall:.2f} | {paper[1] if paper else '-'} |")
        _overlay_error(R, [f"table1_{k}" for k in keys], list(labels), fig / "fig11_error.png",
                       "Figure 11: path-following error, rotor 1 at 75 % from 20 s")
        md += ["## 6. Table 1 and Figure 11", "",
               "Spiral, rotor 1 at 75 % from 20 s, noise, biased estimates. Wall time: this machine, "
               "through the FMUs (the paper: Matlab/Simulink).", "",
               "| controller | status | path error % | paper % | RMS m | max m | chattering N/s | "
               "peak variation N | wall s | paper wall s |", "|---|---|---|---|---|---|---|---|---|---|",
               *rows, "", "![](figures/fig11_error.png)", ""]
        errs = {k: _mean(R.results[f"table1_{k}"], "path_error_pct") for k in ("smc_sign", "mrac", "asmc")}
        best = min(errs, key=lambda k: errs[k] if not math.isnan(errs[k]) else math.inf)
        claims.append(("ASMC has the smallest path-following error of SMC, MRAC, ASMC",
                       "reproduced" if best == "asmc" else "not reproduced",
                       ", ".join(f"{k} {fmt(v)} %" for k, v in errs.items())))

    if "flight_test" in chosen:
        rows = []
        for key, lab in (("asmc", "ASMC"), ("smc", "SMC (boundary layer)"), ("mrac", "MRAC"), ("pid", "PID")):
            r = R.run(f"flight_test_{key}")
            plot_run(r[0]["data"], fig, f"flight test, {lab}", prefix=f"flight_test_{key}_")
            rows.append(f"| {lab} | {_status(r)} | {_stat(r, 'recovery_time_s', 1)} | "
                        f"{_stat(r, 'rms_error_m', 3)} | {_stat(r, 'max_error_m', 3)} |")
        md += ["## 7. The flight test in simulation (Figures 13-14)", "",
               "1.380 kg with a 0.364 kg payload dropped at 17 s (not told to the controller), estimates "
               "0.91 kg, Ixx = Iyy = 0.0075, Izz = 0.013 kg m²; motion capture 250 Hz over a 20 ms + "
               "[0, 10] ms jitter link, attitude 150 Hz; rotor 1 at 50 % from 58 s.", "",
               "| controller | status | recovery after drop s | RMS m | max m |", "|---|---|---|---|---|",
               *rows, "",
               "![](figures/flight_test_asmc_altitude.png) ![](figures/flight_test_asmc_topview.png)", ""]
        rec = _mean(R.results["flight_test_asmc"], "recovery_time_s")
        claims.append(("ASMC returns to the reference altitude about 8 s after the drop",
                       "reproduced" if not math.isnan(rec) and 4.0 <= rec <= 12.0 else "not reproduced",
                       f"recovery {fmt(rec, 1)} s (n/a: not within 5 cm before the descent at 25 s)"))

    sys.stderr.write("\n")
    if sweeps:  # section 8: the shipped sweeps (quadfmu sweep, on a local Dask cluster)
        from quadfmu.sweep import report_section

        md += report_section(out)
    md[5:5] = ["## The paper's claims", "", "| claim | result | measured |", "|---|---|---|",
               *[f"| {c} | **{s}** | {m} |" for c, s, m in claims], ""]
    (out / "report.md").write_text("\n".join(md) + "\n")
    summary = {tag: [{k: v for k, v in r.items() if k != "data"} for r in runs] for tag, runs in R.results.items()}
    (out / "results.json").write_text(json.dumps({"claims": claims, "runs": summary}, indent=1, default=str))
    print(f"wrote {out / 'report.md'} ({R.done} runs in {time.time() - R.t0:.0f} s)")
    return 0
