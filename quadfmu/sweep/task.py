"""The Dask task: one run of a sweep in a worker process (:func:`run_task`).

Each run is one Dask task, executed in a worker process that
imports the orchestrator and keeps its extracted FMUs across tasks. With ``spec["fmus"]``
({client path: sha256}) the FMUs are the worker's own verified copies
(:mod:`.cluster`) and a kept run folder comes back as data (``row["run_files"]``). A task whose
worker process dies (an FMU can take its host down) is recorded as failed:
``distributed.scheduler.allowed-failures`` is 0 and ``worker-saturation`` 1.0
for the sweep, so a dying worker takes down only the task it was running.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from .results import METRICS


def run_task(spec: dict) -> dict:
    """One run in a worker: run_scenario, flight metrics, a small dict (never raises; on a worker
    refused by the environment check it raises ``distributed.Reschedule``: the run goes elsewhere)."""
    import shutil
    import tempfile

    fmus = spec.get("fmus")
    if fmus is not None:
        from .cluster import refused_here

        if refused_here():  # a worker whose environment differs from the client's: not here
            from distributed import Reschedule

            raise Reschedule()
    t0 = time.perf_counter()
    row: dict = {"key": spec["key"], "worker_pid": os.getpid()}
    keep = spec.get("run_dir")  # a folder, or True: the run's folder returns as data (row["run_files"])
    ship = keep is True
    out = Path(keep) if keep and not ship else Path(tempfile.mkdtemp(prefix="quadfmu-sweep-")) / "run"
    try:
        from orchestrator import load_scenario, run_scenario

        from quadfmu.analysis import flight_metrics

        overrides = spec["overrides"]
        if fmus is not None:  # FMUs by content (quadfmu.sweep.cluster): this worker's verified copies
            from .cluster import localize

            overrides = localize(overrides, fmus)
        scen = load_scenario(spec["scenario"], overrides=overrides)
        expect = spec.get("check", spec["key"])  # None: no check
        if expect and scen.fingerprint() != expect:
            raise RuntimeError("the resolved scenario differs on this worker (other scenario or FMU files "
                               "at the same paths: a worker needs the client's files, see README 'Sweeps')")
        # the metrics read the recorded values from memory; CSV files only for a kept run folder
        res = run_scenario(scen, out_dir=out, progress=False, force=True,   # a failed run's folder is rerun
                           recording="both" if keep else "memory")
        meta = res.info.get("scenario", {}).get("meta", {}) if isinstance(res.info, dict) else {}
        drop = meta.get("drop_time")
        if drop is not None and (res.t_end is None or res.t_end <= drop):
            drop = None  # recovery applies only to runs that reach the drop
        m = flight_metrics(res.load(), drop_time=drop, hold_end=meta.get("hold_end"))
        reason = "" if res.status == "completed" else (res.message or "")
        log = (res.info.get("status", {}) or {}).get("log") if isinstance(res.info, dict) else None
        if res.status == "failed" and log:  # the FMU's last message says why
            reason += " (" + " ".join(str(log[-1]).split())[-200:] + ")"
        row.update({"status": res.status, "t_end_s": res.t_end, "reason": reason})
        row.update({k: m.get(k, float("nan")) for k in METRICS})
    except Exception as e:  # noqa: BLE001 - a failed run is a result
        row.update({"status": "failed", "t_end_s": float("nan"), "reason": f"{type(e).__name__}: {e}"})
    finally:
        if ship and out.is_dir():
            from .cluster import pack_folder

            row["run_files"] = pack_folder(out)
        if not keep or ship:
            shutil.rmtree(out.parent, ignore_errors=True)
    row["wall_time_s"] = time.perf_counter() - t0
    return row
