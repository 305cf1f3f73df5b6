"""The link FMU ``NetworkLink``: one connection's link model as a native FMU (FMI 2.0 and 3.0), for
users who wire the project's FMUs in their own tool.

Built by ``quadfmu build`` with the other native FMUs, into ``build/fmus/links/native/NetworkLink.fmu``
(FMI 2.0) and ``build/fmus/links/native/fmi3/NetworkLink.fmu`` (FMI 3.0), from the variable table
below and its C model ``orchestrator/cexec/linkfmu.c`` (the link models of
``orchestrator/cexec/linkmodel.c``, the twin of ``orchestrator/linkmodel.py``).

What it does at ``doStep(t, h)`` (outputs valid at t, held over [t, t + h), as every sampled
component of the project): with T = round(t * ticks_per_second), the value of ``u`` is sent as a
sample at T (``use_u_time = false``), or, with ``use_u_time = true``, at
round(u_time * ticks_per_second) and only when ``u_time`` changed since the last sample (the host
supplies the producer's send time, e.g. the producer's own time output); then ``y`` is the value
held at T under the link model and the ordering rule, ``age`` = (T - its send tick) /
ticks_per_second. Before any arrival, y is ``u`` as set before initialisation (sent at the start).
The models, their parameters and the draws are the orchestrator's (orchestrator/README.md,
"Connections, delays, jitter and link models"): ``seed`` and ``stream`` give the generator
``numpy.random.default_rng([seed, stream])``, the orchestrator's stream of connection index
``stream`` in a scenario of that seed. No ``delay_dist = "trace"`` (an FMU reads no files).

What differs from the orchestrator when a host steps it at a fixed rate: without ``use_u_time``
every doStep is a sent sample, so a host stepping the link faster than the producer sends each
held producer value several times (each with its own draws: a repeated sample can survive a
loss), and the send time is the link's step, not the producer's; a sample becomes visible at the
link's first step at or after its arrival, so arrivals between steps are seen up to one link
step late. With ``use_u_time``, a ``ticks_per_second`` that is the scenario's time base, the link
stepped at every consumer point before the consumer and the producer's time as ``u_time``, the
link delivers exactly the samples of the orchestrator's connection (``tests/fmus/test_linkfmu.py``).
"""
from __future__ import annotations

from pathlib import Path

from modelkit.schema import bounded, calculated, table


class NetworkLink:
    """The variable table and description of the link FMU (quadfmu.model_description.describe)."""

    description = ("One network link: samples of u delivered as y after a fixed, jittered and drawn "
                   "delay (normal or lognormal), with Bernoulli or Gilbert-Elliott loss, spikes and "
                   "an ordering rule (latest or fifo); age is the held sample's age. "
                   "The orchestrator's link models (quadfmu, orchestrator/README.md).")
    MODEL_MODULE = "orchestrator.cexec.linkfmu"   # the C model: orchestrator/cexec/linkfmu.c
    SAMPLED = True
    FEEDTHROUGH = True
    # the ranges orchestrator/cexec/linkfmu.c's mk_setup accepts (FMI min / max)
    PARAMETERS = bounded(table(
        ("delay", "s", "fixed delay", 0.0),
        ("jitter", "s", "uniform extra delay in [0, jitter)", 0.0),
        ("loss", "1", "Bernoulli loss probability per sample (loss_model = 0)", 0.0),
        ("loss_model", "1", "0: Bernoulli, 1: Gilbert-Elliott", 0),
        ("p_gb", "1", "Gilbert-Elliott: good -> bad per sample", 0.0),
        ("p_bg", "1", "Gilbert-Elliott: bad -> good per sample", 1.0),
        ("loss_good", "1", "Gilbert-Elliott: loss probability in the good state", 0.0),
        ("loss_bad", "1", "Gilbert-Elliott: loss probability in the bad state", 1.0),
        ("delay_dist", "1", "random delay added: 0 none, 1 normal (clamped at 0), 2 lognormal", 0),
        ("delay_mean", "s", "normal: mean", 0.0),
        ("delay_std", "s", "normal: standard deviation", 0.0),
        ("delay_median", "s", "lognormal: median", 0.001),
        ("delay_sigma", "1", "lognormal: sigma of the log", 0.0),
        ("spike_p", "1", "probability per sample that a spike starts", 0.0),
        ("spike_delay", "s", "extra delay of the samples in a spike", 0.0),
        ("spike_len", "1", "mean spike length (samples, geometric)", 1.0),
        ("order", "1", "0: latest (a sample overtaken by a newer one is dropped), 1: fifo", 0),
        ("seed", "1", "the run's seed", 0),
        ("stream", "1", "the stream (the connection index of the orchestrator)", 0),
        ("ticks_per_second", "1", "time base: times are rounded to ticks of 1/ticks_per_second s", 1000000.0),
        ("use_u_time", "1", "true: u_time is the send time, a sample is sent when it changes", False),
    ), {**{n: (0.0, 1.0) for n in ("loss", "p_gb", "p_bg", "loss_good", "loss_bad", "spike_p")},
        **{n: (0.0, None) for n in ("delay", "jitter", "delay_mean", "delay_std", "delay_median", "delay_sigma",
                                    "spike_delay", "seed", "stream")},
        "loss_model": (0, 1), "delay_dist": (0, 2), "order": (0, 1), "spike_len": (1.0, None),
        "ticks_per_second": (1.0, 1e12)})
    INPUTS = table(
        ("u", "1", "the value sent", 0.0),
        ("u_time", "s", "its send time (with use_u_time)", 0.0),
    )
    # after initialisation y is u as set before it (calculated), age 0
    OUTPUTS = calculated(table(
        ("y", "1", "the value delivered (held until a newer sample arrives); after initialisation: u", 0.0),
        ("age", "s", "the age of the held value: time minus its send time", 0.0),
    ), ("y",))


def adapters() -> list[tuple[Path, type]]:
    """(source, description class) pairs for quadfmu.native.build_native."""
    return [(Path(__file__), NetworkLink)]


LINKS_DIR = "links"   # under build/fmus: links/native/NetworkLink.fmu, links/native/fmi3/NetworkLink.fmu
