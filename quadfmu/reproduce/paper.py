"""The paper's experiments (sections 1-7 of the report), the delay tolerance (8), the tuning studies (9)
and the sweep studies (section 10), registered in report order. Every run is a shipped scenario in scenarios/ (see
scenarios/generate.py for the choices) with the one gain set of each controller."""
from __future__ import annotations

import math

from quadfmu.analysis import fmt, plot_adaptation, plot_run

from .registry import EVERY_EARLIER, experiment
from .runner import all_completed, ci95, mean, overlay_error, stat, status

EFFICIENCIES = (0.7, 0.6, 0.5, 0.4, 0.3)
PAPER_TABLE1 = {"smc_sign": (18.15, 62.72), "mrac": (12.47, 13.11), "asmc": (3.18, 42.80)}
# cost=: each experiment's share of the work for the scheduler's longest-first order: its CPU seconds in
# `quadfmu reproduce --flavour native` on 2 processes (runs and figures; 2026-12-16 10:05 UTC, load 10)


@experiment("smc_spiral", runs=4, cost=8.2, claims={
    "chatter": "SMC chatters; a boundary layer removes it",
    "survives_75": "SMC survives one propeller at 75 %"})
def smc_spiral(R, sec):
    fig = R.figures
    a, b = R.run("spiral_smc_sign"), R.run("spiral_smc")
    quiet = {f"sensor.noise_{g}": 0.0 for g in ("position", "velocity", "attitude", "rates", "rotors")}
    a0 = R.run("spiral_smc_sign", quiet, tag="spiral_smc_sign_noise_free")
    b0 = R.run("spiral_smc", quiet, tag="spiral_smc_noise_free")
    plot_run(a[0]["data"], fig, "SMC (sign): spiral, 75 % from 17 s", prefix="fig3-5_smc_sign_")
    plot_run(b[0]["data"], fig, "SMC (boundary layer)", prefix="fig3-5_smc_bl_")
    sec.md += ["## 1. SMC on the spiral (Figures 3-5)", "",
               "Rotor 1 at 75 % from 17 s (the text; Figure 3's caption says 20 s), noise at 200 Hz, "
               "biased estimates.", "",
               "| controller | status | path error % | RMS m | chattering N/s |", "|---|---|---|---|---|",
               f"| SMC sign | {status(a)} | {stat(a, 'path_error_pct')} | {stat(a, 'rms_error_m', 3)} | "
               f"{stat(a, 'chattering_N_per_s', 1)} |",
               f"| SMC boundary layer | {status(b)} | {stat(b, 'path_error_pct')} | "
               f"{stat(b, 'rms_error_m', 3)} | {stat(b, 'chattering_N_per_s', 1)} |",
               f"| SMC sign, noise-free feedback | {status(a0)} | {stat(a0, 'path_error_pct')} | "
               f"{stat(a0, 'rms_error_m', 3)} | {stat(a0, 'chattering_N_per_s', 1)} |",
               f"| SMC boundary layer, noise-free feedback | {status(b0)} | {stat(b0, 'path_error_pct')} | "
               f"{stat(b0, 'rms_error_m', 3)} | {stat(b0, 'chattering_N_per_s', 2)} |", "",
               "With noise-free feedback the sign law still switches at the sampling rate while the "
               "boundary layer is smooth; with the paper's noise both pass the noise through their "
               "high-gain loops.", "",
               "![](figures/fig3-5_smc_sign_trajectory3d.png) ![](figures/fig3-5_smc_sign_roll.png) "
               "![](figures/fig3-5_smc_sign_inputs.png) ![](figures/fig3-5_smc_bl_inputs.png)", ""]
    cs, cb = mean(a, "chattering_N_per_s"), mean(b, "chattering_N_per_s")
    sec.judge("chatter", cs > 10 * cb,
              f"with noise: {fmt(cs, 1)} N/s (sign) vs {fmt(cb, 2)} N/s (boundary layer); "
              f"noise-free: {fmt(mean(a0, 'chattering_N_per_s'), 1)} vs "
              f"{fmt(mean(b0, 'chattering_N_per_s'), 2)} N/s")
    sec.judge("survives_75", all_completed(a), f"sign SMC: {status(a)}")


@experiment("smc_efficiency", runs=len(EFFICIENCIES), cost=1.0, uses=("smc_spiral",), claims={
    "fails_lower": "SMC fails for lower efficiencies"})
def smc_efficiency(R, sec):
    rows = []
    base = R.results.get("spiral_smc_sign")  # experiment 1's run at 0.75, when it ran
    lowest = 0.75 if base and all_completed(base) else None
    if base:
        rows.append(f"| 0.75 (experiment 1) | {status(base)} | {stat(base, 'rms_error_m', 3)} |")
    for eff in EFFICIENCIES:
        runs = R.run("spiral_smc_sign", {"faults.fault1_efficiency": eff}, tag=f"smc_eff_{eff}")
        rows.append(f"| {eff:.2f} | {status(runs)} | {stat(runs, 'rms_error_m', 3)} |")
        if all_completed(runs) and (lowest is None or eff < lowest):
            lowest = eff
    sec.md += ["## 2. SMC with lower propeller efficiency", "",
               "The paper: \"this control law fails for lower values of the motor's efficiency\".", "",
               "| efficiency of rotor 1 from 17 s | status | RMS m |", "|---|---|---|", *rows, "",
               f"Lowest efficiency at which the sign SMC still completes: **{fmt(lowest)}**"
               if lowest is not None else "The sign SMC completed at none of these efficiencies.", ""]
    failed_lower = any(not all_completed(R.results[f"smc_eff_{e}"]) for e in EFFICIENCIES)
    sec.judge("fails_lower", failed_lower,
              f"lowest completing efficiency {fmt(lowest)} (tried 0.75 and {', '.join(map(str, EFFICIENCIES))})")


@experiment("smc_roll_fault", runs=2, cost=3.4, claims={"crashes": "SMC crashes under the roll fault"})
def smc_roll_fault(R, sec):
    r = R.run("spiral_smc_sign_rollfault")
    rb = R.run("spiral_smc_rollfault")
    plot_run(r[0]["data"], R.figures, "SMC (sign), roll fed back = 0 on [5, 9.8] s", prefix="smc_roll_fault_")
    sec.md += ["## 3. SMC with the roll fed back forced to zero on [5, 9.8] s", "",
               f"Sign SMC: {status(r)}; RMS {stat(r, 'rms_error_m', 3)} m, max {stat(r, 'max_error_m', 3)} m. "
               f"Boundary-layer SMC: {status(rb)}; RMS {stat(rb, 'rms_error_m', 3)} m, max "
               f"{stat(rb, 'max_error_m', 3)} m.",
               "", "![](figures/smc_roll_fault_trajectory3d.png) ![](figures/smc_roll_fault_roll.png)", ""]
    crashed = any(x["status"] == "crashed" for x in r)
    sec.judge("crashes", crashed, f"sign SMC: {status(r)}, max error {stat(r, 'max_error_m', 2)} m; "
                                  f"boundary layer: {status(rb)}")


def _faults_section(R, sec, key: str, label: str, figs: str, number: int) -> None:
    """Sections 4 and 5: MRAC or ASMC on the spiral with the roll fault and 50 %."""
    r = R.run(f"spiral_{key}_faults")
    plot_run(r[0]["data"], R.figures, f"{label}: roll fault, 50 % from 20 s", prefix=f"{key}_faults_")
    sec.md += [f"## {number}. {label} on the spiral with the roll fault and 50 % ({figs})", "",
               f"Status: {status(r)}; path error {stat(r, 'path_error_pct')} %, RMS "
               f"{stat(r, 'rms_error_m', 3)} m, max {stat(r, 'max_error_m', 3)} m, chattering "
               f"{stat(r, 'chattering_N_per_s', 1)} N/s, peak thrust variation "
               f"{stat(r, 'peak_thrust_variation_N', 2)} N.", "",
               f"![](figures/{key}_faults_trajectory3d.png) ![](figures/{key}_faults_roll.png) "
               f"![](figures/{key}_faults_inputs.png)", ""]


@experiment("mrac_faults", runs=1, cost=2.6)
def mrac_faults(R, sec):
    _faults_section(R, sec, "mrac", "MRAC", "Figures 6-8", 4)


@experiment("asmc_faults", runs=1, cost=2.5, uses=("mrac_faults",), claims={
    "survive": "MRAC and ASMC survive the roll fault and 50 %",
    "variation": "MRAC's inputs vary more than ASMC's"})
def asmc_faults(R, sec):
    _faults_section(R, sec, "asmc", "ASMC", "Figures 9-10", 5)
    if "spiral_mrac_faults" not in R.results:  # the claims compare with MRAC: judged when both ran
        return
    m, a = R.results["spiral_mrac_faults"], R.results["spiral_asmc_faults"]
    sec.judge("survive", all_completed(m) and all_completed(a), f"MRAC {status(m)}, ASMC {status(a)}")
    vm, va = mean(m, "chattering_N_per_s"), mean(a, "chattering_N_per_s")
    sec.judge("variation", vm > va, f"chattering MRAC {fmt(vm, 1)} vs ASMC {fmt(va, 1)} N/s")


@experiment("table1", runs=5, cost=2.8, claims={
    "smallest": "ASMC has the smallest path-following error of SMC, MRAC, ASMC"})
def table1(R, sec):
    keys = ("smc_sign", "smc", "mrac", "asmc", "pid")
    labels = ("SMC (sign)", "SMC (boundary layer)", "MRAC", "ASMC", "PID (not in the paper)")
    rows = []
    for key, lab in zip(keys, labels):
        r = R.run(f"table1_{key}")
        wall = ci95([x["wall_time"] for x in r])[0]
        paper = PAPER_TABLE1.get(key)
        rows.append(f"| {lab} | {status(r)} | {stat(r, 'path_error_pct')} | "
                    f"{paper[0] if paper else '-'} | {stat(r, 'rms_error_m', 3)} | "
                    f"{stat(r, 'max_error_m', 3)} | {stat(r, 'chattering_N_per_s', 1)} | "
                    f"{stat(r, 'peak_thrust_variation_N', 2)} | {wall:.2f} | {paper[1] if paper else '-'} |")
    overlay_error(R, [f"table1_{k}" for k in keys], list(labels), R.figures / "fig11_error.png",
                  "Figure 11: path-following error, rotor 1 at 75 % from 20 s")
    sec.md += ["## 6. Table 1 and Figure 11", "",
               "Spiral, rotor 1 at 75 % from 20 s, noise, biased estimates. Wall time: this machine, "
               "through the FMUs (the paper: Matlab/Simulink).", "",
               "| controller | status | path error % | paper % | RMS m | max m | chattering N/s | "
               "peak variation N | wall s | paper wall s |", "|---|---|---|---|---|---|---|---|---|---|",
               *rows, "", "![](figures/fig11_error.png)", ""]
    errs = {k: mean(R.results[f"table1_{k}"], "path_error_pct") for k in ("smc_sign", "mrac", "asmc")}
    best = min(errs, key=lambda k: errs[k] if not math.isnan(errs[k]) else math.inf)
    sec.judge("smallest", best == "asmc", ", ".join(f"{k} {fmt(v)} %" for k, v in errs.items()))


def _adaptation_lines(R, runs, key: str, label: str) -> list[str]:
    """The adapted parameters of a flight test: figure and ranges over the run (first seed)."""
    C = runs[0]["data"].get("ctrl", {})
    fig = plot_adaptation(runs[0]["data"], R.figures / f"flight_test_{key}_adaptation.png",
                          f"flight test, {label}: adapted parameters")
    if fig is None:
        return []
    rng = ", ".join(f"{k} [{C[k].min():.4g}, {C[k].max():.4g}] (end {C[k][-1]:.4g})"
                    for k in ("mass_est", "Pi1_22", "Ixx_est", "d_z", "PiPhi_z_1") if k in C)
    return [f"{label}, adapted parameters over the run (seed 1): {rng}.", "",
            f"![](figures/{fig.name})", ""]


@experiment("flight_test", runs=4, cost=18.6, claims={
    "recovery": "ASMC returns to the reference altitude within about 8 s of the drop",
    "bounded": "ASMC's adapted parameters stay bounded over the 80 s"})
def flight_test(R, sec):
    rows, adapt = [], []
    for key, lab in (("asmc", "ASMC"), ("smc", "SMC (boundary layer)"), ("mrac", "MRAC"), ("pid", "PID")):
        r = R.run(f"flight_test_{key}")
        plot_run(r[0]["data"], R.figures, f"flight test, {lab}", prefix=f"flight_test_{key}_")
        rows.append(f"| {lab} | {status(r)} | {stat(r, 'recovery_time_s', 1)} | "
                    f"{stat(r, 'rms_error_m', 3)} | {stat(r, 'max_error_m', 3)} |")
        adapt += _adaptation_lines(R, r, key, lab)
    sec.md += ["## 7. The flight test in simulation (Figures 13-14)", "",
               "1.380 kg with a 0.364 kg payload dropped at 17 s (not told to the controller), estimates "
               "0.91 kg, Ixx = Iyy = 0.0075, Izz = 0.013 kg m²; motion capture 250 Hz over a 20 ms + "
               "[0, 10] ms jitter link, attitude 150 Hz; rotor 1 at 50 % from 58 s.", "",
               "| controller | status | recovery after drop s | RMS m | max m |", "|---|---|---|---|---|",
               *rows, "",
               "![](figures/flight_test_asmc_altitude.png) ![](figures/flight_test_asmc_topview.png)", "",
               "The adaptive laws run through the projection operator (controllers/README.md, \"Bounded "
               "adaptation\"); ASMC's regressor holds the weight (\"ASMC: the mass estimate\"), so its mass "
               "estimate -Pi_1,11 follows the mass (its range below) instead of running to the edge of its "
               "interval (2 m_hat = 1.82 kg) as it did before that change; without the projection (and the "
               "weight) it grew without bound (-Pi_1,11 about 540 kg at 80 s, RMS 0.80 m, no recovery).", "",
               *adapt]
    runs = R.results["flight_test_asmc"]
    rec = mean(runs, "recovery_time_s")
    sec.judge("recovery", not math.isnan(rec) and rec <= 12.0,
              f"recovery {fmt(rec, 1)} s (the paper: about 8 s; n/a: not within 5 cm before the descent at 25 s)")
    C = [x["data"].get("ctrl", {}) for x in runs]
    if all("mass_est" in c for c in C):
        lo, hi = min(float(c["mass_est"].min()) for c in C), max(float(c["mass_est"].max()) for c in C)
        sec.judge("bounded", all(x["status"] == "completed" for x in runs) and hi < 10.0,
                  f"mass estimate -Pi_1,11 in [{lo:.3g}, {hi:.3g}] kg over 80 s")


DELAYS = (0.02, 0.06, 0.1, 0.15)


@experiment("delay_tolerance", runs=4 * len(DELAYS), cost=11.9, claims={})
def delay_tolerance(R, sec):
    """Each controller's tolerance to the motion-capture delay: the flight test (cut at 40 s, before
    the motor fault) with the mocap link's delay raised, its 0-10 ms jitter kept."""
    rows = []
    for key, lab in (("asmc", "ASMC"), ("smc", "SMC (boundary layer)"), ("mrac", "MRAC"), ("pid", "PID")):
        cells, largest = [], None
        for d in DELAYS:
            r = R.run(f"flight_test_{key}", {"connections[mocap->ctrl].delay": d, "stop": 40.0},
                      tag=f"delay_{key}_{int(round(d * 1000))}ms")
            ok = all_completed(r)
            cells.append(f"{stat(r, 'rms_error_m', 3)}" if ok else status(r))
            if ok and (largest is None or d > largest) and all(
                    all_completed(R.results[f"delay_{key}_{int(round(e * 1000))}ms"]) for e in DELAYS if e < d):
                largest = d
        tol = "none tried" if largest is None else (f">= {largest * 1000:.0f} ms" if largest == DELAYS[-1]
                                                     else f"{largest * 1000:.0f} ms")
        rows.append(f"| {lab} | {tol} | " + " | ".join(cells) + " |")
    sec.md += ["## 8. Delay tolerance", "",
               "The flight test cut at 40 s (after the descent, before the motor fault), the motion-capture link's delay "
               "raised from the paper's 20 ms (jitter 0-10 ms kept); RMS m where the run completes. "
               "Tolerance: the largest delay up to which every run completes.", "",
               "| controller | tolerates | " + " | ".join(f"{d * 1000:.0f} ms" for d in DELAYS) + " |",
               "|---|---|" + "---|" * len(DELAYS), *rows, ""]


CONTROLLERS = (("asmc", "ASMC"), ("smc", "SMC"), ("mrac", "MRAC"), ("pid", "PID"))


def _controller_of(scenario: str) -> tuple[str | None, set]:
    """The controller NAME a shipped scenario's ``ctrl`` instance runs, and the gains it sets itself."""
    import tomllib
    from pathlib import Path

    from quadfmu.components import controller_fmus

    from .runner import SCEN

    raw = tomllib.loads((SCEN / f"{scenario}.toml").read_text(encoding="utf-8"))
    ctrl = raw.get("instances", {}).get("ctrl", {})
    stem = Path(str(ctrl.get("fmu", ""))).stem
    name = next((n for n, m in controller_fmus().items() if m == stem), None)
    return name, set(ctrl.get("parameters", {}))


def _study_gains(key: str):
    """The best gains file of controller ``key``'s shipped study (docs/tuning/<key>/<key>.toml)."""
    from .runner import REPO

    return REPO / "docs" / "tuning" / key / f"{key}.toml"


def _rerun_plan(R, key: str, label: str) -> tuple[list[str], str | None, list[tuple[str, dict, str]]]:
    """Every run of this report with controller ``key``, to rerun with the other gain set where it
    differs from the default one: the hand-chosen set (controllers/gains/<key>_hand.toml) when the
    study's was adopted, else the study's best (docs/tuning/<key>/<key>.toml, not adopted).
    (the section's first lines, "hand" | "tuned" | None (no study), the reruns as ``run_many`` jobs)."""
    import tomllib

    from controllers.common import GAINS_DIR, load_gains
    from quadfmu.components import controller_classes

    typed = controller_classes()[key].typed_values   # compared as typed: 0.0 in one file is "sign" in another
    study = _study_gains(key)
    default = typed(load_gains(key))
    if (GAINS_DIR / f"{key}_hand.toml").is_file():
        hand, tuned, other = typed(load_gains(f"{key}_hand")), default, "hand"
        md = [f"**{label}**: the default set is the study's best (docs/tuning/{key}/), adopted; the hand-chosen "
              f"one is controllers/gains/{key}_hand.toml."]
    elif study.is_file():
        g = tomllib.loads(study.read_text(encoding="utf-8"))
        tuned = typed({k: float(v) for k, v in g.get("gains", g).items() if not isinstance(v, (dict, str))})
        hand, other = default, "tuned"
        md = [f"**{label}**: the default set is the hand-chosen one; the study's best "
              f"(docs/tuning/{key}/{key}.toml) was not adopted (README, Tuning)."]
    else:
        return [f"**{label}**: the hand-chosen set is the default; no study was run.", ""], None, []
    alt = hand if other == "hand" else tuned
    changed = {k: v for k, v in alt.items() if default.get(k) != v}
    md[-1] += (" They differ in " + ", ".join(f"{k} {fmt(hand.get(k, float('nan')), 4)} -> "
                                              f"{fmt(tuned.get(k, float('nan')), 4)}" for k in changed) + ".")
    md.append("")
    mine = [(tag, scen, ov) for tag, (scen, ov) in list(R.calls.items())
            if not tag.startswith(("hand_", "tuned_")) and _controller_of(scen)[0] == key]
    R.total += len(mine) * R.seeds   # the progress line's total: these runs are not in the registry's
    jobs = []
    for tag, scen, ov in mine:
        own = _controller_of(scen)[1]
        aov = {**ov, **{f"ctrl.{k}": v for k, v in changed.items() if k not in own and f"ctrl.{k}" not in ov}}
        jobs.append((scen, aov, f"{other}_{tag}"))
    return md, other, jobs


def _rerun_table(R, md: list[str], other: str | None, jobs: list, reruns: list[list[dict]]) -> list[str]:
    """The section of one controller: ``md`` and the table of each run against its rerun."""
    if other is None:
        return md
    rows = []
    for (_, _, atag), a in zip(jobs, reruns):
        tag = atag[len(other) + 1:]
        h, t = (a, R.results[tag]) if other == "hand" else (R.results[tag], a)

        def cell(r, k, nd):
            return stat(r, k, nd) if all_completed(r) else (status(r) if k == "rms_error_m" else "-")
        rows.append(f"| {tag} | {status(h)} / {status(t)} | {cell(h, 'rms_error_m', 3)} / {cell(t, 'rms_error_m', 3)} | "
                    f"{cell(h, 'max_error_m', 3)} / {cell(t, 'max_error_m', 3)} | "
                    f"{cell(h, 'chattering_N_per_s', 0)} / {cell(t, 'chattering_N_per_s', 0)} | "
                    f"{cell(h, 'recovery_time_s', 1)} / {cell(t, 'recovery_time_s', 1)} |")
    if not rows:
        return md + ["(no run of this controller in this report: run it without --only)", ""]
    return md + ["| run | status hand / tuned | RMS m | max m | chattering N/s | recovery s |",
                 "|---|---|---|---|---|---|", *rows, ""]


def _reruns(R, plans: list) -> list[list[str]]:
    """The plans' reruns in one ``run_many`` (spread over the processes when scheduled; the
    longest first by the original run's wall time), then each plan's section."""
    jobs = [j for _, _, js in plans for j in js]
    costs = [sum(r.get("wall_time") or 0.0 for r in R.results.get(tag[tag.index("_") + 1:], []))
             for _, _, tag in jobs]
    done = iter(R.run_many(jobs, costs))
    return [_rerun_table(R, md, other, js, [next(done) for _ in js]) for md, other, js in plans]


def _tuned_against_hand(R, key: str, label: str) -> list[str]:
    """Every run of this report with controller ``key`` rerun with the other gain set (see
    ``_rerun_plan``); a table of both."""
    return _reruns(R, [_rerun_plan(R, key, label)])[0]


@experiment("tuning", runs=0, uses=EVERY_EARLIER)   # reruns the runs of the others (R.calls)
def tuning(R, sec):
    """What `quadfmu tune` changed against the hand-chosen gains: every run of this report with a
    controller whose study's set was adopted, rerun with the hand-chosen set; and the studies'
    held-out comparison (docs/tuning/<controller>/summary.md, written by the study; not rerun here)."""
    from .runner import REPO

    sec.md += ["## 9. What tuning changed (`quadfmu tune`)", "",
               "Each controller's study (scenarios/tuning/<controller>.toml: training runs of 30 s on noise "
               "seeds 101-102, held out 201-202, never this report's seeds) is in docs/tuning/<controller>/ "
               "(summary.md: the held-out comparison). A study's best set is adopted as the controller's one "
               "default set (controllers/gains/<controller>.toml, every experiment of this report) only "
               "where it beat the hand-chosen set on the held-out runs (the hand-chosen set is then kept "
               "as controllers/gains/<controller>_hand.toml). Every run above with a controller that has "
               "a study is rerun here with its other set (the hand-chosen one if the study's was adopted, "
               "else the study's best): hand-chosen / tuned, same seeds; a cell is '-' unless both runs "
               "completed; recovery n/a: no drop, or not within 5 cm after it.", ""]
    for md in _reruns(R, [_rerun_plan(R, key, lab) for key, lab in CONTROLLERS]):   # the reruns at once
        sec.md += md
    sec.md += ["### The studies", ""]
    found = False
    for key, _ in CONTROLLERS:
        f = REPO / "docs" / "tuning" / key / "summary.md"
        if f.is_file():
            found = True
            lines = f.read_text().splitlines()
            head = [i for i, ln in enumerate(lines) if ln.startswith("| run |")]
            table = lines[head[0]:head[0] + 2] if head else []
            sec.md += [f"**{key}** ([summary](../tuning/{key}/summary.md)): "
                       + next((ln for ln in lines if " trials: " in ln), ""), "", *table,
                       *[ln for ln in lines if ln.startswith("| **")], "",
                       *[ln for ln in lines if ln.startswith("Training J")], ""]
    if not found:
        sec.md += ["No study has been run (`quadfmu tune scenarios/tuning/asmc.toml`).", ""]


@experiment("sweeps", runs=0, opt_in="sweeps")
def sweeps(R, sec):
    """Section 10: the shipped sweeps (quadfmu sweep, on a local Dask cluster)."""
    from quadfmu.sweep import report_section

    sec.md += report_section(R.out, flavour=R.flavour)
