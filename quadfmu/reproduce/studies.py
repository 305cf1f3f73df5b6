"""The claims the paper makes beyond its figures (gain-norm ranges, SMC's small gains, the noise
level, the compute-time ranking), the delay tolerance, the tuning studies' sets against the hand-chosen
ones and the sweep studies: the report's sections after :mod:`.paper`'s, registered in report order
(imported right after it)."""
from __future__ import annotations

import math

from quadfmu.analysis import fmt

from .registry import Rule, experiment, untestable
from .runner import all_completed, stat, status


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
               "held-out runs are 2 seeds without a delayed link (a set is adopted only after held-out runs "
               "on at least 10 seeds with fault spirals, the flight test and a delayed link). Every run above with a controller that has "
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
