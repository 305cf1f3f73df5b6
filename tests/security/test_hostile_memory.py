"""Memory flat after the run: `quadfmu run`'s summary reads the CSVs in
chunks, so a long run's summary costs what a short one's costs; its figures are the
in-memory ones."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hostile_support import ROOT, _limits


@pytest.fixture(scope="module")
def hover_run(tmp_path_factory, fmu_dir):
    from orchestrator import run_scenario

    from quadfmu.flavours import flavour_overrides

    scen = ROOT / "scenarios" / "hover.toml"
    ov = {k: v for k, v in flavour_overrides(str(scen), {}, "native").items() if k.endswith(".fmu")}
    ov["stop"] = 3.0
    out = tmp_path_factory.mktemp("hover") / "run"
    run_scenario(str(scen), overrides=ov, out_dir=out)
    return out


def test_streamed_summary_equals_the_loaded_one(hover_run, monkeypatch):
    from orchestrator import load_run

    from quadfmu import analysis

    full = analysis.flight_metrics(load_run(hover_run))
    for rows in (7, 1000, 1 << 16):   # chunk boundaries everywhere, and one chunk
        monkeypatch.setattr(analysis, "STREAM_ROWS", rows)
        got = analysis._streamed_metrics(hover_run)
        for k in ("path_error_pct", "rms_error_m", "max_error_m", "chattering_N_per_s"):
            assert got[k] == pytest.approx(full[k], rel=1e-9, abs=1e-15), (rows, k)
    assert analysis.streamed_summary_line(hover_run) == analysis.summary_line(load_run(hover_run))


def _inflate(run: Path, dest: Path, times: int) -> None:
    """``run``'s folder with every CSV's rows repeated ``times`` times (time shifted on)."""
    import shutil

    shutil.copytree(run, dest)
    info = json.loads((run / "run.json").read_text())
    span = info["stop"] - info["start"]
    for inst in info["instances"].values():
        if not inst.get("csv"):
            continue
        src = (run / inst["csv"]).read_text().splitlines(keepends=True)
        with open(dest / inst["csv"], "w") as f:
            f.write(src[0])
            for k in range(times):
                for ln in src[1:]:
                    t, rest = ln.split(",", 1)
                    f.write(f"{float(t) + k * span!r},{rest}")


def test_row2_summary_of_a_long_run_in_bounded_memory(tmp_path, hover_run):
    """A summary of ~40 MB of CSV within 210 MiB of address space (loading it whole: about 260 MiB;
    the streamed summary about 150, of which 140 are the interpreter, numpy and the imports)."""
    big = tmp_path / "big"
    _inflate(hover_run, big, 120)
    size = sum(p.stat().st_size for p in big.glob("*.csv"))
    assert size > 38 << 20, size
    code = ("import sys; from types import SimpleNamespace as N; from quadfmu.cli import _tracking_summary; "
            f"line = _tracking_summary(N(data=None, out_dir={str(big)!r}, load=lambda: __import__("
            f"'orchestrator').load_run({str(big)!r}))); print(line); sys.exit(0 if line else 3)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         preexec_fn=_limits(210))
    assert res.returncode == 0, res.stderr[-1500:]
    assert res.stdout.startswith("tracking: path-following error"), res.stdout
