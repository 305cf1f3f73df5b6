"""The controller twins (controllers/*.c) beyond the generic tests of test_native.py:
their FMU state holds the adaptive and integral states, restorable many times and serialisable,
checked on the recorded closed-loop inputs of their first twin case."""
from __future__ import annotations

import numpy as np
import pytest

from native_controller_cases import CONTROLLER_TWIN_CASES
from native_support import NAMES, Driven, assert_bit_identical, native_fmu

CONTROLLERS = [n for n in NAMES if n in CONTROLLER_TWIN_CASES]
STATELESS = {"SMC"}   # its command depends on the inputs at t only


@pytest.mark.parametrize("fmi", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_fmu_state_holds_the_adaptive_and_integral_states(fmu_dir, name, fmi):
    params, stop, h, inputs = CONTROLLER_TWIN_CASES[name][0]
    n = round(stop / h)
    times = [k * h for k in range(n + 1)]
    cols = inputs(times)
    k0, k1 = n * 3 // 5, n * 3 // 5 + 400    # the state taken mid-flight (after the take-off)

    def steps(f, a, b):
        outs = f.names("output")
        rows = []
        for k in range(a, b):
            f.set({c: col[k] for c, col in cols.items()})
            f.step(times[k], h)
            rows.append(f.get(outs))
        return np.array(rows, dtype=float)

    path = native_fmu(fmu_dir, name, fmi)
    f = Driven(path, name="ctrl", params=params)
    fresh = Driven(path, name="fresh", params=params, start_time=times[k0])   # it starts where f is
    try:
        f.init()
        fresh.init()
        outs = f.names("output")
        steps(f, 0, k0)
        state = f.fmu.getFMUState()
        blob = f.fmu.serializeFMUState(state)
        first = steps(f, k0, k1)
        for _ in range(3):   # restorable any number of times
            f.fmu.setFMUState(state)
            assert_bit_identical(steps(f, k0, k1), first, outs, f"{name}: after restoring the state")
        # the state is the whole story: a fresh instance given it continues identically, while
        # without it (its integrators and estimates at their initial values) it does not
        fresh_run = steps(fresh, k0, k1)
        if name in STATELESS:
            assert_bit_identical(fresh_run, first, outs, f"{name}: stateless")
        else:
            assert np.any(fresh_run != first), f"{name}: the internal state makes no difference?"
        fresh.fmu.setFMUState(fresh.fmu.deserializeFMUState(blob))
        assert_bit_identical(steps(fresh, k0, k1), first, outs, f"{name}: deserialised state")
        f.fmu.freeFMUState(state)
    finally:
        f.close()
        fresh.close()
