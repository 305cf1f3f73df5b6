"""Run options: every choice between a fast path and its reference, in one frozen object.

:class:`RunOptions` is passed down from ``run_scenario(..., options=...)`` (and the CLI's
``--executor``) to the loop, the backends and the recorder; nothing reads a module switch.
``RunOptions()`` is the default (every fast path where it applies); :meth:`RunOptions.reference`
is every reference path at once (the specification the fast paths are tested against).
The tests that compare a fast path with its reference pass options that differ in that one
field.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

EXECUTORS = ("auto", "compiled", "reference")


@dataclass(frozen=True)
class RunOptions:
    """How a run is executed (never what it computes: every choice gives the same results).

    * ``executor``: "auto" (the C executor, ``cexec/``, when its planner finds every
      instance drivable from C, else "compiled"; run.json's ``executor`` says which ran and
      why), "compiled" (the schedule's periodic part as
      compiled Python points, ``lean.py``), "reference" (the heap loop of ``loop.py`` alone);
    * ``binary_rows``: the recorder keeps rows of C doubles as bytes (``results.RowStore``);
      False: every row as the list handed;
    * ``raw_calls``: FMI 2.0 SetReal / DoStep / GetReal through prototypes without argtypes;
      False: fmpy's prototypes;
    * ``keep_gil_for_pythonfmu``: those calls of a pythonfmu FMU keep the GIL held
      (``backends/pythonfmu_fixes.py``);
    * ``cache_function_tables``: fmpy's function table built once per FMU class and process
      (``backends/fmi.py`` ``slave_class``); False: fmpy's own per instance.
    """

    executor: str = "auto"
    binary_rows: bool = True
    raw_calls: bool = True
    keep_gil_for_pythonfmu: bool = True
    cache_function_tables: bool = True

    def __post_init__(self):
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor={self.executor!r}: use one of {', '.join(EXECUTORS)}")

    @classmethod
    def reference(cls) -> "RunOptions":
        """Every reference path: the heap loop, three fmpy calls per step, rows as lists."""
        return cls(executor="reference", binary_rows=False, raw_calls=False,
                   keep_gil_for_pythonfmu=False, cache_function_tables=False)

    def but(self, **changes) -> "RunOptions":
        """A copy with ``changes`` (``RunOptions().but(executor="reference")``)."""
        return replace(self, **changes)


DEFAULT = RunOptions()
