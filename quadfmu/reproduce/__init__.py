"""`quadfmu reproduce`: the paper's experiments through the FMUs, side by side with the paper.

Every run is a shipped scenario in scenarios/ (see scenarios/generate.py for the
choices), run through the orchestrator's `fmi` backend with the one gain set of
each controller (the native C twins by default), on 10 noise seeds (``--seeds``) that chose no
gain. The report states each of the paper's claims, its rule, on how many seeds the rule holds,
and the measured figure (mean ± 95 % interval); nothing here is tuned to make a claim true.

The experiments are a registry (:mod:`.registry`); the report is their sections in
registration order under the claims table assembled from their verdicts.

| module | what lives there |
|---|---|
| :mod:`.registry` | :class:`Experiment`, :class:`Section`, :class:`Rule` (a claim's pre-registered test), :class:`Claim` (a verdict), ``@experiment``, ``untestable`` |
| :mod:`.runner` | :class:`Runner` (runs a scenario with seeds, keeps results, progress) and the formatting helpers |
| :mod:`.paper` | the paper's experiments and their rules, the ablations, the claims not tested before, delay tolerance, tuning and the sweep studies (``--sweeps``) |
| :mod:`.cost` | the controllers' per-step cost, Python model and C twin (the compute-cost section) |
| :mod:`.links_study` | the bursty-link study (``--sweeps``, after the sweep studies): its two sweeps, survival map, RMS against burst length |
| :mod:`.schedule` | the experiments on the execution service (one worker process per core), longest first (``cost``) in the order their ``uses`` allow, the last one's ``run_many`` spread over them; the report as from one process |

Adding an experiment: a function ``def my_experiment(R, sec)`` decorated with
``@experiment("my_experiment", runs=N, claims={"key": Rule(...)}, uses=(...))``
in :mod:`.paper` (or a module imported below it), in the place of the report it takes.
A claim is a :class:`Rule` written before the runs: the paper's words, the metric measured on each
seed, the comparison, the threshold and why it separates the claim from its negation (a threshold
every controller passes tests nothing about one of them); claims no run decides are declared with
``untestable(quote, reason)``. The experiment runs scenarios with ``R.run(SCENARIO_STEM, overrides,
tag=...)`` (``runs`` = how many per seed; every seed of the report, ``R.seeds``), writes figures into
``R.figures``, appends its markdown to ``sec.md`` (its heading ``## Title``: the report numbers the
sections) and hands each declared claim's per-seed values to ``sec.judge("key", values, "the
measured figure", R.stop)``: the rule decides each seed, the verdict is the count ("10/10").
``uses`` names earlier experiments whose results (``R.results[tag]``) its claims read: the
experiments run on several processes, and an experiment sees only its own results and those
of the experiments it ``uses`` (their status and metrics, not their recorded arrays).
Runs that need no recorded arrays afterwards (a table's reruns) go through ``R.run_many(jobs)``
at once: when the experiment is the last one left, the scheduler spreads them over the processes.
``cost`` (the CPU seconds it takes, figures included, roughly) orders the experiments longest first.
An opt-in section of ``--sweeps`` (``opt_in="sweeps"``) may live in a module of its own beside
:mod:`.paper`, imported below on one line.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from . import paper  # noqa: F401 - registers the experiments
from . import studies  # noqa: F401 - and the sections after them, in report order
# opt-in sections (`--sweeps`): a module beside paper.py registering @experiment(..., opt_in="sweeps"),
# imported here on one line of its own
from . import links_study  # noqa: F401 - the bursty-link study (--sweeps)
from .registry import REGISTRY, UNTESTABLE, Claim, Experiment, Rule, Section, claim_sources, experiment, untestable
from .runner import Runner
from .schedule import run_section, run_sections

EXPERIMENTS = tuple(e.name for e in REGISTRY if e.opt_in is None)
# which experiments each claim of the paper is judged on (the fast-run test uses this)
CLAIM_SOURCES = claim_sources()

__all__ = ["CLAIM_SOURCES", "DEFAULT_SEEDS", "EXPERIMENTS", "REGISTRY", "UNTESTABLE", "Claim", "Experiment",
           "Rule", "Runner", "Section", "experiment", "reproduce", "untestable"]


DEFAULT_SEEDS = 10   # noise seeds per experiment of `quadfmu reproduce` (--seeds)


def _header(backend: str, seeds: int, stop: float | None, flavour: str = "python") -> list[str]:
    from .runner import FIRST_SEED

    return ["# quadfmu reproduction of the paper's experiments", "",
            f"Backend `{backend}`" + (f", FMU flavour `{flavour}`" if flavour != "python" else "")
            + f", {seeds} noise seed(s) per experiment (seeds {FIRST_SEED}-{FIRST_SEED + seeds - 1}, none used to "
              "choose a gain)"
            + (": every figure is the mean ± 95 % interval (Student t) over the seeds that completed"
               if seeds > 1 else " (one run, as the paper)")
            + (f", missions cut at {stop} s (fast mode)" if stop else "") + ".",
            "Metrics (`controllers/metrics.py`): path-following error = 100 ∫||r − r_ref|| dt / ∫||r_ref|| dt "
            "on the true position; distance to the path = time mean of the distance to the reference curve (m); "
            "RMS and max of ||r − r_ref|| (m); chattering = total variation of the "
            "rotor thrust commands per second, mean over rotors (N/s); peak variation = largest change of a "
            "thrust command between two samples (N); recovery = time after the drop until the altitude "
            "error stays within 5 cm.", "",
            "Verdicts: each claim's rule (metric, comparison, threshold: `quadfmu/reproduce/paper.py` and `studies.py`, fixed before "
            "these runs) is decided on each seed; **reproduced** = on every seed, **not reproduced** = on none, "
            "**partly** = on some (the count says how many).", ""]


def _claims_table(claims: list[Claim]) -> list[str]:
    from .registry import UNTESTABLE

    return ["## The paper's claims", "", "| claim | rule (per seed) | seeds | result | measured |",
            "|---|---|---|---|---|",
            *[f"| {_cell(c.claim)} | {_cell(c.rule)} | {c.held} | **{c.result}** | {_cell(c.measured)} |"
              for c in claims],
            *[f"| {_cell(q)} | - | - | **untestable** | {_cell(why)} |" for q, why in UNTESTABLE], ""]


def _cell(text: str) -> str:
    """A markdown table cell: its pipes escaped (the paper's norms are written ||G||)."""
    return text.replace("|", "\\|")


def _numbered(sections_md: list[str]) -> list[str]:
    """The sections' "## " headings numbered in report order (an experiment writes none)."""
    import re

    out, n = [], 0
    for ln in sections_md:
        if ln.startswith("## "):
            n += 1
            ln = f"## {n}. " + re.sub(r"^## (\d+\. )?", "", ln)
        out.append(ln)
    return out


def _not_run(flags: dict) -> list[str]:
    """The opt-in experiments this report did not run, and where their shipped results are."""
    left = [e for e in REGISTRY if e.opt_in is not None and not flags.get(e.opt_in)]
    if not left:
        return []
    return ["## Studies run on request", "",
            "Not run for this report: " + ", ".join(f"`{e.name}` (`quadfmu reproduce --{e.opt_in}`)" for e in left)
            + ". The shipped results of the sweep studies, with their figures, are in `docs/reproduction/sweeps/` "
              "(a folder per study: `results.csv`, `summary.md`, the figures; the bursty-link study also its "
              "report section, `bursty_links/section.md`).", ""]


def reproduce(out: Path, seeds: int = DEFAULT_SEEDS, only: str | None = None, backend: str = "fmi",
              stop: float | None = None, sweeps: bool = False, flavour: str = "native",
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
    R.end_progress()  # the progress line ends before the opt-in sections (they print their own)
    sections += [run_section(e, R) for e in extra]
    claims = [c for s in sections for c in s.claims]
    md = (_header(backend, seeds, stop, flavour) + _claims_table(claims) + _numbered([ln for s in sections for ln in s.md])
          + _not_run(flags))
    (out / "report.md").write_text("\n".join(md) + "\n")
    summary = {tag: [{k: v for k, v in r.items() if k != "data"} for r in runs] for tag, runs in R.results.items()}
    (out / "results.json").write_text(json.dumps({"claims": [c._asdict() for c in claims], "runs": summary},
                                                 indent=1, default=str))
    print(f"wrote {out / 'report.md'} ({R.done} runs in {time.time() - R.t0:.0f} s)")
    return 0
