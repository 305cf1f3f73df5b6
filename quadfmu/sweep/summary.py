"""What a sweep writes besides results.csv: ``summary.md`` (per grid axis and controller)
and the PNG plots."""
from __future__ import annotations

import itertools
import math
from pathlib import Path

from .results import _cell, read_results
from .spec import Sweep


def _num(s) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return float("nan")


def _axis_values(sw: Sweep, key: str) -> list:
    """The sorted values of a single-key grid axis."""
    return sorted(p[0] for _, ks, pts in sw.axes if ks == [key] for p in pts)


def _groups(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(r["controller"] for r in rows))


def _of_sweep(sw: Sweep, rows: list[dict]) -> list[dict]:
    """The rows of this sweep's runs (results may hold runs of an earlier version of the file)."""
    keys = {r.key for r in sw.runs}
    return [r for r in rows if r["key"] in keys]


def _at(rows: list[dict], group: str, **values) -> list[dict]:
    """The rows of one controller at the given axis values (keys as in the results)."""
    return [r for r in rows if r["controller"] == group and all(r.get(k) == _cell(v) for k, v in values.items())]


def _completed(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r["status"] == "completed"]


def _mean(rows: list[dict], metric: str) -> float:
    x = [_num(r[metric]) for r in rows]
    return sum(x) / len(x) if x else float("nan")


def summarize(sw: Sweep, rows: list[dict]) -> str:
    """summary.md: per grid axis, per controller, the mean metrics of the completed runs at
    each value, how many runs completed, and the range of values every run survives."""
    rows = _of_sweep(sw, rows)
    n_ok = sum(r["status"] == "completed" for r in rows)
    md = [f"# Sweep `{sw.name}`", "", f"{len(rows)} of {len(sw.runs)} runs in results.csv; {n_ok} completed, "
          f"{sum(r['status'] == 'crashed' for r in rows)} crashed, {sum(r['status'] == 'failed' for r in rows)} "
          "failed. Cells: mean RMS tracking error of the completed runs (m), and completed / runs. "
          "'survives up to': the largest value such that every run at it and at every smaller value "
          "completed ('>= v (all tried)': all completed); 'survives down to': the same from the largest "
          "value down.", ""]
    for ax in sw.grid_axes:
        md += _axis_table(_axis_values(sw, ax), ax, rows)
    bad = [r for r in rows if r["status"] != "completed"]
    if bad:
        md += _not_completed_table(sw, bad)
    return "\n".join(md)


def _axis_table(order: list, ax: str, rows: list[dict]) -> list[str]:
    """One grid axis: a row per controller, a cell per value, the range every run survives."""
    md = [f"## `{ax}`", "", "| controller | " + " | ".join(_cell(v) for v in order) +
          " | survives up to | survives down to |", "|---" * (len(order) + 3) + "|"]
    for g in _groups(rows):
        cells, ok = [], {}
        for v in order:
            sel = _at(rows, g, **{ax: v})
            comp = _completed(sel)
            ok[v] = bool(sel) and len(comp) == len(sel)
            mean = _mean(comp, "rms_error_m")
            cells.append(f"{'-' if math.isnan(mean) else f'{mean:.3f}'} ({len(comp)}/{len(sel)})")
        md.append(f"| {g} | " + " | ".join(cells) + f" | {_edge(_survives(order, ok), order[-1], '>=')} | "
                  f"{_edge(_survives(order[::-1], ok), order[0], '<=')} |")
    md.append("")
    return md


def _survives(order: list, ok: dict):
    """The last value of ``order`` up to which every value's runs all completed (None: not the first)."""
    last = None
    for v in order:
        if not ok[v]:
            break
        last = v
    return last


def _edge(v, end, sign: str) -> str:
    return "none" if v is None else (f"{sign} {_cell(v)} (all tried)" if v == end else _cell(v))


def _not_completed_table(sw: Sweep, bad: list[dict]) -> list[str]:
    md = ["## Runs that did not complete", "", "| controller | " + " | ".join(sw.columns) +
          " | status | t s | reason |", "|---" * (len(sw.columns) + 4) + "|"]
    for r in bad:
        t = _num(r["t_end_s"])
        md.append(f"| {r['controller']} | " + " | ".join(r.get(c, "") for c in sw.columns) +
                  f" | {r['status']} | {'' if math.isnan(t) else f'{t:.2f}'} | "
                  f"{r['reason'].replace('|', '/')[:120]} |")
    md.append("")
    return md


def plot(sw: Sweep, rows: list[dict], out: Path) -> list[Path]:
    """metric against each grid axis (one line per controller, mean over the other axes;
    below it the fraction of runs completed), a heat map per pair of grid axes, and the
    RMS error against each randomly drawn key."""
    from quadfmu.figures import pyplot

    plt = pyplot()
    rows = _of_sweep(sw, rows)
    groups = _groups(rows)
    if not groups:  # nothing in results.csv yet
        return []
    # (file name, figure maker): each figure is made, saved and closed before the next
    figures = [(f"{_safe(ax)}.png", _axis_figure, (ax,)) for ax in sw.grid_axes]
    figures += [(f"heatmap_{_safe(x)}__{_safe(y)}.png", _heatmap_figure, (x, y))
                for x, y in itertools.combinations(sw.grid_axes, 2)]
    figures += [(f"random_{_safe(k)}.png", _random_figure, (k,)) for k in sw.random_keys]
    files: list[Path] = []
    for name, make, args in figures:
        fig = make(plt, sw, *args, rows, groups)
        if fig is None:
            continue
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(out / name)
    return files


def _axis_figure(plt, sw: Sweep, ax: str, rows: list[dict], groups: list[str]):
    vals = _axis_values(sw, ax)
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                                     gridspec_kw={"height_ratios": [2, 2, 1]})
    for g in groups:
        sel = [_at(rows, g, **{ax: v}) for v in vals]
        comp = [_completed(s) for s in sel]
        a1.plot(vals, [_mean(c, "rms_error_m") for c in comp], "o-", label=g)
        a2.plot(vals, [_mean(c, "path_error_pct") for c in comp], "o-", label=g)
        a3.plot(vals, [len(c) / len(s) if s else float("nan") for s, c in zip(sel, comp)], "o-", label=g)
    a1.set_ylabel("RMS error (m)"), a2.set_ylabel("path error (%)"), a3.set_ylabel("completed")
    a3.set_xlabel(ax), a3.set_ylim(-0.05, 1.05)
    for a in (a1, a2, a3):
        a.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a1.set_title(f"{sw.name}: mean of the completed runs", fontsize=10)
    return fig


def _heatmap_figure(plt, sw: Sweep, ax_x: str, ax_y: str, rows: list[dict], groups: list[str]):
    import numpy as np

    xs, ys = _axis_values(sw, ax_x), _axis_values(sw, ax_y)
    fig, axs = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
    for a, g in zip(axs[0], groups):
        z = np.full((len(ys), len(xs)), np.nan)
        for i, vy in enumerate(ys):
            for j, vx in enumerate(xs):
                comp = _completed(_at(rows, g, **{ax_x: vx, ax_y: vy}))
                if comp:
                    z[i, j] = _mean(comp, "rms_error_m")
        im = a.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        for (i, j), v in np.ndenumerate(z):
            if not np.isnan(v):
                a.text(j, i, f"{v:.3f}", ha="center", va="center", fontsize=7, color="w")
        a.set_xticks(range(len(xs)), [_cell(v) for v in xs], fontsize=7, rotation=45)
        a.set_yticks(range(len(ys)), [_cell(v) for v in ys], fontsize=7)
        a.set_xlabel(ax_x, fontsize=8), a.set_ylabel(ax_y, fontsize=8)
        a.set_title(f"{g}: RMS (m); blank = none completed", fontsize=8)
        fig.colorbar(im, ax=a)
    return fig


def _random_figure(plt, sw: Sweep, key: str, rows: list[dict], groups: list[str]):
    """Drawn values: one point per completed run (None when no run has a value)."""
    pts = [(_num(r.get(key)), _num(r["rms_error_m"]), r["controller"]) for r in _completed(rows)]
    if not pts or all(math.isnan(x) for x, _, _ in pts):
        return None
    fig, a = plt.subplots(figsize=(7, 3.8))
    for g in groups:
        a.plot([x for x, _, c in pts if c == g], [y for _, y, c in pts if c == g], "o", label=g, ms=4)
    a.set_xlabel(key), a.set_ylabel("RMS error (m)"), a.grid(alpha=0.3), a.legend(fontsize=8)
    a.set_title(f"{sw.name}: random draws (completed runs)", fontsize=10)
    return fig


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "._" else "_" for c in key).strip("_")


def report(sw: Sweep, out: Path) -> list[Path]:
    rows = read_results(out)
    (out / "summary.md").write_text(summarize(sw, rows) + "\n")
    return [out / "summary.md", *plot(sw, rows, out)]
