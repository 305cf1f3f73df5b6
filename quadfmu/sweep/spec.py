"""The sweep file: its format, the data model (:class:`Sweep`, :class:`Run`) and parsing.

A sweep file (TOML) names one or several base scenarios and the keys to vary;
every key is a scenario override as accepted by the orchestrator (`--set` keys:
``INST.PARAM``, ``INST.rate``, ``INST.fmu``, ``connections[TARGET].delay`` with
TARGET ``inst.var`` or, for a grouped connection (``vars = ...``), ``SRC->DST``,
``seed``, ``stop``, ...)::

    name = "latency"                        # optional; default: the file name
    base = ["../flight_test_asmc.toml", "../flight_test_pid.toml"]   # or one path
    [set]                                   # applied to every run
    stop = 50.0
    [axes]                                  # grid: the cartesian product of the lists
    "connections[mocap->ctrl].delay" = [0.0, 0.02, 0.04]
    attitude.rate = [100, 150]              # dotted keys may be written unquoted
    [zip.noise]                             # keys varied together: one axis, equal lengths
    seed = [1, 2]
    mocap.seed = [1, 2]
    [random]                                # n draws from a seeded numpy Generator
    n = 10
    seed = 7
    [random.draw]                           # uniform | loguniform | integers (inclusive) | choice
    "ctrl.mass_hat" = { uniform = [0.8, 1.0] }

The runs are: bases x grid x zip groups x random draws (the same n draws at every grid
point; with no [axes], n runs per base). :func:`parse_sweep` checks the file's structure;
:func:`quadfmu.sweep.resolve.resolve` then resolves and checks every run.
"""
from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator import ScenarioError

SWEEP_KEYS = {"name", "description", "base", "set", "axes", "zip", "random"}
RANDOM_KEYS = {"n", "seed", "draw"}
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")


class SweepError(ScenarioError):
    """A bad sweep file; ``problems`` are one-line messages naming file and key."""


@dataclass
class Run:
    key: str                    # Scenario.fingerprint() of the resolved scenario (FMUs in build/fmus)
    base: str                   # base scenario file (absolute)
    controller: str             # meta.controller of the base, else the base's stem
    values: dict                # varied key -> value (the CSV's axis columns)
    overrides: dict             # everything applied to the base ([set], the varied keys, FMU snapshots)
    scenario: dict = field(default_factory=dict, repr=False)  # the base as parsed (with _path)
    check: str = ""             # fingerprint of what the worker loads (FMU snapshot paths): verified there


@dataclass
class Sweep:
    path: Path
    name: str
    bases: list[Path]
    fixed: dict
    axes: list[tuple[str, list[str], list[tuple]]]  # (axis name, keys, points) grid and zip axes
    random_keys: list[str]
    runs: list[Run] = field(default_factory=list)
    description: str = ""
    draws: list[dict] = field(default_factory=lambda: [{}])  # the random draws ([{}]: none)

    @property
    def columns(self) -> list[str]:
        """The varied keys, in the order of the file (the base first when there are several)."""
        cols = ["base"] if len(self.bases) > 1 else []
        for _, keys, _ in self.axes:
            cols += keys
        return cols + self.random_keys

    @property
    def grid_axes(self) -> list[str]:
        """Single-key grid axes with numeric values: the x axes of the standard plots."""
        out = []
        for name, keys, points in self.axes:
            if len(keys) == 1 and name == keys[0] and len(points) > 1 and all(
                    isinstance(p[0], (int, float)) and not isinstance(p[0], bool) for p in points):
                out.append(keys[0])
        return out


def _flatten(d: dict, prefix: str = "", leaf=None) -> dict:
    """{"attitude": {"rate": [..]}} -> {"attitude.rate": [..]} (TOML nests dotted keys)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and not (leaf and leaf(v)):
            out.update(_flatten(v, key, leaf))
        else:
            out[key] = v
    return out


def _is_dist(v: dict) -> bool:
    return len(v) == 1 and next(iter(v)) in DISTRIBUTIONS


def _draw(rng, dist: dict):
    (kind, arg), = dist.items()
    if kind == "uniform":
        return float(rng.uniform(arg[0], arg[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(arg[0]), math.log(arg[1]))))
    if kind == "integers":
        return int(rng.integers(arg[0], arg[1], endpoint=True))
    return arg[int(rng.integers(len(arg)))]


def _check_dist(where: str, dist: dict) -> str | None:
    (kind, arg), = dist.items()
    if not isinstance(arg, list) or not arg:
        return f"{where}: {kind} needs a non-empty list"
    if kind == "choice":
        return None
    if len(arg) != 2 or not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in arg):
        return f"{where}: {kind} needs [low, high] (two numbers)"
    if arg[0] > arg[1]:
        return f"{where}: {kind} low {arg[0]} > high {arg[1]}"
    if kind == "loguniform" and arg[0] <= 0:
        return f"{where}: loguniform needs low > 0"
    if kind == "integers" and not all(isinstance(a, int) for a in arg):
        return f"{where}: integers needs two integers"
    return None


def _base_label(path: Path) -> str:
    try:
        meta = tomllib.loads(path.read_text()).get("meta", {})
    except (OSError, tomllib.TOMLDecodeError):
        meta = {}
    return str(meta.get("controller") or path.stem)


def parse_sweep(path) -> Sweep:
    """Read and check a sweep file's structure (not the scenarios: see :func:`resolve`);
    raises :class:`SweepError` with every problem found (one line each, naming the key)."""
    return _Parser(Path(path)).parse()


class _Parser:
    """One sweep file: each section checked by its own method, problems collected in ``P``."""

    def __init__(self, path: Path):
        self.path = path
        self.P: list[str] = []
        self.seen: dict[str, str] = {}   # varied or fixed key -> the section that gives it

    def problem(self, msg: str) -> None:
        self.P.append(f"{self.path}: {msg}")

    def parse(self) -> Sweep:
        raw = self.read()
        bases = self.structure(raw)
        if self.P:
            raise SweepError(self.P)
        fixed = _flatten(raw.get("set", {}))
        self.seen = {k: "set" for k in fixed}
        axes = self.axes(raw.get("axes", {})) + self.zips(raw.get("zip", {}))
        random_keys, draws = self.random(raw.get("random"))
        if self.P:
            raise SweepError(self.P)
        path = self.path
        return Sweep(path=path, name=str(raw.get("name") or path.stem), bases=bases, fixed=fixed, axes=axes,
                     random_keys=random_keys, description=str(raw.get("description", "")), draws=draws)

    def read(self) -> dict:
        path = self.path
        try:
            return tomllib.loads(path.read_text(encoding="utf-8"))
        except OSError as e:
            raise SweepError([f"{path}: cannot read the sweep file ({e.strerror})"]) from None
        except tomllib.TOMLDecodeError as e:
            raise SweepError([f"{path}: TOML syntax error: {e} (keys with brackets such as "
                              f"connections[mocap->ctrl].delay must be quoted)"]) from None

    def structure(self, raw: dict) -> list[Path]:
        """The top-level keys, the base scenarios (absolute paths) and the section types."""
        for k in raw:
            if k not in SWEEP_KEYS:
                self.problem(f"unknown key {k!r} (use {', '.join(sorted(SWEEP_KEYS))})")
        base = raw.get("base")
        bases: list[Path] = []
        if base is None:
            self.problem("base: missing (the scenario file to vary, relative to the sweep file)")
        else:
            for b in base if isinstance(base, list) else [base]:
                if not isinstance(b, str):
                    self.problem(f"base: {b!r} is not a path string")
                    continue
                p = (self.path.parent / b).resolve()
                if not p.is_file():
                    self.problem(f"base: {b!r}: no such scenario file ({p})")
                bases.append(p)
            if isinstance(base, list) and not base:
                self.problem("base: empty list")
        for sect in ("set", "axes", "zip", "random"):
            if sect in raw and not isinstance(raw[sect], dict):
                self.problem(f"{sect}: must be a table ([{sect}])")
        return bases

    def claim(self, key: str, where: str) -> None:
        if key in self.seen:
            self.problem(f"{where}: {key!r} is also given in [{self.seen[key]}]")
        self.seen[key] = where

    def axes(self, table: dict) -> list[tuple[str, list[str], list[tuple]]]:
        """[axes]: one grid axis per key."""
        out = []
        for key, values in _flatten(table).items():
            self.claim(key, "axes")
            if not isinstance(values, list) or not values:
                self.problem(f"axes.{key}: expected a non-empty list of values, got {values!r}")
                continue
            out.append((key, [key], [(v,) for v in values]))
        return out

    def zips(self, groups: dict) -> list[tuple[str, list[str], list[tuple]]]:
        """[zip.NAME]: one axis per group, its keys varied together."""
        out = []
        for group, table in groups.items():
            if not isinstance(table, dict) or not table:
                self.problem(f"zip.{group}: expected a table of KEY = [values]")
                continue
            flat = _flatten(table)
            lens = {k: len(v) if isinstance(v, list) else -1 for k, v in flat.items()}
            for k, n in lens.items():
                self.claim(k, f"zip.{group}")
                if n <= 0:
                    self.problem(f"zip.{group}.{k}: expected a non-empty list of values")
            if len({n for n in lens.values()}) > 1:
                self.problem(f"zip.{group}: the lists differ in length "
                             f"({', '.join(f'{k}: {n}' for k, n in lens.items())})")
                continue
            if all(n > 0 for n in lens.values()):
                out.append((group, list(flat), list(zip(*flat.values()))))
        return out

    def random(self, rand: dict | None) -> tuple[list[str], list[dict]]:
        """[random]: (the drawn keys, the n draws); ([], [{}]) without the section."""
        if rand is None:
            return [], [{}]
        for k in rand:
            if k not in RANDOM_KEYS:
                self.problem(f"random.{k}: unknown key (use n, seed, draw)")
        n, seed, dists = rand.get("n"), rand.get("seed"), _flatten(rand.get("draw", {}), leaf=_is_dist)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            self.problem(f"random.n: expected an integer >= 1, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            self.problem(f"random.seed: expected an integer >= 0 (draws are reproducible from it), "
                         f"got {seed!r}")
        if not dists:
            self.problem("random.draw: no keys to draw (e.g. \"ctrl.mass_hat\" = { uniform = [0.8, 1.0] })")
        for k, d in dists.items():
            self.claim(k, "random.draw")
            if not isinstance(d, dict) or not _is_dist(d):
                self.problem(f"random.draw.{k}: expected {{ uniform | loguniform | integers | choice = [...] }}")
            elif (msg := _check_dist(f"{self.path}: random.draw.{k}", d)):
                self.P.append(msg)
        if self.P:
            return [], [{}]
        import numpy as np

        rng = np.random.default_rng(seed)
        return list(dists), [{k: _draw(rng, d) for k, d in dists.items()} for _ in range(n)]


def points(sw: Sweep):
    """(base, {varied key: value}) for every run, in a fixed order."""
    for base in sw.bases:
        for combo in itertools.product(*[pts for _, _, pts in sw.axes]):
            vals = {}
            for (_, keys, _), pt in zip(sw.axes, combo):
                vals.update(zip(keys, pt))
            for d in sw.draws:
                yield base, {**vals, **d}

