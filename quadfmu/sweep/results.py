"""The results of a sweep: the row schema, the database ``DIR/results.sqlite`` that holds them
and ``DIR/results.csv``, an export written from it.

The database (Python's sqlite3, WAL journal) is the record: each result is stored in one
transaction, so a row is complete or absent whatever kills the writer; readers (the summary,
a user's query while the sweep runs) are safe at any time; resuming skips exactly the runs
whose complete row of this sweep is there. Tables::

    meta(name TEXT PRIMARY KEY, value TEXT)   -- format, the sweep's name, its columns (JSON)
    results(key TEXT PRIMARY KEY, status TEXT, row TEXT, written TEXT)
        -- key: the run's key (its resolved scenario's fingerprint); row: JSON {column: cell},
        -- the cells as results.csv writes them; written: ISO time of the transaction

A run that is done (status completed, stopped or crashed) is skipped on resume only if its row
parses and has every column of this sweep; a failed run's row is replaced when it runs again.
A database whose columns differ (another sweep's folder) is refused. ``results.csv`` holds the
rows of this sweep's runs in the sweep's order, rewritten atomically (a temporary file renamed
over it) at most every few seconds while results arrive and when the sweep ends, interrupted
or not; it is never read back.

The writer holds the folder's lock (``orchestrator.folderlock``): one sweep per folder.
"""
from __future__ import annotations

import csv
import json
import os
import sqlite3
import time
from pathlib import Path

from .spec import Sweep, SweepError

METRICS = ("path_error_pct", "rms_error_m", "max_error_m", "chattering_N_per_s",
           "peak_thrust_variation_N", "recovery_time_s")
DONE_STATUSES = ("completed", "stopped", "crashed")
DB_NAME = "results.sqlite"
CSV_NAME = "results.csv"
FORMAT = "1"
EXPORT_EVERY_S = 2.0


def csv_columns(sw: Sweep) -> list[str]:
    return ["key", "controller", *sw.columns, "status", "t_end_s", "reason", *METRICS, "wall_time_s"]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _complete(row: str, columns: list[str]) -> dict | None:
    """The stored row as a dict if it is one of this sweep's complete rows, else None."""
    try:
        data = json.loads(row)
    except (TypeError, ValueError):
        return None
    if not isinstance(data, dict) or any(not isinstance(data.get(c), str) for c in columns):
        return None
    return {c: data[c] for c in columns}


def _connect(path: Path, readonly: bool = False) -> sqlite3.Connection:
    if readonly:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=30)
    else:
        con = sqlite3.connect(path, timeout=30)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")
    return con


def read_results(out: Path) -> list[dict]:
    """Every stored row of the sweep folder ``out`` (the cells as in results.csv); [] if no
    sweep has stored anything there. Safe while a sweep writes."""
    path = Path(out) / DB_NAME
    if not path.exists():
        return []
    con = _connect(path, readonly=True)
    try:
        rows = []
        for (text,) in con.execute("SELECT row FROM results ORDER BY rowid"):
            try:
                data = json.loads(text)
            except ValueError:
                continue
            if isinstance(data, dict):
                rows.append(data)
        return rows
    finally:
        con.close()


class ResultsStore:
    """The results of sweep ``sw`` in folder ``out``: :attr:`done` (key -> row of the runs
    that need not run again), :meth:`add` (one result, one transaction), :meth:`export_csv`,
    :meth:`close` (exports and closes)."""

    def __init__(self, out: Path, sw: Sweep):
        self.out = Path(out)
        self.path, self.csv_path = self.out / DB_NAME, self.out / CSV_NAME
        self.columns = csv_columns(sw)
        self.order = [r.key for r in sw.runs]
        self._last_export = 0.0
        self._con = None
        try:
            self._con = _connect(self.path)
            with self._con:
                self._con.execute("CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)")
                self._con.execute("CREATE TABLE IF NOT EXISTS results (key TEXT PRIMARY KEY, status TEXT NOT NULL, "
                                  "row TEXT NOT NULL, written TEXT NOT NULL)")
                meta = dict(self._con.execute("SELECT name, value FROM meta"))
                if "columns" in meta and json.loads(meta["columns"]) != self.columns:
                    raise SweepError([f"{self.path}: written by another sweep "
                                      f"(columns {', '.join(json.loads(meta['columns']))}); use another --out"])
                if meta.get("sweep", sw.name) != sw.name:
                    raise SweepError([f"--out {self.out}: holds the results of another sweep "
                                      f"({meta['sweep']!r}, not {sw.name!r}); fix: use another --out"])
                if meta.get("format", FORMAT) != FORMAT:
                    raise SweepError([f"{self.path}: results format {meta['format']} (this version reads "
                                      f"{FORMAT}); use another --out"])
                self._con.executemany("INSERT OR IGNORE INTO meta VALUES (?, ?)",
                                      [("format", FORMAT), ("sweep", sw.name), ("columns", json.dumps(self.columns))])
        except (SweepError, sqlite3.DatabaseError) as e:
            if self._con is not None:
                self._con.close()
            if isinstance(e, SweepError):
                raise
            raise SweepError([f"{self.path}: not a results database ({e}); use another --out"]) from None
        keys = set(self.order)
        self.done: dict[str, dict] = {}
        for key, status, text in self._con.execute("SELECT key, status, row FROM results"):
            row = _complete(text, self.columns) if key in keys else None
            if row is not None and status in DONE_STATUSES and row["status"] == status and row["key"] == key:
                self.done[key] = row

    def add(self, row: dict) -> None:
        """Store one result (replacing a failed row of the same run) in one transaction."""
        cells = {k: _cell(row.get(k)) for k in self.columns}
        with self._con:
            self._con.execute("INSERT OR REPLACE INTO results VALUES (?, ?, ?, ?)",
                              (cells["key"], cells["status"], json.dumps(cells),
                               time.strftime("%Y-%m-%dT%H:%M:%S%z")))
        if time.monotonic() - self._last_export >= EXPORT_EVERY_S:
            self.export_csv()

    def rows(self) -> list[dict]:
        """This sweep's stored rows, in the sweep's order."""
        stored = {}
        for key, text in self._con.execute("SELECT key, row FROM results"):
            row = _complete(text, self.columns)
            if row is not None:
                stored[key] = row
        return [stored[k] for k in self.order if k in stored]

    def export_csv(self) -> Path:
        tmp = self.csv_path.with_name(f".{CSV_NAME}.{os.getpid()}.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, self.columns)
            w.writeheader()
            w.writerows(self.rows())
        os.replace(tmp, self.csv_path)
        self._last_export = time.monotonic()
        return self.csv_path

    def close(self) -> None:
        if self._con is None:
            return
        try:
            self.export_csv()
        finally:
            self._con.close()
            self._con = None
