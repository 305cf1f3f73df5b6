"""The Python API for notebooks and scripts (in the style of ``fmpy.simulate_fmu``).

Run a scenario (a file or a dict) with overrides and get the results as numpy arrays,
load an earlier run, run a sweep::

    import quadfmu

    run = quadfmu.simulate("scenarios/hover.toml", {"ctrl.mass_hat": 1.0}, stop_time=5.0)
    run.status, run.t_end                 # "completed", 5.0
    z = run["plant"]["z"]                 # numpy array; run["plant"]["time"] its sample times
    run.array("plant")                    # the instance as one numpy structured array (fmpy's shape)
    run.frame("plant")                    # a pandas DataFrame indexed by time (needs pandas)
    run.frame()                           # every instance on one time axis: columns "plant.z", "ctrl.T1", ...
    run.to_xarray()                       # the same as an xarray Dataset, units in each variable's attrs
    run.metrics()                         # path-following error, RMS, chattering, recovery, ...

    again = quadfmu.load(run.dir)         # the same run from its folder

    sw = quadfmu.run_sweep("scenarios/sweeps/latency_study.toml", workers=2)
    sw.rows                               # one dict per run (typed: floats, the varied values as given)
    sw.frame()                            # the rows as a pandas DataFrame

(In a script, call ``run_sweep`` under ``if __name__ == "__main__":``: the local cluster's worker
processes import the main module; a notebook needs nothing.)

A scenario dict is the TOML file as a dict (``tomllib.load``); its relative FMU paths are
resolved against ``base_dir`` (default: the current folder). Overrides are the keys of
``quadfmu run --set`` (``INST.PARAM``, ``INST.rate``, ``seed``, ``stop``,
``"connections[SRC->DST].delay"``, ...). Bad input raises ``orchestrator.ScenarioError``
(``.problems``: one line per problem, naming the key and the fix); a run that fails or
crashes is returned with its status, not raised. pandas and xarray are optional (the
``notebook`` extra): only ``frame`` and ``to_xarray`` need them. ``flavour`` picks the FMUs
(``"python"`` or ``"pythonfmu"``: the pythonfmu ones; ``"native"``, ``"native-fmi3"``: their C
twins), as ``--fmus`` does.
The FMUs are built first when their sources changed (``quadfmu build``; ``build=False`` skips).
An example that the tests execute: docs/api_example.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Run", "SweepResult", "load", "run_sweep", "simulate"]


def _frame(columns: dict, index: str | None = None):
    from quadfmu.extras import require

    pd = require("pandas", "notebook", "a DataFrame (or use .array() / the dict of numpy arrays)")
    df = pd.DataFrame(columns)
    return df.set_index(index) if index else df


@dataclass
class Run:
    """One co-simulation run: its status (from run.json) and its recorded signals."""

    dir: Path
    status: str
    t_end: float | None
    message: str
    exit_code: int | None
    wall_time: float | None
    info: dict = field(repr=False, default_factory=dict)   # run.json
    _data: dict | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    @property
    def data(self) -> dict[str, dict[str, np.ndarray]]:
        """{instance: {"time": array, variable: array}} of every recorded instance (read once)."""
        if self._data is None:
            from orchestrator import load_run

            self._data = load_run(self.dir)
        return self._data

    @property
    def instances(self) -> list[str]:
        return list(self.data)

    def __getitem__(self, instance: str) -> dict[str, np.ndarray]:
        try:
            return self.data[instance]
        except KeyError:
            raise KeyError(f"{instance!r}: no recorded instance of that name in {self.dir}; "
                           f"recorded: {', '.join(self.data) or 'none'}") from None

    def array(self, instance: str) -> np.ndarray:
        """The instance's signals as one numpy structured array (fields: time, then the variables)."""
        cols = self[instance]
        out = np.empty(len(cols["time"]), dtype=[(n, "f8") for n in cols])
        for n, v in cols.items():
            out[n] = v
        return out

    def units(self) -> dict[str, dict[str, str | None]]:
        """{instance: {variable: unit}} (run.json's; time in s)."""
        from orchestrator.results import run_units

        return run_units(self.info)

    def joined(self):
        """(times, {"INST.VAR": values}, {"INST.VAR": unit}): every recorded variable on the union
        of the instances' sample times, each value its instance's latest sample at or before the
        time, NaN before its first (orchestrator.export.join; what ``quadfmu export`` writes)."""
        from orchestrator.export import join

        return join(self.data, self.units())

    def frame(self, instance: str | None = None):
        """A pandas DataFrame indexed by time: the instance's signals, or (no instance) every
        recorded variable on one time axis (:meth:`joined`, columns ``INST.VAR``; pandas must be
        installed)."""
        if instance is not None:
            return _frame(self[instance], index="time")
        times, cols, _ = self.joined()
        return _frame({"time": times, **cols}, index="time")

    def to_xarray(self):
        """An xarray Dataset of :meth:`joined`: one variable per ``INST.VAR`` on the ``time``
        coordinate, its unit in ``attrs["units"]``; the scenario's name and the run's status in
        the Dataset's attrs (xarray must be installed)."""
        from quadfmu.extras import require

        xr = require("xarray", "notebook", "Run.to_xarray()")
        times, cols, units = self.joined()
        data_vars = {n: ("time", v, {"units": units[n]} if units[n] else {}) for n, v in cols.items()}
        return xr.Dataset(data_vars, coords={"time": ("time", times, {"units": "s"})},
                          attrs={"name": str(self.info.get("name", "")), "status": self.status,
                                 "run_dir": str(self.dir)})

    def metrics(self) -> dict[str, float]:
        """The flight metrics of the run (quadfmu.analysis.flight_metrics, as `quadfmu reproduce`
        computes them: the payload-drop time and hold end from the scenario's [meta])."""
        from quadfmu.analysis import flight_metrics

        meta = (self.info.get("scenario") or {}).get("meta") or {}
        return flight_metrics(self.data, drop_time=meta.get("drop_time"), hold_end=meta.get("hold_end"))


def _run_from_info(run_dir: Path, info: dict) -> Run:
    st = info.get("status") or {}
    return Run(dir=run_dir, status=st.get("state", "unknown"), t_end=st.get("t"),
               message=st.get("message", ""), exit_code=info.get("exit_code"),
               wall_time=info.get("wall_time_s"), info=info)


def _flavour(flavour: str) -> str:
    from quadfmu.flavours import FMUS

    return FMUS.get(flavour, flavour)


def simulate(scenario, overrides: dict | None = None, *, stop_time: float | None = None,
             out_dir=None, backend: str = "fmi", base_dir=None, build: bool = True,
             progress: bool = False, force: bool = False, flavour: str = "python") -> Run:
    """Run a scenario; returns a :class:`Run` (the run folder is written as by ``quadfmu run``).

    ``scenario``: a ``.toml`` or ``.ssp`` path, or a scenario dict; ``overrides``: as
    ``--set``; ``stop_time``: the same as the override ``stop``; ``out_dir``: the run folder
    (default ``runs/<name>-<timestamp>``; one holding an earlier run is refused unless
    ``force``, which replaces it); ``backend``: "fmi" or "python"; ``base_dir``: where
    a dict's relative FMU paths start (default: the current folder)."""
    from orchestrator import run_scenario

    if build:
        from quadfmu.build import DEFAULT_OUT, build_all

        build_all(DEFAULT_OUT, verbose=False)
    ov = dict(overrides or {})
    if stop_time is not None:
        ov["stop"] = stop_time
    if isinstance(scenario, dict) and base_dir is not None:
        scenario = {**scenario, "_base_dir": str(Path(base_dir))}
    if _flavour(flavour) != "python":
        from quadfmu.flavours import flavour_overrides

        ov = flavour_overrides(scenario, ov, _flavour(flavour))
    res = run_scenario(scenario, overrides=ov, out_dir=out_dir, backend=backend, progress=progress,
                       force=force)
    return Run(dir=Path(res.out_dir), status=res.status, t_end=res.t_end, message=res.message,
               exit_code=res.exit_code, wall_time=res.wall_time, info=res.info)


def load(run_dir) -> Run:
    """An earlier run from its folder (``quadfmu run``, ``simulate`` or ``--keep-runs`` of a sweep).
    ``status`` is run.json's, except ``"dead"`` for a run that says it is running while no live
    process writes it (killed: see ``orchestrator.runfolder.run_state``)."""
    import dataclasses

    from orchestrator.runfolder import run_state

    run_dir = Path(run_dir)
    if not (run_dir / "run.json").is_file():
        raise FileNotFoundError(f"{run_dir}: not a run folder (no run.json); give the folder a run wrote")
    st = run_state(run_dir)
    return dataclasses.replace(_run_from_info(run_dir, st["info"]), status=st["state"])


@dataclass
class SweepResult:
    """A finished sweep: its folder, the counts and one row per run (as in results.csv)."""

    dir: Path
    total: int
    completed: int
    failed: int
    skipped: int
    rows: list[dict] = field(repr=False, default_factory=list)
    files: list[Path] = field(repr=False, default_factory=list)   # summary.md and the plots

    def frame(self):
        """results.csv as a pandas DataFrame (pandas must be installed)."""
        cols = list(self.rows[0]) if self.rows else []
        return _frame({c: [r.get(c) for r in self.rows] for c in cols})


def typed_row(row: dict, run) -> dict:
    """A results row with numbers as numbers: the varied values as the sweep file gives them,
    the metrics, ``t_end_s`` and ``wall_time_s`` as floats (None where empty)."""
    from quadfmu.sweep.results import METRICS

    out = {**row, **run.values}
    for k in (*METRICS, "t_end_s", "wall_time_s"):
        if k in out:
            out[k] = float(out[k]) if out[k] not in ("", None) else None
    return out


def run_sweep(path, *, out=None, workers: int | None = None, scheduler: str | None = None,
          keep_runs: bool = False, progress: bool = False, build: bool = True,
          flavour: str = "python") -> SweepResult:
    """Run a sweep file as ``quadfmu sweep`` does (resumable into the same ``out``; default
    ``out/sweeps/NAME``) and return its results, one typed row per run (:func:`typed_row`) in the
    sweep's order. ``flavour``: the FMUs, as for :func:`simulate`. Raises
    ``quadfmu.sweep.SweepError`` (a ScenarioError) with every problem of the file before
    anything runs."""
    from quadfmu.extras import require

    require("dask.distributed", "sweep", "run_sweep")
    from quadfmu.sweep import parse_sweep, read_results, run_in_folder

    sw = parse_sweep(path)
    out = Path(out) if out else Path("out") / "sweeps" / sw.name
    stats, files = run_in_folder(sw, out, scheduler=scheduler, workers=workers, keep_runs=keep_runs,
                                 progress=progress, build=build, flavour=_flavour(flavour))
    by_key = {r.key: r for r in sw.runs}
    order = {r.key: i for i, r in enumerate(sw.runs)}
    rows = sorted((typed_row(r, by_key[r["key"]]) for r in read_results(out) if r.get("key") in order),
                  key=lambda r: order[r["key"]])
    return SweepResult(dir=out, total=stats["total"], completed=stats["completed"], failed=stats["failed"],
                       skipped=stats["skipped"], rows=rows, files=files)
