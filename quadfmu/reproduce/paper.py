"""The paper's experiments (sections 1-7 of the report), the delay tolerance (8), the tuning studies (9)
and the sweep studies (section 10), registered in report order. Every run is a shipped scenario in scenarios/ (see
scenarios/generate.py for the choices) with the one gain set of each controller."""
from __future__ import annotations

import math

from quadfmu.analysis import fmt, plot_adaptation, plot_run

from .registry import Rule, experiment, untestable
from .runner import all_completed, ci95, completes, interval, mean, overlay_error, ratios, stat, status, values

EFFICIENCIES = (0.7, 0.6, 0.5, 0.4, 0.3)
PAPER_TABLE1 = {"smc_sign": (18.15, 62.72), "mrac": (12.47, 13.11), "asmc": (3.18, 42.80)}
# Table 1's metrics also after the take-off transient: the spirals start on the ground at the origin and
# climb onto the reference, which starts 1 m up (every controller's error is largest there)
TAKE_OFF = 5.0
QUIET = {f"sensor.noise_{g}": 0.0 for g in ("position", "velocity", "attitude", "rates", "rotors")}
# cost=: each experiment's share of the work for the scheduler's longest-first order: its CPU seconds in
# `quadfmu reproduce --flavour native` on 2 processes (runs and figures; 2026-12-16 10:05 UTC, load 10),
# times the 10 seeds where it runs them

# -------------------------------------------------------------------------------------- the rules
# Every claim of the paper the runs decide, as a rule fixed before the runs: the metric measured on each
# noise seed, the comparison, the threshold, and what the threshold separates. Changing one is a commit
# that says why.
R_CHATTER_QUIET = Rule(
    "SMC chatters; a boundary layer removes it (noise-free feedback)",
    "chattering of the sign SMC / the boundary-layer SMC, same seed, noise-free feedback", ">=", 10.0,
    "removing chattering is removing at least 90 % of the input activity; with noise the ratio is about 2")
R_CHATTER_NOISE = Rule(
    "SMC chatters; a boundary layer removes it (with the paper's sensor noise, Figures 4-5)",
    "chattering of the sign SMC / the boundary-layer SMC, same seed, the paper's noise", ">=", 10.0,
    "as the noise-free rule: the paper's figures have noise, so this is the claim as printed")
R_SURVIVES_75 = Rule(
    "SMC survives one propeller at 75 % (Figures 3-5)",
    "the sign SMC completes the 60 s spiral, rotor 1 at 75 % from 17 s (1 = completed)", ">=", 1.0,
    "the same law crashes at 70 % (section 2): the efficiency is near the edge")
R_FAILS_LOWER = Rule(
    "SMC fails for lower efficiencies",
    "the sign SMC completes with rotor 1 at 50 % from 17 s (1 = completed)", "<", 1.0,
    "50 % is the fault MRAC and ASMC survive (sections 4-5): the contrast the paper draws")
R_ROLL_CRASH = Rule(
    "SMC crashes under the roll fault",
    "the sign SMC completes the spiral with the roll fed back as 0 on [5, 9.8] s (1 = completed)", "<", 1.0,
    "MRAC and ASMC complete the same fault (sections 4-5)")
R_MRAC_SURVIVES = Rule(
    "MRAC survives the roll fault and a 50 % propeller (Figures 6-8)",
    "MRAC completes the roll-fault spiral, rotor 1 at 50 % from 20 s (1 = completed)", ">=", 1.0,
    "the sign SMC crashes at 50 % (section 2)")
R_ASMC_SURVIVES = Rule(
    "ASMC survives the roll fault and a 50 % propeller (Figures 9-10)",
    "ASMC completes the roll-fault spiral, rotor 1 at 50 % from 20 s (1 = completed)", ">=", 1.0,
    "the sign SMC crashes at 50 % (section 2)")
R_VARIATION = Rule(
    "MRAC's inputs vary more than ASMC's (Figures 8 and 10, Table 1)",
    "chattering of MRAC / ASMC on the roll-fault spiral, same seed", ">", 1.0,
    "1 = as much input activity")
R_SMALLEST = Rule(
    "ASMC has the smallest path-following error of SMC, MRAC, ASMC (Table 1, Figure 11)",
    "ASMC's path-following error % / the smaller of the sign SMC's and MRAC's, same seed, whole run", "<", 1.0,
    "1 = as small as the better of the other two")
R_SMALLEST_PATH = Rule(
    "ASMC has the smallest path-following error (distance to the path, after the take-off)",
    f"ASMC's mean distance to the reference path / the smaller of the sign SMC's and MRAC's, t >= {TAKE_OFF:g} s",
    "<", 1.0, "the origin-invariant metric, the take-off transient left out (section 6)")
R_RECOVERY = Rule(
    "ASMC returns to the reference altitude approximately 8 s after the payload drop (Figure 13)",
    "ASMC's recovery time after the drop at 17 s (s; never within 5 cm before 25 s: no value)", "<=", 8.0,
    "the paper's 8 s; that it is the adaptation's is the next rule (MRAC and PID recover too)", until=25.0)
R_RECOVERY_ADAPTIVE = Rule(
    "the recovery is the adaptation's (implied: 'the autopilot is not informed' of the drop)",
    "ASMC with the mass adaptation frozen (Gamma_eta_11 = 1e-9): recovery time (s; never = inf)", ">", 8.0,
    "without the adaptation ASMC has no altitude integral: if it still recovers, the rule above tests "
    "nothing about ASMC", until=25.0)
R_MOTOR_FAULT = Rule(
    "ASMC follows the trajectory after one motor drops to 50 % at 58 s (Figure 14)",
    "ASMC completes the 80 s flight test (1 = completed)", ">=", 1.0,
    "frozen inertia adaptation crashes at 59.5 s (ablations)", until=80.0)


def _run_table(rows: list[tuple[str, list[dict]]], cols: list[tuple[str, str, int]]) -> list[str]:
    """A markdown table: one row per (label, runs), a column per (header, metric, digits)."""
    out = ["| run | status | " + " | ".join(h for h, _, _ in cols) + " |", "|---|---|" + "---|" * len(cols)]
    for lab, runs in rows:
        out.append(f"| {lab} | {status(runs)} | " + " | ".join(stat(runs, k, nd) for _, k, nd in cols) + " |")
    return out


@experiment("smc_spiral", runs=4, cost=30.0, claims={
    "chatter_quiet": R_CHATTER_QUIET, "chatter_noise": R_CHATTER_NOISE, "survives_75": R_SURVIVES_75})
def smc_spiral(R, sec):
    fig = R.figures
    a, b = R.run("spiral_smc_sign"), R.run("spiral_smc")
    a0 = R.run("spiral_smc_sign", QUIET, tag="spiral_smc_sign_noise_free")
    b0 = R.run("spiral_smc", QUIET, tag="spiral_smc_noise_free")
    plot_run(a[0]["data"], fig, "SMC (sign): spiral, 75 % from 17 s", prefix="fig3-5_smc_sign_")
    plot_run(b[0]["data"], fig, "SMC (boundary layer)", prefix="fig3-5_smc_bl_")
    cols = [("path error %", "path_error_pct", 2), ("RMS m", "rms_error_m", 3), ("chattering N/s", "chattering_N_per_s", 2)]
    sec.md += ["## SMC on the spiral (Figures 3-5)", "",
               "Rotor 1 at 75 % from 17 s (the text; Figure 3's caption says 20 s), noise at 200 Hz, "
               "biased estimates.", "",
               *_run_table([("SMC sign", a), ("SMC boundary layer", b), ("SMC sign, noise-free feedback", a0),
                            ("SMC boundary layer, noise-free feedback", b0)], cols), "",
               "With noise-free feedback the sign law still switches at the sampling rate while the "
               "boundary layer is smooth; with the paper's noise both pass the noise through their "
               "high-gain loops.", "",
               "![](figures/fig3-5_smc_sign_trajectory3d.png) ![](figures/fig3-5_smc_sign_roll.png) "
               "![](figures/fig3-5_smc_sign_inputs.png) ![](figures/fig3-5_smc_bl_inputs.png)", ""]
    q, n = ratios(a0, b0, "chattering_N_per_s"), ratios(a, b, "chattering_N_per_s")
    sec.judge("chatter_quiet", q, f"ratio {interval(q, 0)} ({stat(a0, 'chattering_N_per_s', 1)} vs "
                                  f"{stat(b0, 'chattering_N_per_s', 2)} N/s)", R.stop)
    sec.judge("chatter_noise", n, f"ratio {interval(n, 2)} ({stat(a, 'chattering_N_per_s', 1)} vs "
                                  f"{stat(b, 'chattering_N_per_s', 1)} N/s)", R.stop)
    sec.judge("survives_75", completes(a), f"sign SMC: {status(a)}", R.stop)


@experiment("smc_efficiency", runs=len(EFFICIENCIES), cost=10.0, uses=("smc_spiral",), claims={
    "fails_lower": R_FAILS_LOWER})
def smc_efficiency(R, sec):
    rows = []
    base = R.results.get("spiral_smc_sign")  # experiment 1's run at 0.75, when it ran
    if base:
        rows.append(f"| 0.75 (the spiral above) | {status(base)} | {stat(base, 'rms_error_m', 3)} |")
    for eff in EFFICIENCIES:
        runs = R.run("spiral_smc_sign", {"faults.fault1_efficiency": eff}, tag=f"smc_eff_{eff}")
        rows.append(f"| {eff:.2f} | {status(runs)} | {stat(runs, 'rms_error_m', 3)} |")
    sec.md += ["## SMC with lower propeller efficiency", "",
               "The paper: \"this control law fails for lower values of the motor's efficiency\".", "",
               "| efficiency of rotor 1 from 17 s | status | RMS m (crashed runs: up to the crash) |",
               "|---|---|---|", *rows, ""]
    r50 = R.results["smc_eff_0.5"]
    sec.judge("fails_lower", completes(r50), f"at 50 %: {status(r50)}; at 70 %: {status(R.results['smc_eff_0.7'])}",
              R.stop)


@experiment("smc_roll_fault", runs=2, cost=20.0, claims={"crashes": R_ROLL_CRASH})
def smc_roll_fault(R, sec):
    r = R.run("spiral_smc_sign_rollfault")
    rb = R.run("spiral_smc_rollfault")
    plot_run(r[0]["data"], R.figures, "SMC (sign), roll fed back = 0 on [5, 9.8] s", prefix="smc_roll_fault_")
    sec.md += ["## SMC with the roll fed back forced to zero on [5, 9.8] s", "",
               *_run_table([("sign SMC", r), ("boundary-layer SMC", rb)],
                           [("RMS m", "rms_error_m", 3), ("max m", "max_error_m", 3)]),
               "", "![](figures/smc_roll_fault_trajectory3d.png) ![](figures/smc_roll_fault_roll.png)", ""]
    sec.judge("crashes", completes(r), f"sign SMC: {status(r)}, max error {stat(r, 'max_error_m', 2)} m; "
                                       f"boundary layer: {status(rb)}", R.stop)


def _faults_section(R, sec, key: str, label: str, figs: str) -> list[dict]:
    """Sections 4 and 5: MRAC or ASMC on the spiral with the roll fault and 50 %."""
    r = R.run(f"spiral_{key}_faults")
    plot_run(r[0]["data"], R.figures, f"{label}: roll fault, 50 % from 20 s", prefix=f"{key}_faults_")
    sec.md += [f"## {label} on the spiral with the roll fault and 50 % ({figs})", "",
               f"Status: {status(r)}; path error {stat(r, 'path_error_pct')} %, RMS "
               f"{stat(r, 'rms_error_m', 3)} m, max {stat(r, 'max_error_m', 3)} m, chattering "
               f"{stat(r, 'chattering_N_per_s', 1)} N/s, peak thrust variation "
               f"{stat(r, 'peak_thrust_variation_N', 2)} N.", "",
               f"![](figures/{key}_faults_trajectory3d.png) ![](figures/{key}_faults_roll.png) "
               f"![](figures/{key}_faults_inputs.png)", ""]
    return r


@experiment("mrac_faults", runs=1, cost=15.0, claims={"survives": R_MRAC_SURVIVES})
def mrac_faults(R, sec):
    r = _faults_section(R, sec, "mrac", "MRAC", "Figures 6-8")
    sec.judge("survives", completes(r), f"MRAC {status(r)}", R.stop)


@experiment("asmc_faults", runs=1, cost=15.0, uses=("mrac_faults",), claims={
    "survives": R_ASMC_SURVIVES, "variation": R_VARIATION})
def asmc_faults(R, sec):
    a = _faults_section(R, sec, "asmc", "ASMC", "Figures 9-10")
    sec.judge("survives", completes(a), f"ASMC {status(a)}", R.stop)
    if "spiral_mrac_faults" not in R.results:  # the comparison with MRAC: judged when both ran
        return
    m = R.results["spiral_mrac_faults"]
    v = ratios(m, a, "chattering_N_per_s")
    sec.judge("variation", v, f"ratio {interval(v)} (MRAC {stat(m, 'chattering_N_per_s', 1)} vs ASMC "
                              f"{stat(a, 'chattering_N_per_s', 1)} N/s; seeds where both completed)", R.stop)


def _ratio_to_best(R, metric: str) -> list[float]:
    """Per seed: ASMC's ``metric`` over the smaller of the sign SMC's and MRAC's on Table 1."""
    a, s, m = (R.results[f"table1_{k}"] for k in ("asmc", "smc_sign", "mrac"))
    out = []
    for x, y, z in zip(a, s, m):
        others = [r["metrics"].get(metric, math.nan) for r in (y, z) if r["status"] == "completed"]
        others = [v for v in others if not math.isnan(v)]
        v = x["metrics"].get(metric, math.nan) if x["status"] == "completed" else math.nan
        out.append(v / min(others) if others and min(others) > 0 else (math.nan if not others else math.inf))
    return out


def _ranking(R, keys, metric: str) -> str:
    def key(k):
        v = mean(R.results[f"table1_{k}"], metric)
        return math.inf if math.isnan(v) else v
    order = sorted(keys, key=key)
    return " < ".join(order)


@experiment("table1", runs=5, cost=25.0, claims={"smallest": R_SMALLEST, "smallest_path": R_SMALLEST_PATH})
def table1(R, sec):
    keys = ("smc_sign", "smc", "mrac", "asmc", "pid")
    labels = ("SMC (sign)", "SMC (boundary layer)", "MRAC", "ASMC", "PID (not in the paper)")
    rows = []
    for key, lab in zip(keys, labels):
        r = R.run(f"table1_{key}", after=TAKE_OFF)
        wall = ci95([x["wall_time"] for x in r])[0]
        paper = PAPER_TABLE1.get(key)
        rows.append(f"| {lab} | {status(r)} | {stat(r, 'path_error_pct')} | "
                    f"{paper[0] if paper else '-'} | {stat(r, 'path_error_pct_after')} | "
                    f"{stat(r, 'path_distance_m', 3)} | {stat(r, 'path_distance_m_after', 3)} | "
                    f"{stat(r, 'rms_error_m', 3)} | {stat(r, 'max_error_m', 3)} | "
                    f"{stat(r, 'chattering_N_per_s', 1)} | {stat(r, 'peak_thrust_variation_N', 2)} | "
                    f"{wall:.2f} | {paper[1] if paper else '-'} |")
    overlay_error(R, [f"table1_{k}" for k in keys], list(labels), R.figures / "fig11_error.png",
                  "Figure 11: path-following error, rotor 1 at 75 % from 20 s")
    paper3 = ("smc_sign", "mrac", "asmc")
    sec.md += ["## Table 1 and Figure 11", "",
               "Spiral, rotor 1 at 75 % from 20 s, noise, biased estimates. Wall time: this machine, "
               "through the FMUs (the paper: Matlab/Simulink).", "",
               "Two path-following errors. **Today's** (the paper does not define its own): 100 ∫||r − r_ref|| dt "
               "/ ∫||r_ref|| dt, the tracking error relative to the reference's distance from the inertial "
               "origin: it counts a lag along the path as error and its value changes when the origin moves "
               "(the spiral starts 1 m up, so the early error weighs more than the late one). **Distance to the "
               "path**: the time mean of each position's distance to the reference path (the curve, whatever "
               "the time), in metres: origin-invariant, and what 'path following' says. Each over the whole run "
               f"and after the take-off transient (t >= {TAKE_OFF:g} s: the vehicle starts on the ground, below "
               "the reference).", "",
               "| controller | status | path error % | paper % | % after take-off | distance to path m | "
               "after take-off m | RMS m | max m | chattering N/s | peak variation N | wall s | paper wall s |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
               "Ranking of the paper's three laws (smallest first; the paper: asmc < mrac < smc_sign):", "",
               f"- path error %, whole run: {_ranking(R, paper3, 'path_error_pct')}; after take-off: "
               f"{_ranking(R, paper3, 'path_error_pct_after')}",
               f"- distance to the path, whole run: {_ranking(R, paper3, 'path_distance_m')}; after take-off: "
               f"{_ranking(R, paper3, 'path_distance_m_after')}", "", "![](figures/fig11_error.png)", ""]
    w, p = _ratio_to_best(R, "path_error_pct"), _ratio_to_best(R, "path_distance_m_after")
    errs = ", ".join(f"{k} {stat(R.results[f'table1_{k}'], 'path_error_pct')} %" for k in paper3)
    sec.judge("smallest", w, f"ratio {interval(w)}; {errs}", R.stop)
    dist = ", ".join(f"{k} {stat(R.results[f'table1_{k}'], 'path_distance_m_after', 3)} m" for k in paper3)
    sec.judge("smallest_path", p, f"ratio {interval(p)}; {dist}", R.stop)


def _adaptation_lines(R, runs, key: str, label: str) -> list[str]:
    """The adapted parameters of a flight test: figure and ranges over the run (first seed)."""
    C = runs[0]["data"].get("ctrl", {})
    fig = plot_adaptation(runs[0]["data"], R.figures / f"flight_test_{key}_adaptation.png",
                          f"flight test, {label}: adapted parameters")
    if fig is None:
        return []
    rng = ", ".join(f"{k} [{C[k].min():.4g}, {C[k].max():.4g}] (end {C[k][-1]:.4g})"
                    for k in ("mass_est", "Pi1_22", "Ixx_est", "d_z", "PiPhi_z_1") if k in C)
    return [f"{label}, adapted parameters over the run (first seed): {rng}.", "",
            f"![](figures/{fig.name})", ""]


FROZEN_MASS = {"ctrl.Gamma_eta_11": 1e-9}


@experiment("flight_test", runs=5, cost=80.0, claims={
    "recovery": R_RECOVERY, "recovery_adaptive": R_RECOVERY_ADAPTIVE, "motor_fault": R_MOTOR_FAULT})
def flight_test(R, sec):
    rows, adapt = [], []
    for key, lab in (("asmc", "ASMC"), ("smc", "SMC (boundary layer)"), ("mrac", "MRAC"), ("pid", "PID")):
        r = R.run(f"flight_test_{key}")
        plot_run(r[0]["data"], R.figures, f"flight test, {lab}", prefix=f"flight_test_{key}_")
        after = [x for x in r if x["status"] != "completed" and x["t_end"] >= 58.0]
        rows.append(f"| {lab} | {status(r)} | {len(after)} | {stat(r, 'recovery_time_s', 1)} | "
                    f"{stat(r, 'rms_error_m', 3)} | {stat(r, 'max_error_m', 3)} |")
        adapt += _adaptation_lines(R, r, key, lab)
    fz = R.run("flight_test_asmc", {**FROZEN_MASS, "stop": 30.0}, tag="flight_test_asmc_frozen_mass")
    sec.md += ["## The flight test in simulation (Figures 13-14)", "",
               "1.380 kg with a 0.364 kg payload dropped at 17 s (not told to the controller), estimates "
               "0.91 kg, Ixx = Iyy = 0.0075, Izz = 0.013 kg m²; motion capture 250 Hz over a 20 ms + "
               "[0, 10] ms jitter link, attitude 150 Hz; rotor 1 at 50 % from 58 s, to 80 s.", "",
               "| controller | status | crashed after the 58 s motor fault | recovery after drop s | RMS m | max m |",
               "|---|---|---|---|---|---|", *rows,
               f"| ASMC, mass adaptation frozen (Gamma_eta_11 = 1e-9), to 30 s | {status(fz)} | - | "
               f"{stat(fz, 'recovery_time_s', 1)} | {stat(fz, 'rms_error_m', 3)} | {stat(fz, 'max_error_m', 3)} |", "",
               "Recovery: the time after the drop until the altitude error stays within 5 cm up to the descent "
               "at 25 s (n/a: never). The mean is over the seeds that recovered.", "",
               "![](figures/flight_test_asmc_altitude.png) ![](figures/flight_test_asmc_topview.png)", "",
               "The adaptive laws run through the projection operator (controllers/README.md, \"Bounded "
               "adaptation\", a deviation from the printed laws); ASMC's regressor holds the weight (\"ASMC: the "
               "mass estimate\"), so its mass estimate -Pi_1,11 follows the mass instead of running to the edge "
               "of its interval. Its inertia estimates do run to their bound (3 I_hat); the ablations show what "
               "the verdicts owe to that.", "", *adapt]
    a = R.results["flight_test_asmc"]
    rec = values(a, "recovery_time_s")
    sec.judge("recovery", rec, f"recovery {stat(a, 'recovery_time_s', 1)} s (the paper: about 8 s; MRAC "
              f"{stat(R.results['flight_test_mrac'], 'recovery_time_s', 1)}, PID "
              f"{stat(R.results['flight_test_pid'], 'recovery_time_s', 1)} s)", R.stop)
    never = values(fz, "recovery_time_s", never=math.inf)
    sec.judge("recovery_adaptive", never, f"frozen: {status(fz)}, recovered on "
              f"{sum(math.isfinite(v) for v in never)} of {len(never)} seeds", R.stop)
    sec.judge("motor_fault", completes(a), f"ASMC {status(a)}; SMC {status(R.results['flight_test_smc'])}, "
              f"MRAC {status(R.results['flight_test_mrac'])}, PID {status(R.results['flight_test_pid'])}", R.stop)


R_FIG9_WINDOW = Rule(
    "ASMC follows the trajectory with the roll fed back as 0 on Figure 9's [5, 12] s (its caption)",
    "ASMC completes the roll-fault spiral with the fault on [5, 12] s, rotor 1 at 50 % from 20 s (1 = completed)",
    ">=", 1.0, "MRAC crashes in that window (the table beside it)")


@experiment("fig9_window", runs=2, cost=15.0, uses=("mrac_faults", "asmc_faults"), claims={"asmc": R_FIG9_WINDOW})
def fig9_window(R, sec):
    """The roll fault on Figure 9's caption window [5, 12] s beside the text's [5, 9.8] s (4.8 s)."""
    rows = []
    for key, lab in (("mrac", "MRAC"), ("asmc", "ASMC")):
        long = R.run(f"spiral_{key}_faults", {"sensor.fault1_end": 12.0}, tag=f"spiral_{key}_faults_5_12")
        rows += [(f"{lab}, [5, 9.8] s (the text; sections above)", R.results.get(f"spiral_{key}_faults", [])),
                 (f"{lab}, [5, 12] s (Figure 9's caption)", long)]
    sec.md += ["## The roll-fault window: the text's [5, 9.8] s and Figure 9's [5, 12] s", "",
               "The text says the roll fed back is zero for 4.8 s (from 5 s); Figure 9's caption says [5, 12] s. "
               "The sections above use the text's window; both here, rotor 1 at 50 % from 20 s.", "",
               *_run_table(rows, [("RMS m", "rms_error_m", 3), ("max m", "max_error_m", 3)]), ""]
    a = R.results["spiral_asmc_faults_5_12"]
    sec.judge("asmc", completes(a), f"ASMC {status(a)}; MRAC {status(R.results['spiral_mrac_faults_5_12'])}", R.stop)


# ------------------------------------------------------------------------------------ ablations
# Every verdict that rests on a deviation from the printed equations or on a chosen gain, with and
# without it on the same seeds: (what is changed, the claim's experiment and key, the run the verdict
# reads, the variant's scenario and overrides, its tag). The verdict's value is the claim's own
# (ABLATION_VALUES: the same function of the runs as in the experiment).
ABLATIONS = (
    ("allocation: per-rotor clip (`allocation = 0`) instead of prioritised", "mrac_faults", "survives",
     "spiral_mrac_faults", {"ctrl.allocation": 0}, "abl_mrac_faults_clip"),
    ("allocation: per-rotor clip (`allocation = 0`) instead of prioritised", "asmc_faults", "survives",
     "spiral_asmc_faults", {"ctrl.allocation": 0}, "abl_asmc_faults_clip"),
    ("allocation: per-rotor clip (`allocation = 0`) instead of prioritised", "smc_spiral", "survives_75",
     "spiral_smc_sign", {"ctrl.allocation": 0}, "abl_smc_sign_clip"),
    ("allocation: per-rotor clip (`allocation = 0`) instead of prioritised", "smc_efficiency", "fails_lower",
     "spiral_smc_sign", {"ctrl.allocation": 0, "faults.fault1_efficiency": 0.5}, "abl_smc_eff_0.5_clip"),
    ("allocation: per-rotor clip (`allocation = 0`) instead of prioritised", "smc_roll_fault", "crashes",
     "spiral_smc_sign_rollfault", {"ctrl.allocation": 0}, "abl_smc_roll_clip"),
    ("inertia adaptation frozen (Gamma_eta_22 = 33 = 44 = 1e-9)", "flight_test", "motor_fault",
     "flight_test_asmc", {f"ctrl.Gamma_eta_{i}{i}": 1e-9 for i in (2, 3, 4)}, "abl_flight_asmc_frozen_inertia"),
    ("inertia projection bound 1.7 I_hat instead of 3 I_hat (`inertia_factor = 1.7`)", "flight_test", "motor_fault",
     "flight_test_asmc", {"ctrl.inertia_factor": 1.7}, "abl_flight_asmc_inertia_1.7"),
    ("inertia adaptation frozen (Gamma_eta_22 = 33 = 44 = 1e-9)", "asmc_faults", "survives",
     "spiral_asmc_faults", {f"ctrl.Gamma_eta_{i}{i}": 1e-9 for i in (2, 3, 4)}, "abl_asmc_faults_frozen_inertia"),
    ("no projection (`projection = 0`: the printed, unbounded laws)", "flight_test", "recovery",
     "flight_test_asmc", {"ctrl.projection": 0, "stop": 30.0}, "abl_flight_asmc_no_projection"),
    ("`d_rotor = 1.98` (the SMC study's best) instead of 1 N", "smc_spiral", "survives_75",
     "spiral_smc_sign", {"ctrl.d_rotor": 1.98}, "abl_smc_sign_d_rotor"),
    ("`d_rotor = 1.98` (the SMC study's best) instead of 1 N", "smc_efficiency", "fails_lower",
     "spiral_smc_sign", {"ctrl.d_rotor": 1.98, "faults.fault1_efficiency": 0.5}, "abl_smc_eff_0.5_d_rotor"),
    ("reference rates off for ASMC (`ref_rates = 0`; shipped on)", "flight_test", "recovery",
     "flight_test_asmc", {"ctrl.ref_rates": 0, "stop": 30.0}, "abl_flight_asmc_no_rates"),
    ("reference rates off for ASMC (`ref_rates = 0`; shipped on)", "asmc_faults", "survives",
     "spiral_asmc_faults", {"ctrl.ref_rates": 0}, "abl_asmc_faults_no_rates"),
    ("reference rates on for MRAC (`ref_rates = 1`; shipped off)", "mrac_faults", "survives",
     "spiral_mrac_faults", {"ctrl.ref_rates": 1}, "abl_mrac_faults_rates"),
    ("reference rates on for the sign SMC (`ref_rates = 1`; shipped off)", "smc_roll_fault", "crashes",
     "spiral_smc_sign_rollfault", {"ctrl.ref_rates": 1}, "abl_smc_roll_rates"),
    ("reference rates on for the sign SMC (`ref_rates = 1`; shipped off)", "smc_spiral", "survives_75",
     "spiral_smc_sign", {"ctrl.ref_rates": 1}, "abl_smc_sign_rates"),
)
# the claim's value from its runs, as the experiment computes it (claim key -> function of the runs)
ABLATION_VALUES = {"survives": completes, "motor_fault": completes, "survives_75": completes,
                   "fails_lower": completes, "crashes": completes,
                   "recovery": lambda runs: values(runs, "recovery_time_s")}
ABLATION_BASE = {("mrac_faults", "survives"): "spiral_mrac_faults", ("asmc_faults", "survives"): "spiral_asmc_faults",
                 ("flight_test", "motor_fault"): "flight_test_asmc", ("flight_test", "recovery"): "flight_test_asmc",
                 ("smc_spiral", "survives_75"): "spiral_smc_sign", ("smc_efficiency", "fails_lower"): "smc_eff_0.5",
                 ("smc_roll_fault", "crashes"): "spiral_smc_sign_rollfault"}


@experiment("ablation_runs", runs=len(ABLATIONS), cost=150.0)
def ablation_runs(R, sec):
    """The ablations' variants (no section of its own: "ablations" tabulates them); an experiment of
    its own, which reads nothing, so that it starts at once, beside the experiments it varies."""
    R.run_many([(scen, ov, tag) for _, _, _, scen, ov, tag in ABLATIONS])


@experiment("ablations", runs=0, cost=0.1, uses=("smc_spiral", "smc_efficiency", "smc_roll_fault", "mrac_faults",
                                                 "asmc_faults", "flight_test", "ablation_runs"))
def ablations(R, sec):
    """Each verdict that rests on a deviation or a chosen gain, with and without it (same seeds)."""
    from .registry import REGISTRY, verdict

    rules = {(e.name, k): r for e in REGISTRY for k, r in e.claims.items()}
    done = [R.results.get(a[-1], []) for a in ABLATIONS]
    rows = []
    for (what, exp, key, scen, ov, tag), runs in zip(ABLATIONS, done):
        rule, base = rules[(exp, key)], R.results.get(ABLATION_BASE[(exp, key)])
        fn = ABLATION_VALUES[key]
        if R.stop is not None and rule.until > R.stop:
            shipped = variant = ("not judged", "-")
        else:
            shipped = verdict(rule, fn(base)) if base else ("-", "-")
            variant = verdict(rule, fn(runs))
        rows.append(f"| {rule.quote} | {what} | {shipped[0]} ({shipped[1]}) | {variant[0]} ({variant[1]}) | "
                    f"{status(runs)} |")
    sec.md += ["## Ablations: each verdict with and without the choice it rests on", "",
               "Same seeds; the verdict is the claim's own rule on the variant's runs. Allocation: every "
               "controller of this report allocates alike, with the prioritised allocation of its shipped gains "
               "(controllers/README.md, \"Allocation under saturation\"; the paper does not say how its thrusts "
               "saturate); the clip rows give the verdicts with the per-rotor clip of the inverse of (6).", "",
               "| claim | changed | verdict as shipped | verdict changed | runs changed |", "|---|---|---|---|---|",
               *rows, ""]


# ----------------------------------------------------------------- claims not tested before
def _norm(rows: list[list[float]]) -> float:
    """The equi-induced Euclidean norm (largest singular value) the paper uses for its gain matrices."""
    import numpy as np

    return float(np.linalg.norm(np.array(rows, float), 2))


def gain_norms() -> dict[str, dict[str, float]]:
    """The shipped gain matrices' norms: MRAC's Gamma_x and Gamma_Phi (one diagonal per channel, the
    same for every channel), ASMC's Gamma_eta (4 x 4) and Gamma_Theta ((43): 4 x 9)."""
    from controllers.common import load_gains

    m, a = load_gains("mrac"), load_gains("asmc")
    theta = [[0.0] * 9 for _ in range(4)]
    for k, (i, j) in enumerate(((1, 1), (2, 3), (2, 4), (2, 7), (3, 2), (3, 5), (3, 8), (4, 6), (4, 9)), start=1):
        theta[i - 1][j - 1] = float(a[f"gamma_{k}"])
    return {"mrac": {"Gamma_x": _norm([[m["Gamma_x_q"], 0, 0], [0, m["Gamma_x_qd"], 0], [0, 0, m["Gamma_x_xi"]]]),
                     "Gamma_Phi": _norm([[m["Gamma_Phi_1"], 0, 0], [0, m["Gamma_Phi_2"], 0], [0, 0, m["Gamma_Phi_3"]]])},
            "asmc": {"Gamma_eta": _norm([[a[f"Gamma_eta_{i}{j}"] for j in range(1, 5)] for i in range(1, 5)]),
                     "Gamma_Theta": _norm(theta)}}


# the paper's ranges ("if ||G|| > hi ... excessively responsive; if ||G|| < lo ... too slow")
GAIN_RANGES = {"mrac": {"Gamma_x": (10.0, 100.0), "Gamma_Phi": (0.5, 10.0)},
               "asmc": {"Gamma_eta": (10.0, 100.0), "Gamma_Theta": (1.0, 10.0)}}


def outside_factor(value: float, lo: float, hi: float) -> float:
    """1 inside [lo, hi], else how many times outside (lo / value below, value / hi above)."""
    if value <= 0:
        return math.inf
    return max(lo / value, value / hi, 1.0)


R_NORMS_MRAC = Rule("MRAC works with ||Gamma_x|| in [10, 100] and ||Gamma_Phi|| in [0.5, 10]",
                    "the shipped MRAC gains: how many times their norms lie outside the ranges (1 = inside)",
                    "<=", 1.0, "a set outside the ranges that flies every experiment contradicts them")
R_NORMS_ASMC = Rule("ASMC works with ||Gamma_eta|| in [10, 100] and ||Gamma_Theta|| in [1, 10]",
                    "the shipped ASMC gains: how many times their norms lie outside the ranges (1 = inside)",
                    "<=", 1.0, "as for MRAC")


@experiment("gain_norms", runs=0, cost=0.1, claims={"mrac": R_NORMS_MRAC, "asmc": R_NORMS_ASMC})
def gain_norms_section(R, sec):
    norms = gain_norms()
    rows = []
    for law, d in norms.items():
        for g, v in d.items():
            lo, hi = GAIN_RANGES[law][g]
            rows.append(f"| {law.upper()} | {g} | {fmt(v, 4)} | [{lo:g}, {hi:g}] | {fmt(outside_factor(v, lo, hi), 1)} |")
    sec.md += ["## The adaptation gains against the paper's ranges", "",
               "The paper: MRAC is \"excessively responsive\" above ||Gamma_x|| = 100 and ||Gamma_Phi|| = 10 and "
               "\"too slow\" below 10 and 0.5; ASMC above ||Gamma_eta|| = 100, ||Gamma_Theta|| = 10 and below 10, 1 "
               "(equi-induced Euclidean norms). Tested here: whether the shipped sets, which fly every experiment, "
               "lie in those ranges. ASMC's Gamma_eta_11 multiplies the weight in its regressor (controllers/README.md, "
               "\"ASMC: the mass estimate\"), so its scale is not the paper's. \"Responsive\" and \"slow\" are not "
               "defined well enough to test.", "",
               "| law | matrix | norm | paper's range | times outside |", "|---|---|---|---|---|", *rows, ""]
    for law in ("mrac", "asmc"):
        worst = max(outside_factor(v, *GAIN_RANGES[law][g]) for g, v in norms[law].items())
        sec.judge(law, [worst], ", ".join(f"||{g}|| = {fmt(v, 3)}" for g, v in norms[law].items()))


C_VALUES, K_VALUES = (0.5, 1.0, 2.0), (0.0, 0.1, 0.3)
R_SMC_SMALL = Rule("SMC works best with smaller c > 0 and k_i in [0, 1]",
                   f"the best (smallest RMS) cell of the c x k_i grid {C_VALUES} x {K_VALUES} has c <= 1 and "
                   "k_i <= 0.1 (1 = yes), per seed", ">=", 1.0,
                   "4 of the 9 cells are 'small'; a best cell at random would pass on 44 % of the seeds")


@experiment("smc_gains", runs=len(C_VALUES) * len(K_VALUES) - 1, cost=40.0, uses=("table1",),
            claims={"small": R_SMC_SMALL})
def smc_gains(R, sec):
    """A small sweep over the boundary-layer SMC's c and k_i (k_u1..k_u4) on Table 1's spiral."""
    from controllers.common import load_gains

    g = load_gains("smc")
    jobs, cells = [], {}
    for c in C_VALUES:
        for k in K_VALUES:
            if c == g["c"] and k == g["k_u1"] and "table1_smc" in R.results:
                cells[(c, k)] = "table1_smc"
                continue
            tag = f"smc_c{c:g}_k{k:g}"
            jobs.append(("table1_smc", {"ctrl.c": c, **{f"ctrl.k_u{i}": k for i in range(1, 5)}}, tag))
            cells[(c, k)] = tag
    R.run_many(jobs)
    rows = [f"| c = {c:g} | " + " | ".join(
        (stat(R.results[cells[(c, k)]], "rms_error_m", 3) if all_completed(R.results[cells[(c, k)]])
         else status(R.results[cells[(c, k)]])) for k in K_VALUES) + " |" for c in C_VALUES]
    n = len(R.results[cells[(C_VALUES[0], K_VALUES[0])]])
    best = []
    for s in range(n):
        rms = {ck: (R.results[t][s]["metrics"].get("rms_error_m", math.inf)
                    if R.results[t][s]["status"] == "completed" else math.inf) for ck, t in cells.items()}
        c, k = min(rms, key=rms.get)
        best.append(1.0 if c <= 1.0 and k <= 0.1 else 0.0)
    sec.md += ["## SMC's c and k_i", "",
               "The boundary-layer SMC on Table 1's spiral (rotor 1 at 75 % from 20 s), c and k_u1..k_u4 of (21) "
               f"varied (shipped: c = {g['c']:g}, k_i = {g['k_u1']:g}); RMS m, mean ± 95 % interval.", "",
               "| | " + " | ".join(f"k_i = {k:g}" for k in K_VALUES) + " |", "|---|" + "---|" * len(K_VALUES), *rows, ""]
    sec.judge("small", best, f"best cell small on {int(sum(best))} of {n} seeds", R.stop)


NOISE_SCALES = (0.0, 0.5, 2.0)


@experiment("noise_level", runs=5 * len(NOISE_SCALES), cost=60.0, uses=("table1",))
def noise_level(R, sec):
    """Table 1's runs with the sensor noise scaled (every group's standard deviation times the factor)."""
    from plant.sensors import GROUPS

    keys = ("smc_sign", "smc", "mrac", "asmc", "pid")
    jobs = [(f"table1_{k}", {f"sensor.noise_{g}": f * std for g, _, _, std, _ in GROUPS}, f"noise_{f:g}_{k}")
            for f in NOISE_SCALES for k in keys]
    R.run_many(jobs)
    scales = sorted((*NOISE_SCALES, 1.0))

    def runs(f, k):
        return R.results.get(f"table1_{k}" if f == 1.0 else f"noise_{f:g}_{k}", [])

    rows = [f"| {k} | " + " | ".join((stat(runs(f, k), "rms_error_m", 3) if all_completed(runs(f, k))
                                      else status(runs(f, k))) for f in scales) + " |" for k in keys]
    chat = [f"| {k} | " + " | ".join(stat(runs(f, k), "chattering_N_per_s", 1) for f in scales) + " |"
            for k in ("smc_sign", "smc")]
    ranking = []
    for f in scales:
        a, s, m = runs(f, "asmc"), runs(f, "smc_sign"), runs(f, "mrac")
        if a and s and m:
            w = [x["metrics"].get("path_error_pct", math.nan) < min(y["metrics"].get("path_error_pct", math.inf),
                                                                    z["metrics"].get("path_error_pct", math.inf))
                 for x, y, z in zip(a, s, m)]
            ranking.append(f"{f:g}x: {sum(w)}/{len(w)}")
    sec.md += ["## The sensor noise level", "",
               "Table 1's runs with every noise group's standard deviation scaled (1x = the paper's levels, "
               "the Table 1 section). RMS m:", "",
               "| controller | " + " | ".join(f"{f:g}x" for f in scales) + " |", "|---|" + "---|" * len(scales),
               *rows, "", "Chattering N/s (the boundary layer's claim depends on the noise):", "",
               "| controller | " + " | ".join(f"{f:g}x" for f in scales) + " |", "|---|" + "---|" * len(scales),
               *chat, "", "Seeds on which ASMC has the smallest path error % of the paper's three: "
               + ", ".join(ranking) + ".", ""]


R_RANKING = Rule("MRAC is the fastest law, then ASMC, then SMC (Table 1's simulation times 13.11 / 42.80 / 62.72 s)",
                 "per flavour (Python model, C twin): 1 if the per-step cost ranks MRAC < ASMC < SMC", ">=", 1.0,
                 "6 orders of three laws: one in six passes by chance")
R_RK4 = Rule("each RK4 step of (41)-(42) takes about 33 us (C++ on a 2 GHz Cortex-A15)",
             "the C twin's whole ASMC step (us, this machine, through fmi2DoStep)", "<=", 33.0,
             "an upper bound: the step includes more than the RK4 of the adaptation; another processor")


@experiment("compute_cost", runs=0, cost=5.0, claims={"ranking": R_RANKING, "rk4": R_RK4})
def compute_cost(R, sec):
    """Per-step cost of each controller's step function, Python model and C twin, side by side."""
    from .cost import step_costs

    cost = step_costs()
    laws = ("mrac", "asmc", "smc")
    rows = [f"| {k.upper()} | {fmt(cost['python'][k], 1)} | {fmt(cost['native'][k], 2)} |" for k in (*laws, "pid")]
    ok = [1.0 if cost[f]["mrac"] < cost[f]["asmc"] < cost[f]["smc"] else 0.0 for f in ("python", "native")]
    order = {f: " < ".join(sorted(laws, key=lambda k: cost[f][k])) for f in ("python", "native")}
    sec.md += ["## Compute cost per step", "",
               "One controller step (the law with its allocation; the C twin through fmi2DoStep of its native FMU, "
               "the Python model through `Controller.step`), inputs at the hover state, CPU time, median of "
               "rounds alternating between the controllers (a ratio on a loaded machine, not an absolute time). "
               "The paper's Table 1 times whole Simulink simulations; the ranking is what compares.", "",
               "| controller | Python us | C us |", "|---|---|---|", *rows, "",
               f"Ranking (fastest first): Python {order['python']}, C {order['native']}; the paper: mrac < asmc < smc.", ""]
    sec.judge("ranking", ok, f"Python {order['python']}; C {order['native']}")
    sec.judge("rk4", [cost["native"]["asmc"]], f"ASMC C step {fmt(cost['native']['asmc'], 2)} us")


untestable("Sliding mode control is easy to code; MRAC moderately; ASMC not (Table 1)",
           "a judgement about writing code, not a property of the runs")
untestable("SMC's chattering prevents its application on actual quadrotors unless a boundary layer is introduced",
           "no hardware here; the chattering itself is tested (section on SMC on the spiral)")
untestable("MRAC: with ||Gamma_x|| > 100 the time needed to integrate (33) grows considerably",
           "a statement about the paper's variable-step Simulink solver; the RK4 step here has a fixed cost")
untestable("The flight test results are satisfactory (Figures 13-14, the real quadrotor)",
           "a flight on hardware; the simulated flight test is the section above")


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
    sec.md += ["## Delay tolerance", "",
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


# the experiments whose runs section "What tuning changed" reruns with the other gain set (the paper's
# experiments and the delay tolerance; not the ablations and sweeps, which vary the gains themselves)
TUNING_RERUNS = ("smc_spiral", "smc_efficiency", "smc_roll_fault", "mrac_faults", "asmc_faults", "table1",
                 "flight_test", "fig9_window", "delay_tolerance")


@experiment("tuning", runs=0, uses=TUNING_RERUNS)   # reruns the runs of those (R.calls)
def tuning(R, sec):
    """What `quadfmu tune` changed against the hand-chosen gains: every run of this report with a
    controller whose study's set was adopted, rerun with the hand-chosen set; and the studies'
    held-out comparison (docs/tuning/<controller>/summary.md, written by the study; not rerun here)."""
    import controllers.common as cc
    from quadfmu.tune.report import ADOPTION_RULE, adoption, read_holdout

    from .runner import REPO

    sec.md += ["## What tuning changed (`quadfmu tune`)", "",
               "Each controller's study (scenarios/tuning/<controller>.toml: training runs of 30 s on noise "
               "seeds 101-102, held out 201-202, never this report's seeds) is in docs/tuning/<controller>/ "
               "(summary.md: the held-out comparison). The adoption rule (`quadfmu.tune.report.adoption`): "
               f"{ADOPTION_RULE}; an adopted set becomes the controller's one default set "
               "(controllers/gains/<controller>.toml, every experiment of this report; the hand-chosen set is "
               "then kept as controllers/gains/<controller>_hand.toml). Its verdict per study is below; the "
               "held-out runs are 2 seeds without a delayed link (issue 26 asks for at least 10 seeds with "
               "fault spirals, the flight test and a delayed link before a set is adopted). Every run above with a controller that has "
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
            ok, why = adoption(*read_holdout(f.read_text()))
            adopted = (cc.GAINS_DIR / f"{key}_hand.toml").is_file()
            sec.md += [f"Adoption rule on these held-out runs: **{'adopt' if ok else 'do not adopt'}** ({why}); "
                       f"{'adopted' if adopted else 'not adopted'} (controllers/gains/).", ""]
    if not found:
        sec.md += ["No study has been run (`quadfmu tune scenarios/tuning/asmc.toml`).", ""]


@experiment("sweeps", runs=0, opt_in="sweeps")
def sweeps(R, sec):
    """Section 10: the shipped sweeps (quadfmu sweep, on a local Dask cluster)."""
    from quadfmu.sweep import report_section

    sec.md += report_section(R.out, flavour=R.flavour)
