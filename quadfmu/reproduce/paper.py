"""The paper's experiments (sections 1-7 of the report), the delay tolerance (8), the tuning studies (9)
and the sweep studies (section 10), registered in report order. Every run is a shipped scenario in scenarios/ (see
scenarios/generate.py for the choices) with the one gain set of each controller."""
from __future__ import annotations

import math

from quadfmu.analysis import fmt
from quadfmu.figures import plot_adaptation, plot_run

from .registry import Rule, experiment, untestable
from .runner import all_completed, ci95, completes, interval, mean, overlay_error, ratios, stat, status, values

EFFICIENCIES = (0.7, 0.6, 0.5, 0.4, 0.3)
PAPER_TABLE1 = {"smc_sign": (18.15, 62.72), "mrac": (12.47, 13.11), "asmc": (3.18, 42.80)}
# Table 1's metrics also after the take-off transient: the spirals start on the ground at the origin and
# climb onto the reference, which starts 1 m up (every controller's error is largest there)
TAKE_OFF = 5.0
QUIET = {f"sensor.noise_{g}": 0.0 for g in ("position", "velocity", "attitude", "rates", "rotors")}
# cost=: each experiment's share of the work for the scheduler's longest-first order: its CPU seconds in
# `quadfmu reproduce --fmus native` on 2 processes (runs and figures, one seed; benchmarks/README.md),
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
