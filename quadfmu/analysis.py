"""Quadrotor-specific reading of a run directory: flight metrics and the summary line (the standard
plots: :mod:`quadfmu.figures`).

The orchestrator is generic; this module knows the project's instance roles.
Roles are found by the variables an instance recorded:

* plant: records ``x y z`` (true state) - the scenarios name it ``plant``;
* reference: records ``x_ref y_ref z_ref`` - ``traj``;
* controller: records ``T1 .. T4`` and ``u1 .. u4`` - ``ctrl``;
* sensors: record ``*_m`` channels - ``sensor`` (or ``mocap`` / ``attitude``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controllers import metrics


def _find(run: dict, needed: tuple[str, ...], prefer: str) -> str | None:
    if prefer in run and all(n in run[prefer] for n in needed):
        return prefer
    for name, data in run.items():
        if all(n in data for n in needed):
            return name
    return None


def roles(run: dict) -> dict[str, str | None]:
    return {
        "plant": _find(run, ("x", "y", "z"), "plant"),
        "traj": _find(run, ("x_ref", "y_ref", "z_ref"), "traj"),
        "ctrl": _find(run, ("T1", "T2", "T3", "T4"), "ctrl"),
        "sensor": _find(run, ("phi_m",), "sensor"),
    }


def tracking(run: dict):
    """(t, r_true, r_ref) at the reference's sample times (plant interpolated linearly)."""
    ro = roles(run)
    if not ro["plant"] or not ro["traj"]:
        return None
    P, R = run[ro["plant"]], run[ro["traj"]]
    t = R["time"]
    t = t[t <= P["time"][-1]]
    r = np.stack([np.interp(t, P["time"], P[k]) for k in ("x", "y", "z")], axis=1)
    ref = np.stack([R[k][: len(t)] for k in ("x_ref", "y_ref", "z_ref")], axis=1)
    return t, r, ref


def flight_metrics(run: dict, drop_time: float | None = None, t_from: float = 0.0,
                   hold_end: float | None = None) -> dict[str, float]:
    """Path-following error (%), RMS and max error (m), chattering (N/s),
    peak control variation (N), and the payload-drop recovery time (s): the
    time after ``drop_time`` until the altitude error stays within 5 cm up to
    ``hold_end`` (the end of the hold at constant altitude; default: the run's end)."""
    out: dict[str, float] = {}
    tr = tracking(run)
    if tr is not None and len(tr[0]) > 2:
        t, r, ref = tr
        sel = t >= t_from
        t, r, ref = t[sel], r[sel], ref[sel]
        out["path_error_pct"] = metrics.path_following_error_percent(t, r, ref)
        out["path_distance_m"] = metrics.mean_path_distance(t, r, ref)
        out["rms_error_m"] = metrics.rms_error(t, r, ref)
        out["max_error_m"] = metrics.max_error(r, ref)
        if drop_time is not None and drop_time >= 0:
            w = t < hold_end if hold_end is not None else np.ones(len(t), bool)
            out["recovery_time_s"] = metrics.recovery_time(t[w], r[w, 2] - ref[w, 2], drop_time, tol=0.05)
    c = roles(run)["ctrl"]
    if c:
        C = run[c]
        T = np.stack([C[f"T{i}"] for i in range(1, 5)], axis=1)
        if len(C["time"]) > 2:
            out["chattering_N_per_s"] = metrics.chattering(C["time"], T)
            out["peak_thrust_variation_N"] = metrics.peak_control_variation(T)
    return out


def summary_line(run: dict) -> str:
    m = flight_metrics(run)
    if "rms_error_m" not in m:
        return ""
    return (f"tracking: path-following error {m['path_error_pct']:.2f} %, RMS {m['rms_error_m']:.3f} m, "
            f"max {m['max_error_m']:.3f} m" +
            (f"; chattering {m['chattering_N_per_s']:.1f} N/s" if "chattering_N_per_s" in m else ""))


STREAM_ROWS = 8192   # rows per chunk of streamed_summary_line (a few MB)


def streamed_summary_line(run_dir) -> str:
    """:func:`summary_line` of a run folder, read in chunks (``orchestrator.results.iter_columns``):
    the same figures (sums in another order: equal to about 1e-12) for the memory of a chunk,
    whatever the run's length (loading a 138 MB run took 619 MB)."""
    m = _streamed_metrics(Path(run_dir))
    if "rms_error_m" not in m:
        return ""
    return (f"tracking: path-following error {m['path_error_pct']:.2f} %, RMS {m['rms_error_m']:.3f} m, "
            f"max {m['max_error_m']:.3f} m" +
            (f"; chattering {m['chattering_N_per_s']:.1f} N/s" if "chattering_N_per_s" in m else ""))


def _run_csvs(run_dir: Path) -> dict[str, Path]:
    from orchestrator.results import load_run_info

    meta = load_run_info(run_dir)
    return {n: run_dir / i["csv"] for n, i in meta.get("instances", {}).items()
            if i.get("csv") and (run_dir / i["csv"]).exists()}


def _streamed_metrics(run_dir: Path) -> dict[str, float]:
    from orchestrator.results import csv_names, iter_columns

    files = _run_csvs(run_dir)
    heads = {n: dict.fromkeys(csv_names(p)) for n, p in files.items()}
    ro = roles(heads)
    out: dict[str, float] = {}
    if ro["plant"] and ro["traj"]:
        acc = _TrackingSums()
        plant = iter_columns(files[ro["plant"]], ["time", "x", "y", "z"], STREAM_ROWS)
        buf = None      # plant samples from the one before the next reference time on
        done = False
        for R in iter_columns(files[ro["traj"]], ["time", "x_ref", "y_ref", "z_ref"], STREAM_ROWS):
            t = R["time"]
            while not done and (buf is None or buf["time"][-1] < t[-1]):
                chunk = next(plant, None)
                if chunk is None:
                    done = True
                else:
                    buf = chunk if buf is None else {k: np.concatenate([buf[k], chunk[k]]) for k in buf}
            if buf is None or not len(buf["time"]):
                break
            keep = t <= buf["time"][-1] if done else np.ones(len(t), bool)
            t = t[keep]
            if len(t):
                r = np.stack([np.interp(t, buf["time"], buf[k]) for k in ("x", "y", "z")], axis=1)
                ref = np.stack([R[k][keep] for k in ("x_ref", "y_ref", "z_ref")], axis=1)
                acc.add(t, r, ref)
                first = max(int(np.searchsorted(buf["time"], t[-1], "right")) - 1, 0)
                buf = {k: v[first:] for k, v in buf.items()}
            if not keep.all():
                break
        if acc.n > 2:
            out.update(acc.result())
    c = ro["ctrl"]
    if c:
        names = ["time"] + [f"T{i}" for i in range(1, 5)]
        n, t0, t1, last, tv = 0, None, None, None, np.zeros(4)
        for C in iter_columns(files[c], names, STREAM_ROWS):
            T = np.stack([C[f"T{i}"] for i in range(1, 5)], axis=1)
            if last is not None:
                T = np.vstack([last, T])
            tv += np.sum(np.abs(np.diff(T, axis=0)), axis=0)
            last = T[-1:]
            t0 = C["time"][0] if t0 is None else t0
            t1 = C["time"][-1]
            n += len(C["time"])
        if n > 2:
            out["chattering_N_per_s"] = float(np.mean(tv / (t1 - t0)))
    return out


class _TrackingSums:
    """The running sums of metrics.path_following_error_percent, rms_error and max_error."""

    def __init__(self):
        self.n, self.err, self.ref, self.sq, self.max = 0, 0.0, 0.0, 0.0, -np.inf
        self.t0 = self.last = None

    def add(self, t, r, ref) -> None:
        sel = t >= 0.0                       # flight_metrics' t_from = 0
        t, r, ref = t[sel], r[sel], ref[sel]
        if not len(t):
            return
        e = metrics.position_error_norm(r, ref)
        nr = np.linalg.norm(ref, axis=1)
        if self.last is not None:            # the trapezoid across the chunk boundary
            t, e, nr = (np.concatenate([[self.last[0]], t]), np.concatenate([[self.last[1]], e]),
                        np.concatenate([[self.last[2]], nr]))
        else:
            self.t0 = t[0]
        dt = np.diff(t)
        self.err += float(np.sum(0.5 * (e[1:] + e[:-1]) * dt))
        self.ref += float(np.sum(0.5 * (nr[1:] + nr[:-1]) * dt))
        self.sq += float(np.sum(0.5 * (e[1:] ** 2 + e[:-1] ** 2) * dt))
        self.max = max(self.max, float(np.max(e)))
        self.n += int(sel.sum())
        self.last = (t[-1], e[-1], nr[-1])

    def result(self) -> dict[str, float]:
        return {"path_error_pct": 100.0 * self.err / self.ref if self.ref > 0 else float("nan"),
                "rms_error_m": float(np.sqrt(self.sq / (self.last[0] - self.t0))),
                "max_error_m": self.max}


# ------------------------------------------------------------------------ plots

# ``fast`` (every plotting function's option, default True): the figures drawn cheaply (pictures,
# not results: their bytes may change): each curve thinned to what the pixel columns can show
# (``thin``), fixed subplot parameters instead of tight_layout per figure, pyplot's figures reused
# (``pyplot``). ``fast=False``: the reference path (every sample, tight_layout, new figures), e.g. to
# check a picture against it.
def fmt(v: float, nd: int = 2) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{nd}f}"
