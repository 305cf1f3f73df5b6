"""The C single loop of a shipped single-rate scenario (the peer of the native flavour).

Builds ``c_loop/c_loop.c`` with the project's C twins taken from the native FMUs' ``sources/``
(``build/fmus/native/<Model>.fmu``: the model, the code it shares, the generated
``mk_variables.h``, the model kit's ``mk_fail`` / ``mk_repr``): every twin defines the same
``mk_setup`` / ``mk_step`` / ``mk_state_size`` and its own ``MkVars``, so each model is compiled
into its own objects with those three names renamed (``-Dqf_setup=<Model>_qf_setup`` ...) and
reached through ``c_loop_twin.c``'s table; the model kit's helpers (``mk_model.c``) are linked once, and nothing of the FMU framework.  Same flags as
the FMUs (``orchestrator.fmubuild.COMMON_CFLAGS`` and ``quadfmu.native.CFLAGS``).  The instances, start values and connections come from
the loaded scenario; the step order is the orchestrator's (run.json ``order``: the discrete
instances in dataflow order, then the continuous plant).

What the loop leaves out (the orchestrator does all of it): FMI calls, recording, stop
conditions, the non-finite check, delays and jitter, several rates (it refuses a scenario with
them).  It prints the plant's outputs after the last step, and :func:`check` compares them with
the last CSV row of the same scenario through ``--flavour native``: equal to the last bit, so
it is the same closed loop.

    .venv/bin/python benchmarks/c_loop.py [--scenario scenarios/table1_asmc.toml] [--reps 5]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent / "c_loop"
SCENARIO = ROOT / "scenarios" / "table1_asmc.toml"
RENAMED = ("mk_setup", "mk_step", "mk_state_size")
FRAMEWORK = {"mk_model.c", "quadfmu_core.c", "quadfmu_fmi2.c", "quadfmu_fmi3.c"}


def _native_fmu(spec) -> Path:
    p = ROOT / "build" / "fmus" / "native" / Path(spec.fmu.path).name
    if not p.is_file():
        raise SystemExit(f"c_loop: {p}: no native FMU; fix: quadfmu build")
    return p


def plan(scenario: Path = SCENARIO) -> dict:
    """The loop's instances, start values, connections and report from the loaded scenario."""
    from orchestrator import load_scenario

    scen = load_scenario(scenario)
    periods = {s.period_ticks for s in scen.instances.values() if not s.continuous}
    if len(periods) != 1 or any(c.delay or c.jitter for c in scen.connections):
        raise SystemExit(f"c_loop: {scenario.name}: one rate and zero-delay connections only")
    period = periods.pop()
    base = scen.timebase.ticks_per_second
    if base % period:
        raise SystemExit(f"c_loop: {scenario.name}: rate not an integer")
    order = list(scen.order) + [n for n, s in scen.instances.items() if s.end_of_step and n not in scen.order]
    models = {n: scen.instances[n].fmu.model_identifier for n in order}
    end = [n for n in order if scen.instances[n].continuous]
    return {"scenario": scenario, "rate": base // period,
            "steps": scen.timebase.ticks(scen.stop - scen.start) // period, "order": order, "models": models,
            "fmus": {n: _native_fmu(scen.instances[n]) for n in order},
            "params": [(n, k, v) for n in order for k, v in scen.instances[n].parameters.items()],
            "conns": [(c.src, c.src_var, c.dst, c.dst_var) for c in scen.connections],
            "report": [(n, v) for n in end for v in scen.instances[n].record]}


def build(p: dict, out: Path) -> Path:
    """Compile the loop for the models of plan ``p`` into ``out``; the executable's path."""
    from orchestrator import fmubuild
    from quadfmu.native import CFLAGS

    host = fmubuild.LINUX64     # its compiler: $CC or cc
    flags = [*fmubuild.COMMON_CFLAGS, *CFLAGS]   # the FMUs' flags on every platform, the shared-library ones aside
    objs, core = [], None
    for model, fmu in sorted({m: p["fmus"][n] for n, m in p["models"].items()}.items()):
        src = out / model
        with zipfile.ZipFile(fmu) as z:
            for name in z.namelist():
                if name.startswith("sources/") and not name.endswith("/"):
                    (src / Path(name).relative_to("sources")).parent.mkdir(parents=True, exist_ok=True)
                    (src / Path(name).relative_to("sources")).write_bytes(z.read(name))
        ren = [f"-D{n}={model}_{n}" for n in RENAMED]
        units = [f for f in sorted(src.glob("*.c")) if f.name not in FRAMEWORK] + [HERE / "c_loop_twin.c"]
        if core is None:     # mk_fail, mk_repr: the model kit's helpers, linked once (no FMU framework)
            core = model
            units.append(src / "mk_model.c")
        for u in units:
            o = out / f"{model}-{u.stem}.o"
            fmubuild.compile_c(host, [u], o, output="object", flags=flags, cflags=[*ren, f"-DTWIN={model}"],
                               include_dirs=[src, HERE])
            objs.append(str(o))
    twins = " ".join(f"X({m})" for m in sorted(set(p["models"].values())))
    exe = out / "c_loop"
    fmubuild.compile_c(host, [HERE / "c_loop.c", *objs], exe, output="executable", flags=flags,
                       cflags=[f"-DTWINS={twins}"], include_dirs=[HERE], libs=("m",))
    return exe


def argv(p: dict, reps: int) -> list[str]:
    a = [str(p["steps"]), str(p["rate"]), str(reps)]
    for n in p["order"]:
        a += ["I", n, p["models"][n]]
    for n, k, v in p["params"]:
        a += ["P", n, k, repr(float(v))]
    for s, sv, d, dv in p["conns"]:
        a += ["C", s, sv, d, dv]
    for n, v in p["report"]:
        a += ["R", n, v]
    return a


def run(exe: Path, p: dict, reps: int) -> tuple[list[float], list[float]]:
    """CPU seconds of each repetition's loop, and the reported values after the last one."""
    r = subprocess.run([str(exe), *argv(p, reps)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"c_loop failed ({r.returncode}): {r.stderr[-2000:]}")
    lines = [ln.split() for ln in r.stdout.strip().splitlines()]
    return [float(ln[0]) for ln in lines], [float(x) for x in lines[-1][1:]]


def check(p: dict, final: list[float]) -> list[str]:
    """The reported values against the last CSV row of the scenario through --flavour native
    (the same FMUs): the names of the values that differ (none: the same closed loop)."""
    from orchestrator import load_run, run_scenario
    from quadfmu.flavours import flavour_overrides

    ov = flavour_overrides(p["scenario"], None, "native")
    with tempfile.TemporaryDirectory(prefix="c-loop-check-") as d:
        res = run_scenario(str(p["scenario"]), overrides=ov, out_dir=d)
        data = load_run(d)
    if res.status != "completed":
        return [f"the native run ended {res.status}: {res.message}"]
    return [f"{n}.{v}: C loop {x!r}, native flavour {float(data[n][v][-1])!r}"
            for (n, v), x in zip(p["report"], final) if float(data[n][v][-1]) != x]


def main(argv_=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=SCENARIO)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv_)
    sys.path.insert(0, str(ROOT))
    p = plan(args.scenario.resolve())
    with tempfile.TemporaryDirectory(prefix="c-loop-") as d:
        exe = build(p, Path(d))
        cpu, final = run(exe, p, args.reps)
    bad = check(p, final)
    print(f"C single loop, {args.scenario.name}: {p['steps']} points at {p['rate']} Hz, instances "
          f"{' -> '.join(p['order'])}; loop CPU s median {statistics.median(cpu):.4f} "
          f"(min {min(cpu):.4f}, {len(cpu)} repetitions)")
    print("final plant state equal to the native flavour's last CSV row: "
          + ("yes (every value, bit for bit)" if not bad else "NO:\n  " + "\n  ".join(bad)))
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
