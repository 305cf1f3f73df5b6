"""The bursty-link study as a section of `quadfmu reproduce --sweeps`: the shipped sweeps
``scenarios/sweeps/bursty_links.toml`` (Gilbert-Elliott loss rate x mean burst length on the
mocap -> ctrl link) and ``bursty_links_presets.toml`` (the link presets of ``scenarios/links/``),
each controller on the flight test, two noise seeds. Figures: a survival map per controller and the
RMS error against the burst length.

Also :func:`main`, to make the section's figures and table from finished sweep folders (the committed
``docs/reproduction/sweeps/bursty_links/``)::

    .venv/bin/python -c "import sys; from quadfmu.reproduce.links_study import main; main(sys.argv[1:])" \
        SWEEPS_DIR docs/reproduction/sweeps/bursty_links > docs/reproduction/sweeps/bursty_links/section.md
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from quadfmu.analysis import fmt

from .registry import experiment

STUDIES = ("bursty_links", "bursty_links_presets")
L_KEY, B_KEY = "meta.loss_rate", "meta.burst_samples"
PRESET_KEY = "connections[mocap->ctrl].preset"


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _ok(r: dict) -> bool:
    return r["status"] == "completed"


def _mean(xs):
    xs = [x for x in xs if x is not None and not math.isnan(x)]
    return sum(xs) / len(xs) if xs else float("nan")


def _controllers(rows):
    out = []
    for r in rows:
        if r["controller"] not in out:
            out.append(r["controller"])
    return out


def grid(rows: list[dict]):
    """{controller: {(L, B): (completed, runs, mean RMS of the completed)}}, the Ls and the Bs."""
    Ls = sorted({float(r[L_KEY]) for r in rows})
    Bs = sorted({float(r[B_KEY]) for r in rows})
    out = {}
    for c in _controllers(rows):
        cells = {}
        for L in Ls:
            for B in Bs:
                rs = [r for r in rows if r["controller"] == c and float(r[L_KEY]) == L and float(r[B_KEY]) == B]
                if rs:
                    ok = [r for r in rs if _ok(r)]
                    cells[(L, B)] = (len(ok), len(rs), _mean([float(r["rms_error_m"]) for r in ok]))
        out[c] = cells
    return out, Ls, Bs


def tolerates(cells: dict, Ls, Bs) -> str:
    """Per burst length, the largest loss rate up to which every run completed."""
    parts = []
    for B in Bs:
        best, tried = None, [L for L in Ls if (L, B) in cells]
        for L in tried:
            if cells[(L, B)][0] < cells[(L, B)][1]:
                break
            best = L
        text = "none tried" if best is None and not tried else (
            f"fails at {tried[0]:g}" if best is None else f"{best:g}" + (" (all tried)" if best == tried[-1] else ""))
        parts.append(f"B={B:g}: {text}")
    return ", ".join(parts)


def figures(rows: list[dict], dest: Path) -> list[Path]:
    """survival map per controller (loss rate x burst length: share completed, mean RMS written in)
    and RMS against the burst length (one line per loss rate, a panel per controller)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g, Ls, Bs = grid(rows)
    ctrls = list(g)
    dest.mkdir(parents=True, exist_ok=True)
    out = []
    fig, axes = plt.subplots(1, len(ctrls), figsize=(3.2 * len(ctrls), 3.2), squeeze=False)
    for ax, c in zip(axes[0], ctrls):
        img = [[(g[c][(L, B)][0] / g[c][(L, B)][1]) if (L, B) in g[c] else math.nan for B in Bs] for L in Ls]
        ax.imshow(img, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        for i, L in enumerate(Ls):
            for j, B in enumerate(Bs):
                cell = g[c].get((L, B))
                if cell:
                    ax.text(j, i, f"{cell[0]}/{cell[1]}\n{fmt(cell[2], 2)}" if cell[0] else f"0/{cell[1]}",
                            ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(Bs)), [f"{B:g}" for B in Bs])
        ax.set_yticks(range(len(Ls)), [f"{L:g}" for L in Ls])
        ax.set_xlabel("mean burst (samples at 250 Hz)")
        ax.set_title(c, fontsize=9)
    axes[0][0].set_ylabel("loss rate")
    fig.suptitle("Survival on bursty mocap links: runs completed, mean RMS (m)", fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.17, top=0.82, wspace=0.3)
    out.append(dest / "bursty_links_survival.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(ctrls), figsize=(3.2 * len(ctrls), 3.0), squeeze=False, sharey=True)
    for ax, c in zip(axes[0], ctrls):
        for L in Ls:
            xs = [B for B in Bs if (L, B) in g[c] and g[c][(L, B)][0]]
            ax.plot(xs, [g[c][(L, B)][2] for B in xs], marker="o", label=f"L={L:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("mean burst (samples)")
        ax.set_title(c, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("RMS error (m), completed runs")
    axes[0][-1].legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.17, top=0.9, wspace=0.1)
    out.append(dest / "bursty_links_rms.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)
    return out


def section(bursty: list[dict], presets: list[dict], figs: list[Path], fig_prefix: str) -> list[str]:
    """The report's markdown for the two studies' rows and their figures."""
    md = ["## Bursty motion-capture links (`scenarios/sweeps/bursty_links*.toml`)", "",
          "Each controller on the flight test (cut at 50 s, before the motor fault) with the mocap -> "
          "controller link made the `wired` preset (6-7 ms) plus Gilbert-Elliott bursty loss: loss rate L "
          "x mean burst B samples at 250 Hz (p_bg = 1/B, p_gb = L / (B (1 - L))), two noise seeds; then "
          "each link preset of `scenarios/links/` in place of the link. A lost sample leaves the "
          "controller holding the last pose it received.", ""]
    g, Ls, Bs = grid(bursty)
    md += ["| controller | completes every run up to the loss rate, per mean burst |", "|---|---|"]
    md += [f"| {c} | {tolerates(g[c], Ls, Bs)} |" for c in g]
    md += ["", "Mean RMS tracking error (m) of the completed runs, completed / runs:", "",
           "| controller | " + " | ".join(f"L={L:g} B={B:g}" for L in Ls for B in Bs if (L, B) in g[next(iter(g))]) + " |",
           "|---|" + "---|" * sum((L, B) in g[next(iter(g))] for L in Ls for B in Bs)]
    for c in g:
        cells = [g[c][(L, B)] for L in Ls for B in Bs if (L, B) in g[c]]
        md.append(f"| {c} | " + " | ".join(f"{fmt(x[2], 3)} ({x[0]}/{x[1]})" for x in cells) + " |")
    md += ["", *[f"![]({fig_prefix}{f.name})" for f in figs], ""]
    if presets:
        names = []
        for r in presets:
            if r[PRESET_KEY] not in names:
                names.append(r[PRESET_KEY])
        md += ["Link presets (mean RMS m, completed / runs):", "",
               "| controller | " + " | ".join(Path(n).stem for n in names) + " |", "|---|" + "---|" * len(names)]
        for c in _controllers(presets):
            cells = []
            for n in names:
                rs = [r for r in presets if r["controller"] == c and r[PRESET_KEY] == n]
                ok = [r for r in rs if _ok(r)]
                cells.append(f"{fmt(_mean([float(r['rms_error_m']) for r in ok]), 3)} ({len(ok)}/{len(rs)})")
            md.append(f"| {c} | " + " | ".join(cells) + " |")
        md.append("")
    return md


def bursty_links(R, sec):
    """Section 11: the bursty-link study (both sweeps, on a local Dask cluster)."""
    from quadfmu.sweep.command import run_in_folder
    from quadfmu.sweep.spec import parse_sweep
    from quadfmu.sweep.studies import SHIPPED

    rows = {}
    for name in STUDIES:
        d = R.out / "sweeps" / name
        run_in_folder(parse_sweep(SHIPPED / f"{name}.toml"), d, build=False, flavour=R.flavour)
        rows[name] = _rows(d / "results.csv")
    figs = figures(rows["bursty_links"], R.figures)
    sec.md += section(rows["bursty_links"], rows["bursty_links_presets"], figs, "figures/")


experiment("bursty_links", runs=0, opt_in="sweeps", cost=120.0)(bursty_links)


def main(args: list[str]) -> int:
    """SWEEPS_DIR (holding bursty_links/ and bursty_links_presets/) FIGURES_DIR: the figures
    written there, the section's markdown printed."""
    import sys
    if len(args) != 2:
        print("usage: main([SWEEPS_DIR, FIGURES_DIR])", file=sys.stderr)
        return 2
    sweeps, dest = Path(args[0]), Path(args[1])
    bursty = _rows(sweeps / "bursty_links" / "results.csv")
    presets = _rows(sweeps / "bursty_links_presets" / "results.csv")
    figs = figures(bursty, dest)
    print("\n".join(section(bursty, presets, figs, "")))
    return 0

