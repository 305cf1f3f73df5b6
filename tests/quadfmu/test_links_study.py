"""The bursty-link study's section (quadfmu/reproduce/links_study.py): its tolerance table from rows,
and the committed results (docs/reproduction/sweeps/bursty_links*) read back into it."""
from __future__ import annotations

from pathlib import Path

import pytest

from quadfmu import sweep as S
from quadfmu.reproduce import REGISTRY
from quadfmu.reproduce.links_study import _rows, grid, section, tolerates

DOCS = Path(__file__).resolve().parents[2] / "docs" / "reproduction" / "sweeps"


def row(c, L, B, ok, rms=0.1):
    return {"controller": c, "meta.loss_rate": str(L), "meta.burst_samples": str(B),
            "status": "completed" if ok else "crashed", "rms_error_m": str(rms)}


def test_tolerance_per_burst_length():
    rows = [row("A", 0.1, 1, True), row("A", 0.5, 1, True), row("A", 0.1, 5, True), row("A", 0.5, 5, False),
            row("A", 0.5, 5, True), row("A", 0.1, 25, False), row("A", 0.5, 25, True)]
    g, Ls, Bs = grid(rows)
    assert g["A"][(0.5, 5)][:2] == (1, 2)
    assert tolerates(g["A"], Ls, Bs) == "B=1: 0.5 (all tried), B=5: 0.1, B=25: fails at 0.1"


def test_section_of_the_committed_study():
    bursty = _rows(DOCS / "bursty_links" / "results.csv")
    presets = _rows(DOCS / "bursty_links_presets" / "results.csv")
    assert len(bursty) == 136 and len(presets) == 24
    md = section(bursty, presets, [], "figures/")
    for c in ("SMC (boundary layer)", "MRAC", "ASMC", "PID"):
        assert sum(ln.startswith(f"| {c} |") for ln in md) == 3     # tolerance, RMS, presets
    assert any(e.name == "bursty_links" and e.opt_in == "sweeps" for e in REGISTRY)
    assert (DOCS / "bursty_links" / "section.md").read_text().splitlines()[:len(md[:3])] == md[:3]


@pytest.mark.parametrize("name,n", [("bursty_links", 136), ("bursty_links_presets", 24)])
def test_shipped_study_validates(name, n):
    """Its structure (bases x points x seeds), and every link configuration it sets loads on the first
    base (the whole resolution, 136 loads, is what `quadfmu sweep` does: 6 s, too slow here)."""
    from orchestrator import load_scenario
    from quadfmu.sweep.spec import parse_sweep

    sw = parse_sweep(DOCS.parents[2] / "scenarios" / "sweeps" / f"{name}.toml")
    points = [p for ax, _, p in sw.axes if ax != "noise"]
    assert len(sw.bases) * len(points[0]) * 2 == n
    keys = [k for ax, ks, _ in sw.axes if ax != "noise" for k in ks]
    for point in points[0]:
        s = load_scenario(sw.bases[0], {**sw.fixed, **dict(zip(keys, point))})
        mocap = next(c for c in s.connections if c.src == "mocap")
        assert mocap.link is not None and mocap.link.order == "latest"   # the preset replaced the fifo link
        if name == "bursty_links":   # wired (6 ms) + Gilbert-Elliott at the point's rate
            assert float(mocap.delay) == 0.006 and mocap.link.loss_model == "gilbert-elliott"
            assert abs(mocap.link.stationary_loss() - point[0]) < 1e-12
    assert len(_rows(DOCS / name / "results.csv")) == n
