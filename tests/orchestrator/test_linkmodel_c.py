"""The C link model (orchestrator/cexec/linkmodel.c) against the Python reference (linkmodel.py,
links.Ring), bit for bit: the generator's doubles, every model's arrivals and the deliveries of a
probe (a sample every 4 ticks read every tick) under both orders."""
from __future__ import annotations

import ctypes as C
import dataclasses
import math
import struct

import numpy as np
import pytest

from orchestrator.linkmodel import LinkParams, Stream, c_fields
from linkmodel_support import MODELS, Pcg, arrivals_c, arrivals_python, build_lib, handover, probe_c, probe_python



@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    lib = build_lib(tmp_path_factory.mktemp("linkmodel"))
    if lib is None:
        pytest.skip("no C compiler")
    return lib


def bits(xs):
    return [None if x is None else struct.pack("<d", x) for x in xs]


def test_generator_is_numpys_pcg64(lib):
    f = c_fields(None, 0, 0.0, 1000, seed=7, index=3)
    g = Pcg(f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])
    raw = [lib.lm_pcg64_next(C.byref(g)) for _ in range(1000)]
    assert raw == [int(x) for x in np.random.default_rng([7, 3]).bit_generator.random_raw(1000)]
    g = Pcg(f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])
    s = Stream(7, 3)
    assert bits([lib.lm_pcg64_double(C.byref(g)) for _ in range(3000)]) == bits([s.u() for _ in range(3000)])


def test_seed_is_numpys_seed_sequence(lib):
    """lm_pcg64_seed(seed, index) (SeedSequence in C, the link FMU's) = default_rng([seed, index])."""
    for seed, index in ((0, 0), (1, 0), (1, 2), (7, 3), (123456789, 17), (2**32 - 1, 2**32 - 1)):
        g = Pcg()
        lib.lm_pcg64_seed(C.byref(g), C.c_uint32(seed), C.c_uint32(index))
        f = c_fields(None, 0, 0.0, 1000, seed, index)
        assert (g.s_hi, g.s_lo, g.i_hi, g.i_lo) == (f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])


@pytest.mark.parametrize("name", MODELS)
def test_arrivals_bit_for_bit(lib, name):
    link = MODELS[name] and dataclasses.replace(MODELS[name], order="latest")
    kw = dict(delay_ticks=20, jitter_ticks=10.0 if name in ("jitter", "all") else 0.0, base=1000, seed=5, index=2)
    py, c = arrivals_python(link, 4000, **kw), arrivals_c(lib, link, 4000, **kw)
    assert bits(py) == bits(c)
    lost = sum(a is None for a in py)
    assert (lost > 0) == (name in ("bernoulli", "gilbert-elliott", "all"))
    assert all(a is None or (math.isfinite(a) and a >= k * 4 + 20) for k, a in enumerate(py))


@pytest.mark.parametrize("order", ["latest", "fifo"])
@pytest.mark.parametrize("name", MODELS)
def test_deliveries_bit_for_bit(lib, name, order):
    link = dataclasses.replace(MODELS[name] or LinkParams(), order=order)
    kw = dict(delay_ticks=3, jitter_ticks=10.0 if name in ("jitter", "all") else 0.0, base=1000, seed=11, index=0)
    py, c = probe_python(link, 1500, **kw), probe_c(lib, link, 1500, **kw)
    assert py == c
    # the consumer never goes back in time
    sent = [s for _, _, s in py]
    assert all(b >= a for a, b in zip(sent, sent[1:]))


@pytest.mark.parametrize("order", ["latest", "fifo"])
@pytest.mark.parametrize("name", ["jitter", "gilbert-elliott", "trace", "spikes", "all"])
def test_c_carries_on_from_the_python_state(lib, name, order):
    """A C executor taking over mid-run (links.Ring.c_state, lm_link_resume): 1300 samples in Python
    (past a block of 1024 draws), then both on: the same deliveries."""
    link = dataclasses.replace(MODELS[name] or LinkParams(), order=order)
    kw = dict(delay_ticks=3, jitter_ticks=10.0 if name in ("jitter", "all") else 0.0, base=1000, seed=2, index=1)
    py, c = handover(lib, link, 1300, 700, **kw)
    assert py == c
