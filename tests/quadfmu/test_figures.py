"""The figures' fast path (quadfmu.figures, ``fast=True``): curves thinned to what the pixels show."""
from __future__ import annotations

import numpy as np
import pytest

from quadfmu import analysis

from quadfmu import figures


def _noisy(n: int = 60_000, seed: int = 3):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 80.0, n)
    y = np.sin(t) + 0.3 * rng.standard_normal(n)
    y[n // 5 + 1] = 9.0      # one-sample spikes, up and down
    y[2 * n // 3 + 1] = -7.5
    return t, y


def test_thin_keeps_every_chunks_extremes_ends_and_gaps():
    t, y = _noisy()
    z = np.cos(t)
    y[30_000:30_010] = np.nan                     # a gap: must stay a gap
    tt, yy, zz = figures.thin(t, y, z, bins=500)
    assert len(tt) < len(t) / 10 and np.all(np.diff(tt) > 0)
    assert tt[0] == t[0] and tt[-1] == t[-1]
    idx = np.searchsorted(t, tt)
    assert np.array_equal(t[idx], tt) and np.array_equal(z[idx], zz)   # samples, not new points
    assert np.isnan(yy).any()
    size = -(-len(t) // 500)
    for start in range(0, len(t), size):       # each chunk's min and max of each series are drawn
        mine = (idx >= start) & (idx < start + size)
        for full, part in ((y, yy), (z, zz)):
            chunk = full[start:start + size]
            if np.isnan(chunk).all():
                continue
            assert np.nanmax(part[mine]) == np.nanmax(chunk) and np.nanmin(part[mine]) == np.nanmin(chunk)


def test_thin_draws_short_curves_whole_and_nothing_when_off():
    t, y = _noisy(3000)
    assert all(np.array_equal(a, b) for a, b in zip(figures.thin(t, y), (t, y)))
    t, y = _noisy()
    assert len(figures.thin(t, y)[0]) < len(t)
    assert all(np.array_equal(a, b) for a, b in zip(figures.thin(t, y, fast=False), (t, y)))   # the reference path


def _column_extents(t, y) -> np.ndarray:
    """(top, bottom) row of the drawn line in each pixel column of a figure as the reports draw it
    (a new figure each time: pyplot(fast=False); a figure handed out again would keep this test's
    axis("off") for the next plot)."""
    plt = figures.pyplot(fast=False)
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(t, y, lw=0.6, color="k")
    ax.set_xlim(t[0], t[-1]), ax.set_ylim(-10, 10), ax.axis("off")
    fig.subplots_adjust(**figures._STRIP)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, 0] < 128
    plt.close(fig)
    cols = np.flatnonzero(img.any(0))
    return np.array([(np.flatnonzero(img[:, c])[[0, -1]]) for c in cols])


@pytest.mark.parametrize("seed", [3, 4])
def test_a_thinned_curve_covers_the_same_pixels_in_every_column(seed):
    """No spike disappears: the thinned line reaches the same highest and lowest pixel as every
    sample drawn, and in each pixel column about as high and as low: within one pixel (antialiasing)
    in 95 % of them, a few pixels where a chunk's min-to-max segment straddles two columns (measured:
    at most 4 px in 14-19 of 559 columns of this noise)."""
    t, y = _noisy(seed=seed)
    full, fast = _column_extents(t, y), _column_extents(*figures.thin(t, y))
    assert full.shape == fast.shape
    assert full[:, 0].min() == fast[:, 0].min() and full[:, 1].max() == fast[:, 1].max()   # the spikes
    d = np.abs(full - fast).max(1)
    assert (d <= 1).mean() >= 0.95 and d.max() <= 5


def test_a_reused_figure_draws_the_bytes_of_a_new_one(fmu_dir, tmp_path, monkeypatch):
    """_Reusing hands out a kept figure again, emptied: the PNGs of a run drawn on the figures of
    another run's are byte for byte those drawn on new figures (every kind plot_run and
    plot_adaptation draw, and a kind drawn again after another kind of the same size)."""
    from orchestrator import run_scenario

    from quadfmu.reproduce.runner import SCEN

    runs = [run_scenario(SCEN / f"{s}.toml", overrides={"stop": 4.0}, out_dir=tmp_path / s,
                         recording="memory").load() for s in ("flight_test_mrac", "spiral_smc_sign")]

    def draw(folder, order):   # order: indices into runs; the files are named by position, titled by run
        for k, i in enumerate(order):
            figures.plot_run(runs[i], tmp_path / folder, f"run {i}", prefix=f"{k}_")
            figures.plot_adaptation(runs[i], tmp_path / folder / f"{k}_adaptation.png", f"run {i}")

    for folder, order in (("new_a", [0]), ("new_b", [1]), ("reused", [0, 1, 0])):   # b on a's figures, a on b's
        monkeypatch.setattr(figures, "_REUSING", None)
        draw(folder, order)
    for new, k in (("new_b", 1), ("new_a", 2)):
        names = sorted(p.name for p in (tmp_path / new).iterdir())
        assert len(names) >= 6
        for n in names:
            assert (tmp_path / "reused" / f"{k}_{n[2:]}").read_bytes() == (tmp_path / new / n).read_bytes(), (new, n)
