"""run.json: what a run directory says about its run (written at the start, updated at the end).

:func:`base_info` is the content at the start (resolved scenario, FMUs with sha256 and
GUID, time base, order, connections, versions; status ``running``); :func:`finish_info`
adds the end status, times and per-instance counts.  ``FORMAT`` names the layout.
"""
from __future__ import annotations

import datetime as _dt
import functools
import os
import platform

from .fmufiles import sha256_file
from .model import Scenario

FORMAT = "orchestrator-run/1"
# packages whose versions run.json records; an application adds its own, either installed
# with an entry point in the group ENTRY_POINTS (value: its distribution name, e.g. in
# pyproject.toml [project.entry-points."orchestrator.versions"] app = "app") or at run time
# with add_version_package
VERSION_PACKAGES = ["fmpy", "pythonfmu", "numpy"]
ENTRY_POINTS = "orchestrator.versions"


def add_version_package(name: str) -> None:
    """Record the installed version of package ``name`` in every later run.json."""
    if name not in VERSION_PACKAGES:
        VERSION_PACKAGES.append(name)


@functools.lru_cache(maxsize=1)
def _registered_packages() -> tuple[str, ...]:
    from importlib.metadata import entry_points

    try:
        return tuple(sorted({ep.value for ep in entry_points(group=ENTRY_POINTS)}))
    except Exception:  # noqa: BLE001 - broken metadata must not stop a run
        return ()


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    names = VERSION_PACKAGES + [p for p in _registered_packages() if p not in VERSION_PACKAGES]
    out.update(_versions(tuple(names)))
    out["platform"] = _platform()
    out["pid"] = os.getpid()
    return out


@functools.lru_cache(maxsize=None)
def _versions(names: tuple) -> dict:
    """The installed versions of ``names`` (read once per process: the metadata lookups were a
    tenth of a native run's CPU time)."""
    from importlib.metadata import version

    out = {}
    for mod in names:
        try:
            out[mod] = version(mod)
        except Exception:  # noqa: BLE001
            out[mod] = None
    return out


@functools.lru_cache(maxsize=None)
def _platform() -> str:
    return platform.platform()


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def base_info(scen: Scenario, backend: str) -> dict:
    tb = scen.timebase
    inst_info = {}
    for name, spec in scen.instances.items():
        f = spec.fmu
        inst_info[name] = {
            "fmu": str(f.path), "sha256": sha256_file(f.path), "guid": f.guid,
            "fmi_version": f.fmi_version, "model_name": f.model_name,
            "generation_tool": f.generation_tool, "continuous": spec.continuous,
            "step_semantics": "standard" if spec.continuous else spec.step_semantics,
            "rate_hz": str(1 / spec.period) if spec.period else None,
            "period_s": str(spec.period) if spec.period else None,
            "phase_s": str(spec.phase), "parameters": dict(spec.parameters),
            "recorded": list(spec.record),
            "units": [f.variables[v].unit for v in spec.record],
            "csv": f"{name}.csv" if spec.record else None, "steps": 0,
        }
    return {
        "format": FORMAT,
        "name": scen.name, "description": scen.description,
        "scenario_file": str(scen.path.resolve()) if scen.path else None,
        "scenario": scen.to_dict(), "overrides": {k: v for k, v in scen.overrides.items()},
        "backend": backend, "algorithm": scen.algorithm, "seed": scen.seed,
        "start": float(scen.start), "stop": float(scen.stop),
        "timebase": {"ticks_per_second": tb.ticks_per_second},
        "step_size_convention": "t = tick/ticks_per_second rounded once; h = (next_tick - tick)/ticks_per_second rounded once",
        "order": list(scen.order) + [n for n, i in scen.instances.items() if i.end_of_step],
        "instances": inst_info,
        "connections": [{"from": f"{c.src}.{c.src_var}", "to": f"{c.dst}.{c.dst_var}",
                         "delay_s": str(c.delay), "jitter_s": str(c.jitter),
                         **({"link": c.link.source} if c.link is not None else {})} for c in scen.connections],
        "stop_when": [{"expr": c.expr, "after": str(c.after), "status": c.status, "message": c.message}
                      for c in scen.stop_when],
        "meta": scen.meta,
        "versions": package_versions(),
        "started_at": now_iso(), "finished_at": None, "wall_time_s": None,
        "simulated_s": 0.0, "real_time_factor": None,
        "status": {"state": "running"},
        "exit_code": None,
    }


def finish_info(info: dict, status: dict, exit_code: int, sim: float, wall: float, timing: dict,
                counts: dict[str, tuple[int, int]], conn_modes: list[str]) -> None:
    """The end of the run into ``info``; ``counts``: instance -> (steps, CSV rows)."""
    info.update({
        "finished_at": now_iso(), "wall_time_s": wall, "simulated_s": sim,
        "real_time_factor": (sim / wall) if wall > 0 else None,
        "status": status, "exit_code": exit_code, "timing": dict(timing),
    })
    for name, (steps, rows) in counts.items():
        info["instances"][name]["steps"] = steps
        info["instances"][name]["rows"] = rows
    for k, mode in enumerate(conn_modes):
        info["connections"][k]["transfer"] = mode


# run.json keys that legitimately change between two runs of the same scenario (at any depth)
VOLATILE = frozenset({"format", "started_at", "finished_at", "wall_time_s", "real_time_factor", "versions",
                      "timing", "sha256", "guid", "scenario_file", "process", "executor"})
# scenario_file: the checkout's path; process: the writer's pid and start time; executor: which
# loop ran the points (the C executor, the compiled points, the reference loop), not what they computed


def stable_info(obj):
    """run.json content without the ``VOLATILE`` keys: equal for two runs with equal results."""
    if isinstance(obj, dict):
        return {k: stable_info(v) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [stable_info(v) for v in obj]
    return obj
