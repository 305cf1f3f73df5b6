"""What every part of ``run.py`` shares: the machine and commit of a measurement, the spread of
a sample, the FMUs built, one run of a scenario with its costs."""
from __future__ import annotations

import os
import platform
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=False).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                    capture_output=True, text=True, check=False).stdout.strip())
    except OSError:
        commit, dirty = "", False
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "commit": commit, "dirty": dirty, "loadavg_at_start": load,
            "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}


def spread(xs):
    xs = sorted(xs)
    return {"median": statistics.median(xs), "min": xs[0], "max": xs[-1], "n": len(xs), "all": xs}


def ensure_fmus():
    fmus = ROOT / "build" / "fmus"
    from quadfmu.components import adapters

    need = [cls.__name__ for cls in adapters().values()]   # every FMU script of fmus/
    if not all((fmus / f"{n}.fmu").exists() for n in need):
        from quadfmu.build import build_all
        build_all()


def instance_names(scenario: Path) -> list[str]:
    import tomllib

    with open(scenario, "rb") as f:
        return list(tomllib.load(f)["instances"])


def run_once(scenario: Path, backend: str, overrides=None) -> dict:
    from orchestrator import run_scenario

    with tempfile.TemporaryDirectory(prefix="bench-") as d:
        c0 = time.process_time()
        res = run_scenario(str(scenario), overrides=overrides, out_dir=d, backend=backend)
        cpu = time.process_time() - c0
    if res.status in ("failed", "interrupted"):   # a crash (stop condition) is a result: SMC's flight test
        raise RuntimeError(f"{scenario.name} ({backend}): {res.status}: {res.message}")
    info = res.info
    sim = info["simulated_s"]
    n_in = {}
    for c in info["connections"]:
        n_in[c["to"].split(".")[0]] = True
    steps = {k: v["steps"] for k, v in info["instances"].items()}
    calls = sum(s * (3 if n_in.get(k) else 2) for k, s in steps.items())
    setup = info["timing"].get("setup_s", 0.0)
    loop = info["timing"].get("loop_s", res.wall_time - setup)   # a crashed run has no loop_s
    return {"status": res.status, "wall_s": res.wall_time, "cpu_s": cpu, "loop_s": loop,
            "setup_s": setup, "simulated_s": sim,
            "instance_steps": sum(steps.values()), "fmi_calls": calls}
