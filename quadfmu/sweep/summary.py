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


def summarize(sw: Sweep, rows: list[dict]) -> str:
    """summary.md: per grid axis, per controller, the mean metrics of the completed runs at
    each value, how many runs completed, and the range of values every run survives."""
    keys = {r.key for r in sw.runs}
    rows = [r for r in rows if r["key"] in keys]
    n_ok = sum(r["status"] == "completed" for r in rows)
    md = [f"# Sweep `{sw.name}`", "", f"{len(rows)} of {len(sw.runs)} runs in results.csv; {n_ok} completed, "
          f"{sum(r['status'] == 'crashed' for r in rows)} crashed, {sum(r['status'] == 'failed' for r in rows)} "
          "failed. Cells: mean RMS tracking error of the completed runs (m), and completed / runs. "
          "'survives up to': the largest value such that every run at it and at every smaller value "
          "completed ('>= v (all tried)': all completed); 'survives down to': the same from the largest "
          "value down.", ""]
    for ax in sw.grid_axes:
        order = _axis_values(sw, ax)
        md += [f"## `{ax}`", "", "| controller | " + " | ".join(_cell(v) for v in order) +
               " | survives up to | survives down to |", "|---" * (len(order) + 3) + "|"]
        for g in _groups(rows):
            cells, ok = [], {}
            for v in order:
                sel = [r for r in rows if r["controller"] == g and r.get(ax) == _cell(v)]
                comp = [r for r in sel if r["status"] == "completed"]
                ok[v] = bool(sel) and len(comp) == len(sel)
                rms = [_num(r["rms_error_m"]) for r in comp]
                mean = sum(rms) / len(rms) if rms else float("nan")
                cells.append(f"{'-' if math.isnan(mean) else f'{mean:.3f}'} ({len(comp)}/{len(sel)})")
            up = None
            for v in order:
                if not ok[v]:
                    break
                up = v
            down = None
            for v in reversed(order):
                if not ok[v]:
                    break
                down = v
            def edge(v, end, sign):
                return "none" if v is None else (f"{sign} {_cell(v)} (all tried)" if v == end else _cell(v))

            md.append(f"| {g} | " + " | ".join(cells) + f" | {edge(up, order[-1], '>=')} | "
                      f"{edge(down, order[0], '<=')} |")
        md.append("")
    bad = [r for r in rows if r["status"] != "completed"]
    if bad:
        md += ["## Runs that did not complete", "", "| controller | " + " | ".join(sw.columns) +
               " | status | t s | reason |", "|---" * (len(sw.columns) + 4) + "|"]
        for r in bad:
            t = _num(r["t_end_s"])
            md.append(f"| {r['controller']} | " + " | ".join(r.get(c, "") for c in sw.columns) +
                      f" | {r['status']} | {'' if math.isnan(t) else f'{t:.2f}'} | "
                      f"{r['reason'].replace('|', '/')[:120]} |")
        md.append("")
    return "\n".join(md)


def plot(sw: Sweep, rows: list[dict], out: Path) -> list[Path]:
    """metric against each grid axis (one line per controller, mean over the other axes;
    below it the fraction of runs completed), and a heat map per pair of grid axes."""
    from quadfmu.analysis import _plt

    plt = _plt()
    keys = {r.key for r in sw.runs}
    rows = [r for r in rows if r["key"] in keys]
    files: list[Path] = []
    groups = _groups(rows)
    if not groups:  # nothing in results.csv yet
        return files

    def save(fig, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(out / name)

    for ax in sw.grid_axes:
        vals = _axis_values(sw, ax)
        fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                                         gridspec_kw={"height_ratios": [2, 2, 1]})
        for g in groups:
            ys = {m: [] for m in ("rms_error_m", "path_error_pct")}
            frac = []
            for v in vals:
                sel = [r for r in rows if r["controller"] == g and r.get(ax) == _cell(v)]
                comp = [r for r in sel if r["status"] == "completed"]
                frac.append(len(comp) / len(sel) if sel else float("nan"))
                for m in ys:
                    x = [_num(r[m]) for r in comp]
                    ys[m].append(sum(x) / len(x) if x else float("nan"))
            a1.plot(vals, ys["rms_error_m"], "o-", label=g)
            a2.plot(vals, ys["path_error_pct"], "o-", label=g)
            a3.plot(vals, frac, "o-", label=g)
        a1.set_ylabel("RMS error (m)"), a2.set_ylabel("path error (%)"), a3.set_ylabel("completed")
        a3.set_xlabel(ax), a3.set_ylim(-0.05, 1.05)
        for a in (a1, a2, a3):
            a.grid(alpha=0.3)
        a1.legend(fontsize=8)
        a1.set_title(f"{sw.name}: mean of the completed runs", fontsize=10)
        save(fig, f"{_safe(ax)}.png")
    import numpy as np

    for ax_x, ax_y in itertools.combinations(sw.grid_axes, 2):
        xs = _axis_values(sw, ax_x)
        ys = _axis_values(sw, ax_y)
        fig, axs = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
        for a, g in zip(axs[0], groups):
            z = np.full((len(ys), len(xs)), np.nan)
            for i, vy in enumerate(ys):
                for j, vx in enumerate(xs):
                    comp = [_num(r["rms_error_m"]) for r in rows if r["controller"] == g and
                            r.get(ax_x) == _cell(vx) and r.get(ax_y) == _cell(vy) and r["status"] == "completed"]
                    if comp:
                        z[i, j] = sum(comp) / len(comp)
            im = a.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            for (i, j), v in np.ndenumerate(z):
                if not np.isnan(v):
                    a.text(j, i, f"{v:.3f}", ha="center", va="center", fontsize=7, color="w")
            a.set_xticks(range(len(xs)), [_cell(v) for v in xs], fontsize=7, rotation=45)
            a.set_yticks(range(len(ys)), [_cell(v) for v in ys], fontsize=7)
            a.set_xlabel(ax_x, fontsize=8), a.set_ylabel(ax_y, fontsize=8)
            a.set_title(f"{g}: RMS (m); blank = none completed", fontsize=8)
            fig.colorbar(im, ax=a)
        save(fig, f"heatmap_{_safe(ax_x)}__{_safe(ax_y)}.png")
    for key in sw.random_keys:  # drawn values: one point per completed run
        pts = [(_num(r.get(key)), _num(r["rms_error_m"]), r["controller"]) for r in rows
               if r["status"] == "completed"]
        if not pts or all(math.isnan(x) for x, _, _ in pts):
            continue
        fig, a = plt.subplots(figsize=(7, 3.8))
        for g in groups:
            a.plot([x for x, _, c in pts if c == g], [y for _, y, c in pts if c == g], "o", label=g, ms=4)
        a.set_xlabel(key), a.set_ylabel("RMS error (m)"), a.grid(alpha=0.3), a.legend(fontsize=8)
        a.set_title(f"{sw.name}: random draws (completed runs)", fontsize=10)
        save(fig, f"random_{_safe(key)}.png")
    return files


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "._" else "_" for c in key).strip("_")


def report(sw: Sweep, out: Path) -> list[Path]:
    rows = read_results(out)
    (out / "summary.md").write_text(summarize(sw, rows) + "\n")
    return [out / "summary.md", *plot(sw, rows, out)]
