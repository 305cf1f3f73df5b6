"""``run.py``'s table (Markdown) and goals (measured, limit, met) from its results."""
from __future__ import annotations

GOALS = {"spiral60_fmi_wall_s": 1.0, "fmi_over_python": 1.5, "asmc_adapt_us": 33.0}


def table(res: dict) -> str:
    m = res["machine"]
    lines = [f"quadfmu benchmark  {m['date_utc']} UTC  commit {m['commit']}{' (dirty)' if m['dirty'] else ''}",
             f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}; "
             f"{res['config']['reps']} repetitions per backend, median (min..max)", ""]
    if res.get("missions"):
        lines += _missions_table(res)
    if res.get("calls"):
        lines.append("| FMI call, us per call (CPU) | inputs / outputs | SetReal | DoStep (incl. the model) | GetReal "
                     "| SetReal, fmpy's prototypes | DoStep, fmpy's | GetReal, fmpy's |")
        lines.append("|---|---|---|---|---|---|---|---|")
        for k, r in res["calls"].items():
            lines.append(f"| {r['flavour'].split(',')[0]} {k} | {r['inputs']} / {r['outputs']} | {r['SetReal_raw_us']:.2f} "
                         f"| {r['DoStep_raw_us']:.2f} | {r['GetReal_raw_us']:.2f} | {r['SetReal_fmpy_us']:.2f} "
                         f"| {r['DoStep_fmpy_us']:.2f} | {r['GetReal_fmpy_us']:.2f} |")
        lines.append("")
    lines += _rest_table(res)
    return "\n".join(lines)


def _missions_table(res: dict) -> list[str]:
    lines = []
    lines.append("| mission | ctrl | fmi wall s | python wall s | fmi / python | RTF fmi | RTF python | "
                 "fmi CPU s | python CPU s | fmi, plant recorded only: wall s | FMI calls / sim s |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for key, row in res["missions"].items():
        mission, c = key.rsplit("_", 1)
        f, p = row["fmi"], row["python"]
        lines.append(f"| {mission} | {c.upper()} | {f['wall_s']['median']:.3f} ({f['wall_s']['min']:.3f}..{f['wall_s']['max']:.3f}) "
                     f"| {p['wall_s']['median']:.3f} ({p['wall_s']['min']:.3f}..{p['wall_s']['max']:.3f}) "
                     f"| {row['fmi_over_python']:.2f} | {f['rtf']:.0f}x | {p['rtf']:.0f}x "
                     f"| {f['cpu_s']['median']:.3f} | {p['cpu_s']['median']:.3f} "
                     f"| {row['fmi_plant_only']['wall_s']['median']:.3f} | {row['fmi_calls_per_sim_s']:.0f} |")
    lines.append("")
    return lines


def _rest_table(res: dict) -> list[str]:
    m = res["machine"]
    lines = []
    d = res["direct"]
    lines.append("| direct call | us median (min..max) |")
    lines.append("|---|---|")
    for k, v in d.items():
        lines.append(f"| {k[:-3]} | {v['median']:.2f} ({v['min']:.2f}..{v['max']:.2f}) |")
    lines.append("")
    if res.get("breakdown"):
        b = res["breakdown"]
        lines.append(f"| where the time goes: {b['scenario']}, python backend, loop {b['loop_s']:.3f} s "
                     f"| s | us per 200 Hz point | share |")
        lines.append("|---|---|---|---|")
        for k, v in b["parts"].items():
            lines.append(f"| {k} | {v['s']:.3f} | {v['us_per_200Hz_tick']:.1f} | {100 * v['share']:.0f} % |")
        row = res["missions"].get("spiral60_asmc")
        if row:
            fmi_layer = row["fmi"]["loop_s"]["median"] - row["python"]["loop_s"]["median"]
            lines.append(f"| FMI layer (fmi loop - python loop, medians) | {fmi_layer:.3f} | "
                         f"{1e6 * fmi_layer / (row['simulated_s'] * 200):.1f} | "
                         f"{row['fmi_us_per_call']:.2f} us per call |")
        lines.append("")
    if res.get("scaling"):
        lines.append("| mission length (ASMC spiral, fmi) | wall s | loop ms per sim s | peak RSS MiB "
                     "| traced Python peak of a second run, MiB |")
        lines.append("|---|---|---|---|---|")
        for k, v in res["scaling"].items():
            lines.append(f"| {k} s | {v['wall_s']:.2f} | {v['loop_per_sim_s_ms']:.2f} | {v['maxrss_kib'] / 1024:.1f} "
                         f"| {v['traced_peak_kib'] / 1024:.2f} |")
        lines.append("")
    if res.get("peers"):
        pv = res["peers"]["variants"]
        lines.append(f"| peers: {res['peers']['scenario']} (60 s) | wall s median (min..max) | CPU s median (min..max) |")
        lines.append("|---|---|---|")
        for k, v in pv.items():
            w, c = v["wall_s"], v["cpu_s"]
            lines.append(f"| {k} | {w['median']:.3f} ({w['min']:.3f}..{w['max']:.3f}) "
                         f"| {c['median']:.3f} ({c['min']:.3f}..{c['max']:.3f}) |")
        if res["peers"]["native_missing"]:
            lines.append(f"(native*: {', '.join(res['peers']['native_missing'])} without a native twin, "
                         "kept as pythonfmu FMU)")
        same = res["peers"].get("c_loop_same_state")
        if same is not None:
            lines.append("(C single loop: final plant state " + ("equal to the native flavour's last CSV row, bit for bit)"
                                                               if same else "DIFFERS from the native flavour's)"))
        lines.append("")
    la0, la1 = m.get("loadavg_at_start"), m.get("loadavg_at_end")
    if la0:
        lines.append(f"load average (1, 5, 15 min) at start {', '.join(f'{x:.1f}' for x in la0)}"
                     + (f", at end {', '.join(f'{x:.1f}' for x in la1)}" if la1 else "")
                     + f" on {m['cores']} cores")
        lines.append("")
    g = res["goals"]
    lines.append("| goal | measured | limit | |")
    lines.append("|---|---|---|---|")
    for k, v in g.items():
        lim = f"{v['op']} {v['limit']:g}" if v.get("limit") else ""
        if v["measured"] is None:
            lines.append(f"| {k} | - | {lim} | NOT MEASURED: {v.get('note', '')} |")
        else:
            verdict = "met" if v["met"] else "NOT MET"
            note = f" ({v['note']})" if v.get("note") else ""
            lines.append(f"| {k} | {v['measured']:.3g}{v.get('unit', '')} | {lim} | {verdict}{note} |")
    if res.get("sweep_source"):
        lines.append(f"(sweep and reproduce goals: {res['sweep_source']})")
    return lines



def goals(res: dict) -> dict:
    """{goal: {measured, limit, op, met, note}}: the peers' goals, the container's, the sweep
    benchmark's, then the missions' (wall time, FMI overhead, ASMC step, scaling) where the
    missions were measured."""
    from peers import _goal, peer_goals, sweep_goals

    out = {}
    if res.get("peers"):
        out.update(peer_goals(res["peers"]))
    if res.get("container"):
        from container_bench import container_goals

        out.update(container_goals(res["container"]))
    sg, res["sweep_source"] = sweep_goals()
    out.update(sg)
    if not res.get("missions") or "direct" not in res:
        return out
    spiral = [r for k, r in res["missions"].items() if k.startswith("spiral60")]
    worst = max(r["fmi"]["wall_s"]["median"] for r in spiral) if spiral else float("nan")
    ratio = max(r["fmi_over_python"] for r in res["missions"].values()) if res["missions"] else float("nan")
    adapt = res["direct"]["asmc_adapt_us"]["median"]
    out["spiral60_fmi_wall_s (worst controller)"] = _goal(worst, GOALS["spiral60_fmi_wall_s"])
    out["fmi_over_python (worst)"] = _goal(ratio, GOALS["fmi_over_python"])
    out["asmc_adapt_us"] = _goal(adapt, GOALS["asmc_adapt_us"])
    sc = res.get("scaling") or {}
    if "10" in sc and "600" in sc:
        out["loop cost per sim s, 600 s / 60 s (linear = 1)"] = _goal(
            sc["600"]["loop_per_sim_s_ms"] / sc["60"]["loop_per_sim_s_ms"], 1.1)
        out["peak RSS 600 s / 10 s (flat = 1)"] = _goal(sc["600"]["maxrss_kib"] / sc["10"]["maxrss_kib"], 1.1)
        out["traced Python peak 600 s / 10 s (flat = 1)"] = _goal(
            sc["600"]["traced_peak_kib"] / sc["10"]["traced_peak_kib"], 1.1)
    return out
