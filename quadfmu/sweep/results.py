"""The results of a sweep: the row schema and ``DIR/results.csv`` (appended as results arrive;
reopening it keeps the runs that are done, which makes a sweep resumable)."""
from __future__ import annotations

import csv
from pathlib import Path

from .spec import Sweep, SweepError

METRICS = ("path_error_pct", "rms_error_m", "max_error_m", "chattering_N_per_s",
           "peak_thrust_variation_N", "recovery_time_s")
DONE_STATUSES = ("completed", "stopped", "crashed")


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

