"""`quadfmu reproduce`: the paper's experiments through the FMUs, side by side with the paper.

Every run is a shipped scenario in scenarios/ (see scenarios/generate.py for the
choices), run through the orchestrator's `fmi` backend with the one gain set of
each controller. The report states each of the paper's claims and whether it
reproduced, with the measured figure; nothing here is tuned to make a claim true.

The experiments are a registry (:mod:`.registry`); the report is their sections in
registration order under the claims table assembled from their verdicts.

| module | what lives there |
|---|---|
| :mod:`.registry` | :class:`Experiment`, :class:`Section`, :class:`Claim`, the ``@experiment`` decorator |
| :mod:`.runner` | :class:`Runner` (runs a scenario with seeds, keeps results, progress) and the formatting helpers |
| :mod:`.paper` | the paper's experiments (sections 1-7), delay tolerance (8), tuning (9) and the sweep studies (section 10, ``--sweeps``) |
| :mod:`.links_study` | the bursty-link study (section 11, ``--sweeps``): its two sweeps, survival map, RMS against burst length |
| :mod:`.schedule` | the experiments on several forked processes (one per core), longest first (``cost``) in the order their ``uses`` allow, the last one's ``run_many`` spread over them; the report as from one process |

Adding an experiment: a function ``def my_experiment(R, sec)`` decorated with
``@experiment("my_experiment", runs=N, claims={"key": "the paper's claim"}, uses=(...))``
in :mod:`.paper` (or a module imported below it), in the place of the report it takes.
It runs scenarios with ``R.run(SCENARIO_STEM, overrides, tag=...)`` (``runs`` = how many
per seed), writes figures into ``R.figures``, appends its markdown to ``sec.md`` and
judges each declared claim once with ``sec.judge("key", ok, "the measured figure")``.
``uses`` names earlier experiments whose results (``R.results[tag]``) its claims read: the
experiments run on several processes, and an experiment sees only its own results and those
of the experiments it ``uses`` (their status and metrics, not their recorded arrays).
Runs that need no recorded arrays afterwards (a table's reruns) go through ``R.run_many(jobs)``
at once: when the experiment is the last one left, the scheduler spreads them over the processes.
``cost`` (the CPU seconds it takes, figures included, roughly) orders the experiments longest first.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from . import paper  # noqa: F401 - registers the experiments
from . import links_study  # noqa: F401 - section 11, the bursty-link study (--sweeps)
from .registry import REGISTRY, Claim, Experiment, Section, claim_sources, experiment
from .runner import Runner
from .schedule import run_section, run_sections

EXPERIMENTS = tuple(e.name for e in REGISTRY if e.opt_in is None)
# which experiments each claim of the paper is judged on (the fast-run test uses this)
CLAIM_SOURCES = claim_sources()

__all__ = ["CLAIM_SOURCES", "EXPERIMENTS", "REGISTRY", "Claim", "Experiment", "Runner", "Section",
           "experiment", "reproduce"]


def _header(backend: str, seeds: int, stop: float | None, flavour: str = "python") -> list[str]:
    return ["# quadfmu reproduction of the paper's experiments", "",
            f"Backend `{backend}`" + (f", FMU flavour `{flavour}`" if flavour != "python" else "")
            + f", {seeds} noise seed(s) per experiment"
            + (" (mean ± 95 % interval)" if seeds > 1 else " (one run, as the paper)")
            + (f", missions cut at {stop} s (fast mode)" if stop else "") + ".",
            "Metrics (`controllers/metrics.py`): path-following error = 100 ∫||r − r_ref|| dt / ∫||r_ref|| dt "
            "on the true position; RMS and max of ||r − r_ref|| (m); chattering = total variation of the "
            "rotor thrust commands per second, mean over rotors (N/s); peak variation = largest change of a "
            "thrust command between two samples (N); recovery = time after the drop until the altitude "
            "error stays within 5 cm.", ""]


def _claims_table(claims: list[Claim]) -> list[str]:
    return ["## The paper's claims", "", "| claim | result | measured |", "|---|---|---|",
            *[f"| {c} | **{s}** | {m} |" for c, s, m in claims], ""]


def reproduce(out: Path, seeds: int = 1, only: str | None = None, backend: str = "fmi",
              stop: float | None = None, sweeps: bool = False, flavour: str = "python",
              workers: int | None = None) -> int:
    """Run the experiments (names containing ``only``), write out/report.md; 0 on success.
    ``workers``: processes the experiments run on (default: one per core; :mod:`.schedule`)."""
    from quadfmu.build import DEFAULT_OUT

    if not (DEFAULT_OUT / "QuadrotorPlant.fmu").exists():
        print(f"FMUs missing in {DEFAULT_OUT}: run `quadfmu build` first", file=sys.stderr)
        return 2
    wanted = [w.strip() for w in only.split(",")] if only else []
    chosen = [e for e in REGISTRY if e.opt_in is None and (not wanted or any(w in e.name for w in wanted))]
    if not chosen:
        print(f"--only {only!r} matches no experiment; names: {', '.join(EXPERIMENTS)}", file=sys.stderr)
        return 2
    flags = {"sweeps": sweeps}
    extra = [e for e in REGISTRY if e.opt_in is not None and flags.get(e.opt_in)]
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    R = Runner(out, seeds, backend, sum(e.runs for e in chosen), stop, flavour)
    sections = run_sections(chosen, R, workers if workers is not None else (os.cpu_count() or 1))
    sys.stderr.write("\n")  # the progress line ends before the opt-in sections (they print their own)
    sections += [run_section(e, R) for e in extra]
    claims = [c for s in sections for c in s.claims]
    md = _header(backend, seeds, stop, flavour) + _claims_table(claims) + [ln for s in sections for ln in s.md]
    (out / "report.md").write_text("\n".join(md) + "\n")
    summary = {tag: [{k: v for k, v in r.items() if k != "data"} for r in runs] for tag, runs in R.results.items()}
    (out / "results.json").write_text(json.dumps({"claims": claims, "runs": summary}, indent=1, default=str))
    print(f"wrote {out / 'report.md'} ({R.done} runs in {time.time() - R.t0:.0f} s)")
    return 0
