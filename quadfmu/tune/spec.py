"""The tuning-file format and its complete check (every problem, one line each, before anything runs).

A tuning file (TOML; paths relative to it)::

    name = "asmc"                        # optional; default: the file name
    description = "..."
    controller = "asmc"                  # a controller NAME: its gains (controllers/gains/<NAME>.toml)
    instance = "ctrl"                    # optional: the controller's instance in every scenario
    trials = 200                         # default of --trials

    [sampler]                            # Optuna
    kind = "tpe"                         # tpe | cmaes | random
    seed = 1
    startup_trials = 10                  # random trials before the model (TPE, CMA-ES)
    pruning = true                       # prune a trial whose running mean is worse than the median

    [gains]                              # the gains to tune and their ranges
    K_z = [1.0, 6.0]                     # linear range [low, high]
    Gamma_eta_11 = { low = 1.0, high = 100.0, log = true }
    ref_rates = { choices = [0, 1] }     # a categorical gain
    K_theta = { same_as = "K_phi" }      # tied: takes the value of another tuned gain

    [training]                           # the runs of every trial
    scenarios = ["../flight_test_asmc.toml",
                 { file = "../spiral_asmc_faults.toml", set = { stop = 40.0 }, seeds = [103] }]
    seeds = [101, 102]                   # noise seeds (quadfmu.seeds): not the reproduction's 1, 2, 3
    [training.set]                       # overrides of every training run (any --set key)
    stop = 30.0

    [objective]                          # J = mean RMS (m) + chattering_weight * mean chattering (N/s)
    chattering_weight = 0.001
    incomplete_penalty = 10.0            # a run that crashed: J = penalty + missing fraction of its time

    [holdout]                            # reported only, never seen by the optimiser
    scenarios = ["../flight_test_asmc.toml"]
    seeds = [201]
    [holdout.set]
    stop = 80.0

Every training and held-out run is resolved with ``orchestrator.load_scenario`` (the gains at
their lower bounds applied) before anything runs: an unknown scenario, override or gain, an
empty range is one line each, exit 2.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from quadfmu.sweep import SweepError

TOP_KEYS = {"name", "description", "controller", "instance", "trials", "sampler", "gains", "training",
            "objective", "holdout"}
SAMPLER_KEYS = {"kind", "seed", "startup_trials", "pruning"}
SAMPLERS = ("tpe", "cmaes", "random")
SET_KEYS = {"scenarios", "seeds", "set"}
OBJECTIVE_KEYS = {"chattering_weight", "incomplete_penalty"}


class TuningError(SweepError):
    """A bad tuning file; ``problems`` are one-line messages naming file and key."""


@dataclass
class Gain:
    name: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple = ()
    same_as: str | None = None

    def suggest(self, trial, values: dict | None = None):
        if self.same_as:
            return values[self.same_as]
        if self.choices:
            return trial.suggest_categorical(self.name, list(self.choices))
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)

    def contains(self, v: float) -> bool:
        if self.same_as:
            return True
        return v in self.choices if self.choices else self.low <= v <= self.high

    def describe(self) -> str:
        if self.same_as:
            return f"= {self.same_as}"
        if self.choices:
            return "choices " + ", ".join(str(c) for c in self.choices)
        return f"[{self.low:g}, {self.high:g}]" + (" log" if self.log else "")


@dataclass
class RunSet:
    """Scenarios x seeds with overrides: the training or the held-out runs."""
    scenarios: list[tuple[Path, dict, list | None]]   # (scenario file, its own overrides, its own seeds)
    seeds: list[int]
    fixed: dict


@dataclass
class Tuning:
    path: Path
    name: str
    controller: str
    instance: str
    trials: int
    gains: list[Gain]
    training: RunSet
    holdout: RunSet | None
    sampler: str = "tpe"
    sampler_seed: int = 1
    startup_trials: int = 10
    pruning: bool = True
    chattering_weight: float = 0.0
    incomplete_penalty: float = 10.0
    description: str = ""
    hand_chosen: dict = field(default_factory=dict)   # the controller's gains file

    def fingerprint(self) -> str:
        """sha256 of what the study's trials depend on (controller, instance, gains and ranges,
        training runs, objective, sampler): a study folder resumes only the study of the same
        fingerprint (``trials``, ``description`` and the held-out runs may change between runs)."""
        import hashlib
        import json
        from dataclasses import asdict

        what = {"controller": self.controller, "instance": self.instance,
                "gains": [asdict(g) for g in self.gains],
                "training": [[str(p), own, seeds] for p, own, seeds in self.training.scenarios]
                + [self.training.seeds, self.training.fixed],
                "objective": [self.chattering_weight, self.incomplete_penalty],
                "sampler": [self.sampler, self.sampler_seed, self.startup_trials, self.pruning]}
        return hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()

    def values(self, params: dict) -> dict:
        """Every tuned gain's value from a trial's params (tied gains filled in)."""
        out = dict(params)
        for g in self.gains:
            if g.same_as:
                out[g.name] = out[g.same_as]
        return out


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _runset(raw, where: str, path: Path, P: list) -> RunSet | None:
    if not isinstance(raw, dict):
        P.append(f"{path}: [{where}] must be a table with scenarios, seeds and set")
        return None
    for k in sorted(set(raw) - SET_KEYS):
        P.append(f"{path}: {where}.{k}: unknown key; expected one of {', '.join(sorted(SET_KEYS))}")
    scen = raw.get("scenarios")
    out = []
    if not isinstance(scen, list) or not scen:
        P.append(f"{path}: {where}.scenarios: a non-empty list of scenario files is needed")
        scen = []
    for i, s in enumerate(scen):
        ov, own_seeds = {}, None
        if isinstance(s, dict):
            extra = sorted(set(s) - {"file", "set", "seeds"})
            if extra:
                P.append(f"{path}: {where}.scenarios[{i}].{extra[0]}: unknown key; expected file, set, seeds")
            own_seeds = s.get("seeds")
            if own_seeds is not None and not (isinstance(own_seeds, list) and own_seeds and all(
                    isinstance(x, int) and not isinstance(x, bool) for x in own_seeds)):
                P.append(f"{path}: {where}.scenarios[{i}].seeds: a non-empty list of integers is needed")
                own_seeds = None
            ov = s.get("set", {})
            if not isinstance(ov, dict):
                P.append(f"{path}: {where}.scenarios[{i}].set: must be a table of overrides")
                ov = {}
            s = s.get("file")
        if not isinstance(s, str):
            P.append(f"{path}: {where}.scenarios[{i}]: a scenario file path (string) or {{ file, set }}")
            continue
        f = (path.parent / s).resolve()
        if not f.is_file():
            P.append(f"{path}: {where}.scenarios[{i}] = {s!r}: no such scenario file ({f})")
            continue
        out.append((f, _flatten(ov), own_seeds))
    seeds = raw.get("seeds", [1])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(x, int) and not isinstance(x, bool)
                                                           for x in seeds):
        P.append(f"{path}: {where}.seeds: a non-empty list of integers is needed")
        seeds = [1]
    if len(set(seeds)) != len(seeds):
        P.append(f"{path}: {where}.seeds: a seed is listed twice")
    fixed = raw.get("set", {})
    if not isinstance(fixed, dict):
        P.append(f"{path}: {where}.set: must be a table of overrides")
        fixed = {}
    return RunSet(out, list(seeds), _flatten(fixed))


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _gain(name: str, v, path: Path, P: list) -> Gain | None:
    if isinstance(v, list):
        v = {"low": v[0], "high": v[1]} if len(v) == 2 else {"bad": v}
    if not isinstance(v, dict):
        P.append(f"{path}: gains.{name}: a range [low, high], {{ low, high, log }} or {{ choices = [...] }}")
        return None
    extra = sorted(set(v) - {"low", "high", "log", "choices", "same_as"})
    if extra:
        P.append(f"{path}: gains.{name}: unknown key {extra[0]!r}; a range [low, high], "
                 f"{{ low, high, log }} or {{ choices = [...] }}")
        return None
    if "same_as" in v:
        if set(v) != {"same_as"} or not isinstance(v["same_as"], str):
            P.append(f"{path}: gains.{name}: {{ same_as = \"OTHER\" }} takes nothing else")
            return None
        return Gain(name, same_as=v["same_as"])
    if "choices" in v:
        ch = v["choices"]
        if not isinstance(ch, list) or not ch or not all(_num(c) for c in ch):
            P.append(f"{path}: gains.{name}.choices: a non-empty list of numbers is needed")
            return None
        return Gain(name, choices=tuple(float(c) for c in ch))
    lo, hi, log = v.get("low"), v.get("high"), v.get("log", False)
    if not (_num(lo) and _num(hi)):
        P.append(f"{path}: gains.{name}: low and high must be finite numbers")
        return None
    if not hi > lo:
        P.append(f"{path}: gains.{name}: empty range [{lo}, {hi}]; low must be below high")
        return None
    if not isinstance(log, bool):
        P.append(f"{path}: gains.{name}.log: must be true or false")
        return None
    if log and lo <= 0:
        P.append(f"{path}: gains.{name}: a log range needs low > 0 (got {lo})")
        return None
    return Gain(name, float(lo), float(hi), log)


def _gains_section(raw: dict, cls, cname, path, P: list[str]) -> list[Gain]:
    """The tuned gains of ``[gains]``, sources before the gains tied to them (``same_as``)."""
    gains = []
    graw = raw.get("gains")
    if not isinstance(graw, dict) or not graw:
        P.append(f"{path}: [gains]: name at least one gain to tune with its range")
        graw = {}
    known = {g.name for g in cls.GAINS} if cls else set()
    for name, v in graw.items():
        if cls is not None and name not in known:
            import difflib

            near = difflib.get_close_matches(name, sorted(known), n=3)
            P.append(f"{path}: gains.{name}: not a gain of {cname}" + (f" (did you mean {', '.join(near)}?)"
                                                                         if near else ""))
            continue
        g = _gain(name, v, path, P)
        if g is not None:
            gains.append(g)
    free = {g.name for g in gains if not g.same_as}
    for g in gains:
        if g.same_as and g.same_as not in free:
            P.append(f"{path}: gains.{g.name}: same_as = {g.same_as!r} is not a tuned gain with a range")
    gains.sort(key=lambda g: g.same_as is not None)   # sources first
    return gains


def _table(raw: dict, name: str, keys, path, P: list[str]) -> dict:
    """The sub-table ``[name]`` (empty when absent), its unknown keys reported."""
    s = raw.get(name, {})
    if not isinstance(s, dict):
        P.append(f"{path}: [{name}] must be a table")
        return {}
    for k in sorted(set(s) - keys):
        P.append(f"{path}: {name}.{k}: unknown key; expected one of {', '.join(sorted(keys))}")
    return s


def _check_sampler(s: dict, path, P: list[str]) -> str:
    kind = s.get("kind", "tpe")
    if kind not in SAMPLERS:
        P.append(f"{path}: sampler.kind = {kind!r}: one of {', '.join(SAMPLERS)}")
    for k, default in (("seed", 1), ("startup_trials", 10)):
        if not isinstance(s.get(k, default), int) or s.get(k, default) < 0:
            P.append(f"{path}: sampler.{k}: a non-negative integer is needed")
    if not isinstance(s.get("pruning", True), bool):
        P.append(f"{path}: sampler.pruning: must be true or false")
    return kind


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise TuningError([f"{path}: cannot read the tuning file ({e.strerror})"]) from None
    except tomllib.TOMLDecodeError as e:
        raise TuningError([f"{path}: not valid TOML ({e})"]) from None


def parse_tuning(path) -> Tuning:
    """Read and check a tuning file (not the scenarios: :func:`quadfmu.tune.study.resolve` does)."""
    from quadfmu.components import controller_classes

    path = Path(path).resolve()
    P: list[str] = []
    raw = _read_toml(path)
    for k in sorted(set(raw) - TOP_KEYS):
        P.append(f"{path}: {k}: unknown key; expected one of {', '.join(sorted(TOP_KEYS))}")
    ctrls = controller_classes()
    cname = raw.get("controller")
    cls = ctrls.get(cname) if isinstance(cname, str) else None
    if cls is None:
        P.append(f"{path}: controller = {cname!r}: not a controller; one of {', '.join(sorted(ctrls))}")
    trials = raw.get("trials", 100)
    if not isinstance(trials, int) or isinstance(trials, bool) or trials < 1:
        P.append(f"{path}: trials = {trials!r}: a positive integer is needed")
        trials = 1
    hand = {}
    if cls is not None:
        from controllers.common import load_gains

        hand = load_gains(cls.NAME)
    gains = _gains_section(raw, cls, cname, path, P)
    s = _table(raw, "sampler", SAMPLER_KEYS, path, P)
    kind = _check_sampler(s, path, P)
    o = _table(raw, "objective", OBJECTIVE_KEYS, path, P)
    for k in OBJECTIVE_KEYS & set(o):
        if not _num(o[k]) or o[k] < 0:
            P.append(f"{path}: objective.{k}: a number >= 0 is needed")
    training = _runset(raw.get("training"), "training", path, P)
    holdout = _runset(raw["holdout"], "holdout", path, P) if "holdout" in raw else None
    inst = raw.get("instance", "ctrl")
    if not isinstance(inst, str):
        P.append(f"{path}: instance: the controller's instance name (string)")
    if P:
        raise TuningError(P)
    return Tuning(path=path, name=str(raw.get("name", path.stem)), controller=cname, instance=inst,
                  trials=trials, gains=gains, training=training, holdout=holdout, sampler=kind,
                  sampler_seed=int(s.get("seed", 1)), startup_trials=int(s.get("startup_trials", 10)),
                  pruning=bool(s.get("pruning", True)),
                  chattering_weight=float(o.get("chattering_weight", 0.0)),
                  incomplete_penalty=float(o.get("incomplete_penalty", 10.0)),
                  description=str(raw.get("description", "")), hand_chosen=hand)
