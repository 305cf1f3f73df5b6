"""The C link model (orchestrator/cexec/linkmodel.c) through ctypes, and the Python reference driven
the same way: a probe sends a sample at every ``send_every`` ticks and reads at every ``read_every``
(tests/orchestrator/test_linkmodel_c.py, tests/orchestrator/test_linkmodel_stats.py)."""
from __future__ import annotations

import ctypes as C
from pathlib import Path

from orchestrator.linkmodel import Arrivals, LinkParams, Stream, c_fields
from orchestrator.links import Ring

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "orchestrator" / "cexec" / "linkmodel.c"


class Params(C.Structure):
    _fields_ = [("delay_ticks", C.c_int64), ("jitter_ticks", C.c_double), ("ticks_per_second", C.c_double),
                ("random", C.c_int), ("loss_model", C.c_int), ("loss", C.c_double),
                ("p_gb", C.c_double), ("p_bg", C.c_double), ("loss_good", C.c_double), ("loss_bad", C.c_double),
                ("dist", C.c_int), ("delay_mean", C.c_double), ("delay_std", C.c_double),
                ("delay_median", C.c_double), ("delay_sigma", C.c_double),
                ("trace", C.POINTER(C.c_double)), ("trace_n", C.c_int64),
                ("spike_p", C.c_double), ("spike_delay", C.c_double), ("spike_len", C.c_double),
                ("order", C.c_int)]


class Pcg(C.Structure):
    _fields_ = [(n, C.c_uint64) for n in ("s_hi", "s_lo", "i_hi", "i_lo")]


class Link(C.Structure):
    _fields_ = [("p", Params), ("g", Pcg), ("tpos", C.c_int64), ("spike_left", C.c_int64),
                ("log1mp", C.c_double), ("bad", C.c_int), ("last", C.c_double)]


class Queue(C.Structure):
    _fields_ = [("nv", C.c_int), ("cap", C.c_int64), ("head", C.c_int64), ("len", C.c_int64),
                ("arr", C.POINTER(C.c_double)), ("sent", C.POINTER(C.c_int64)), ("vals", C.POINTER(C.c_double)),
                ("fixed", C.c_int)]


def build_lib(dest: Path):
    """linkmodel.c alone as a shared library, with the C executor's flags (None without a compiler)."""
    from orchestrator import cbuild, fmubuild

    if cbuild.PLATFORM not in fmubuild.available()[0]:
        return None
    so = dest / "liblinkmodel.so"
    fmubuild.compile_c(cbuild.PLATFORM, [SRC], so, flags=cbuild.CFLAGS, libs=("m",))
    lib = C.CDLL(str(so))
    lib.lm_pcg64_double.restype = C.c_double
    lib.lm_pcg64_next.restype = C.c_uint64
    lib.lm_queue_read.restype = C.POINTER(C.c_double)
    lib.lm_queue_read.argtypes = [C.POINTER(Queue), C.c_double, C.POINTER(C.c_int64)]
    lib.lm_link_push.argtypes = [C.POINTER(Link), C.POINTER(Queue), C.c_int64, C.POINTER(C.c_double)]
    lib.lm_link_send.argtypes = [C.POINTER(Link), C.c_int64, C.POINTER(C.c_double)]
    lib.lm_queue_first.argtypes = [C.POINTER(Queue), C.POINTER(C.c_double), C.c_int64]
    lib.lm_queue_init.argtypes = [C.POINTER(Queue), C.c_int, C.c_int64]
    lib.lm_queue_push.argtypes = [C.POINTER(Queue), C.c_int, C.c_double, C.c_int64, C.POINTER(C.c_double)]
    lib.lm_link_resume.argtypes = [C.POINTER(Link), C.POINTER(Params), C.POINTER(Pcg), C.c_int64, C.c_int64,
                                   C.c_int, C.c_double]
    return lib


def c_link(lib, link, delay_ticks, jitter_ticks, base, seed, index):
    f = c_fields(link, delay_ticks, jitter_ticks, base, seed, index)
    trace = (C.c_double * max(1, len(f["trace"])))(*f["trace"])
    p = Params(**{k: v for k, v in f.items() if k in dict(Params._fields_) and k != "trace"})
    p.trace = C.cast(trace, C.POINTER(C.c_double))
    g = Pcg(f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])
    L = Link()
    assert lib.lm_link_init(C.byref(L), C.byref(p), C.byref(g)) == 0
    L._keep = trace
    return L


def py_ring(link: LinkParams | None, delay_ticks, jitter_ticks, base, seed, index) -> Ring:
    model = None
    if jitter_ticks or (link is not None and link.random):
        model = Arrivals(delay_ticks, jitter_ticks, link, base, Stream(seed, index))
    return Ring(delay_ticks, model, fifo=link is not None and link.order == "fifo")


def probe_python(link, n_send, send_every=4, read_every=1, delay_ticks=0, jitter_ticks=0.0, base=1000,
                 seed=1, index=0):
    """[(read tick, value held, its send tick)] of a probe whose value is its send tick."""
    ring = py_ring(link, delay_ticks, jitter_ticks, base, seed, index)
    ring.init(-1.0, 0)
    out = []
    for t in range(0, n_send * send_every, read_every):
        if t % send_every == 0:
            ring.publish(t, float(t))
        out.append((t, ring.read(t), ring.sent(t)))
    return out


def probe_c(lib, link, n_send, send_every=4, read_every=1, delay_ticks=0, jitter_ticks=0.0, base=1000,
            seed=1, index=0):
    L = c_link(lib, link, delay_ticks, jitter_ticks, base, seed, index)
    q = Queue()
    assert lib.lm_queue_init(C.byref(q), 1, 4) == 0
    v = (C.c_double * 1)(-1.0)
    lib.lm_queue_first(C.byref(q), v, 0)
    sent = C.c_int64()
    out = []
    try:
        for t in range(0, n_send * send_every, read_every):
            if t % send_every == 0:
                v[0] = float(t)
                assert lib.lm_link_push(C.byref(L), C.byref(q), t, v) >= 0
            r = lib.lm_queue_read(C.byref(q), float(t), C.byref(sent))
            out.append((t, r[0], sent.value))
    finally:
        lib.lm_queue_free(C.byref(q))
    return out


def arrivals_python(link, n, send_every=4, delay_ticks=0, jitter_ticks=0.0, base=1000, seed=1, index=0):
    """Each sample's arrival (None: lost), before the ordering rule."""
    m = Arrivals(delay_ticks, jitter_ticks, link, base, Stream(seed, index))
    return [m.arrival(k * send_every) for k in range(n)]


def arrivals_c(lib, link, n, send_every=4, delay_ticks=0, jitter_ticks=0.0, base=1000, seed=1, index=0):
    L = c_link(lib, link, delay_ticks, jitter_ticks, base, seed, index)
    a = C.c_double()
    out = []
    for k in range(n):
        out.append(a.value if lib.lm_link_send(C.byref(L), k * send_every, C.byref(a)) else None)
    return out


def handover(lib, link, n_first, n_then, send_every=4, delay_ticks=0, jitter_ticks=0.0, base=1000, seed=1, index=0):
    """The probe run by the Python Ring for n_first samples, then carried on by the C twin from
    Ring.c_state() (lm_link_resume, the queue's entries) beside the Python Ring: both reads."""
    ring = py_ring(link, delay_ticks, jitter_ticks, base, seed, index)
    ring.init(-1.0, 0)
    T = 0
    while T < n_first * send_every:
        if T % send_every == 0:
            ring.publish(T, float(T))
        ring.read(T)
        T += 1
    f = ring.c_state(base)
    trace = (C.c_double * max(1, len(f["trace"])))(*f["trace"])
    p = Params(**{k: v for k, v in f.items() if k in dict(Params._fields_) and k != "trace"})
    p.trace = C.cast(trace, C.POINTER(C.c_double))
    g = Pcg(f["s_hi"], f["s_lo"], f["i_hi"], f["i_lo"])
    L = Link()
    lib.lm_link_resume(C.byref(L), C.byref(p), C.byref(g), f["tpos"], f["spike_left"], f["bad"], f["last"])
    q = Queue()
    assert lib.lm_queue_init(C.byref(q), 1, 4) == 0
    (a0, v0, s0), *rest = f["entries"]
    lib.lm_queue_first(C.byref(q), (C.c_double * 1)(v0), s0)
    for a, v, s in rest:
        assert lib.lm_queue_push(C.byref(q), 1, a, s, (C.c_double * 1)(v)) == 0
    sent = C.c_int64()
    py, c = [], []
    try:
        for T in range(T, (n_first + n_then) * send_every):
            if T % send_every == 0:
                ring.publish(T, float(T))
                v = (C.c_double * 1)(float(T))
                assert lib.lm_link_push(C.byref(L), C.byref(q), T, v) >= 0
            py.append((T, ring.read(T), ring.sent(T)))
            r = lib.lm_queue_read(C.byref(q), float(T), C.byref(sent))
            c.append((T, r[0], sent.value))
    finally:
        lib.lm_queue_free(C.byref(q))
    return py, c


# the link models every C-against-Python test runs (tests/orchestrator/test_linkmodel_c.py, tests/fmus/test_linkfmu.py)
TRACE = (0.004, 0.0, 0.0125, 0.05, 0.002, 0.0031)
MODELS = {
    "jitter": None,
    "bernoulli": LinkParams(loss=0.2),
    "gilbert-elliott": LinkParams(loss_model="gilbert-elliott", p_gb=0.05, p_bg=0.3, loss_good=0.01, loss_bad=0.9),
    "normal": LinkParams(delay_dist="normal", delay_mean=0.004, delay_std=0.003),
    "lognormal": LinkParams(delay_dist="lognormal", delay_median=0.004, delay_sigma=0.8),
    "trace": LinkParams(delay_dist="trace", trace=TRACE),
    "spikes": LinkParams(spike_p=0.02, spike_delay=0.1, spike_len=5.0),
    "spike1": LinkParams(spike_p=0.1, spike_delay=0.01, spike_len=1.0),
    "all": LinkParams(loss_model="gilbert-elliott", p_gb=0.02, p_bg=0.25, loss_good=0.0, loss_bad=1.0,
                      delay_dist="lognormal", delay_median=0.003, delay_sigma=0.6, spike_p=0.01,
                      spike_delay=0.2, spike_len=8.0),
}
