"""Link models: what a connection does to each sample sent along it (the reference of the C twin).

A connection's link model (``LinkParams``, validated by :func:`validate_link`) turns the tick
at which the producer sends a sample into its arrival tick (a float) or ``None`` (lost):
a fixed ``delay`` (exact ticks), uniform ``jitter``, a random delay (``delay_dist`` normal,
lognormal or a recorded trace), spikes, Bernoulli or Gilbert-Elliott loss.  The ordering rule
(``order``) and the hold of the last value are in ``links.Ring``.  Semantics: orchestrator/README.md,
"Link models"; the C twin: ``orchestrator/cexec/linkmodel.c`` (``tests/orchestrator/test_linkmodel_c.py``
compares the two bit for bit).

The stream.  Every draw of connection ``i`` comes from one generator: numpy's PCG64 seeded
``[seed, i]`` (``numpy.random.default_rng``), read as doubles ``(next_uint64 >> 11) * 2**-53``
in [0, 1) (numpy's ``Generator.random``), so a connection with jitter alone draws exactly what
it drew before the link models existed.  :func:`initial_state` gives the generator's 128-bit
state and increment, which is all the C side needs.  Draws, in this order:

* once, before the first sample: ``delay_dist = "trace"``: u -> offset ``floor(u * n)``;
* per sent sample (a lost one included, so the stream does not depend on the outcomes):
  1. ``jitter > 0``: u -> ``u * jitter`` (in ticks);
  2. ``delay_dist`` normal / lognormal: u1, u2 -> ``z = sqrt(-2 log(1 - u1)) cos(2 pi u2)``
     (Box-Muller, its cosine half); normal: ``max(0, mean + std z)``; lognormal:
     ``median exp(sigma z)``; trace: ``trace[(offset + k) mod n]`` for the k-th sample (no draw);
  3. ``spike_p > 0``: outside a spike u -> a spike starts when ``u < spike_p``, then u2 -> its
     length ``1 + floor(log(1 - u2) / log(1 - 1 / spike_len))`` samples (1 when spike_len = 1);
     inside a spike no draw; each sample of a spike gets ``spike_delay`` more;
  4. loss: Bernoulli (``loss > 0``): u, lost when ``u < loss``; Gilbert-Elliott: u, lost when
     ``u < loss_bad`` (bad state) or ``u < loss_good`` (good state), then u2, the transition for
     the next sample: good -> bad when ``u2 < p_gb``, bad -> good when ``u2 < p_bg`` (it starts
     good).

Arrival (ticks, float): ``((tick + delay) + jitter) + (random delay + spike) * ticks_per_second``,
each term added only where its model is on; the operations and their order are the C twin's.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

TWO_PI = 6.283185307179586
DISTS = ("normal", "lognormal", "trace")
LOSS_MODELS = ("bernoulli", "gilbert-elliott")
ORDERS = ("latest", "fifo")
# keys of a connection that make a link model (beside delay and jitter)
LINK_KEYS = ("loss", "loss_model", "p_gb", "p_bg", "loss_good", "loss_bad", "delay_dist",
             "delay_mean", "delay_std", "delay_median", "delay_sigma", "delay_trace",
             "spike_p", "spike_delay", "spike_len", "order", "age_to", "preset")
PRESET_KEYS = set(LINK_KEYS) - {"age_to", "preset"} | {"delay", "jitter"}


@dataclass
class LinkParams:
    """A connection's validated link model (every value a float, delays in seconds)."""
    loss: float = 0.0
    loss_model: str = "bernoulli"
    p_gb: float = 0.0
    p_bg: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0
    delay_dist: str | None = None
    delay_mean: float = 0.0
    delay_std: float = 0.0
    delay_median: float = 0.0
    delay_sigma: float = 0.0
    trace: tuple = ()
    trace_file: str | None = None
    spike_p: float = 0.0
    spike_delay: float = 0.0
    spike_len: float = 1.0
    order: str = "latest"
    age_to: tuple | None = None          # (instance, input)
    source: dict = field(default_factory=dict)   # the keys as given (run.json)

    @property
    def random(self) -> bool:
        """Whether it draws anything (jitter aside)."""
        return bool(self.delay_dist or self.spike_p > 0 or self.loss > 0
                    or self.loss_model == "gilbert-elliott")

    def stationary_loss(self) -> float:
        """Gilbert-Elliott: the long-run loss rate (pi_bad = p_gb / (p_gb + p_bg))."""
        if self.loss_model != "gilbert-elliott":
            return self.loss
        s = self.p_gb + self.p_bg
        pb = self.p_gb / s if s > 0 else 0.0
        return pb * self.loss_bad + (1 - pb) * self.loss_good


def initial_state(seed: int, index: int) -> tuple[int, int]:
    """(state, inc): the 128-bit PCG64 state of connection ``index``'s generator, before any draw."""
    import numpy as np
    s = np.random.default_rng([seed, index]).bit_generator.state["state"]
    return int(s["state"]), int(s["inc"])


class Stream:
    """The connection's uniform doubles in [0, 1), drawn 1024 at a time (the same sequence)."""

    __slots__ = ("rng", "buf", "k", "seed", "index", "blocks")

    def __init__(self, seed: int, index: int):
        import numpy as np
        self.rng = np.random.default_rng([seed, index])
        self.seed, self.index = seed, index
        self.buf = None
        self.k = 1024
        self.blocks = 0       # blocks of 1024 drawn

    def u(self) -> float:
        k = self.k
        if k >= 1024:
            self.buf = self.rng.random(1024).tolist()
            self.blocks += 1
            k = 0
        self.k = k + 1
        return self.buf[k]

    def used(self) -> int:
        """How many doubles have been used."""
        return (self.blocks - 1) * 1024 + self.k if self.blocks else 0

    def state_now(self) -> tuple[int, int]:
        """(state, inc): the 128-bit PCG64 state after the doubles used (the next one is the C
        side's first), for a C executor taking over mid-run."""
        import numpy as np
        g = np.random.PCG64()
        g.state = np.random.default_rng([self.seed, self.index]).bit_generator.state
        g.advance(self.used())
        s = g.state["state"]
        return int(s["state"]), int(s["inc"])


class Arrivals:
    """The per-sample part of a link model: ``arrival(tick)`` -> arrival tick, or None (lost)."""

    __slots__ = ("d", "jit", "base", "u", "s", "p", "dist", "has_extra", "trace", "tpos", "spike_left",
                 "log1mp", "bad", "ge", "arrival")

    def __init__(self, delay_ticks: int, jitter_ticks: float, p: LinkParams | None, base: int, stream: Stream):
        self.d, self.jit, self.base, self.u, self.s = delay_ticks, jitter_ticks, base, stream.u, stream
        p = p or LinkParams()
        self.p = p
        self.dist = p.delay_dist
        self.has_extra = bool(p.delay_dist or p.spike_p > 0)
        self.trace = p.trace
        self.tpos = 0
        if self.dist == "trace":
            self.tpos = math.floor(self.u() * len(p.trace))
        self.spike_left = 0
        self.log1mp = math.log(1.0 - 1.0 / p.spike_len) if p.spike_len > 1.0 else 0.0
        self.bad = False
        self.ge = p.loss_model == "gilbert-elliott"
        # jitter alone (the shipped scenarios' links): the same operations without the model's tests
        self.arrival = self._model if p.random else self._jitter

    def _jitter(self, tick: int):
        s = self.s            # Stream.u inline (the hot path of every jittered connection)
        k = s.k
        if k >= 1024:
            s.buf = s.rng.random(1024).tolist()
            s.blocks += 1
            k = 0
        s.k = k + 1
        return tick + self.d + s.buf[k] * self.jit

    def _model(self, tick: int):
        p, u = self.p, self.u
        a = tick + self.d
        if self.jit:
            a = a + u() * self.jit
        extra = 0.0
        dist = self.dist
        if dist is not None:
            if dist == "trace":
                extra = self.trace[self.tpos]
                self.tpos += 1
                if self.tpos == len(self.trace):
                    self.tpos = 0
            else:
                u1 = u()
                u2 = u()
                z = math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(TWO_PI * u2)
                if dist == "normal":
                    extra = p.delay_mean + p.delay_std * z
                    if extra < 0.0:
                        extra = 0.0
                else:
                    extra = p.delay_median * math.exp(p.delay_sigma * z)
        if p.spike_p > 0.0:
            if self.spike_left == 0 and u() < p.spike_p:
                u2 = u()
                self.spike_left = 1 if self.log1mp == 0.0 else 1 + math.floor(math.log(1.0 - u2) / self.log1mp)
            if self.spike_left > 0:
                extra = extra + p.spike_delay
                self.spike_left -= 1
        if self.has_extra:
            a = a + extra * self.base
        if self.ge:
            lost = u() < (p.loss_bad if self.bad else p.loss_good)
            if self.bad:
                if u() < p.p_bg:
                    self.bad = False
            elif u() < p.p_gb:
                self.bad = True
            if lost:
                return None
        elif p.loss > 0.0 and u() < p.loss:
            return None
        return a


# --------------------------------------------------------------------------- validation

def _num(P, keys, c, key, ov, lo=None, hi=None, lo_open=False, what="a number"):
    v = c[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        P.add(keys + (key,), f"{key} = {v!r} is not a finite number", f"write {what}", override=ov)
        return None
    v = float(v)
    if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
        P.add(keys + (key,), f"{key} = {v!r} is out of range", f"use {what}", override=ov)
        return None
    return v


def read_preset(keys, c: dict, base_dir: Path, P, ovf) -> dict:
    """The connection ``c`` with its ``preset`` file's keys filled in.  A preset written in the
    scenario file is completed and overridden by the keys beside it; a preset given by ``--set``
    replaces the file's link keys (``delay`` and ``jitter`` included); a key given by ``--set``
    always wins.  ``ovf(key)``: the ``--set`` key that gave ``key``, or None."""
    ov = ovf("preset")
    name = c["preset"]
    if not isinstance(name, str):
        P.add(keys + ("preset",), f"preset = {name!r} is not a file name", "write e.g. preset = \"links/wifi.toml\"",
              override=ov)
        return c
    path = _resolve(name, base_dir)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        P.add(keys + ("preset",), f"cannot read the preset {str(path)!r} ({e.strerror})",
              "name a link preset file, relative to the scenario file (e.g. links/wifi.toml)", override=ov)
        return c
    except tomllib.TOMLDecodeError as e:
        P.add(keys + ("preset",), f"the preset {str(path)!r} is not TOML: {e}", "correct its syntax", override=ov)
        return c
    bad = sorted(set(data) - PRESET_KEYS)
    if bad:
        P.add(keys + ("preset",), f"the preset {str(path)!r} has unknown keys {', '.join(bad)}",
              f"use only {', '.join(sorted(PRESET_KEYS))}", override=ov)
        return c
    own = {k: v for k, v in c.items() if k != "preset" and (ov is None or k not in PRESET_KEYS or ovf(k))}
    return {**data, **own}


def _resolve(name: str, base_dir: Path) -> Path:
    from .paths import project_root
    p = Path(name).expanduser()
    if p.is_absolute():
        return p
    for cand in (base_dir / p, (project_root(base_dir.resolve()) or base_dir) / p):
        if cand.exists():
            return cand
    return base_dir / p


def read_trace(path: Path) -> tuple[tuple | None, str | None]:
    """(delays, None) or (None, the problem) of a trace file: one delay in seconds per line."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        return None, f"cannot read the trace file {str(path)!r} ({getattr(e, 'strerror', None) or e})"
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s:
            continue
        try:
            v = float(s)
        except ValueError:
            return None, f"{path}:{n}: {s[:40]!r} is not a number"
        if not math.isfinite(v) or v < 0:
            return None, f"{path}:{n}: delay {s!r} is negative or not finite"
        out.append(v)
    if not out:
        return None, f"the trace file {str(path)!r} holds no delay"
    return tuple(out), None


def _validate_loss(p: LinkParams, keys: tuple, c: dict, P, ovf) -> None:
    """loss_model, the probabilities (loss, Gilbert-Elliott's four, spike_p) and their combinations."""
    if "loss_model" in c:
        if c["loss_model"] not in LOSS_MODELS:
            P.add(keys + ("loss_model",), f"unknown loss_model {c['loss_model']!r}",
                  f"use one of {', '.join(LOSS_MODELS)}", override=ovf("loss_model"))
        else:
            p.loss_model = c["loss_model"]
    ge_keys = ("p_gb", "p_bg", "loss_good", "loss_bad")
    for k in ("loss",) + ge_keys + ("spike_p",):
        if k in c:
            v = _num(P, keys, c, k, ovf(k), 0.0, 1.0, what="a probability in [0, 1]")
            if v is not None:
                setattr(p, k, v)
    if p.loss_model == "gilbert-elliott" and "loss" in c:
        P.add(keys + ("loss",), "loss with loss_model = \"gilbert-elliott\"",
              "give the per-state loss as loss_good / loss_bad instead", override=ovf("loss"))
    if p.loss_model != "gilbert-elliott":
        for k in ge_keys:
            if k in c:
                P.add(keys + (k,), f"{k} without loss_model = \"gilbert-elliott\"",
                      "add loss_model = \"gilbert-elliott\" or remove the key", override=ovf(k))


def _validate_delay(p: LinkParams, keys: tuple, c: dict, base_dir: Path, P, ovf) -> None:
    """delay_dist and the keys of each distribution (a trace file read and checked)."""
    dist_keys = {"normal": ("delay_mean", "delay_std"), "lognormal": ("delay_median", "delay_sigma"),
                 "trace": ("delay_trace",)}
    dist = c.get("delay_dist")
    if "delay_dist" in c and dist not in DISTS:
        P.add(keys + ("delay_dist",), f"unknown delay_dist {dist!r}", f"use one of {', '.join(DISTS)}",
              override=ovf("delay_dist"))
        dist = None
    elif dist is not None:
        p.delay_dist = dist
    for d, ks in dist_keys.items():
        for k in ks:
            if k in c and d != dist and not ("delay_dist" in c and dist is None):
                P.add(keys + (k,), f"{k} belongs to delay_dist = \"{d}\"",
                      f"set delay_dist = \"{d}\" or remove {k}", override=ovf(k))
    if dist in ("normal", "lognormal"):
        for k in dist_keys[dist]:
            if k not in c:
                P.add(keys + (k,), f"delay_dist = \"{dist}\" needs {k}", f"add {k} = ... (seconds)",
                      override=ovf("delay_dist"))
                continue
            pos = k == "delay_median"
            v = _num(P, keys, c, k, ovf(k), 0.0, lo_open=pos,
                     what="a number > 0 (s)" if pos else "a number >= 0" + ("" if k == "delay_sigma" else " (s)"))
            if v is not None:
                setattr(p, k, v)
    if dist == "trace":
        name = c.get("delay_trace")
        if not isinstance(name, str):
            P.add(keys + ("delay_trace",), f"delay_dist = \"trace\" needs delay_trace = \"FILE.csv\" (got {name!r})",
                  "name a file of delays in seconds, one per line, relative to the scenario file",
                  override=ovf("delay_trace") or ovf("delay_dist"))
        else:
            path = _resolve(name, base_dir)
            tr, problem = read_trace(path)
            if problem:
                P.add(keys + ("delay_trace",), problem,
                      "give a file with one delay >= 0 in seconds per line", override=ovf("delay_trace"))
            else:
                p.trace, p.trace_file = tr, str(path)


def _validate_spikes_order_age(p: LinkParams, keys: tuple, c: dict, P, ovf) -> None:
    """spike_delay / spike_len, order and age_to."""
    for k, lo, what in (("spike_delay", 0.0, "a delay >= 0 (s)"), ("spike_len", 1.0, "a mean length >= 1 (samples)")):
        if k in c:
            v = _num(P, keys, c, k, ovf(k), lo, what=what)
            if v is not None:
                setattr(p, k, v)
    if p.spike_p > 0 and "spike_delay" not in c:
        P.add(keys + ("spike_p",), "spike_p without spike_delay", "add spike_delay = ... (s)", override=ovf("spike_p"))
    if "order" in c:
        if c["order"] not in ORDERS:
            P.add(keys + ("order",), f"unknown order {c['order']!r}", f"use one of {', '.join(ORDERS)}",
                  override=ovf("order"))
        else:
            p.order = c["order"]
    if "age_to" in c:
        a = c["age_to"]
        if not isinstance(a, str) or a.count(".") < 1:
            P.add(keys + ("age_to",), f"age_to = {a!r} is not INSTANCE.INPUT", "write e.g. age_to = \"ctrl.age\"",
                  override=ovf("age_to"))
        else:
            p.age_to = tuple(a.split(".", 1))


def validate_link(keys: tuple, c: dict, base_dir: Path, P, ovf) -> LinkParams | None:
    """The link model of connection ``c`` (already merged with its preset); None when it has
    none of the link keys (a plain delay / jitter connection) or a problem was added.
    ``ovf(key)`` is the ``--set`` key that gave ``key``, if any.  The problems come in the order of
    the keys' groups: loss, delay distribution, spikes, order, age_to."""
    given = {k: c[k] for k in LINK_KEYS if k in c and k != "preset"}
    if not given:
        return None
    n0 = len(P.items)
    p = LinkParams(source=dict(given))
    _validate_loss(p, keys, c, P, ovf)
    _validate_delay(p, keys, c, base_dir, P, ovf)
    _validate_spikes_order_age(p, keys, c, P, ovf)
    return p if len(P.items) == n0 else None


def c_state(model: "Arrivals | None", delay_ticks: int, base: int) -> dict:
    """A link's state now, for the C twin's ``lm_link_resume``: ``c_fields`` with the generator's
    state after the doubles used and the model's ``tpos``, ``spike_left``, ``bad``."""
    if model is None:
        return {**c_fields(None, delay_ticks, 0.0, base, 0, 0), "tpos": 0, "spike_left": 0, "bad": 0}
    f = c_fields(model.p, delay_ticks, model.jit, base, model.s.seed, model.s.index)
    state, inc = model.s.state_now()
    m64 = (1 << 64) - 1
    f.update(s_hi=state >> 64, s_lo=state & m64, i_hi=inc >> 64, i_lo=inc & m64,
             tpos=model.tpos, spike_left=model.spike_left, bad=int(model.bad))
    if not model.p.random:     # jitter alone: the C side draws nothing else
        f["random"] = 0
    return f


def c_fields(link: LinkParams | None, delay_ticks: int, jitter_ticks: float, base: int,
             seed: int, index: int) -> dict:
    """What the C twin (cexec/linkmodel.h) needs for one connection: the ``lm_params`` fields by
    name (the trace as a tuple, for the caller to keep alive) and the generator's initial state
    as 64-bit halves ``s_hi``, ``s_lo``, ``i_hi``, ``i_lo``."""
    p = link or LinkParams()
    state, inc = initial_state(seed, index)
    m64 = (1 << 64) - 1
    return {
        "delay_ticks": delay_ticks, "jitter_ticks": float(jitter_ticks), "ticks_per_second": float(base),
        "random": int(p.random), "loss_model": LOSS_MODELS.index(p.loss_model), "loss": p.loss,
        "p_gb": p.p_gb, "p_bg": p.p_bg, "loss_good": p.loss_good, "loss_bad": p.loss_bad,
        "dist": 0 if p.delay_dist is None else 1 + DISTS.index(p.delay_dist),
        "delay_mean": p.delay_mean, "delay_std": p.delay_std, "delay_median": p.delay_median,
        "delay_sigma": p.delay_sigma, "trace": p.trace, "trace_n": len(p.trace),
        "spike_p": p.spike_p, "spike_delay": p.spike_delay, "spike_len": p.spike_len,
        "order": ORDERS.index(p.order),
        "s_hi": state >> 64, "s_lo": state & m64, "i_hi": inc >> 64, "i_lo": inc & m64,
    }
