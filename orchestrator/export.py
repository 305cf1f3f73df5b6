"""A run folder's recorded signals on one time axis, and as CSV, MAT or Parquet files.

:func:`joined` puts every instance's recorded variables on the union of their sample times (an
as-of join: at each time the instance's latest sample at or before it, NaN before its first
sample; sample and hold, which is what a co-simulation input sees), columns named
``INSTANCE.VARIABLE``; :func:`export_run` writes that table as

* ``csv``: ``time,INST.VAR,...`` (fmpy.util.read_csv reads it, fmpy.util.plot_result plots it);
* ``mat``: the Dymola / OpenModelica result layout ("dsres", MAT version 4, ``Aclass`` =
  ``Atrajectory / 1.1 / (blank) / binTrans``): ``name`` and ``description`` one column per
  variable (the description ends with ``[unit]`` as Dymola writes it), ``dataInfo`` (4 x n:
  data set, column, 0 = linear interpolation, -1 = undefined outside the time range),
  ``data_1`` the start and end of the run with the numeric parameters of run.json, ``data_2``
  the signals (one row per variable, time first).  Dymola's ``dymload``, OpenModelica's
  ``OMPython`` / ``DyMat`` and ``scipy.io.loadmat`` read it (scipy.io writes it: the ``export``
  extra);
* ``parquet``: one column per variable, float64 (a String variable: string), each field's
  ``unit`` in its metadata, run.json in the schema's ``run.json`` metadata (pyarrow: the
  ``export`` extra).

String variables go to csv and parquet only (MAT 4 holds numbers: they are left out, named in
the returned notes).  The MAT and Parquet writers import scipy.io and pyarrow when called: an
application checks that they are installed first.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .results import load_run, load_run_info, run_units

FORMATS = ("csv", "mat", "parquet")


def joined(run_dir) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str | None]]:
    """(times, {"INST.VAR": values}, {"INST.VAR": unit}) of a run folder (:func:`join`)."""
    return join(load_run(run_dir), run_units(load_run_info(run_dir)))


def join(data: dict, units: dict) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str | None]]:
    """``load_run``'s ``{instance: {"time": t, var: values}}`` on one time axis: (times,
    {"INST.VAR": values}, {"INST.VAR": unit}), instances in ``data``'s order; ``times`` is the
    sorted union of every instance's sample times; ``units``: ``run_units``' dict."""
    times = np.unique(np.concatenate([np.asarray(d["time"], float) for d in data.values()]
                                     or [np.empty(0)]))
    cols: dict[str, np.ndarray] = {}
    col_units: dict[str, str | None] = {}
    for inst, d in data.items():
        t = np.asarray(d["time"], float)
        idx = np.searchsorted(t, times, side="right") - 1     # latest sample at or before each time
        before = idx < 0
        idx = np.maximum(idx, 0)
        for var, values in d.items():
            if var == "time":
                continue
            v = np.asarray(values)
            if v.dtype == object:
                out = v[idx] if len(v) else np.full(len(times), None, dtype=object)
                out[before] = None
            else:
                out = v.astype(float)[idx] if len(v) else np.full(len(times), np.nan)
                out[before] = np.nan
            cols[f"{inst}.{var}"] = out
            col_units[f"{inst}.{var}"] = units.get(inst, {}).get(var)
    return times, cols, col_units


def default_path(run_dir, fmt: str) -> Path:
    run_dir = Path(run_dir)
    return run_dir / "export" / f"{run_dir.resolve().name}.{fmt}"


def export_run(run_dir, fmt: str, out: Path | None = None) -> tuple[Path, list[str]]:
    """Write the run's joined table as ``fmt`` (one of :data:`FORMATS`) to ``out`` (default
    ``RUNDIR/export/RUNNAME.FMT``); returns the path and notes (variables left out)."""
    if fmt not in FORMATS:
        raise ValueError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    run_dir = Path(run_dir)
    out = Path(out) if out else default_path(run_dir, fmt)
    out.parent.mkdir(parents=True, exist_ok=True)
    times, cols, units = joined(run_dir)
    tmp = out.with_name(out.name + ".tmp")
    notes = {"csv": _write_csv, "mat": _write_mat, "parquet": _write_parquet}[fmt](
        tmp, times, cols, units, load_run_info(run_dir))
    tmp.replace(out)
    return out, notes


def _write_csv(path: Path, times, cols, units, info) -> list[str]:
    """The run's own CSV format (results.py: repr() of every value), NaN before an instance's
    first sample, a String variable quoted (empty before its first sample)."""
    from .results import csv_cell, format_block, format_rows_reference

    names = list(cols)
    with open(path, "wb") as f:
        f.write((",".join(csv_cell(c) for c in ["time", *names]) + "\n").encode("utf-8"))
        if all(cols[n].dtype != object for n in names):
            f.write(format_block(np.column_stack([times, *(cols[n] for n in names)])))
        else:
            vs = [[_plain(cols[n][i]) for n in names] for i in range(len(times))]
            f.write(format_rows_reference(times.tolist(), vs))
    return []


def _plain(v):
    if v is None:
        return ""
    return v if isinstance(v, str) else float(v)


def _char_matrix(texts: list[str]) -> np.ndarray:
    """One text per column (binTrans), blank-padded: a MAT 4 text matrix."""
    width = max([1, *(len(t) for t in texts)])
    m = np.full((width, len(texts)), " ", dtype="U1")
    for j, t in enumerate(texts):
        m[:len(t), j] = list(t)
    return m


def _write_mat(path: Path, times, cols, units, info) -> list[str]:
    import scipy.io as sio
    numeric = [n for n, v in cols.items() if v.dtype != object]
    notes = [f"{n}: a String variable, not written (MAT 4 holds numbers)" for n in cols if n not in numeric]
    params = []
    for inst, spec in (info.get("instances") or {}).items():
        for p, v in sorted((spec.get("parameters") or {}).items()):
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                params.append((f"{inst}.{p}", float(v)))
    names = ["time", *(p for p, _ in params), *numeric]
    descr = ["Time in [s]", *("parameter" for _ in params),
             *((f"[{units[n]}]" if units.get(n) else "") for n in numeric)]
    info_m = np.zeros((4, len(names)), dtype=np.int32)
    info_m[:, 0] = (0, 1, 0, -1)                                # time: the abscissa
    for k in range(len(params)):
        info_m[:, 1 + k] = (1, 2 + k, 0, 0)                     # data_1, constant over the run
    for k in range(len(numeric)):
        info_m[:, 1 + len(params) + k] = (2, 2 + k, 0, -1)      # data_2
    t0, t1 = (float(times[0]), float(times[-1])) if len(times) else (0.0, 0.0)
    data_1 = np.array([[t0, t1], *([v, v] for _, v in params)], dtype=float)
    data_2 = np.vstack([times.astype(float), *(cols[n].astype(float) for n in numeric)]) \
        if len(times) else np.zeros((1 + len(numeric), 0))
    with open(path, "wb") as f:
        # scipy.io writes an array's memory in its shape's order: contiguous arrays only
        sio.savemat(f, {"Aclass": np.ascontiguousarray(_char_matrix(["Atrajectory", "1.1", "", "binTrans"]).T),
                        "name": _char_matrix(names), "description": _char_matrix(descr),
                        "dataInfo": info_m, "data_1": data_1, "data_2": np.ascontiguousarray(data_2)},
                    format="4", oned_as="column")
    return notes


def _write_parquet(path: Path, times, cols, units, info) -> list[str]:
    import pyarrow as pa
    import pyarrow.parquet as pq
    fields, arrays = [pa.field("time", pa.float64(), metadata={"unit": "s"})], [pa.array(times, pa.float64())]
    for n, v in cols.items():
        meta = {"unit": units[n]} if units.get(n) else None
        if v.dtype == object:
            fields.append(pa.field(n, pa.string(), metadata=meta))
            arrays.append(pa.array(list(v), pa.string()))
        else:
            fields.append(pa.field(n, pa.float64(), metadata=meta))
            arrays.append(pa.array(v, pa.float64()))
    schema = pa.schema(fields, metadata={"run.json": json.dumps(info, default=str)})
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)
    return []
