"""`quadfmu tune`: gains found by an optimiser (Optuna), each trial's runs as Dask tasks through
the sweep machinery (:mod:`quadfmu.sweep`).

| module | what lives there |
|---|---|
| :mod:`.spec` | the tuning-file format (its docstring), :class:`Tuning`, :func:`parse_tuning` |
| :mod:`.study` | the runs resolved, the objective, the Optuna study (SQLite, resume) and its ask-and-tell loop on Dask, the held-out evaluation |
| :mod:`.report` | trials.csv, the plots, the best gains file, summary.md |
| :mod:`.command` | the ``quadfmu tune`` command and its exit codes |
"""
from .command import tune_command
from .spec import Gain, Tuning, TuningError, parse_tuning

__all__ = ["Gain", "Tuning", "TuningError", "parse_tuning", "tune_command"]
