"""The link FMU (quadfmu/linkfmu.py, orchestrator/cexec/linkfmu.c), FMI 2.0 and 3.0: valid for fmpy,
and driven through fmpy as a host would (1 kHz steps, the producer's time as u_time) it delivers the
samples of the Python loop's connection (links.Ring with the same link model and seed) bit for bit,
on every model and both orders; without u_time every step is a sample; bad parameters fail
initialisation with the parameter named."""
from __future__ import annotations

import dataclasses

import pytest
from fmpy.validation import validate_fmu

from quadfmu.build import DEFAULT_OUT
from quadfmu.linkfmu import LINKS_DIR
from quadfmu.native import out_dir_of
from linkmodel_support import probe_python
from native_support import Driven
from linkmodel_support import MODELS

FMUS = {fmi: out_dir_of(DEFAULT_OUT / LINKS_DIR, fmi) / "NetworkLink.fmu" for fmi in (2, 3)}
FMU_MODELS = {k: v for k, v in MODELS.items() if k != "trace"}   # an FMU reads no trace file


@pytest.fixture(scope="module", autouse=True)
def built(fmu_dir):
    assert all(p.is_file() for p in FMUS.values()), "quadfmu build did not build the link FMU"


def params(link, jitter, order, seed, stream, use_u_time=True):
    p = {"delay": 0.003, "jitter": jitter, "order": 1 if order == "fifo" else 0, "seed": seed, "stream": stream,
         "ticks_per_second": 1000.0, "use_u_time": use_u_time}
    if link is not None:
        p.update(loss=link.loss, loss_model=1 if link.loss_model == "gilbert-elliott" else 0, p_gb=link.p_gb,
                 p_bg=link.p_bg, loss_good=link.loss_good, loss_bad=link.loss_bad,
                 delay_dist={None: 0, "normal": 1, "lognormal": 2}[link.delay_dist], delay_mean=link.delay_mean,
                 delay_std=link.delay_std, delay_median=link.delay_median or 0.001, delay_sigma=link.delay_sigma,
                 spike_p=link.spike_p, spike_delay=link.spike_delay, spike_len=link.spike_len)
    return p


def drive(fmi, p, n_steps, send_every):
    """(tick, y, age) after each doStep(k / 1000, 1 ms); the producer's sample at tick 4k is its time."""
    f = Driven(FMUS[fmi], params={**p, "u": -1.0, "u_time": -1.0})
    try:
        f.init()
        out = []
        u = ut = -1.0
        for T in range(n_steps):
            if T % send_every == 0:
                u = ut = T / 1000
            f.set({"u": u, "u_time": ut})
            f.step(T / 1000, 0.001)
            y, age = f.get(["y", "age"])
            out.append((T, y, age))
        return out
    finally:
        f.close()


@pytest.mark.parametrize("fmi", [2, 3])
def test_validates(fmi):
    assert validate_fmu(str(FMUS[fmi])) == []


@pytest.mark.parametrize("order", ["latest", "fifo"])
@pytest.mark.parametrize("name", FMU_MODELS)
def test_delivers_the_python_loops_samples(name, order):
    link = dataclasses.replace(FMU_MODELS[name] or dataclasses.replace(MODELS["bernoulli"], loss=0.0), order=order)
    jit = 9.0 if name in ("jitter", "all") else 0.0
    want = probe_python(link, 400, send_every=4, read_every=1, delay_ticks=3, jitter_ticks=jit, base=1000,
                        seed=6, index=2)
    for fmi in (2, 3) if name in ("all", "gilbert-elliott") else (2,):
        got = drive(fmi, params(link, jit / 1000, order, 6, 2), 1600, 4)
        # the held value is the producer's stamp (its send time), or -1 before the first arrival
        assert [(T, y) for T, y, _ in got] == [(T, float(v) / 1000 if v >= 0 else -1.0) for T, v, _ in want]
        assert [age for _, _, age in got] == [(T - s) / 1000 for T, _, s in want]


def test_without_u_time_every_step_is_a_sample():
    link = MODELS["bernoulli"]
    p = params(link, 0.0, "latest", 3, 0, use_u_time=False)
    # stepped at 4 ms, it matches a producer at 250 Hz read every 4 ms; the value sent is u
    want = probe_python(link, 300, send_every=4, read_every=4, delay_ticks=3, base=1000, seed=3, index=0)
    f = Driven(FMUS[2], params={**p, "u": -1.0})
    try:
        f.init()
        got = []
        for T in range(0, 1200, 4):
            f.set({"u": float(T)})
            f.step(T / 1000, 0.004)
            got.append((T, *f.get(["y", "age"])))
    finally:
        f.close()
    assert [(T, y) for T, y, _ in got] == [(T, v) for T, v, _ in want]
    assert [a for *_, a in got] == [(T - s) / 1000 for T, _, s in want]


@pytest.mark.parametrize("bad,named", [({"loss": 1.5}, "loss = 1.5"), ({"order": 3}, "order = 3"),
                                       ({"delay": -0.1}, "delay = -0.1"), ({"spike_len": 0.5}, "spike_len = 0.5"),
                                       ({"ticks_per_second": 0.5}, "ticks_per_second = 0.5")])
def test_bad_parameter_fails_initialisation_naming_it(bad, named):
    log = []
    f = Driven(FMUS[2], params=bad, log=log)
    try:
        with pytest.raises(Exception):
            f.init()
        assert any(named in m for _, m in log), log
    finally:
        f.close()


def test_fmu_state_restores_the_link():
    """getFMUstate / setFMUstate (FMI 2.0): the queue, the generator and the model's state are in the
    copied state: the steps replayed after a restore deliver the same values."""
    p = params(MODELS["all"], 0.009, "latest", 4, 1)
    f = Driven(FMUS[2], params={**p, "u": -1.0, "u_time": -1.0})
    try:
        f.init()

        def steps(T0, T1):
            out = []
            for T in range(T0, T1):
                u = (T // 4 * 4) / 1000
                f.set({"u": u, "u_time": u})
                f.step(T / 1000, 0.001)
                out.append(tuple(f.get(["y", "age"])))
            return out

        steps(0, 300)
        state = f.fmu.getFMUstate()
        a = steps(300, 700)
        f.fmu.setFMUstate(state)
        assert steps(300, 700) == a
        f.fmu.freeFMUstate(state)
    finally:
        f.close()
