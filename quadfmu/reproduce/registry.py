"""The registry of the reproduction's experiments and of the paper's claims, each with its rule.

An experiment is one function ``fn(runner, section)``: it runs its scenarios through
``runner.run`` (which keeps every result, so a later experiment may read an earlier one's),
writes its figures into ``runner.figures`` and fills its :class:`Section`: the report
section (markdown lines) and its verdicts on the claims it declared (``section.judge``). The report is the experiments' sections
in registration order, under a claims table assembled from their verdicts.

Pre-registered verdicts: each claim an experiment declares is a :class:`Rule`: the paper's words
(``quote``), the figure measured on each noise seed (``metric``), the comparison and the threshold,
and why that threshold separates the claim from its negation (``why``). The experiment hands the
per-seed values to ``section.judge``; the rule, not the experiment, decides each seed, and the
verdict is the count of seeds on which it holds ("10/10"). A rule is changed only by a commit that
says why. Claims of the paper that no run can decide are :func:`untestable` with the reason.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


@dataclass(frozen=True)
class Rule:
    """A claim of the paper as a test decided on each seed: ``metric op threshold``."""
    quote: str        # the claim as the paper states it (the claims table's first column)
    metric: str       # what is measured on one seed (words, with the unit)
    op: str           # one of < <= > >=
    threshold: float
    why: str = ""     # what the threshold separates (a value every controller reaches is no test)
    until: float = 0.0  # the mission time the runs must reach to decide it (a fast run cut earlier: not judged)

    def __post_init__(self):
        if self.op not in _OPS:
            raise ValueError(f"rule {self.quote!r}: op {self.op!r} is not one of {' '.join(_OPS)}")
        if not math.isfinite(self.threshold):
            raise ValueError(f"rule {self.quote!r}: threshold {self.threshold!r} must be finite")

    def holds(self, value: float | None) -> bool:
        """On one seed; a missing or NaN figure (a run that did not get there) never holds."""
        if value is None:
            return False
        v = float(value)
        return not math.isnan(v) and _OPS[self.op](v, self.threshold)

    def text(self) -> str:
        return f"{self.metric} {self.op} {self.threshold:g}"


class Claim(NamedTuple):
    """One row of the claims table."""
    claim: str      # the paper's claim
    result: str     # "reproduced" (every seed) | "not reproduced" (none) | "partly" | "not judged" | "untestable"
    measured: str   # the figure it is judged on
    rule: str = ""  # Rule.text(), or the reason a claim is untestable
    held: str = ""  # seeds on which the rule holds: "10/10"


def verdict(rule: Rule, values: list[float | None]) -> tuple[str, str]:
    """(result, "k/N") of ``rule`` over the per-seed ``values``."""
    k, n = sum(rule.holds(v) for v in values), len(values)
    result = "not judged" if n == 0 else ("reproduced" if k == n else "not reproduced" if k == 0 else "partly")
    return result, f"{k}/{n}"


@dataclass
class Section:
    """What an experiment returns: its markdown lines and its claims, in the order judged."""
    experiment: "Experiment"
    md: list[str] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)

    def judge(self, key: str, values: list[float | None], measured: str, stop: float | None = None) -> None:
        """The verdict on the claim the experiment declared as ``key``: its rule on each seed's value.
        ``stop``: the missions' cut (fast mode); a rule needing a later time is then not judged."""
        rule = self.experiment.claims[key]
        if stop is not None and rule.until > stop:
            self.claims.append(Claim(rule.quote, "not judged", f"missions cut at {stop:g} s (needs {rule.until:g} s)",
                                     rule.text(), "-"))
            return
        result, held = verdict(rule, values)
        self.claims.append(Claim(rule.quote, result, measured, rule.text(), held))


@dataclass(frozen=True)
class Experiment:
    name: str                       # what --only matches (substring)
    fn: Callable[..., Section]
    runs: int                       # runs per seed (the progress total)
    claims: dict[str, Rule]         # key -> the claim's rule
    uses: tuple[str, ...] = ()      # earlier experiments whose results it reads for its claims
    opt_in: str | None = None       # a reproduce() flag that selects it (not --only): e.g. "sweeps"
    cost: float = 0.0               # what it costs, any unit (the scheduler starts the longest first)


REGISTRY: list[Experiment] = []
EVERY_EARLIER = "*"   # uses=EVERY_EARLIER: every experiment registered before (it reads all their runs)
# claims of the paper no run decides: (quote, reason), in the order declared
UNTESTABLE: list[tuple[str, str]] = []


def experiment(name: str, runs: int, claims: dict[str, Rule] | None = None, uses: tuple[str, ...] | str = (),
               opt_in: str | None = None, cost: float | None = None):
    """Decorator: registers ``fn(runner, section) -> None`` as an experiment (in definition order).
    ``claims``: key -> :class:`Rule`. ``cost``: its share of the work for the scheduler's
    longest-first order (default: ``runs``; the shipped ones: CPU seconds measured, figures included)."""
    def register(fn):
        nonlocal uses
        if uses == EVERY_EARLIER:
            uses = tuple(e.name for e in REGISTRY if e.opt_in is None)
        if any(e.name == name for e in REGISTRY):
            raise ValueError(f"experiment {name!r} registered twice")
        missing = [u for u in uses if not any(e.name == u for e in REGISTRY)]
        if missing:
            raise ValueError(f"experiment {name!r} uses {missing}, which are not registered before it")
        bad = [k for k, r in (claims or {}).items() if not isinstance(r, Rule)]
        if bad:
            raise ValueError(f"experiment {name!r}: claims {bad} have no Rule (metric, comparison, threshold)")
        REGISTRY.append(Experiment(name, fn, runs, dict(claims or {}), tuple(uses), opt_in,
                                   float(runs if cost is None else cost)))
        return fn
    return register


def untestable(quote: str, reason: str) -> None:
    """Declares a claim of the paper that no run here decides, with the reason (the claims table lists it)."""
    if any(q == quote for q, _ in UNTESTABLE):
        raise ValueError(f"untestable claim {quote!r} declared twice")
    UNTESTABLE.append((quote, reason))


def claim_sources() -> dict[str, tuple[str, ...]]:
    """claim -> the experiments it is judged on (the ones it uses, then its own)."""
    return {r.quote: (*e.uses, e.name) for e in REGISTRY for r in e.claims.values()}
