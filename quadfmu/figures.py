"""The standard figures of a run (``quadfmu plot``, the reproduction, sweeps): each curve thinned to
what the pixel columns show, fixed subplot parameters per kind of figure, the faults and the payload
drop marked.  Which instance plays which role: :func:`quadfmu.analysis.roles`."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controllers import metrics
from quadfmu.analysis import fmt, roles, tracking


THIN_BINS = 1000   # chunks per curve: more than the axes' pixel columns of these figures at 90 dpi (~500)


def thin(*series, bins: int = THIN_BINS, fast: bool = True) -> list[np.ndarray]:
    """The samples to draw of curves sharing one index (``t, y`` or ``x, y, z``): in each of ``bins``
    contiguous chunks the first and last sample and every one where a series has its minimum or
    maximum (or a NaN: the gap stays), so no spike disappears; every sample when there are fewer than
    4 ``bins``, or with ``fast`` off."""
    arrays = [np.asarray(a) for a in series]
    n = len(arrays[0])
    if not fast or n <= 4 * bins:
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
    arguments, emptied (lines, collections, patches, texts, images and legend removed, titles and
    axis labels blanked, the colour cycle restarted): a new figure costs matplotlib's axes, ticks and text layout again, a good part
    of drawing one (benchmarks/README.md). ``save_figure`` recomputes its data limits and keeps it open.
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
            for loc in ("left", "center", "right"):    # as a new figure: no title or label of the last use
                ax.set_title("", loc=loc)
            ax.set_xlabel(""), ax.set_ylabel("")
        return made


_REUSING: _Reusing | None = None


def pyplot(fast: bool = True):
    """pyplot on Agg (``fast``: through :class:`_Reusing`); MissingExtra naming ``[plot]``
    without matplotlib."""
    global _REUSING
    from quadfmu.extras import require

    matplotlib = require("matplotlib", "plot", "figures")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not fast:
        return plt
    if _REUSING is None:
        _REUSING = _Reusing(plt)
    return _REUSING


def save_figure(plt, fig, path: Path, margins: dict, dpi: int = 90, fast: bool = True) -> Path:
    """``fig`` at ``path`` (the format from its suffix: png, svg, pdf) with ``margins``
    (``Figure.subplots_adjust``'s arguments: fixed for each kind of figure, no layout computed) or,
    with ``fast`` off, tight_layout; closed (a figure :class:`_Reusing` hands out again is kept,
    its data limits recomputed first)."""
    reused = getattr(fig, "_quadfmu_reused", False)
    if reused:
        for ax in fig.axes:
            ax.relim()
            ax.autoscale_view()
    if fast:
        fig.subplots_adjust(**margins)
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    if not reused:
        plt.close(fig)
    return path


FORMATS = ("png", "svg", "pdf")


def fault_events(run: dict) -> list[tuple[float, str]]:
    """(time, label) of every change of a rotor's efficiency the run recorded (the faults
    instance's ``eta1..eta4``): ``rotor 1 at 75 %``, ``rotor 1 restored``."""
    F = next((d for d in run.values() if all(f"eta{i}" in d for i in range(1, 5))), None)
    if F is None or len(F["time"]) < 2:
        return []
    out = []
    for i in range(1, 5):
        eta = np.asarray(F[f"eta{i}"], float)
        for k in np.flatnonzero(np.diff(eta) != 0) + 1:
            v = eta[k]
            out.append((float(F["time"][k]), f"rotor {i} " + ("restored" if v >= 1 else f"at {v * 100:.0f} %")))
    return sorted(out)


def run_events(info: dict, run: dict) -> list[tuple[float, str]]:
    """The markers of a run's figures: its rotor faults (:func:`fault_events`) and the payload
    drop of its scenario (``meta.drop_time``)."""
    meta = (info.get("scenario") or {}).get("meta") or {}
    ev = fault_events(run)
    if isinstance(meta.get("drop_time"), (int, float)) and meta["drop_time"] >= 0:
        ev.append((float(meta["drop_time"]), "payload drop"))
    return sorted(ev)


def run_title(info: dict, fallback: str = "") -> str:
    """A run's figure title: the scenario's name and its controller (``meta.controller``)."""
    scen = info.get("scenario") or {}
    name = info.get("name") or scen.get("name") or fallback
    ctrl = (scen.get("meta") or {}).get("controller")
    return f"{name}: {ctrl}" if ctrl and name else (name or ctrl or fallback)


def plant_constants(info: dict) -> dict[str, float]:
    """The plant's ``T_max`` and ``k_thrust`` (N, N s^2/rad^2) as the run used them: its
    parameters in run.json, else the start values of its FMU's modelDescription (if the FMU file
    is still there); {} for what neither gives."""
    insts = info.get("instances") or {}
    name = next((n for n, i in insts.items() if {"x", "y", "z"} <= set(i.get("recorded") or [])), None)
    if name is None:
        return {}
    inst = insts[name]
    out = {k: float(v) for k, v in (inst.get("parameters") or {}).items()
           if k in ("T_max", "k_thrust") and isinstance(v, (int, float))}
    if len(out) < 2 and inst.get("fmu") and Path(inst["fmu"]).is_file():
        try:   # through the orchestrator's bounded archive reading (fmuinfo, archives.py)
            from orchestrator.fmuinfo import read_fmu_info

            for name, v in read_fmu_info(Path(inst["fmu"])).variables.items():
                if name in ("T_max", "k_thrust") and name not in out and v.start is not None:
                    out[name] = float(v.start)
        except Exception:  # noqa: BLE001 - a marker line is never worth failing the figures
            pass
    return out


def plot_run(run: dict, out_dir: Path, title: str = "", prefix: str = "", *, fast: bool = True,
             fmt: str = "png", dpi: int = 90, events: list | None = None, constants: dict | None = None,
             figures: tuple[str, ...] | None = None) -> list[Path]:
    """Standard figures of a run: 3-D trajectory against the reference, altitude, top view,
    position error, control inputs u1..u4, rotor thrusts T_i against T_max, commanded rotor
    speeds, attitude (true, commanded, measured), measured against true roll (each figure whose
    data the run recorded; nothing to plot: no folder).  ``events``: (time, label) markers on
    the time axes (default: the rotor faults the run recorded, :func:`fault_events`; a command
    adds the payload drop, :func:`run_events`); ``constants``: the plant's ``T_max`` and
    ``k_thrust`` (:func:`plant_constants`: the T_max line and the rotor speeds); ``fmt``: one
    of :data:`FORMATS`; ``figures``: the names to draw (default all: :data:`FIGURES`);
    ``fast``: see above."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: one of {', '.join(FORMATS)}")
    plt = pyplot(fast)
    out_dir = Path(out_dir)
    ro = roles(run)
    sig = {role: (run.get(name) if name else None) for role, name in ro.items()}
    ctx = {"fast": fast, "events": fault_events(run) if events is None else list(events),
           "constants": dict(constants or {})}
    files = []
    for name, figure, margins in _FIGURES:
        if figures is not None and name not in figures:
            continue
        fig = figure(plt, run, sig, title, ctx)
        if fig is None:
            continue
        out_dir.mkdir(parents=True, exist_ok=True)
        files.append(save_figure(plt, fig, out_dir / f"{prefix}{name}.{fmt}", margins, dpi=dpi, fast=fast))
    return files


def plot_variables(run: dict, names: list[str], path: Path, title: str = "", *, fast: bool = True,
                   dpi: int = 90, events: list | None = None, units: dict | None = None) -> Path:
    """One panel per ``INSTANCE.VARIABLE`` of ``names`` against time (``quadfmu plot --vars``);
    KeyError naming the unknown ones and the recorded names."""
    missing = [n for n in names if "." not in n or n.split(".", 1)[1] not in run.get(n.split(".", 1)[0], {})]
    if missing:
        have = [f"{i}.{v}" for i, d in run.items() for v in d if v != "time"]
        raise KeyError(f"{', '.join(missing)}: not recorded; recorded: {', '.join(have)}")
    plt = pyplot(fast)
    h = 1.6 * len(names) + 0.9
    fig, axs = plt.subplots(len(names), 1, figsize=(6.5, h), sharex=True, squeeze=False)
    for ax, n in zip(axs[:, 0], names):
        inst, var = n.split(".", 1)
        ax.plot(*thin(run[inst]["time"], run[inst][var], fast=fast), lw=0.8)
        unit = ((units or {}).get(inst) or {}).get(var)
        ax.set_ylabel(f"{n} ({unit})" if unit else n, fontsize=8), ax.grid(alpha=0.3)
        _mark(ax, events or [])
    axs[-1, 0].set_xlabel("time (s)")
    axs[0, 0].set_title(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(plt, fig, path, dict(left=0.14, right=0.97, bottom=0.5 / h, top=1 - 0.35 / h, hspace=0.15),
                       dpi=dpi, fast=fast)


def _mark(ax, events, labels: bool = True) -> None:
    """A dotted vertical line per event, labelled at the top of the axes."""
    for t, label in events:
        ax.axvline(t, color="0.35", ls=":", lw=0.9)
        if labels:
            ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                        textcoords="offset points", fontsize=6, color="0.3", va="top", rotation=90)


# one function per figure: (plt, run, {role: that instance's signals or None}, title, ctx) -> figure or None

def _against_reference(plt, sig, figsize, plant_xy, ref_xy, plant_kw, ref_kw, fast, three_d=False):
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
    ax.plot(*thin(*plant_xy(P), fast=fast), **plant_kw)
    if R is not None:
        ax.plot(*thin(*ref_xy(R), fast=fast), "--", **ref_kw)
    return fig, ax


def _fig_trajectory3d(plt, run, sig, title, ctx):
    made = _against_reference(plt, sig, (6.5, 5.5), lambda P: (P["x"], P["y"], -P["z"]),
                              lambda R: (R["x_ref"], R["y_ref"], -R["z_ref"]),
                              dict(label="quadrotor", lw=1.2), dict(label="reference", lw=1.0), ctx["fast"],
                              three_d=True)
    if made is None:
        return None
    fig, ax = made
    ax.set_xlabel("X (m)"), ax.set_ylabel("Y (m)"), ax.set_zlabel("altitude -Z (m)")
    ax.legend()
    ax.set_title(title or "trajectory")
    return fig


def _fig_altitude(plt, run, sig, title, ctx):
    made = _against_reference(plt, sig, (6.5, 3.2), lambda P: (P["time"], -P["z"]),
                              lambda R: (R["time"], -R["z_ref"]), dict(label="altitude"), dict(label="reference"),
                              ctx["fast"])
    if made is None:
        return None
    fig, ax = made
    ax.set_xlabel("time (s)"), ax.set_ylabel("altitude -z (m)"), ax.legend(), ax.grid(alpha=0.3)
    _mark(ax, ctx["events"])
    ax.set_title(title)
    return fig


def _fig_topview(plt, run, sig, title, ctx):
    made = _against_reference(plt, sig, (5, 5), lambda P: (P["x"], P["y"]), lambda R: (R["x_ref"], R["y_ref"]),
                              dict(label="quadrotor", lw=1.0), dict(label="reference"), ctx["fast"])
    if made is None:
        return None
    fig, ax = made
    ax.set_aspect("equal"), ax.set_xlabel("X (m)"), ax.set_ylabel("Y (m)"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title(title or "top view")
    return fig


def _fig_error(plt, run, sig, title, ctx):
    tr = tracking(run)
    if tr is None:
        return None
    t, r, ref = tr
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(*thin(t, metrics.position_error_norm(r, ref), fast=ctx["fast"]))
    ax.set_xlabel("time (s)"), ax.set_ylabel("||r - r_ref|| (m)"), ax.grid(alpha=0.3)
    _mark(ax, ctx["events"])
    ax.set_title(title or "position error")
    return fig


def _stack(plt, C, keys_labels, title, ctx, lines=None):
    """Four panels against time: ``keys_labels`` [(key or function of C, label)], ``lines``
    {panel: (value, label)} a dashed horizontal line."""
    fig, axs = plt.subplots(len(keys_labels), 1, figsize=(6.5, 7), sharex=True)
    for k, (ax, (key, lab)) in enumerate(zip(axs, keys_labels)):
        y = key(C) if callable(key) else C.get(key)
        if y is not None:
            ax.plot(*thin(C["time"], y, fast=ctx["fast"]), lw=0.6)
        if lines and k in lines:
            ax.axhline(lines[k][0], color="C3", ls="--", lw=0.9, label=lines[k][1])
            ax.legend(fontsize=7, loc="lower right")
        ax.set_ylabel(lab), ax.grid(alpha=0.3)
        _mark(ax, ctx["events"], labels=k == 0)
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(title)
    return fig


def _fig_inputs(plt, run, sig, title, ctx):
    C = sig["ctrl"]
    if C is None:
        return None
    return _stack(plt, C, [("u1", "u1 (N)"), ("u2", "u2 (N m)"), ("u3", "u3 (N m)"), ("u4", "u4 (N m)")],
                  title or "control inputs", ctx)


def _fig_thrusts(plt, run, sig, title, ctx):
    """T_i against T_max: the commanded thrust of each rotor and its limit (7)."""
    C = sig["ctrl"]
    if C is None:
        return None
    tmax = ctx["constants"].get("T_max")
    lines = {k: (tmax, "T_max") for k in range(4)} if tmax is not None else None
    return _stack(plt, C, [(f"T{i}", f"T{i} (N)") for i in range(1, 5)],
                  title or "rotor thrusts", ctx, lines)


def _fig_rotors(plt, run, sig, title, ctx):
    """The commanded rotor speeds Omega_i = sqrt(clip(T_i, 0, T_max) / k) of (7): the speed of
    each rotor with ideal motors (the plant's default), in rad/s."""
    C, k = sig["ctrl"], ctx["constants"].get("k_thrust")
    if C is None or not k:
        return None
    tmax = ctx["constants"].get("T_max", np.inf)

    def omega(i):
        return lambda C: np.sqrt(np.clip(np.asarray(C[f"T{i}"], float), 0.0, tmax) / k)
    return _stack(plt, C, [(omega(i), f"Omega{i} (rad/s)") for i in range(1, 5)],
                  title or "commanded rotor speeds sqrt(T_i / k)", ctx)


def _fig_attitude(plt, run, sig, title, ctx):
    """Roll, pitch and yaw in degrees: true, commanded (the controller's phi_ref / theta_ref, the
    reference's psi_ref) and measured, where recorded."""
    P = sig["plant"]
    if P is None or not all(k in P for k in ("phi", "theta", "psi")):
        return None
    C, R, S = sig["ctrl"], sig["traj"], sig["sensor"]
    fig, axs = plt.subplots(3, 1, figsize=(6.5, 6), sharex=True)
    for k, (ax, ang, cmd_src, cmd) in enumerate(zip(axs, ("phi", "theta", "psi"), (C, C, R),
                                                   ("phi_ref", "theta_ref", "psi_ref"))):
        if S is not None and f"{ang}_m" in S:
            ax.plot(*thin(S["time"], np.degrees(S[f"{ang}_m"]), fast=ctx["fast"]), lw=0.4, color="0.6",
                    label="measured")
        ax.plot(*thin(P["time"], np.degrees(P[ang]), fast=ctx["fast"]), lw=1.0, label="true")
        if cmd_src is not None and cmd in cmd_src:
            ax.plot(*thin(cmd_src["time"], np.degrees(cmd_src[cmd]), fast=ctx["fast"]), "--", lw=0.8,
                    label="commanded")
        ax.set_ylabel(f"{ang} (deg)"), ax.grid(alpha=0.3)
        _mark(ax, ctx["events"], labels=k == 0)
    axs[0].legend(fontsize=7, loc="upper right")
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(title or "attitude")
    return fig


def _fig_roll(plt, run, sig, title, ctx):
    S, P = sig["sensor"], sig["plant"]
    if S is None or P is None:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(*thin(S["time"], np.degrees(S["phi_m"]), fast=ctx["fast"]), lw=0.5, label="measured roll")
    ax.plot(*thin(P["time"], np.degrees(P["phi"]), fast=ctx["fast"]), lw=1.0, label="true roll")
    ax.set_xlabel("time (s)"), ax.set_ylabel("roll (deg)"), ax.legend(), ax.grid(alpha=0.3)
    _mark(ax, ctx["events"])
    ax.set_title(title or "roll")
    return fig


# (name, figure function, its fixed margins: Figure.subplots_adjust's arguments, chosen for its labels)
_STRIP = dict(left=0.11, right=0.97, bottom=0.15, top=0.90)   # one axes 6.5 x 3.2 in: label, ticks, title
_STACK = dict(left=0.13, right=0.97, bottom=0.07, top=0.95, hspace=0.12)
_FIGURES = (("trajectory3d", _fig_trajectory3d, dict(left=0.02, right=0.95, bottom=0.04, top=0.95)),
            ("altitude", _fig_altitude, _STRIP),
            ("topview", _fig_topview, dict(left=0.14, right=0.96, bottom=0.10, top=0.94)),
            ("error", _fig_error, _STRIP),
            ("inputs", _fig_inputs, _STACK),
            ("thrusts", _fig_thrusts, _STACK),
            ("rotors", _fig_rotors, _STACK),
            ("attitude", _fig_attitude, dict(left=0.13, right=0.97, bottom=0.08, top=0.94, hspace=0.12)),
            ("roll", _fig_roll, _STRIP))
FIGURES = tuple(name for name, _, _ in _FIGURES)


def plot_adaptation(run: dict, path: Path, title: str = "", *, fast: bool = True) -> Path | None:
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
    plt = pyplot(fast)
    fig, axs = plt.subplots(len(panels), 1, figsize=(6.5, 2.0 * len(panels) + 0.8), sharex=True, squeeze=False)
    P = run.get(ro["plant"]) if ro["plant"] else None
    for ax, (ks, lab) in zip(axs[:, 0], panels):
        for k in ks:
            if k in C:
                ax.plot(*thin(C["time"], C[k], fast=fast), lw=0.9, label=k)
        if ks[0] == "mass_est" and P is not None and "m_total" in P:
            ax.plot(*thin(P["time"], P["m_total"], fast=fast), "--", lw=0.9, label="true mass")
        ax.set_ylabel(lab, fontsize=8), ax.grid(alpha=0.3), ax.legend(fontsize=7, loc="best")
    axs[-1, 0].set_xlabel("time (s)")
    axs[0, 0].set_title(title or "adapted parameters")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h = 2.0 * len(panels) + 0.8
    return save_figure(plt, fig, path, dict(left=0.13, right=0.97, bottom=0.45 / h, top=1 - 0.35 / h, hspace=0.15),
                       fast=fast)
