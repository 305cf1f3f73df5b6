"""The registry of the reproduction's experiments.

An experiment is one function ``fn(runner, section)``: it runs its scenarios through
``runner.run`` (which keeps every result, so a later experiment may read an earlier one's),
writes its figures into ``runner.figures`` and fills its :class:`Section`: the report
section (markdown lines) and its verdicts on the claims it declared (``section.judge``). The report is the experiments' sections
in registration order, under a claims table assembled from their verdicts.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple


class Claim(NamedTuple):
    """One row of the claims table."""
    claim: str      # the paper's claim
    result: str     # "reproduced" | "not reproduced"
    measured: str   # the figure it is judged on


@dataclass
class Section:
    """What an experiment returns: its markdown lines and its claims, in the order judged."""
    experiment: "Experiment"
    md: list[str] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)

    def judge(self, key: str, ok: bool, measured: str) -> None:
        """The verdict on the claim the experiment declared as ``key``."""
        self.claims.append(Claim(self.experiment.claims[key], "reproduced" if ok else "not reproduced",
                                 measured))


@dataclass(frozen=True)
class Experiment:
    name: str                       # what --only matches (substring)
    fn: Callable[..., Section]
    runs: int                       # runs per seed (the progress total)
    claims: dict[str, str]          # key -> the paper's claim, as in the claims table
    uses: tuple[str, ...] = ()      # earlier experiments whose results it reads for its claims
    opt_in: str | None = None       # a reproduce() flag that selects it (not --only): e.g. "sweeps"
    cost: float = 0.0               # what it costs, any unit (the scheduler starts the longest first)


REGISTRY: list[Experiment] = []
EVERY_EARLIER = "*"   # uses=EVERY_EARLIER: every experiment registered before (it reads all their runs)


def experiment(name: str, runs: int, claims: dict[str, str] | None = None, uses: tuple[str, ...] | str = (),
               opt_in: str | None = None, cost: float | None = None):
    """Decorator: registers ``fn(runner, section) -> None`` as an experiment (in definition order).
    ``cost``: its share of the work for the scheduler's longest-first order (default: ``runs``; the
    shipped ones: CPU seconds measured, figures included)."""
    def register(fn):
        nonlocal uses
        if uses == EVERY_EARLIER:
            uses = tuple(e.name for e in REGISTRY if e.opt_in is None)
        if any(e.name == name for e in REGISTRY):
            raise ValueError(f"experiment {name!r} registered twice")
        missing = [u for u in uses if not any(e.name == u for e in REGISTRY)]
        if missing:
            raise ValueError(f"experiment {name!r} uses {missing}, which are not registered before it")
        REGISTRY.append(Experiment(name, fn, runs, dict(claims or {}), tuple(uses), opt_in,
                                   float(runs if cost is None else cost)))
        return fn
    return register


def claim_sources() -> dict[str, tuple[str, ...]]:
    """claim -> the experiments it is judged on (the ones it uses, then its own)."""
    return {c: (*e.uses, e.name) for e in REGISTRY for c in e.claims.values()}
