"""The closed-loop container FMU (``quadfmu export-fmu``) driven by a plain C host at h = 10 ms,
against the C single loop of the same twins (``c_loop.py``) and against fmu_manipulation_toolbox's
FMUContainer of the same single-rate scenario (``table1_asmc``, 200 Hz, built from
``quadfmu export-ssp --flavour native`` with a 5 ms step: exact for both).

Each container runs 60 s in the C host of ``tests/c_host`` (one output read per step, from the
extracted folder: no unzip); its loop time is the host process's CPU time with 6000 steps minus
the same with 0 steps (the process, the loading and the initialisation taken out); the C loop
reports its own loop's CPU time.  Variants alternate, ``reps`` times; medians.  Also the life
cycle: 10,000 instantiate / initialise / two steps / free of the container in one C process
(``tests/c_host/fmi2_cycles.c``), RSS after 1,000 and after 10,000.

    .venv/bin/python benchmarks/container_bench.py [--reps 3]     (also part of make bench)
"""
from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "table1_asmc.toml"
C_HOSTS = ROOT / "tests" / "c_host"
STEPS, H = 6000, 0.01


def _cc(src: Path, exe: Path) -> Path:
    import fmpy

    from orchestrator import fmubuild

    fmubuild.compile_c(fmubuild.LINUX64, [src], exe, output="executable", flags=("-O2",),
                       include_dirs=[Path(fmpy.__file__).parent / "c-code"], libs=("dl",))
    return exe


def _extract(fmu: Path, d: Path) -> Path:
    from fmpy import extract

    return Path(extract(str(fmu), unzipdir=str(d)))


def _spec(folder: Path, steps: int, path: Path) -> Path:
    from fmpy import read_model_description

    outs = [v for v in read_model_description(str(folder)).modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]
    read = f"1 {outs[0].valueReference}" if outs else "0"    # the toolbox's container of an SSP has none
    path.write_text(f"{H!r} {steps}\n0\n0\n{read}\n" + "\n" * steps)
    return path


def _child_cpu(cmd: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({p.returncode}): {p.stderr[-500:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _toolbox(tmp: Path, log) -> Path | None:
    """fmu_manipulation_toolbox's container of the scenario (5 ms), or None (not installed)."""
    try:
        from fmu_manipulation_toolbox.assembly import Assembly
    except ImportError:
        log("  fmu_manipulation_toolbox is not installed: its container is not measured")
        return None
    from quadfmu.ssp import export_command

    d = tmp / "toolbox"
    d.mkdir()
    if export_command(str(SCENARIO), str(d / "t1.ssp"), [], flavour="native") != 0:
        return None
    Assembly("t1.ssp", default_step_size=0.005, fmu_directory=d).make_fmu()
    return d / "t1.fmu"


def life_cycles(tmp: Path, folder: Path, n: int = 10_000) -> dict:
    """RSS (KiB) after n/10 and n life cycles of the container in one C process."""
    from fmpy import read_model_description

    md = read_model_description(str(folder))
    exe = _cc(C_HOSTS / "fmi2_cycles.c", tmp / "cycles")
    p = subprocess.run([str(exe), str(folder), md.coSimulation.modelIdentifier, md.guid, str(n), "2"],
                       capture_output=True, text=True, timeout=1200)
    if p.returncode != 0:
        raise RuntimeError(f"fmi2_cycles failed: {p.stderr[-500:]}")
    (n0, r0), (n1, r1) = [map(int, line.split()) for line in p.stdout.split("\n") if line]
    return {"cycles": n1, "rss_kib_at_tenth": r0, "rss_kib_at_end": r1}


def bench_container(reps: int, log, cycles: int = 10_000) -> dict:
    import c_loop

    from quadfmu.container import export_fmu_command

    with tempfile.TemporaryDirectory(prefix="container-bench-") as t:
        tmp = Path(t)
        host_src = C_HOSTS / "fmi_host.c"
        host = _cc(host_src, tmp / "host")
        if export_fmu_command(str(SCENARIO), out=str(tmp / "loop.fmu")) != 0:
            raise RuntimeError("export-fmu of table1_asmc failed")
        fmus = {"container": _extract(tmp / "loop.fmu", tmp / "loop")}
        tb = _toolbox(tmp, log)
        if tb is not None:
            fmus["fmu_manipulation_toolbox container"] = _extract(tb, tmp / "tb")
        p = c_loop.plan(SCENARIO)
        (tmp / "c_loop").mkdir()
        loop_exe = c_loop.build(p, tmp / "c_loop")
        specs = {k: (_spec(f, STEPS, tmp / f"{i}-n.txt"), _spec(f, 0, tmp / f"{i}-0.txt"))
                 for i, (k, f) in enumerate(fmus.items())}
        times: dict[str, list[float]] = {k: [] for k in [*fmus, "C single loop"]}
        for _ in range(reps):
            for k, f in fmus.items():
                full = _child_cpu([str(host), str(f), str(specs[k][0])])
                empty = _child_cpu([str(host), str(f), str(specs[k][1])])
                times[k].append(full - empty)
            times["C single loop"].append(c_loop.run(loop_exe, p, 1)[0][0])
        res = {k: {"cpu_s": {"median": statistics.median(v), "all": v}} for k, v in times.items()}
        log("  " + ", ".join(f"{k}: {v['cpu_s']['median']:.4f} s" for k, v in res.items()))
        out = {"variants": res, "steps": STEPS, "h": H}
        if cycles:
            out["life_cycles"] = life_cycles(tmp, fmus["container"], cycles)
            log(f"  life cycles: {out['life_cycles']}")
        return out


def container_goals(res: dict) -> dict:
    """The container goals from the medians: {goal: {measured, limit, op, met, note}}."""
    from peers import _goal

    v = res["variants"]
    c = v["container"]["cpu_s"]["median"]
    g = {"container at h = 10 ms (C host) / C single loop, table1_asmc (cpu)":
         _goal(c / v["C single loop"]["cpu_s"]["median"], 2.0)}
    tb = v.get("fmu_manipulation_toolbox container")
    g["container / fmu_manipulation_toolbox container, table1_asmc (cpu)"] = _goal(
        c / tb["cpu_s"]["median"] if tb else None, 1.0,
        note="the issue asks for the ratio; the limit 1.0 is 'no slower than the peer'")
    lc = res.get("life_cycles")
    if lc:
        n = lc["cycles"]
        g[f"container life cycles: RSS after {n:,} / after {n // 10:,} (flat = 1)"] = _goal(
            lc["rss_kib_at_end"] / lc["rss_kib_at_tenth"], 1.05)
    return g


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--cycles", type=int, default=10_000)
    args = ap.parse_args(argv)
    sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    res = bench_container(args.reps, log, args.cycles)
    for k, v in container_goals(res).items():
        m = "-" if v["measured"] is None else f"{v['measured']:.3g}"
        verdict = "n/a" if v["met"] is None else "met" if v["met"] else "NOT MET"
        print(f"{k}: {m} (limit {v['op']} {v['limit']}) {verdict}{' (' + v['note'] + ')' if v['note'] else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
