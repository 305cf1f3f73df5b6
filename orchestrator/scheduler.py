"""The multirate master: exact integer-tick scheduling of FMU instances.

See ``orchestrator/README.md`` for the semantics (timing diagram included).
In short, with integer ticks over the scenario's time base:

* a discrete instance with period P and phase p is stepped at
  ``start + p + k P < stop`` with ``doStep(t, P)`` (its setupExperiment start time is
  ``start + p``, its initial outputs held before); its outputs after the step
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
import errno
import time
import traceback
from pathlib import Path

from . import algorithms
from .backends import BACKENDS, FmuError, make_instance, status_name
from .links import direct_blocks
from .loop import Stop, master_loop
from .model import Scenario
from .observers import CsvRecorder, MemoryRecorder, ProgressObserver
from .options import RunOptions
from .plan import make_plan
from .problems import ScenarioError
from .results import write_json_atomic
from .runfolder import RunFolder, open_run_folder
from .runinfo import base_info, finish_info
from .scenario import load_scenario
from .signals import ENDINGS, Interrupted, RunInterrupted, deferred_signals, pending
from .summary import RunResult, summary_text

RECORDINGS = ("csv", "memory", "both")   # run_scenario's recording=
FAILURE_STATES = ("crashed", "failed", "error", "interrupted", "terminated")
# the exit code of a run that ends in one of these states (else 1 for a failure, 0)
EXIT_CODES = {state: code for state, code in ENDINGS.values()}
# errors of the results' filesystem: the run ends failed, saying so (not an internal error)
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}


def default_out_dir(scen: Scenario) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in scen.name) or "run"
    base = Path("runs") / f"{safe}-{stamp}"
    p, k = base, 1
    while p.exists():
        k += 1
        p = base.with_name(f"{base.name}-{k}")
    return p


def _rows_on_disk(out: Path, info: dict, name: str, counted: int) -> int:
    """The complete rows of instance ``name``'s CSV (lines after the header that end with a
    newline; a torn last line is not a row), for run.json after a write failed; ``counted``
    when the instance has no CSV."""
    csv = (info.get("instances", {}).get(name) or {}).get("csv")
    if not csv:
        return counted
    try:
        n = 0
        with open(out / csv, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                n += chunk.count(b"\n")
        return max(n - 1, 0)
    except OSError:
        return counted


_EXIT_INIT_CALLS = ("fmi2ExitInitializationMode", "fmi3ExitInitializationMode", "exit_initialization_mode")


def _refused_parameters(scen: Scenario, e: FmuError, status: dict) -> None:
    """An FMU that refuses to leave initialisation with parameters the scenario gave it: bad input
    (exit code 2), the FMU's own reason (which names the parameter) in the message."""
    inst = scen.instances.get(e.instance)
    if e.call not in _EXIT_INIT_CALLS or inst is None or not inst.parameters:
        return
    errors = [ln for ln in e.log if ln.startswith(("[Error]", "[Fatal]"))]
    why = errors[-1].split("] ", 1)[-1] if errors else ""
    status["bad_input"] = True
    status["message"] += (f": {why}" if why else "") + (
        f" (the FMU refused the scenario's parameters of {e.instance}: "
        f"{', '.join(sorted(inst.parameters))[:200]}; fix: correct the value)")


def run_scenario(scenario_or_path, overrides: dict | None = None, out_dir=None, backend: str = "fmi",
                 progress: bool = False, progress_stream=None, force: bool = False,
                 recording: str = "csv", options: RunOptions | None = None) -> RunResult:
    """Validate and run a scenario; write the run directory; return a RunResult.

    ``scenario_or_path``: a path to a TOML file, a dict, or a loaded Scenario.
    ``overrides``: {"plant.mass": 1.4, "seed": 3, "connections[sensor.u].delay": 0.01, ...}
    ``out_dir``: run directory (created; default ``runs/<name>-<timestamp>``); this run holds
    its lock (``runfolder``): a second run into it raises ScenarioError naming the holder, and a
    folder with an earlier run is refused unless ``force`` (then emptied first).
    ``backend``: a name of ``backends.BACKENDS``: "fmi" (fmpy) or "python" (pythonfmu
    classes in process).
    ``recording``: "csv" (``<instance>.csv`` files, ``RunResult.load()`` reads them), "memory"
    (no CSV: the recorded values stay in memory as ``RunResult.data``, the arrays ``load()``
    would read back; the folder holds run.json only) or "both" (the files and ``data``).
    ``options``: how the run is executed (``options.RunOptions``: the executor, the fast or
    reference paths; default ``RunOptions()``); the results are the same for every choice.
    Raises ScenarioError (nothing is instantiated) for bad input, a busy or unusable
    ``out_dir`` included; FMU failures and stop conditions are reported in the result, not
    raised.  SIGINT / SIGTERM during the run (main thread) end it after the current
    communication point: the run directory is finished (status "interrupted" / "terminated",
    exit code 130 / 143) and :class:`~orchestrator.signals.RunInterrupted` (a
    KeyboardInterrupt carrying the result) is raised once the signal handlers are restored."""
    if backend not in BACKENDS:
        raise ScenarioError([f"--backend {backend}: unknown backend; fix: use {' or '.join(BACKENDS)}"])
    if recording not in RECORDINGS:
        raise ValueError(f"recording={recording!r}: use one of {', '.join(RECORDINGS)}")
    if isinstance(scenario_or_path, Scenario):
        scen = scenario_or_path
        if overrides:
            raise ValueError("overrides apply when loading; pass a path or dict with overrides")
        problems = BACKENDS[backend].check(scen)
        if problems:
            raise ScenarioError([f"instances.{name}.fmu: {problem}; fix: {fix}" for name, problem, fix in problems])
    else:
        scen = load_scenario(scenario_or_path, overrides, check_backend=backend)
    out = Path(out_dir) if out_dir is not None else default_out_dir(scen)
    if pending():   # a signal while the command started (signals.command_signals): nothing is run
        raise Interrupted(pending())
    folder = open_run_folder(out, force=force)
    try:
        observers = []
        if progress:
            observers.append(ProgressObserver(float(scen.start), float(scen.stop), stream=progress_stream,
                                              label=scen.name))
        with deferred_signals() as flag:
            result = _Runner(scen, out, backend, observers, folder, flag, recording,
                             options if options is not None else RunOptions()).run()
    finally:
        folder.close()
    if flag.signum:
        raise RunInterrupted(result, flag.signum)
    return result


class PreparedRun:
    """A run set up but not stepped (:func:`prepared_run`): ``run`` has what the loop and the C
    executor's planner read (``insts``, ``conds``, ``S``, ``E``, ``base``, ``options``,
    ``algorithm``); ``close()`` frees its instances."""

    def __init__(self, runner):
        self.run = runner

    def close(self) -> None:
        for I in self.run.insts.values():
            if I.b is not None:
                I.b.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def prepared_run(scen: Scenario, options: RunOptions | None = None) -> PreparedRun:
    """``scen`` (loaded) set up as ``run_scenario`` sets it up before its first point (the fmi
    backend; instances instantiated and initialised, the links holding their first values,
    recording in memory), without a run folder and without stepping: for a tool that plans a
    run instead of running it (the container FMU's export hands it to
    ``cexec.planner.make_plan``).  Raises ``loop.Stop`` / ``FmuError`` as the setup does."""
    from .signals import StopFlag

    runner = _Runner(scen, Path("."), "fmi", [], None, StopFlag(), "memory",
                     options if options is not None else RunOptions())
    return runner.prepare()


class _Runner:
    """One run: plan, run.json, instances set up, the master loop, every exit path."""

    def __init__(self, scen: Scenario, out: Path, backend: str, observers: list, folder: RunFolder, signals,
                 recording: str = "csv", options: RunOptions | None = None):
        self.scen, self.out, self.backend = scen, out, backend
        self.options = options if options is not None else RunOptions()
        self.folder, self.signals = folder, signals   # signals: the StopFlag master_loop reads
        self.algorithm = algorithms.get(scen.algorithm)
        # the recorder (its row counts go into run.json); "both": the memory copy beside the CSVs
        self.memory = MemoryRecorder() if recording in ("memory", "both") else None
        self.recorder = CsvRecorder(out, memory=self.memory) if recording != "memory" else self.memory
        self.observers = [self.recorder, *([self.memory] if recording == "both" else []), *observers]
        self.recording = recording
        self.insts: dict = {}
        self.conn_modes: list[str] = []
        self.info: dict = {}
        self.tick = None
        self.t_reached = None
        self.executor: dict | None = None    # which loop ran the points, and why (master_loop)
        self.timing: dict = {}

    def prepare(self) -> PreparedRun:
        """Planned and set up, not stepped (:func:`prepared_run`); the instances freed on failure."""
        self._plan()
        prepared = PreparedRun(self)
        try:
            self._setup_instances()
        except BaseException:
            prepared.close()
            raise
        return prepared

    def _plan(self):
        plan = make_plan(self.scen, self.algorithm)
        self.S, self.E, self.base = plan.S, plan.E, plan.base
        self.insts, self.conds, self.conn_modes = plan.insts, plan.conds, plan.conn_modes

    # ------------------------------------------------------------------ setup
    def _setup_instances(self):
        for name, I in self.insts.items():
            # an instance's own time starts at its first communication point: the scenario's
            # start for a continuous one, start + phase for a discrete one (its initial
            # outputs are held until then); FMUs that check that doStep continues from the
            # start time (FMI 2.0 4.2.1, the Reference FMUs) would refuse a later first step
            t0 = (self.S + (0 if I.continuous else I.spec.phase_ticks)) / self.base
            I.b = make_instance(self.backend, name, I.spec.fmu, self.options)
            I.b.setup(t0, I.spec.parameters)
            if I.b.n_errors:
                # an FMU that logs an error during initialization but returns OK (pythonfmu
                # cannot fail exitInitializationMode) would only fail at its first step
                raise Stop("failed", self.S, f"{name}: logged an error during initialization: "
                           + (I.b.log[-1] if I.b.log else ""), instance=name, fmi_status="OK",
                           call="initialization (error logged)")
            vars_ = I.spec.fmu.variables
            ins, outs = [vars_[v] for v in I.in_names], [vars_[v] for v in I.out_names]
            I.b.configure([v.vr for v in ins], [v.vr for v in outs], [v.type for v in ins],
                          [v.type for v in outs], ins, outs)
        for cond in self.conds:
            cond.args = tuple(self.insts[a].b for a in cond.args)
        for I in self.insts.values():
            I.links = [(j, P.b, i) for j, P, i in I.direct]
            I.direct, I.blocks = direct_blocks(I.links)
        self._register_observers()
        # initial outputs
        for name, I in self.insts.items():
            st = I.b.read()
            if st > 1:
                raise Stop("failed", self.S, f"{name}: {I.b.failed_call} returned {status_name(st)} "
                           "after initialization", instance=name, fmi_status=status_name(st),
                           call=I.b.failed_call)
        for I in self.insts.values():
            for ring, i in I.pubs:
                ring.init(I.b.vals[i], self.S)
            if I.end and I.row is not None:
                I.row(t0, I.b.vals)

    def _register_observers(self):
        """Each observer registers its per-step row callback once per instance; an instance
        with several is handed one callable that calls them in turn."""
        for name, I in self.insts.items():
            rec = list(I.spec.record)
            units = [I.spec.fmu.variables[v].unit for v in rec]
            # the outputs come as C doubles (kept as bytes unless the options say otherwise)
            floats = getattr(I.b, "out_buf", None) is not None and self.options.binary_rows
            regs = [(o, o.register(name, rec, units, floats)) for o in self.observers]
            rows = [(o, r) for o, r in regs if r is not None]
            if len(rows) == 1:
                o, I.row = rows[0]
                sink = getattr(o, "sink", None)
                I.sink = sink(name) if sink is not None else None
                if I.sink is not None and I.sink.row != I.row:
                    I.sink = None
            elif rows:
                def row(t, values, rows=tuple(r for _, r in rows)):
                    for r in rows:
                        r(t, values)
                I.row = row

    # ------------------------------------------------------------------ run
    def run(self) -> RunResult:
        scen = self.scen
        wall0 = time.perf_counter()
        status = {"state": "running"}
        interrupted = False
        try:
            self._plan()
            self.info = base_info(scen, self.backend)
            self.info["process"] = self.folder.process   # who writes it: a dead writer is recognised
            if self.recording == "memory":   # no CSV files: the values went to the caller
                self.info["recording"] = "memory"
                for inst in self.info["instances"].values():
                    inst["csv"] = None
            try:
                write_json_atomic(self.out / "run.json", self.info)
                status = self._simulate()
            except Stop as s:
                status = {"state": s.status, "t": (s.tick / self.base) if s.tick is not None else None,
                          "message": s.message}
                status.update(s.extra)
            except FmuError as e:
                t = (self.tick if self.tick is not None else self.S) / self.base
                status = {"state": "failed", "t": t, "message": f"{e} at t={t!r} s",
                          "instance": e.instance, "fmi_status": status_name(e.status), "call": e.call}
                _refused_parameters(scen, e, status)
            except KeyboardInterrupt:   # SIGINT not deferred (a handler of the caller's, or no main thread)
                interrupted = True
                t = (self.t_reached or self.S) / self.base
                status = {"state": "interrupted", "t": t, "message": f"interrupted (Ctrl-C) at t={t!r} s"}
            except Exception as e:  # noqa: BLE001 - orchestrator bug or unexpected error: still finish
                t = (self.tick if self.tick is not None else self.S) / self.base
                if isinstance(e, OSError) and e.errno in _WRITE_ERRNOS:
                    status = {"state": "failed", "t": t, "message": f"cannot write the results at t={t!r} s: "
                              f"{e.filename or self.out}: {e.strerror}", "call": "writing the results"}
                else:
                    status = {"state": "failed", "t": t, "message": f"internal error at t={t!r} s: {e!r}",
                              "traceback": traceback.format_exc()}
        finally:
            result = self._finish(status, time.perf_counter() - wall0)
        if interrupted:
            raise KeyboardInterrupt
        return result

    def _simulate(self) -> dict:
        """Setup and the loop; the completed status (the other endings are exceptions)."""
        scen = self.scen
        t_setup = time.perf_counter()
        self._setup_instances()
        if self.signals.signum:   # a signal during the setup: no step is taken
            raise self.signal_stop(self.S)
        t_loop, cpu_loop = time.perf_counter(), time.process_time()
        self.timing["setup_s"] = t_loop - t_setup
        master_loop(self, self.algorithm, [o.periodic for o in self.observers])
        self.timing["loop_s"] = time.perf_counter() - t_loop
        self.timing["loop_cpu_s"] = time.process_time() - cpu_loop   # this process, every thread
        for o in self.observers:
            if o is not self.recorder:
                o.close(self.t_reached / self.base)
        return {"state": "completed", "t": float(scen.stop),
                "message": f"completed at t={float(scen.stop)!r} s"}

    def signal_stop(self, tick: int) -> Stop:
        """The end of a run by the signal in ``self.signals``, after the point at ``tick``
        (every instance due at it has stepped and recorded its row)."""
        flag = self.signals
        state, _ = flag.ending
        t = tick / self.base
        at = _dt.datetime.fromtimestamp(flag.at, _dt.timezone.utc).isoformat(timespec="milliseconds")
        return Stop(state, tick, f"{state} by {flag.name} at t={t!r} s", signal=flag.name, signal_at=at)

    def _finish(self, status: dict, wall: float) -> RunResult:
        """Close every instance and the recorder, write the final run.json (every exit path)."""
        scen = self.scen
        for I in self.insts.values():
            if I.b is not None:
                if status.get("instance") == I.name:
                    status["log"] = list(I.b.log)
                try:
                    I.b.close()
                except BaseException:  # noqa: BLE001 - keep closing the others
                    pass
        self.recorder.close(None)
        state = status.get("state", "failed")
        if state == "running":
            state = status["state"] = "failed"
        # a custom stop status (e.g. "landed", "stopped") is not a failure
        exit_code = EXIT_CODES.get(state, 1) if state in FAILURE_STATES else 0
        if status.get("bad_input"):   # the FMU refused the scenario's parameters: bad input
            exit_code = 2
        t_end = status.get("t")
        if t_end is None:
            t_end = float(scen.start)
        if self.info:
            counts = {name: (I.steps, self.recorder.rows(name)) for name, I in self.insts.items()}
            if status.get("call") == "writing the results":   # a full disk: the rows the files hold
                counts = {name: (steps, _rows_on_disk(self.out, self.info, name, rows))
                          for name, (steps, rows) in counts.items()}
            finish_info(self.info, status, exit_code, t_end - float(scen.start), wall, self.timing,
                        counts, self.conn_modes)
            if self.executor is not None:
                self.info["executor"] = self.executor
            self.folder.free_reserve()   # room for the last word on a full disk
            try:
                write_json_atomic(self.out / "run.json", self.info)
            except Exception:  # noqa: BLE001
                pass
        return RunResult(status=state, exit_code=exit_code, t_end=t_end, message=status.get("message", ""),
                         out_dir=self.out, wall_time=wall, info=self.info,
                         data=self.memory.data() if self.memory is not None else None)


__all__ = ["RunResult", "run_scenario", "summary_text", "ScenarioError"]
