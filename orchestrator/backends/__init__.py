"""Backends: how one FMU instance is driven.

The contract is :class:`Backend` below (what the scheduler calls, in this order:
``create``, ``setup``, ``configure``, ``read``, then ``step`` per point, ``close``);
``BACKENDS`` maps each backend's name to its class (the CLI's ``--backend`` choices and
``run_scenario``'s check come from it).

* ``fmi`` (``fmi.py``, ``fmi2.py``, ``fmi3.py``): fmpy's low-level FMU2Slave / FMU3Slave,
  the FMI functions called through their ctypes pointers with prebuilt arrays;
* ``python`` (``python.py``): a pythonfmu FMU's slave class in this process, no FMI.

The same floats reach the model code in the same order of calls, so the recorded results
are bit-identical.  ``unzip.py`` holds the unzip cache, ``fmilog.py`` the FMI 2.0 log
dispatch, ``pythonfmu_fixes.py`` the workarounds for pythonfmu's binary.
"""
from __future__ import annotations

from typing import Protocol

from ..fmufiles import sha256_file  # noqa: F401 - re-exported (run.json, sweeps)
from .base import FmuError, Instance, status_name
from . import fmi2, fmi3  # noqa: F401 - importing registers the FMI versions
from .fmi import FmiInstance
from .python import PythonInstance, load_pythonfmu_class
from .unzip import cleanup_extracted, unzip


class Backend(Protocol):
    """One FMU instance driven by a backend.

    * ``create(name, info, options=None)`` (classmethod): the instance object (nothing loaded
      yet); ``options`` the run's ``RunOptions`` (fast or reference paths);
    * ``check(scen) -> [(instance, problem, fix)]`` (staticmethod): what this backend cannot
      run, checked while loading (``--backend``), before anything is instantiated;
    * ``setup(start, params)``: instantiate, setupExperiment, enter initialization mode,
      set start values, exit initialization mode (raises :class:`FmuError`);
    * ``configure(in_vrs, out_vrs, in_types, out_types, in_vars, out_vars)``: prebuild the
      buffers of the hot path (the types and ``model.Variable`` objects of the inputs and
      outputs: per-type calls, FMI 3.0 array elements, all decided here);
    * ``in_buf``: the input values; the scheduler writes ``in_buf[j]`` before ``step``;
    * ``step(t, h) -> status``: set all inputs, doStep(t, h), get all outputs into ``vals``
      (a fresh list of floats, ints, vartypes.Text); status is the worst FMI status (0 ok, 1 warning,
      2 discard, 3 error, 4 fatal);
    * ``read() -> status``: get the outputs into ``vals`` without stepping (after
      initialization);
    * ``out_buf``: None, or a C double buffer (ctypes array) that holds the values of
      ``vals`` after every ``step`` and ``read`` (every output a C double): the recorder
      copies its rows from it;
    * ``keep_gil``: whether the hot calls hold the GIL;
    * the fast path's capabilities: ``c_handle()`` (the function pointers, component, value
      references and buffers the C executor drives it through: ``base.CHandle``; None: it
      cannot), ``call_failed(call, st, t, h, t_end=None)`` (the status after the backend's own handler
      of a hot call that another path made and that failed, or asked to end the run);
    * ``close()``: terminate and free (after a fatal status: free only), remove the
      unzipped folder; never raises;
    * ``HELP``: one line for the ``--backend`` help;
    * ``log`` (the last log lines, a deque of str), ``n_errors`` (log messages with status
      Error or Fatal), ``failed_call`` (the FMI function that returned the bad status),
      ``fatal``, ``end_at`` (None, or the time the outputs are valid at when the FMU asked
      to end the simulation: the step then returns Discard and the loop ends the run stopped).
    """

    HELP: str           # one line for the --backend help
    in_buf: object
    vals: list
    log: object
    n_errors: int
    failed_call: str
    fatal: bool

    @classmethod
    def create(cls, name: str, info) -> "Backend": ...

    @staticmethod
    def check(scen) -> list[tuple[str, str, str]]: ...

    def setup(self, start: float, params: dict) -> None: ...

    def configure(self, in_vrs: list[int], out_vrs: list[int], in_types=None, out_types=None,
                  in_vars=None, out_vars=None) -> None: ...

    def step(self, t: float, h: float) -> int: ...

    def c_handle(self): ...

    def read(self) -> int: ...

    def close(self) -> None: ...


BACKENDS: dict[str, type] = {"fmi": FmiInstance, "python": PythonInstance}
DEFAULT = "fmi"


def make_instance(backend: str, name: str, info, options=None) -> Backend:
    """A new instance of ``backend`` for FMU ``info`` (``options``: the run's RunOptions)."""
    try:
        cls = BACKENDS[backend]
    except KeyError:
        raise ValueError(f"unknown backend {backend!r} (use {' or '.join(BACKENDS)})") from None
    return cls.create(name, info, options)


__all__ = ["BACKENDS", "DEFAULT", "Backend", "FmiInstance", "FmuError", "Instance", "PythonInstance",
           "cleanup_extracted", "load_pythonfmu_class", "make_instance", "sha256_file", "status_name",
           "unzip"]
