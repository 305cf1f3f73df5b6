"""RunOptions (orchestrator/options.py): one object carries every fast/reference choice of a
run, from the CLI and run_scenario down to the backends and the recorder."""
from __future__ import annotations

import dataclasses

import pytest

from orchestrator import RunOptions, run_scenario
from orchestrator.options import EXECUTORS
from orchestrator_support import generic_fmus, write_scenario
from test_orchestrator_timing import CHAIN


def test_reference_is_every_reference_path():
    ref = RunOptions.reference()
    assert ref.executor == "reference"
    assert not any(getattr(ref, f.name) for f in dataclasses.fields(ref) if f.name != "executor")
    fast = RunOptions()
    assert fast.executor == "auto" and fast.binary_rows and fast.raw_calls
    assert fast.but(executor="compiled").executor == "compiled" and fast.executor == "auto"
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.executor = "compiled"
    with pytest.raises(ValueError, match="executor='fast'"):
        RunOptions(executor="fast")
    assert set(EXECUTORS) == {"auto", "compiled", "reference"}


def test_options_reach_the_backends_and_the_recorder(tmp_path, monkeypatch):
    """The run's options are the backends' (no module switch): the reference options give
    fmpy's prototypes and rows kept as lists, the defaults the fast ones."""
    from orchestrator import scheduler

    seen = []
    real = scheduler._Runner._register_observers

    def spy(self):
        real(self)
        seen.append({n: (I.b.options, I.b.keep_gil, I.sink is not None and I.sink.floats)
                     for n, I in self.insts.items()})

    monkeypatch.setattr(scheduler._Runner, "_register_observers", spy)
    scen = write_scenario(tmp_path, CHAIN.replace("{algo}", "jacobi").format(
        **{k: str(v) for k, v in generic_fmus().items()}))
    for k, opts in enumerate((RunOptions.reference(), RunOptions(executor="compiled"))):
        res = run_scenario(scen, out_dir=tmp_path / f"r{k}", overrides={"stop": 0.05}, options=opts)
        assert res.status == "completed", res.message
    ref, fast = seen
    # the generic test FMUs are pythonfmu FMUs: the fast options keep the GIL in their calls
    assert all(o is not None and o.executor == "reference" and not gil and not floats
               for o, gil, floats in ref.values())
    assert all(o.executor == "compiled" and gil and floats for o, gil, floats in fast.values())
