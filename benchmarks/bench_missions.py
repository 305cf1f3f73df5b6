"""``run.py`` sections 1 and 4 (where the time goes): every shipped mission through the fmi and
the python backend, alternating, and the python-backend loop of one mission split into its parts."""
from __future__ import annotations

import time
from pathlib import Path

from bench_common import ROOT, instance_names, run_once, spread


def _controllers() -> tuple[str, ...]:
    """Every controller of controllers/ (quadfmu.components): each has table1_<c> and flight_test_<c>."""
    from quadfmu.components import controller_classes

    return tuple(controller_classes())



MISSIONS = (("spiral60", "table1_{c}.toml", "60 s spiral, 200 Hz, noise, rotor 75 % at 20 s"),
            ("flight80", "flight_test_{c}.toml", "80 s flight test, mocap 250 Hz + 20..30 ms link, "
                                                  "attitude 150 Hz"))


def bench_missions(reps: int, log) -> dict:
    out = {}
    for key, pattern, _ in MISSIONS:
        for c in _controllers():
            sc = ROOT / "scenarios" / pattern.format(c=c)
            lean = {f"{n}.record": [] for n in instance_names(sc) if n != "plant"}
            for be in ("fmi", "python"):      # warm-up: unzip, imports, caches
                run_once(sc, be)
            runs = {"fmi": [], "python": [], "fmi_plant_only": []}
            for r in range(reps):
                order = ("fmi", "python") if r % 2 == 0 else ("python", "fmi")
                for be in order:
                    runs[be].append(run_once(sc, be))
                runs["fmi_plant_only"].append(run_once(sc, "fmi", lean))
            row = {"scenario": sc.name}
            first = runs["fmi"][0]
            row["simulated_s"] = first["simulated_s"]
            row["status"] = first["status"]
            row["instance_steps"] = first["instance_steps"]
            row["fmi_calls_per_sim_s"] = first["fmi_calls"] / first["simulated_s"]
            for be in ("fmi", "python"):
                row[be] = {"wall_s": spread([x["wall_s"] for x in runs[be]]),
                           "cpu_s": spread([x["cpu_s"] for x in runs[be]]),
                           "loop_s": spread([x["loop_s"] for x in runs[be]]),
                           "setup_s": spread([x["setup_s"] for x in runs[be]])}
                row[be]["rtf"] = row["simulated_s"] / row[be]["wall_s"]["median"]
                row[be]["us_per_instance_step"] = 1e6 * row[be]["loop_s"]["median"] / row["instance_steps"]
            row["fmi_plant_only"] = {"wall_s": spread([x["wall_s"] for x in runs["fmi_plant_only"]]),
                                     "cpu_s": spread([x["cpu_s"] for x in runs["fmi_plant_only"]])}
            fm, pm = row["fmi"]["wall_s"]["median"], row["python"]["wall_s"]["median"]
            row["fmi_over_python"] = fm / pm
            row["fmi_us_per_call"] = 1e6 * (row["fmi"]["loop_s"]["median"] - row["python"]["loop_s"]["median"]) \
                / first["fmi_calls"]
            out[f"{key}_{c}"] = row
            log(f"  {key:9s} {c:5s} fmi {fm:6.3f} s  python {pm:6.3f} s  ratio {fm / pm:4.2f}  "
                f"fmi recording the plant only {row['fmi_plant_only']['wall_s']['median']:6.3f} s")
    return out



def bench_breakdown(scenario: Path, reps: int, log) -> dict:
    """The python-backend loop of one mission split into its parts: per instance set_real,
    do_step and get_real (the adapter and model code), the CSV rows, and the master's own loop
    (the rest); timed with perf_counter around each call (adds ~0.1 us per call), fastest of
    ``reps`` runs.  The FMI layer is the fmi loop minus the python loop of the missions table."""
    from orchestrator import backends, results

    perf = time.perf_counter
    acc: dict = {}
    orig_write, orig_format = results.CsvWriter.write, results.format_rows

    def step(self, t, h):
        n = self.name
        t0 = perf()
        if self._in_vr:
            self._set(self._in_vr, self.in_buf)
        t1 = perf()
        ok = self._do(t, h)
        t2 = perf()
        self.vals = self._get(self._out_vr)
        t3 = perf()
        acc[n + ".set_real"] = acc.get(n + ".set_real", 0.0) + t1 - t0
        acc[n + ".do_step"] = acc.get(n + ".do_step", 0.0) + t2 - t1
        acc[n + ".get_real"] = acc.get(n + ".get_real", 0.0) + t3 - t2
        return 0 if ok else 2

    def write(self, t, values):
        t0 = perf()
        orig_write(self, t, values)
        acc["csv rows"] = acc.get("csv rows", 0.0) + perf() - t0

    def format_rows(ts, vs):
        t0 = perf()
        text = orig_format(ts, vs)
        acc["csv text"] = acc.get("csv text", 0.0) + perf() - t0
        return text

    best = None
    saved = backends.PythonInstance.step, results.CsvWriter.write, results.format_rows
    backends.PythonInstance.step, results.CsvWriter.write, results.format_rows = step, write, format_rows
    try:
        for _ in range(reps):
            acc.clear()
            r = run_once(scenario, "python")
            if best is None or r["loop_s"] < best[0]:
                best = (r["loop_s"], dict(acc), r)
    finally:
        backends.PythonInstance.step, results.CsvWriter.write, results.format_rows = saved
    loop, parts, r = best
    parts["master loop (rest)"] = loop - sum(parts.values())
    ticks = r["simulated_s"] * 200.0
    out = {"scenario": scenario.name, "loop_s": loop,
           "parts": {k: {"s": v, "us_per_200Hz_tick": 1e6 * v / ticks, "share": v / loop}
                     for k, v in sorted(parts.items(), key=lambda kv: -kv[1])}}
    for k, v in out["parts"].items():
        log(f"  {k:22s} {v['s']:6.3f} s  {v['us_per_200Hz_tick']:5.1f} us/tick  {100 * v['share']:4.1f} %")
    return out
