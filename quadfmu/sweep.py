"""`quadfmu sweep`: parameter sweeps of scenarios on Dask (`dask.distributed`).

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
point; with no [axes], n runs per base). Every run is resolved with
``orchestrator.load_scenario`` before anything runs; its key is the resolved
scenario's ``fingerprint()`` (scenario and FMU hashes), which makes a sweep
resumable: rows already in ``DIR/results.csv`` (completed, stopped or crashed)
are skipped, failed ones are run again. Then the FMUs are copied into
``DIR/fmus/<sha256>/`` and the runs point at the copies (``Run.check``: the
fingerprint a worker must see, verified before it runs anything).

Each run is one Dask task (:func:`run_task`), executed in a worker process that
imports the orchestrator and keeps its extracted FMUs across tasks. A task whose
worker process dies (an FMU can take its host down) is recorded as failed:
``distributed.scheduler.allowed-failures`` is 0 and ``worker-saturation`` 1.0
for the sweep, so a dying worker takes down only the task it was running.
"""
from __future__ import annotations

import csv
import itertools
import math
import os
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator import ScenarioError

METRICS = ("path_error_pct", "rms_error_m", "max_error_m", "chattering_N_per_s",
           "peak_thrust_variation_N", "recovery_time_s")
DONE_STATUSES = ("completed", "stopped", "crashed")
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


# ----------------------------------------------------------------------------- parsing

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
    """Read and check a sweep file's structure (not the scenarios: see :func:`resolve`)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SweepError([f"{path}: cannot read the sweep file ({e.strerror})"]) from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError([f"{path}: TOML syntax error: {e} (keys with brackets such as "
                          f"connections[mocap->ctrl].delay must be quoted)"]) from None
    P: list[str] = []
    for k in raw:
        if k not in SWEEP_KEYS:
            P.append(f"{path}: unknown key {k!r} (use {', '.join(sorted(SWEEP_KEYS))})")
    base = raw.get("base")
    bases: list[Path] = []
    if base is None:
        P.append(f"{path}: base: missing (the scenario file to vary, relative to the sweep file)")
    else:
        for b in base if isinstance(base, list) else [base]:
            if not isinstance(b, str):
                P.append(f"{path}: base: {b!r} is not a path string")
                continue
            p = (path.parent / b).resolve()
            if not p.is_file():
                P.append(f"{path}: base: {b!r}: no such scenario file ({p})")
            bases.append(p)
        if isinstance(base, list) and not base:
            P.append(f"{path}: base: empty list")
    for sect in ("set", "axes", "zip", "random"):
        if sect in raw and not isinstance(raw[sect], dict):
            P.append(f"{path}: {sect}: must be a table ([{sect}])")
    if P:
        raise SweepError(P)

    fixed = _flatten(raw.get("set", {}))
    axes: list[tuple[str, list[str], list[tuple]]] = []
    seen: dict[str, str] = {k: "set" for k in fixed}

    def claim(key: str, where: str) -> None:
        if key in seen:
            P.append(f"{path}: {where}: {key!r} is also given in [{seen[key]}]")
        seen[key] = where

    for key, values in _flatten(raw.get("axes", {})).items():
        claim(key, "axes")
        if not isinstance(values, list) or not values:
            P.append(f"{path}: axes.{key}: expected a non-empty list of values, got {values!r}")
            continue
        axes.append((key, [key], [(v,) for v in values]))
    for group, table in raw.get("zip", {}).items():
        if not isinstance(table, dict) or not table:
            P.append(f"{path}: zip.{group}: expected a table of KEY = [values]")
            continue
        flat = _flatten(table)
        lens = {k: len(v) if isinstance(v, list) else -1 for k, v in flat.items()}
        for k, n in lens.items():
            claim(k, f"zip.{group}")
            if n <= 0:
                P.append(f"{path}: zip.{group}.{k}: expected a non-empty list of values")
        if len({n for n in lens.values()}) > 1:
            P.append(f"{path}: zip.{group}: the lists differ in length "
                     f"({', '.join(f'{k}: {n}' for k, n in lens.items())})")
            continue
        if all(n > 0 for n in lens.values()):
            axes.append((group, list(flat), list(zip(*flat.values()))))

    rand = raw.get("random")
    random_keys: list[str] = []
    draws: list[dict] = [{}]
    if rand is not None:
        for k in rand:
            if k not in RANDOM_KEYS:
                P.append(f"{path}: random.{k}: unknown key (use n, seed, draw)")
        n, seed, dists = rand.get("n"), rand.get("seed"), _flatten(rand.get("draw", {}), leaf=_is_dist)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            P.append(f"{path}: random.n: expected an integer >= 1, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            P.append(f"{path}: random.seed: expected an integer >= 0 (draws are reproducible from it), "
                     f"got {seed!r}")
        if not dists:
            P.append(f"{path}: random.draw: no keys to draw (e.g. \"ctrl.mass_hat\" = {{ uniform = [0.8, 1.0] }})")
        for k, d in dists.items():
            claim(k, "random.draw")
            if not isinstance(d, dict) or not _is_dist(d):
                P.append(f"{path}: random.draw.{k}: expected {{ uniform | loguniform | integers | choice = [...] }}")
            elif (msg := _check_dist(f"{path}: random.draw.{k}", d)):
                P.append(msg)
        if not P:
            import numpy as np

            rng = np.random.default_rng(seed)
            random_keys = list(dists)
            draws = [{k: _draw(rng, d) for k, d in dists.items()} for _ in range(n)]
    if P:
        raise SweepError(P)
    return Sweep(path=path, name=str(raw.get("name") or path.stem), bases=bases, fixed=fixed, axes=axes,
                 random_keys=random_keys, description=str(raw.get("description", "")), draws=draws)


def points(sw: Sweep):
    """(base, {varied key: value}) for every run, in a fixed order."""
    for base in sw.bases:
        for combo in itertools.product(*[pts for _, _, pts in sw.axes]):
            vals = {}
            for (_, keys, _), pt in zip(sw.axes, combo):
                vals.update(zip(keys, pt))
            for d in sw.draws:
                yield base, {**vals, **d}


def _snapshot(src: Path, store: Path, cache: dict) -> Path:
    """Copy an FMU into ``store/<sha256 prefix>/NAME.fmu`` (once): the runs read that copy, so
    rebuilding build/fmus while a sweep runs changes nothing, and DIR holds what it ran."""
    from orchestrator.backends import sha256_file

    if src not in cache:
        import shutil
        import tempfile

        store.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=store, suffix=".fmu.tmp")
        os.close(fd)
        shutil.copyfile(src, tmp)  # hash the copy: the source may be rewritten meanwhile
        dst = store / sha256_file(Path(tmp))[:16] / src.name
        dst.parent.mkdir(exist_ok=True)
        if dst.exists():
            os.unlink(tmp)
        else:
            os.replace(tmp, dst)
        cache[src] = dst
    return cache[src]


def resolve(sw: Sweep, fmu_store: Path | None = None) -> Sweep:
    """Resolve and validate every run with ``load_scenario`` (the FMUs must be built);
    raises :class:`SweepError` with every distinct problem. With ``fmu_store``, once
    everything is valid, each run's FMUs are snapshotted there (see :func:`_snapshot`)
    and the runs point at the copies."""
    from orchestrator import load_scenario

    problems: list[str] = []
    runs, keys = [], {}
    labels = {b: _base_label(b) for b in sw.bases}
    resolved = []
    for base, vals in points(sw):
        ov = {**sw.fixed, **vals}
        try:  # from the file: messages with its line numbers
            resolved.append((base, vals, ov, load_scenario(base, overrides=ov)))
        except ScenarioError as e:
            for pr in e.problems:
                msg = f"{sw.path}: {pr}"
                if msg not in problems:
                    problems.append(msg)
    fingerprints = []
    for base, vals, ov, scen in resolved:
        key = scen.fingerprint()
        if key in keys:
            problems.append(f"{sw.path}: two points give the same scenario ({keys[key]} and {vals}); "
                            "remove the duplicate value")
        keys[key] = vals
        fingerprints.append(key)
    if problems:
        raise SweepError(problems)
    # the workers get the base as parsed (a dict), so they need no scenario files
    raws = {b: {**tomllib.loads(b.read_text(encoding="utf-8")), "_path": str(b)} for b in sw.bases}
    cache: dict = {}
    fmu_store = Path(fmu_store).resolve() if fmu_store is not None else None
    for key, (base, vals, ov, scen) in zip(fingerprints, resolved):
        if fmu_store is not None:
            ov = {**ov, **{f"{n}.fmu": str(_snapshot(i.fmu.path, fmu_store, cache))
                           for n, i in scen.instances.items()}}
            scen = load_scenario(raws[base], overrides=ov)
        shown = ({"base": base.stem} if len(sw.bases) > 1 else {}) | vals
        runs.append(Run(key=key, base=str(base), controller=labels[base], values=shown, overrides=ov,
                        scenario=raws[base], check=scen.fingerprint()))
    sw.runs = runs
    return sw


def load_sweep(path, fmu_store: Path | None = None) -> Sweep:
    """parse + resolve: the complete check of a sweep file."""
    return resolve(parse_sweep(path), fmu_store)


# ----------------------------------------------------------------------------- the task

def run_task(spec: dict) -> dict:
    """One run in a worker: run_scenario, flight metrics, a small dict (never raises)."""
    import shutil
    import tempfile

    t0 = time.perf_counter()
    row: dict = {"key": spec["key"], "worker_pid": os.getpid()}
    keep = spec.get("run_dir")
    out = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="quadfmu-sweep-")) / "run"
    try:
        from orchestrator import load_scenario, run_scenario

        from quadfmu.analysis import flight_metrics

        scen = load_scenario(spec["scenario"], overrides=spec["overrides"])
        expect = spec.get("check", spec["key"])  # None: no check
        if expect and scen.fingerprint() != expect:
            raise RuntimeError("the resolved scenario differs on this worker (other scenario or FMU files "
                               "at the same paths: a worker needs the client's files, see README 'Sweeps')")
        res = run_scenario(scen, out_dir=out, progress=False)
        meta = res.info.get("scenario", {}).get("meta", {}) if isinstance(res.info, dict) else {}
        drop = meta.get("drop_time")
        if drop is not None and (res.t_end is None or res.t_end <= drop):
            drop = None  # recovery applies only to runs that reach the drop
        m = flight_metrics(res.load(), drop_time=drop, hold_end=meta.get("hold_end"))
        reason = "" if res.status == "completed" else (res.message or "")
        log = (res.info.get("status", {}) or {}).get("log") if isinstance(res.info, dict) else None
        if res.status == "failed" and log:  # the FMU's last message says why
            reason += " (" + " ".join(str(log[-1]).split())[-200:] + ")"
        row.update({"status": res.status, "t_end_s": res.t_end, "reason": reason})
        row.update({k: m.get(k, float("nan")) for k in METRICS})
    except Exception as e:  # noqa: BLE001 - a failed run is a result
        row.update({"status": "failed", "t_end_s": float("nan"), "reason": f"{type(e).__name__}: {e}"})
    finally:
        if not keep:
            shutil.rmtree(out.parent, ignore_errors=True)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


# ----------------------------------------------------------------------------- results.csv

def csv_columns(sw: Sweep) -> list[str]:
    return ["key", "controller", *sw.columns, "status", "t_end_s", "reason", *METRICS, "wall_time_s"]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_results(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class ResultsFile:
    """DIR/results.csv: one row per run, appended and flushed as results arrive.

    Opening keeps the rows of runs that are done (the last row per key) and drops
    failed rows (they run again); a file with other columns is refused."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = path, columns
        done: dict[str, dict] = {}
        if path.exists():
            with open(path, newline="") as f:
                rd = csv.DictReader(f)
                if rd.fieldnames and list(rd.fieldnames) != columns:
                    raise SweepError([f"{path}: written by another sweep (columns {', '.join(rd.fieldnames)}); "
                                      "use another --out"])
                for row in rd:
                    if row.get("status") in DONE_STATUSES:
                        done[row["key"]] = row
                    else:
                        done.pop(row.get("key"), None)
        self.done = done
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, columns)
            w.writeheader()
            w.writerows(done.values())
        tmp.replace(path)
        self._f = open(path, "a", newline="")
        self._w = csv.DictWriter(self._f, columns, extrasaction="ignore")

    def append(self, row: dict) -> None:
        self._w.writerow({k: _cell(row.get(k)) for k in self.columns})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


# ----------------------------------------------------------------------------- progress

class SweepProgress:
    """runs done, failed and remaining, with an estimate of the time left (stderr)."""

    def __init__(self, total: int, skipped: int, stream=None, width: int = 24):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        n = self.done + self.failed
        todo = self.total - n
        el = time.perf_counter() - self.t0
        eta = f"~{el / n * todo:.0f} s left" if n else "estimating"
        k = int(round(self.width * n / self.total)) if self.total else self.width
        return (f"sweep [{'#' * k}{'-' * (self.width - k)}] {self.done} done, {self.failed} failed, "
                f"{todo} remaining" + (f" ({self.skipped} already done)" if self.skipped else "") +
                f"; {el:.0f} s, {eta}")

    def update(self, ok: bool | None = None, force: bool = False) -> None:
        if ok is True:
            self.done += 1
        elif ok is False:
            self.failed += 1
        now = time.perf_counter()
        if force or now - self._last >= (0.2 if self.tty else 10.0) or self.done + self.failed == self.total:
            self._last = now
            self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ----------------------------------------------------------------------------- running

def dask_config() -> dict:
    """The scheduler settings of a sweep: a task whose worker dies is failed at once
    (not retried on another worker), and a worker holds one task at a time, so a
    dying worker takes down only the run that killed it."""
    return {"distributed.scheduler.allowed-failures": 0,
            "distributed.scheduler.worker-saturation": 1.0}


def open_client(scheduler: str | None = None, workers: int | None = None):
    """(client, cluster or None): a LocalCluster of worker processes, or an existing scheduler."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set(dask_config())
    # a lost result is recomputed, a dead worker is a failed row: no log lines on the progress bar
    logging.getLogger("distributed.client").setLevel(logging.ERROR)
    if scheduler:
        return Client(scheduler), None
    import signal
    import threading

    n = workers or os.cpu_count() or 1
    # the worker processes inherit SIGINT ignored: Ctrl-C reaches this process only, which
    # cancels the runs and closes the cluster (no traceback from every worker)
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, memory_limit=0)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    return Client(cluster), cluster


def _failed_row(run: Run, exc: BaseException) -> dict:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        reason = ("the worker process died while running it, twice (KilledWorker: an FMU took its host "
                  "down)")
    else:
        reason = f"{type(exc).__name__}: {exc}"
    return {"key": run.key, "status": "failed", "t_end_s": float("nan"), "reason": reason}


def execute(sw: Sweep, out: Path, scheduler: str | None = None, workers: int | None = None,
            keep_runs: bool = False, progress: bool = True, client=None) -> dict:
    """Run the sweep's pending runs; returns {"total", "skipped", "completed", "failed", "wall_s"}.
    ``client``: an existing dask Client to use (not closed here)."""
    out.mkdir(parents=True, exist_ok=True)
    res = ResultsFile(out / "results.csv", csv_columns(sw))
    pending = [r for r in sw.runs if r.key not in res.done]
    stats = {"total": len(sw.runs), "skipped": len(sw.runs) - len(pending), "completed": 0, "failed": 0}
    t0 = time.perf_counter()
    if not pending:
        res.close()
        stats["wall_s"] = 0.0
        return stats
    own = client is None
    cluster = None
    try:
        if own:
            client, cluster = open_client(scheduler, workers)
        else:
            import dask

            dask.config.set(dask_config())
        from dask.distributed import as_completed

        from distributed import KilledWorker

        bar = SweepProgress(len(pending), stats["skipped"]) if progress else None
        by_future, specs, attempts = {}, {}, {}

        def submit(run, i, attempt):
            fut = client.submit(run_task, specs[run.key],
                                key=f"quadfmu-run-{run.key[:20]}-{os.getpid()}-{int(t0)}-{attempt}",
                                pure=False, priority=-i)
            by_future[fut] = run
            attempts[run.key] = attempt
            return fut

        for i, run in enumerate(pending):
            specs[run.key] = {"key": run.key, "check": run.check, "scenario": run.scenario,
                              "overrides": run.overrides,
                              "run_dir": str(out / "runs" / run.key[:16]) if keep_runs else None}
            submit(run, i, 1)
        try:
            ac = as_completed(list(by_future))
            for fut in ac:
                run = by_future.pop(fut)
                try:
                    row = fut.result()
                except KilledWorker as e:
                    # a worker that dies fails every task it held, the run that killed it and
                    # possibly one already handed to it: run each such task once more, alone
                    # on a fresh worker; a run that kills its worker twice is the culprit
                    if attempts[run.key] < 2:
                        ac.add(submit(run, 0, 2))
                        continue
                    row = _failed_row(run, e)
                    row["wall_time_s"] = float("nan")
                except Exception as e:  # noqa: BLE001 - a lost task: recorded
                    row = _failed_row(run, e)
                    row["wall_time_s"] = float("nan")
                row = {**row, "controller": run.controller, **run.values}
                res.append(row)
                ok = row["status"] != "failed"
                stats["completed" if ok else "failed"] += 1
                if bar:
                    bar.update(ok)
        except KeyboardInterrupt:
            client.cancel(list(by_future))
            raise
        finally:
            if bar:
                bar.finish()
    finally:
        res.close()
        if own and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    stats["wall_s"] = time.perf_counter() - t0
    return stats


# ----------------------------------------------------------------------------- report

def _num(s) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return float("nan")


def _axis_values(sw: Sweep, key: str) -> list:
    """The sorted values of a single-key grid axis."""
    return sorted(p[0] for _, ks, pts in sw.axes if ks == [key] for p in pts)


def _groups(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(r["controller"] for r in rows))


def summarize(sw: Sweep, rows: list[dict]) -> str:
    """summary.md: per grid axis, per controller, the mean metrics of the completed runs at
    each value, how many runs completed, and the range of values every run survives."""
    keys = {r.key for r in sw.runs}
    rows = [r for r in rows if r["key"] in keys]
    n_ok = sum(r["status"] == "completed" for r in rows)
    md = [f"# Sweep `{sw.name}`", "", f"{len(rows)} of {len(sw.runs)} runs in results.csv; {n_ok} completed, "
          f"{sum(r['status'] == 'crashed' for r in rows)} crashed, {sum(r['status'] == 'failed' for r in rows)} "
          "failed. Cells: mean RMS tracking error of the completed runs (m), and completed / runs. "
          "'survives up to': the largest value such that every run at it and at every smaller value "
          "completed ('>= v (all tried)': all completed); 'survives down to': the same from the largest "
          "value down.", ""]
    for ax in sw.grid_axes:
        order = _axis_values(sw, ax)
        md += [f"## `{ax}`", "", "| controller | " + " | ".join(_cell(v) for v in order) +
               " | survives up to | survives down to |", "|---" * (len(order) + 3) + "|"]
        for g in _groups(rows):
            cells, ok = [], {}
            for v in order:
                sel = [r for r in rows if r["controller"] == g and r.get(ax) == _cell(v)]
                comp = [r for r in sel if r["status"] == "completed"]
                ok[v] = bool(sel) and len(comp) == len(sel)
                rms = [_num(r["rms_error_m"]) for r in comp]
                mean = sum(rms) / len(rms) if rms else float("nan")
                cells.append(f"{'-' if math.isnan(mean) else f'{mean:.3f}'} ({len(comp)}/{len(sel)})")
            up = None
            for v in order:
                if not ok[v]:
                    break
                up = v
            down = None
            for v in reversed(order):
                if not ok[v]:
                    break
                down = v
            def edge(v, end, sign):
                return "none" if v is None else (f"{sign} {_cell(v)} (all tried)" if v == end else _cell(v))

            md.append(f"| {g} | " + " | ".join(cells) + f" | {edge(up, order[-1], '>=')} | "
                      f"{edge(down, order[0], '<=')} |")
        md.append("")
    bad = [r for r in rows if r["status"] != "completed"]
    if bad:
        md += ["## Runs that did not complete", "", "| controller | " + " | ".join(sw.columns) +
               " | status | t s | reason |", "|---" * (len(sw.columns) + 4) + "|"]
        for r in bad:
            t = _num(r["t_end_s"])
            md.append(f"| {r['controller']} | " + " | ".join(r.get(c, "") for c in sw.columns) +
                      f" | {r['status']} | {'' if math.isnan(t) else f'{t:.2f}'} | "
                      f"{r['reason'].replace('|', '/')[:120]} |")
        md.append("")
    return "\n".join(md)


def plot(sw: Sweep, rows: list[dict], out: Path) -> list[Path]:
    """metric against each grid axis (one line per controller, mean over the other axes;
    below it the fraction of runs completed), and a heat map per pair of grid axes."""
    from quadfmu.analysis import _plt

    plt = _plt()
    keys = {r.key for r in sw.runs}
    rows = [r for r in rows if r["key"] in keys]
    files: list[Path] = []
    groups = _groups(rows)
    if not groups:  # nothing in results.csv yet
        return files

    def save(fig, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(out / name)

    for ax in sw.grid_axes:
        vals = _axis_values(sw, ax)
        fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                                         gridspec_kw={"height_ratios": [2, 2, 1]})
        for g in groups:
            ys = {m: [] for m in ("rms_error_m", "path_error_pct")}
            frac = []
            for v in vals:
                sel = [r for r in rows if r["controller"] == g and r.get(ax) == _cell(v)]
                comp = [r for r in sel if r["status"] == "completed"]
                frac.append(len(comp) / len(sel) if sel else float("nan"))
                for m in ys:
                    x = [_num(r[m]) for r in comp]
                    ys[m].append(sum(x) / len(x) if x else float("nan"))
            a1.plot(vals, ys["rms_error_m"], "o-", label=g)
            a2.plot(vals, ys["path_error_pct"], "o-", label=g)
            a3.plot(vals, frac, "o-", label=g)
        a1.set_ylabel("RMS error (m)"), a2.set_ylabel("path error (%)"), a3.set_ylabel("completed")
        a3.set_xlabel(ax), a3.set_ylim(-0.05, 1.05)
        for a in (a1, a2, a3):
            a.grid(alpha=0.3)
        a1.legend(fontsize=8)
        a1.set_title(f"{sw.name}: mean of the completed runs", fontsize=10)
        save(fig, f"{_safe(ax)}.png")
    import numpy as np

    for ax_x, ax_y in itertools.combinations(sw.grid_axes, 2):
        xs = _axis_values(sw, ax_x)
        ys = _axis_values(sw, ax_y)
        fig, axs = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
        for a, g in zip(axs[0], groups):
            z = np.full((len(ys), len(xs)), np.nan)
            for i, vy in enumerate(ys):
                for j, vx in enumerate(xs):
                    comp = [_num(r["rms_error_m"]) for r in rows if r["controller"] == g and
                            r.get(ax_x) == _cell(vx) and r.get(ax_y) == _cell(vy) and r["status"] == "completed"]
                    if comp:
                        z[i, j] = sum(comp) / len(comp)
            im = a.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            for (i, j), v in np.ndenumerate(z):
                if not np.isnan(v):
                    a.text(j, i, f"{v:.3f}", ha="center", va="center", fontsize=7, color="w")
            a.set_xticks(range(len(xs)), [_cell(v) for v in xs], fontsize=7, rotation=45)
            a.set_yticks(range(len(ys)), [_cell(v) for v in ys], fontsize=7)
            a.set_xlabel(ax_x, fontsize=8), a.set_ylabel(ax_y, fontsize=8)
            a.set_title(f"{g}: RMS (m); blank = none completed", fontsize=8)
            fig.colorbar(im, ax=a)
        save(fig, f"heatmap_{_safe(ax_x)}__{_safe(ax_y)}.png")
    for key in sw.random_keys:  # drawn values: one point per completed run
        pts = [(_num(r.get(key)), _num(r["rms_error_m"]), r["controller"]) for r in rows
               if r["status"] == "completed"]
        if not pts or all(math.isnan(x) for x, _, _ in pts):
            continue
        fig, a = plt.subplots(figsize=(7, 3.8))
        for g in groups:
            a.plot([x for x, _, c in pts if c == g], [y for _, y, c in pts if c == g], "o", label=g, ms=4)
        a.set_xlabel(key), a.set_ylabel("RMS error (m)"), a.grid(alpha=0.3), a.legend(fontsize=8)
        a.set_title(f"{sw.name}: random draws (completed runs)", fontsize=10)
        save(fig, f"random_{_safe(key)}.png")
    return files


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "._" else "_" for c in key).strip("_")


def report(sw: Sweep, out: Path) -> list[Path]:
    rows = read_results(out / "results.csv")
    (out / "summary.md").write_text(summarize(sw, rows) + "\n")
    return [out / "summary.md", *plot(sw, rows, out)]


# ----------------------------------------------------------------------------- reproduce report

SHIPPED = Path(__file__).resolve().parent.parent / "scenarios" / "sweeps"
REPORT_STUDIES = ("latency_study", "attitude_rate_study")


def report_section(out: Path, workers: int | None = None) -> list[str]:
    """`quadfmu reproduce --sweeps`: runs the shipped studies into out/sweeps/NAME (resumable),
    copies their figures into out/figures and returns the report's section (markdown lines)."""
    import shutil

    md = ["## 8. Sweeps on the flight test: motion-capture latency and attitude rate (`quadfmu sweep`)", "",
          "The study the paper could not do: each controller on the flight test against the fixed "
          "mocap -> controller delay and against the attitude sensor's rate (shipped sweep files in "
          "`scenarios/sweeps/`; every run in `sweeps/NAME/results.csv`).", ""]
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for name in REPORT_STUDIES:
        d = out / "sweeps" / name
        sw = resolve(parse_sweep(SHIPPED / f"{name}.toml"), fmu_store=d / "fmus")
        execute(sw, d, workers=workers)
        files = report(sw, d)
        lines = (d / "summary.md").read_text().splitlines()[1:]
        md += [f"### {name}", "", sw.description, "",
               *[("####" + ln[2:]) if ln.startswith("## ") else ln for ln in lines], ""]
        for f in files[1:]:
            dst = out / "figures" / f"sweep_{name}_{f.name}"
            shutil.copyfile(f, dst)
            md.append(f"![](figures/{dst.name})")
        md.append("")
    return md


# ----------------------------------------------------------------------------- command

def sweep_command(path, out: Path | None = None, scheduler: str | None = None, workers: int | None = None,
                  keep_runs: bool = False) -> int:
    """`quadfmu sweep`: 0 all runs ended (completed / stopped / crashed), 1 some failed, 2 bad input."""
    try:
        sw = parse_sweep(path)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    from quadfmu.build import DEFAULT_OUT, build_all

    if workers is not None and workers < 1:
        print("--workers: must be >= 1", file=sys.stderr)
        return 2
    build_all(DEFAULT_OUT, verbose=False)  # FMUs reach the workers as files: built before submission
    out = Path(out) if out else Path("out") / "sweeps" / sw.name
    try:
        resolve(sw, fmu_store=out / "fmus")
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    print(f"sweep {sw.name}: {len(sw.runs)} runs -> {out}", file=sys.stderr)
    try:
        stats = execute(sw, out, scheduler=scheduler, workers=workers, keep_runs=keep_runs)
    except SweepError as e:
        for pr in e.problems:
            print(pr, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted; finished runs are in {out / 'results.csv'} (rerun to resume)", file=sys.stderr)
        return 130
    files = report(sw, out)
    print(f"{stats['completed']} ran, {stats['failed']} failed, {stats['skipped']} already done "
          f"({stats['wall_s']:.0f} s); wrote {out / 'results.csv'}, " + ", ".join(str(f) for f in files))
    return 1 if stats["failed"] else 0
