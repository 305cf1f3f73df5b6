"""The multirate master: exact integer-tick scheduling of FMU instances.

See ``orchestrator/README.md`` for the semantics (timing diagram included).
In short, with integer ticks over the scenario's time base:

* a discrete instance with period P and phase p is stepped at
  ``start + p + k P < stop`` with ``doStep(t, P)``; its outputs after the step
  are valid at t and held until its next point;
* a continuous instance (``continuous = true``) is stepped from every point of
  the instances connected to it (and of its own rate, if any) to the next one,
  ``doStep(t, t_next - t)``, and last at each point; its outputs are the state
  at ``t_next`` afterwards and the state at start after initialization;
* Gauss-Seidel (default): due discrete instances in dataflow order, then
  continuous ones; each reads its inputs right before its step.  Jacobi: all
  due instances read their inputs first, then all step;
* a connection with delay d and jitter bound J delivers a value published at
  t_p at ``a = max(t_p + d + U(0, J), previous a)`` (seeded, never reordered);
  the consumer at t sees the latest value with ``a <= t`` (the producer's value
  after initialization if there is none yet).
"""
from __future__ import annotations

import datetime as _dt
import heapq
import math
import operator
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from .backends import FmuError, make_instance, package_versions, status_name
from .conditions import make_condition_function
from .fmufiles import sha256_file
from .model import Scenario
from .problems import ScenarioError
from .results import CsvWriter, load_run, write_json_atomic
from .scenario import load_scenario

_NEG_INF = float("-inf")
FAILURE_STATES = ("crashed", "failed", "error", "interrupted")


@dataclass
class RunResult:
    status: str                 # completed | stopped | <condition status, e.g. crashed> | failed | interrupted
    exit_code: int              # 0 completed / non-failure stop, 1 failed / crashed / interrupted
    t_end: float                # simulated time reached (s)
    message: str
    out_dir: Path
    wall_time: float
    info: dict = field(repr=False, default_factory=dict)   # the content of run.json

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    def load(self):
        """{instance: {"time": array, var: array}} (see results.load_run)."""
        return load_run(self.out_dir)


class _Stop(Exception):
    def __init__(self, status: str, tick: int | None, message: str, **extra):
        super().__init__(message)
        self.status, self.tick, self.message, self.extra = status, tick, message, extra


class _Ring:
    """Per-connection history of (arrival tick, value), arrivals non-decreasing."""

    __slots__ = ("q", "d", "jit", "rng", "buf", "k", "last")

    def __init__(self, delay_ticks: int, jitter_ticks: float, rng):
        self.q = deque()
        self.d = delay_ticks
        self.jit = jitter_ticks
        self.rng = rng
        self.buf = None
        self.k = 0
        self.last = _NEG_INF

    def publish(self, tick: int, value: float) -> None:
        a = tick + self.d
        if self.jit:
            k = self.k
            if self.buf is None or k >= 1024:
                self.buf = (self.rng.random(1024) * self.jit).tolist()
                k = 0
            a = a + self.buf[k]
            self.k = k + 1
            if a < self.last:
                a = self.last
        self.last = a
        self.q.append((a, value))

    def read(self, tick: int) -> float:
        q = self.q
        while len(q) > 1 and q[1][0] <= tick:
            q.popleft()
        return q[0][1]


class _Inst:
    __slots__ = ("name", "spec", "b", "rank", "continuous", "period", "h", "out_names", "out_index",
                 "in_names", "direct", "blocks", "rings", "pubs", "writer", "rec_n", "conds", "sources",
                 "steps", "first", "check")

    def __init__(self, name, spec, backend_obj):
        self.name = name
        self.spec = spec
        self.b = backend_obj
        self.continuous = spec.continuous
        self.out_names: list[str] = []
        self.out_index: dict[str, int] = {}
        self.in_names: list[str] = []
        self.direct: list = []      # (input index j, producer, output index i) of zero-delay connections
        self.blocks: list = []      # the same grouped: (j0, j1, producer backend, itemgetter) ...
        self.rings: list = []
        self.pubs: list = []
        self.writer = None
        self.rec_n = 0
        self.conds: list = []
        self.sources: list[tuple[int, int]] = []
        self.steps = 0
        self.check = True

    def need_output(self, var: str) -> int:
        i = self.out_index.get(var)
        if i is None:
            i = self.out_index[var] = len(self.out_names)
            self.out_names.append(var)
        return i

    def next_point(self, t: int, stop: int) -> int:
        """Next communication point of a continuous instance after tick t."""
        best = stop
        for ph, per in self.sources:
            if t < ph:
                n = ph
            else:
                n = ph + per * ((t - ph) // per + 1)
            if n < best:
                best = n
        return best


def _direct_blocks(direct):
    """Split zero-delay inputs into blocks copied with one slice assignment
    (consecutive inputs j0..j1-1 from one producer, read with an itemgetter: a grouped
    connection's variables) and the remaining single copies.  Same values, same
    destination: only fewer Python-level iterations per step."""
    blocks, single, run = [], [], []

    def close():
        if len(run) > 1:
            blocks.append((run[0][0], run[-1][0] + 1, run[0][1], operator.itemgetter(*(i for _, _, i in run))))
        else:
            single.extend(run)
        run.clear()

    for j, B, i in sorted(direct, key=lambda x: x[0]):
        if run and (B is not run[-1][1] or j != run[-1][0] + 1):
            close()
        run.append((j, B, i))
    close()
    return single, blocks


class _Cond:
    __slots__ = ("spec", "fn", "args", "after")


def _now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def default_out_dir(scen: Scenario) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in scen.name) or "run"
    base = Path("runs") / f"{safe}-{stamp}"
    p, k = base, 1
    while p.exists():
        k += 1
        p = base.with_name(f"{base.name}-{k}")
    return p


def run_scenario(scenario_or_path, overrides: dict | None = None, out_dir=None, backend: str = "fmi",
                 progress: bool = False, progress_stream=None) -> RunResult:
    """Validate and run a scenario; write the run directory; return a RunResult.

    ``scenario_or_path``: a path to a TOML file, a dict, or a loaded Scenario.
    ``overrides``: {"plant.mass": 1.4, "seed": 3, "connections[sensor.u].delay": 0.01, ...}
    ``out_dir``: run directory (created; default ``runs/<name>-<timestamp>``).
    ``backend``: "fmi" (fmpy) or "python" (pythonfmu classes in process).
    Raises ScenarioError (nothing is instantiated) for bad input; FMU failures
    and stop conditions are reported in the result, not raised.  A
    KeyboardInterrupt finishes the run directory (status "interrupted") and
    is re-raised."""
    if backend not in ("fmi", "python"):
        raise ScenarioError([f"--backend {backend}: unknown backend; fix: use fmi or python"])
    if isinstance(scenario_or_path, Scenario):
        scen = scenario_or_path
        if overrides:
            raise ValueError("overrides apply when loading; pass a path or dict with overrides")
        if backend == "python":
            for name, inst in scen.instances.items():
                if not inst.fmu.is_pythonfmu:
                    raise ScenarioError([f"instances.{name}.fmu: {inst.fmu.path.name} is not a pythonfmu "
                                         "FMU; fix: use --backend fmi"])
    else:
        scen = load_scenario(scenario_or_path, overrides, check_backend=backend)
    out = Path(out_dir) if out_dir is not None else default_out_dir(scen)
    out.mkdir(parents=True, exist_ok=True)
    return _Runner(scen, out, backend, progress, progress_stream).run()


class _Runner:
    def __init__(self, scen: Scenario, out: Path, backend: str, progress: bool, progress_stream):
        self.scen, self.out, self.backend = scen, out, backend
        self.progress, self.progress_stream = progress, progress_stream
        self.insts: dict[str, _Inst] = {}
        self.writers: list[CsvWriter] = []
        self.info: dict = {}
        self.tick = None
        self.timing: dict = {}

    # ------------------------------------------------------------------ run.json
    def _base_info(self) -> dict:
        scen = self.scen
        tb = scen.timebase
        inst_info = {}
        for name, spec in scen.instances.items():
            f = spec.fmu
            inst_info[name] = {
                "fmu": str(f.path), "sha256": sha256_file(f.path), "guid": f.guid,
                "fmi_version": f.fmi_version, "model_name": f.model_name,
                "generation_tool": f.generation_tool, "continuous": spec.continuous,
                "rate_hz": str(1 / spec.period) if spec.period else None,
                "period_s": str(spec.period) if spec.period else None,
                "phase_s": str(spec.phase), "parameters": dict(spec.parameters),
                "recorded": list(spec.record),
                "units": [f.variables[v].unit for v in spec.record],
                "csv": f"{name}.csv" if spec.record else None, "steps": 0,
            }
        return {
            "format": "quadfmu-orchestrator-run/1",
            "name": scen.name, "description": scen.description,
            "scenario_file": str(scen.path.resolve()) if scen.path else None,
            "scenario": scen.to_dict(), "overrides": {k: v for k, v in scen.overrides.items()},
            "backend": self.backend, "algorithm": scen.algorithm, "seed": scen.seed,
            "start": float(scen.start), "stop": float(scen.stop),
            "timebase": {"ticks_per_second": tb.ticks_per_second},
            "step_size_convention": "t = tick/ticks_per_second rounded once; h = (next_tick - tick)/ticks_per_second rounded once",
            "order": list(scen.order) + [n for n, i in scen.instances.items() if i.continuous],
            "instances": inst_info,
            "connections": [{"from": f"{c.src}.{c.src_var}", "to": f"{c.dst}.{c.dst_var}",
                             "delay_s": str(c.delay), "jitter_s": str(c.jitter)} for c in scen.connections],
            "stop_when": [{"expr": c.expr, "after": str(c.after), "status": c.status, "message": c.message}
                          for c in scen.stop_when],
            "meta": scen.meta,
            "versions": package_versions(),
            "started_at": _now_iso(), "finished_at": None, "wall_time_s": None,
            "simulated_s": 0.0, "real_time_factor": None,
            "status": {"state": "running"},
            "exit_code": None,
        }

    # ------------------------------------------------------------------ setup
    def _plan(self):
        scen = self.scen
        tb = scen.timebase
        base = tb.ticks_per_second
        S, E = tb.ticks(scen.start), tb.ticks(scen.stop)
        self.S, self.E, self.base = S, E, base
        import numpy as np

        ranks = {n: r for r, n in enumerate(scen.order)}
        for name, spec in scen.instances.items():
            if spec.continuous:
                ranks[name] = len(ranks)
        # output lists: recorded first, in the scenario's order
        for name, spec in scen.instances.items():
            I = _Inst(name, spec, None)
            I.rank = ranks[name]
            I.period = spec.period_ticks
            I.h = spec.period_ticks / base if spec.period_ticks else 0.0
            for v in spec.record:
                I.need_output(v)
            I.rec_n = len(spec.record)
            self.insts[name] = I
        gs = scen.algorithm == "gauss-seidel"
        self.conn_modes = []
        for c in scen.connections:
            P, C = self.insts[c.src], self.insts[c.dst]
            i = P.need_output(c.src_var)
            j = len(C.in_names)
            C.in_names.append(c.dst_var)
            d_ticks = tb.ticks(c.delay)
            use_ring = d_ticks > 0 or c.jitter > 0 or (gs and P.continuous and C.continuous)
            if use_ring:
                rng = np.random.default_rng([scen.seed, c.index]) if c.jitter > 0 else None
                ring = _Ring(d_ticks, float(c.jitter * base), rng)
                C.rings.append((j, ring))
                P.pubs.append((ring, i))
                self.conn_modes.append("history")
            else:
                C.direct.append((j, P, i))   # P replaced by its backend object at setup
                self.conn_modes.append("direct")
        # continuous groups and their communication grids
        cont = [n for n, i in self.insts.items() if i.continuous]
        group = {n: {n} for n in cont}
        for c in scen.connections:
            if c.src in group and c.dst in group and group[c.src] is not group[c.dst]:
                merged = group[c.src] | group[c.dst]
                for n in merged:
                    group[n] = merged
        for n in cont:
            srcs = set()
            for m in group[n]:
                I = self.insts[m]
                if I.period:
                    srcs.add((S + I.spec.phase_ticks, I.period))
                for c in scen.connections:
                    if m not in (c.src, c.dst):
                        continue
                    other = c.dst if c.src == m else c.src
                    O = self.insts[other]
                    if O.continuous:
                        continue
                    ph = S + O.spec.phase_ticks
                    d = tb.ticks(c.delay)
                    if d == 0:
                        srcs.add((ph, O.period))
                    else:
                        # delayed samples: X's state exactly at t - d (X -> consumer), or X
                        # steps when a delayed value arrives (producer -> X)
                        srcs.add((ph - d, O.period) if c.src == m else (ph + d, O.period))
            self.insts[n].sources = sorted(srcs)
        # stop conditions
        self.conds = []
        for sc in scen.stop_when:
            backs = []
            src = sc.code
            header, body = src.split(":", 1)
            arg_names = []
            for k, (iname, var) in reversed(list(enumerate(sc.refs))):
                I = self.insts[iname]
                idx = I.need_output(var)
                body = body.replace(f"_a{k}", f"_b{iname}.vals[{idx}]")
                if iname not in arg_names:
                    arg_names.insert(0, iname)
            fn = make_condition_function(f"lambda {', '.join('_b' + a for a in arg_names)}:{body}")
            cond = _Cond()
            cond.spec, cond.fn, cond.after = sc, fn, math.ceil(sc.after * base)
            cond.args = arg_names
            self.conds.append(cond)
            for iname in arg_names:
                self.insts[iname].conds.append(cond)

    def _setup_instances(self):
        t0 = self.S / self.base
        for name, I in self.insts.items():
            I.b = make_instance(self.backend, name, I.spec.fmu)
            I.b.setup(t0, I.spec.parameters)
            if I.b.n_errors:
                # an FMU that logs an error during initialization but returns OK (pythonfmu
                # cannot fail exitInitializationMode) would only fail at its first step
                raise _Stop("failed", self.S, f"{name}: logged an error during initialization: "
                            + (I.b.log[-1] if I.b.log else ""), instance=name, fmi_status="OK",
                            call="initialization (error logged)")
            vars_ = I.spec.fmu.variables
            I.b.configure([vars_[v].vr for v in I.in_names], [vars_[v].vr for v in I.out_names])
        for cond in self.conds:
            cond.args = tuple(self.insts[a].b for a in cond.args)
        for I in self.insts.values():
            I.direct, I.blocks = _direct_blocks([(j, P.b, i) for j, P, i in I.direct])
        # writers
        for name, I in self.insts.items():
            if I.spec.record:
                units = [I.spec.fmu.variables[v].unit for v in I.spec.record]
                I.writer = CsvWriter(self.out / f"{name}.csv", list(I.spec.record), units)
                self.writers.append(I.writer)
        # initial outputs
        for name, I in self.insts.items():
            st = I.b.read()
            if st > 1:
                raise _Stop("failed", self.S, f"{name}: {I.b.failed_call} returned {status_name(st)} "
                            "after initialization", instance=name, fmi_status=status_name(st),
                            call=I.b.failed_call)
        for I in self.insts.values():
            for ring, i in I.pubs:
                ring.q.append((_NEG_INF, I.b.vals[i]))
            if I.continuous and I.writer is not None:
                v = I.b.vals
                I.writer.write(t0, v if I.rec_n == len(v) else v[:I.rec_n])

    # ------------------------------------------------------------------ main loop
    def _loop(self):
        S, E, base = self.S, self.E, self.base
        jacobi = self.scen.algorithm == "jacobi"
        heap = []
        for I in self.insts.values():
            first = S if I.continuous else S + I.spec.phase_ticks
            if first < E:
                heap.append((first, I.rank, I))
        heapq.heapify(heap)
        heappop, heappush = heapq.heappop, heapq.heappush
        writers = self.writers
        bar = None
        if self.progress:
            from .progress import ProgressBar
            bar = ProgressBar(float(self.scen.start), float(self.scen.stop), stream=self.progress_stream,
                              label=self.scen.name)
        perf = time.perf_counter
        last_flush = perf()
        npts = 0
        due = []
        t_text_tick, t_text = None, ""
        self.t_reached = S
        while heap:
            t = heap[0][0]
            if t >= E:
                break
            tf = t / base
            self.tick = t
            due.clear()
            while heap and heap[0][0] == t:
                due.append(heappop(heap)[2])
            if jacobi:
                for I in due:
                    buf = I.b.in_buf
                    for j0, j1, B, g in I.blocks:
                        buf[j0:j1] = g(B.vals)
                    for j, B, i in I.direct:
                        buf[j] = B.vals[i]
                    for j, ring in I.rings:
                        buf[j] = ring.read(t)
            for I in due:
                b = I.b
                if not jacobi:
                    buf = b.in_buf
                    for j0, j1, B, g in I.blocks:
                        buf[j0:j1] = g(B.vals)
                    for j, B, i in I.direct:
                        buf[j] = B.vals[i]
                    for j, ring in I.rings:
                        buf[j] = ring.read(t)
                if I.continuous:
                    nt = I.next_point(t, E)
                    st = b.step(tf, (nt - t) / base)
                    tv = nt
                else:
                    nt = t + I.period
                    st = b.step(tf, I.h)
                    tv = t
                if st > 1:
                    self._fail_step(I, t, st)
                I.steps += 1
                vals = b.vals
                s = sum(vals)
                if s - s != 0.0:
                    self._fail_nonfinite(I, t, tv)
                for ring, i in I.pubs:
                    ring.publish(tv, vals[i])
                if I.writer is not None:
                    if tv != t_text_tick:   # the time of a point is formatted once
                        t_text_tick, t_text = tv, repr(tv / base)
                    I.writer.write(t_text, vals if I.rec_n == len(vals) else vals[:I.rec_n])
                if tv > self.t_reached:
                    self.t_reached = tv
                for cond in I.conds:
                    if tv >= cond.after and cond.fn(*cond.args):
                        self._condition(cond, tv)
                if nt < E:
                    heappush(heap, (nt, I.rank, I))
            npts += 1
            if npts & 255 == 0:
                now = perf()
                if bar is not None:
                    bar.update(self.t_reached / base)
                if now - last_flush > 1.0:
                    for w in writers:
                        w.flush()
                    last_flush = now
        self.t_reached = E   # all points before stop are done; continuous instances are at stop
        if bar is not None:
            bar.close(self.t_reached / base)

    def _fail_step(self, I: _Inst, t: int, st: int):
        b = I.b
        raise _Stop("failed", t, f"{I.name}: {b.failed_call} at t={t / self.base!r} s returned "
                    f"{status_name(st)}", instance=I.name, fmi_status=status_name(st), call=b.failed_call)

    def _fail_nonfinite(self, I: _Inst, t: int, tv: int):
        bad = [n for n, v in zip(I.out_names, I.b.vals) if not math.isfinite(v)]
        raise _Stop("failed", tv, f"{I.name}: non-finite output {', '.join(bad)} after the step at "
                    f"t={t / self.base!r} s", instance=I.name, fmi_status="OK", call="non-finite output",
                    variables=bad)

    def _condition(self, cond: _Cond, tv: int):
        sc = cond.spec
        msg = f"stop condition {sc.expr!r} true at t={tv / self.base!r} s"
        if sc.message:
            msg += f": {sc.message}"
        raise _Stop(sc.status, tv, msg, condition={"index": sc.index, "expr": sc.expr,
                                                   "status": sc.status, "message": sc.message})

    # ------------------------------------------------------------------ run
    def run(self) -> RunResult:
        scen = self.scen
        wall0 = time.perf_counter()
        self.t_reached = None
        status = {"state": "running"}
        interrupted = False
        try:
            self._plan()
            self.info = self._base_info()
            write_json_atomic(self.out / "run.json", self.info)
            try:
                t_setup = time.perf_counter()
                self._setup_instances()
                t_loop = time.perf_counter()
                self.timing["setup_s"] = t_loop - t_setup
                self._loop()
                self.timing["loop_s"] = time.perf_counter() - t_loop
                status = {"state": "completed", "t": float(scen.stop),
                          "message": f"completed at t={float(scen.stop)!r} s"}
            except _Stop as s:
                status = {"state": s.status, "t": (s.tick / self.base) if s.tick is not None else None,
                          "message": s.message}
                status.update(s.extra)
            except FmuError as e:
                t = (self.tick if self.tick is not None else self.S) / self.base
                status = {"state": "failed", "t": t, "message": f"{e} at t={t!r} s",
                          "instance": e.instance, "fmi_status": status_name(e.status), "call": e.call}
            except KeyboardInterrupt:
                interrupted = True
                t = (self.t_reached or self.S) / self.base
                status = {"state": "interrupted", "t": t, "message": f"interrupted (Ctrl-C) at t={t!r} s"}
            except Exception as e:  # noqa: BLE001 - orchestrator bug or unexpected error: still finish
                import traceback
                t = (self.tick if self.tick is not None else self.S) / self.base
                status = {"state": "failed", "t": t, "message": f"internal error at t={t!r} s: {e!r}",
                          "traceback": traceback.format_exc()}
        finally:
            for I in self.insts.values():
                if I.b is not None:
                    if status.get("instance") == I.name:
                        status["log"] = list(I.b.log)
                    try:
                        I.b.close()
                    except BaseException:  # noqa: BLE001 - keep closing the others
                        pass
            for w in self.writers:
                try:
                    w.close()
                except Exception:  # noqa: BLE001
                    pass
            wall = time.perf_counter() - wall0
            state = status.get("state", "failed")
            if state == "running":
                state = status["state"] = "failed"
            # a custom stop status (e.g. "landed", "stopped") is not a failure
            exit_code = 1 if state in FAILURE_STATES else 0
            t_end = status.get("t")
            if t_end is None:
                t_end = float(scen.start)
            if self.info:
                sim = t_end - float(scen.start)
                self.info.update({
                    "finished_at": _now_iso(), "wall_time_s": wall, "simulated_s": sim,
                    "real_time_factor": (sim / wall) if wall > 0 else None,
                    "status": status, "exit_code": exit_code, "timing": dict(self.timing),
                })
                for name, I in self.insts.items():
                    self.info["instances"][name]["steps"] = I.steps
                    self.info["instances"][name]["rows"] = I.writer.rows if I.writer else 0
                for k, mode in enumerate(getattr(self, "conn_modes", [])):
                    self.info["connections"][k]["transfer"] = mode
                try:
                    write_json_atomic(self.out / "run.json", self.info)
                except Exception:  # noqa: BLE001
                    pass
        result = RunResult(status=state, exit_code=exit_code, t_end=t_end, message=status.get("message", ""),
                           out_dir=self.out, wall_time=wall, info=self.info)
        if interrupted:
            raise KeyboardInterrupt
        return result


def summary_text(result: RunResult, extra: str | None = None) -> str:
    """One paragraph: status, simulated and wall time, real-time factor, where the results are."""
    info = result.info or {}
    st = info.get("status", {})
    sim = info.get("simulated_s") or 0.0
    rtf = info.get("real_time_factor")
    parts = [f"Run {info.get('name', '')!r} ({info.get('backend')}, {info.get('algorithm')}, seed "
             f"{info.get('seed')}): {result.status.upper()}: {result.message}."]
    parts.append(f"Simulated {sim:.3f} s in {result.wall_time:.2f} s wall"
                 + (f" ({rtf:.1f}x real time)." if rtf else "."))
    if st.get("log"):
        parts.append("Last log lines of " + str(st.get("instance")) + ": " + " | ".join(st["log"][-5:]) + ".")
    if extra:
        parts.append(extra.strip())
    parts.append(f"Results in {result.out_dir}.")
    return " ".join(parts)


__all__ = ["RunResult", "run_scenario", "summary_text", "ScenarioError"]
