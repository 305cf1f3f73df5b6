"""Quadrotor-specific reading of a run directory: flight metrics and standard plots.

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

# The figures drawn cheaply (pictures, not results: their bytes may change): each curve thinned to
# what the pixel columns can show (``thin``) and fixed subplot parameters instead of tight_layout per
# figure. False: the reference path (every sample, tight_layout), e.g. to check a picture against it.
FAST_FIGURES = True
THIN_BINS = 1000   # chunks per curve: more than the axes' pixel columns of these figures at 90 dpi (~500)


def thin(*series, bins: int = THIN_BINS) -> list[np.ndarray]:
    """The samples to draw of curves sharing one index (``t, y`` or ``x, y, z``): in each of ``bins``
    contiguous chunks the first and last sample and every one where a series has its minimum or
    maximum (or a NaN: the gap stays), so no spike disappears; every sample when there are fewer than
    4 ``bins``, or with ``FAST_FIGURES`` off."""
    arrays = [np.asarray(a) for a in series]
    n = len(arrays[0])
    if not FAST_FIGURES or n <= 4 * bins:
        return arrays
    size = -(-n // bins)
    m = n - n % size
    starts = np.arange(0, m, size)
    keep = [starts, starts + size - 1, np.arange(m, n)]   # the chunks' ends, and the short tail whole
    for a in arrays:
        full = a[:m].astype(float).reshape(-1, size)
        nan = np.isnan(full)
        if nan.any():
            keep += [starts + nan.argmax(1)]
            full = np.where(nan, np.nan_to_num(full[~nan].mean() if (~nan).any() else 0.0), full)
        keep += [starts + full.argmin(1), starts + full.argmax(1)]
    idx = np.unique(np.concatenate(keep))
    return [a[idx] for a in arrays]


class _Reusing:
    """pyplot, whose ``subplots`` hands out again the figure of an earlier call with the same
    arguments, emptied (lines, collections, patches, texts, images and legend removed, the colour
    cycle restarted): a new figure costs matplotlib's axes, ticks and text layout again, about 40 %
    of drawing one (measured). ``save_figure`` recomputes its data limits and keeps it open.
    Everything else (``figure``: the 3-D one, ``close``, ...) is pyplot's."""

    def __init__(self, plt):
        self._plt, self._kept = plt, {}

    def __getattr__(self, name):
        return getattr(self._plt, name)

    def subplots(self, *args, **kwargs):
        key = repr((args, sorted(kwargs.items())))
        made = self._kept.get(key)
        if made is None or not self._plt.fignum_exists(made[0].number):
            made = self._kept[key] = self._plt.subplots(*args, **kwargs)
            made[0]._quadfmu_reused = True
            return made
        for ax in made[0].axes:
            for artist in (*ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images):
                artist.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            ax.set_prop_cycle(None)
        return made


_REUSING: _Reusing | None = None


def _plt():
    """pyplot on Agg (with ``FAST_FIGURES``: through :class:`_Reusing`)."""
    global _REUSING
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not FAST_FIGURES:
        return plt
    if _REUSING is None:
        _REUSING = _Reusing(plt)
    return _REUSING


def save_figure(plt, fig, path: Path, margins: dict, dpi: int = 90) -> Path:
    """``fig`` as a PNG at ``path``: with ``margins`` (``Figure.subplots_adjust``'s arguments: fixed
    for each kind of figure, no layout computed) or, with ``FAST_FIGURES`` off, tight_layout; closed
    (a figure :class:`_Reusing` hands out again is kept, its data limits recomputed first)."""
    reused = getattr(fig, "_quadfmu_reused", False)
    if reused:
        for ax in fig.axes:
            ax.relim()
            ax.autoscale_view()
    if FAST_FIGURES:
        fig.subplots_adjust(**margins)
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    if not reused:
        plt.close(fig)
    return path


def plot_run(run: dict, out_dir: Path, title: str = "", prefix: str = "") -> list[Path]:
    """Standard figures of a run as PNG: 3-D trajectory against the reference,
    position error, control inputs, measured against true roll, altitude, top view
    (each figure whose data the run recorded; nothing to plot: no folder)."""
    plt = _plt()
    out_dir = Path(out_dir)
    ro = roles(run)
    sig = {role: (run.get(name) if name else None) for role, name in ro.items()}
    files = []
    for name, figure, margins in _FIGURES:
        fig = figure(plt, run, sig, title)
        if fig is None:
            continue
        out_dir.mkdir(parents=True, exist_ok=True)
        files.append(save_figure(plt, fig, out_dir / f"{prefix}{name}.png", margins))
    return files


# one function per figure: (plt, run, {role: that instance's signals or None}, title) -> figure or None

def _against_reference(plt, sig, figsize, plant_xy, ref_xy, plant_kw, ref_kw, three_d=False):
    """The shape of the figures of the plant against its reference: no figure without the
    plant, the reference where the run recorded it.  plant_xy(P) and ref_xy(R) give the curves'
    coordinates; returns (figure, axes) or None."""
    P, R = sig["plant"], sig["traj"]
    if P is None:
        return None
    if three_d:
        fig = plt.figure(figsize=figsize)
        ax = fig.add_subplot(projection="3d")
    else:
        fig, ax = plt.subplots(figsize=figsize)
    ax.plot(*thin(*plant_xy(P)), **plant_kw)
    if R is not None:
        ax.plot(*thin(*ref_xy(R)), "--", **ref_kw)
    return fig, ax


def _fig_trajectory3d(plt, run, sig, title):
    made = _against_reference(plt, sig, (6.5, 5.5), lambda P: (P["x"], P["y"], -P["z"]),
                              lambda R: (R["x_ref"], R["y_ref"], -R["z_ref"]),
                              dict(label="quadrotor", lw=1.2), dict(label="reference", lw=1.0), three_d=True)
    if made is None:
        return None
    fig, ax = made
    ax.set_xlabel("X (m)"), ax.set_ylabel("Y (m)"), ax.set_zlabel("altitude -Z (m)")
    ax.legend()
    ax.set_title(title or "trajectory")
    return fig


def _fig_altitude(plt, run, sig, title):
    made = _against_reference(plt, sig, (6.5, 3.2), lambda P: (P["time"], -P["z"]),
                              lambda R: (R["time"], -R["z_ref"]), dict(label="altitude"), dict(label="reference"))
    if made is None:
        return None
    fig, ax = made
    ax.set_xlabel("time (s)"), ax.set_ylabel("altitude -z (m)"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title(title)
    return fig


def _fig_topview(plt, run, sig, title):
    made = _against_reference(plt, sig, (5, 5), lambda P: (P["x"], P["y"]), lambda R: (R["x_ref"], R["y_ref"]),
                              dict(label="quadrotor", lw=1.0), dict(label="reference"))
    if made is None:
        return None
    fig, ax = made
    ax.set_aspect("equal"), ax.set_xlabel("X (m)"), ax.set_ylabel("Y (m)"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title(title or "top view")
    return fig


def _fig_error(plt, run, sig, title):
    tr = tracking(run)
    if tr is None:
        return None
    t, r, ref = tr
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(*thin(t, metrics.position_error_norm(r, ref)))
    ax.set_xlabel("time (s)"), ax.set_ylabel("||r - r_ref|| (m)"), ax.grid(alpha=0.3)
    ax.set_title(title or "position error")
    return fig


def _fig_inputs(plt, run, sig, title):
    C = sig["ctrl"]
    if C is None:
        return None
    fig, axs = plt.subplots(4, 1, figsize=(6.5, 7), sharex=True)
    labels = [("u1", "u1 (N)"), ("u2", "u2 (N m)"), ("u3", "u3 (N m)"), ("u4", "u4 (N m)")]
    for ax, (k, lab) in zip(axs, labels):
        if k in C:
            ax.plot(*thin(C["time"], C[k]), lw=0.6)
        ax.set_ylabel(lab), ax.grid(alpha=0.3)
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(title or "control inputs")
    return fig


def _fig_roll(plt, run, sig, title):
    S, P = sig["sensor"], sig["plant"]
    if S is None or P is None:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(*thin(S["time"], np.degrees(S["phi_m"])), lw=0.5, label="measured roll")
    ax.plot(*thin(P["time"], np.degrees(P["phi"])), lw=1.0, label="true roll")
    ax.set_xlabel("time (s)"), ax.set_ylabel("roll (deg)"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title(title or "roll")
    return fig


# (name, figure function, its fixed margins: Figure.subplots_adjust's arguments, chosen for its labels)
_STRIP = dict(left=0.11, right=0.97, bottom=0.15, top=0.90)   # one axes 6.5 x 3.2 in: label, ticks, title
_FIGURES = (("trajectory3d", _fig_trajectory3d, dict(left=0.02, right=0.95, bottom=0.04, top=0.95)),
            ("altitude", _fig_altitude, _STRIP),
            ("topview", _fig_topview, dict(left=0.14, right=0.96, bottom=0.10, top=0.94)),
            ("error", _fig_error, _STRIP),
            ("inputs", _fig_inputs, dict(left=0.13, right=0.97, bottom=0.07, top=0.95, hspace=0.12)),
            ("roll", _fig_roll, _STRIP))


def plot_adaptation(run: dict, path: Path, title: str = "") -> Path | None:
    """The adapted parameters an adaptive controller recorded (its ``ADAPTED`` outputs: the mass
    and inertia estimates, the constant terms), against the plant's true mass; None if none."""
    ro = roles(run)
    C = run.get(ro["ctrl"]) if ro["ctrl"] else None
    if C is None:
        return None
    panels = [(("mass_est",), "mass (kg)"), (("Pi1_22", "Pi1_33", "Pi1_44", "Ixx_est", "Iyy_est", "Izz_est"),
                                             "inertia (kg m^2)"),
              (("d_z", "PiPhi_z_1"), "constant term, altitude (N; MRAC: m/s^2)"),
              (("d_phi", "d_theta", "d_psi", "PiPhi_phi_1", "PiPhi_theta_1"), "constant terms, attitude")]
    panels = [(ks, lab) for ks, lab in panels if any(k in C for k in ks)]
    if not panels:
        return None
    plt = _plt()
    fig, axs = plt.subplots(len(panels), 1, figsize=(6.5, 2.0 * len(panels) + 0.8), sharex=True, squeeze=False)
    P = run.get(ro["plant"]) if ro["plant"] else None
    for ax, (ks, lab) in zip(axs[:, 0], panels):
        for k in ks:
            if k in C:
                ax.plot(*thin(C["time"], C[k]), lw=0.9, label=k)
        if ks[0] == "mass_est" and P is not None and "m_total" in P:
            ax.plot(*thin(P["time"], P["m_total"]), "--", lw=0.9, label="true mass")
        ax.set_ylabel(lab, fontsize=8), ax.grid(alpha=0.3), ax.legend(fontsize=7, loc="best")
    axs[-1, 0].set_xlabel("time (s)")
    axs[0, 0].set_title(title or "adapted parameters")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h = 2.0 * len(panels) + 0.8
    return save_figure(plt, fig, path, dict(left=0.13, right=0.97, bottom=0.45 / h, top=1 - 0.35 / h, hspace=0.15))


def fmt(v: float, nd: int = 2) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{nd}f}"
