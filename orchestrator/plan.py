"""Planning a run: the per-instance run-time state and what each connection and condition needs.

:func:`make_plan` turns a validated Scenario into :class:`Plan`: one :class:`Inst` per
instance (its output list, recorded outputs first; its input copies and histories; its
communication grid if continuous), the transfer mode of each connection (chosen with the
algorithm's ``history_link``) and the stop conditions bound to output indices.  Nothing
is instantiated here; ``scheduler._Runner._setup_instances`` binds the backends.
"""
from __future__ import annotations

import math

from .conditions import make_condition_function
from .linkmodel import Arrivals, Stream
from .links import AgeTap, Ring
from .model import Scenario


class Inst:
    """The run-time state of one instance (slots: the master loop reads them per step)."""

    __slots__ = ("name", "spec", "b", "rank", "continuous", "period", "h", "out_names", "out_index",
                 "in_names", "direct", "blocks", "rings", "pubs", "row", "rec_n", "conds", "sources",
                 "steps", "end", "links", "sink")

    def __init__(self, name, spec):
        self.name = name
        self.spec = spec
        self.b = None               # the backend object (bound at setup)
        self.continuous = spec.continuous
        self.end = spec.end_of_step   # outputs after a step valid at its end (stepsemantics.py)
        self.out_names: list[str] = []
        self.out_index: dict[str, int] = {}
        self.in_names: list[str] = []
        self.direct: list = []      # (input index j, producer, output index i) of zero-delay connections
        self.blocks: list = []      # the same grouped: (j0, j1, producer backend, itemgetter) ...
        self.links: list = []       # at setup: (j, producer backend, i) of the zero-delay inputs, ungrouped
        self.rings: list = []       # (input index j, Ring)
        self.pubs: list = []        # (Ring, output index i) this instance publishes into
        self.row = None             # the recorder's row(t, values), or None
        self.sink = None            # the recorder's row sink (results.RowStore) when ``row`` is its row alone
        self.rec_n = 0
        self.conds: list = []
        self.sources: list[tuple[int, int]] = []
        self.steps = 0

    def need_output(self, var: str) -> int:
        i = self.out_index.get(var)
        if i is None:
            i = self.out_index[var] = len(self.out_names)
            self.out_names.append(var)
        return i

    def next_tick(self, t: int, stop: int) -> int:
        """The tick this instance steps to from its point t (its next point, or stop for a
        continuous instance; a discrete one's next point may be >= stop: it is not stepped)."""
        return self.next_point(t, stop) if self.continuous else t + self.period

    def next_point(self, t: int, stop: int) -> int:
        """Next communication point of a continuous instance after tick t."""
        best = stop
        for ph, per in self.sources:
            if t < ph:
                n = ph
            else:
                n = ph + per * ((t - ph) // per + 1)
            if n < best:
                best = n
        return best


class Cond:
    """A stop condition bound to the outputs it reads: ``fn(*args)`` with args the backends;
    ``error``: the domain error its evaluation raised (then ``fn`` returned True)."""

    __slots__ = ("spec", "fn", "args", "after", "error")

    def __init__(self):
        self.error = None


class Plan:
    def __init__(self, S: int, E: int, base: int):
        self.S, self.E, self.base = S, E, base
        self.insts: dict[str, Inst] = {}
        self.conds: list[Cond] = []
        self.conn_modes: list[str] = []
        self.ages: set = set()       # the age_to inputs fed (a grouped connection feeds one)


def make_plan(scen: Scenario, algorithm) -> Plan:
    tb = scen.timebase
    plan = Plan(tb.ticks(scen.start), tb.ticks(scen.stop), tb.ticks_per_second)
    _instances(scen, plan)
    _connections(scen, plan, algorithm)
    _continuous_grids(scen, plan)
    _conditions(scen, plan)
    return plan


def _instances(scen: Scenario, plan: Plan) -> None:
    ranks = {n: r for r, n in enumerate(scen.order)}
    for name, spec in scen.instances.items():
        if spec.end_of_step:
            ranks[name] = len(ranks)
    # output lists: recorded first, in the scenario's order
    for name, spec in scen.instances.items():
        I = Inst(name, spec)
        I.rank = ranks[name]
        I.period = spec.period_ticks
        I.h = spec.period_ticks / plan.base if spec.period_ticks else 0.0
        for v in spec.record:
            I.need_output(v)
        I.rec_n = len(spec.record)
        plan.insts[name] = I


def _connections(scen: Scenario, plan: Plan, algorithm) -> None:
    tb = scen.timebase
    for c in scen.connections:
        P, C = plan.insts[c.src], plan.insts[c.dst]
        i = P.need_output(c.src_var)
        j = len(C.in_names)
        C.in_names.append(c.dst_var)
        d_ticks = tb.ticks(c.delay)
        link = c.link
        use_ring = d_ticks > 0 or c.jitter > 0 or link is not None or algorithm.history_link(P.end, C.end)
        if use_ring:
            model = None
            if c.jitter > 0 or (link is not None and link.random):
                # one generator per connection: numpy's PCG64 seeded [seed, index] (linkmodel.py)
                model = Arrivals(d_ticks, float(c.jitter * plan.base), link, plan.base,
                                 Stream(scen.seed, c.index))
            ring = Ring(d_ticks, model, fifo=link is not None and link.order == "fifo")
            C.rings.append((j, ring))
            P.pubs.append((ring, i))
            plan.conn_modes.append("history")
            if link is not None and link.age_to and link.age_to not in plan.ages:
                plan.ages.add(link.age_to)
                A = plan.insts[link.age_to[0]]
                A.rings.append((len(A.in_names), AgeTap(ring, plan.base)))
                A.in_names.append(link.age_to[1])
        else:
            C.direct.append((j, P, i))   # P replaced by its backend object at setup
            plan.conn_modes.append("direct")


def _continuous_grids(scen: Scenario, plan: Plan) -> None:
    """Each continuous instance's communication grid: the points of the discrete instances
    connected to its group (of continuous instances connected to each other) and its own rate."""
    tb, S, insts = scen.timebase, plan.S, plan.insts
    cont = [n for n, i in insts.items() if i.continuous]
    group = {n: {n} for n in cont}
    for c in scen.connections:
        if c.src in group and c.dst in group and group[c.src] is not group[c.dst]:
            merged = group[c.src] | group[c.dst]
            for n in merged:
                group[n] = merged
    for n in cont:
        srcs = set()
        for m in group[n]:
            I = insts[m]
            if I.period:
                srcs.add((S + I.spec.phase_ticks, I.period))
            for c in scen.connections:
                if m not in (c.src, c.dst):
                    continue
                other = c.dst if c.src == m else c.src
                O = insts[other]
                if O.continuous:
                    continue
                ph = S + O.spec.phase_ticks
                d = tb.ticks(c.delay)
                if d == 0:
                    srcs.add((ph, O.period))
                else:
                    # delayed samples: X's state exactly at t - d (X -> consumer), or X
                    # steps when a delayed value arrives (producer -> X)
                    srcs.add((ph - d, O.period) if c.src == m else (ph + d, O.period))
        insts[n].sources = sorted(srcs)


def _conditions(scen: Scenario, plan: Plan) -> None:
    """Stop conditions as lambdas of the backends reading ``vals[index]`` directly."""
    for sc in scen.stop_when:
        _, body = sc.code.split(":", 1)
        arg_names = []
        for k, (iname, var) in reversed(list(enumerate(sc.refs))):
            idx = plan.insts[iname].need_output(var)
            body = body.replace(f"_a{k}", f"_b{iname}.vals[{idx}]")
            if iname not in arg_names:
                arg_names.insert(0, iname)
        cond = Cond()
        fn = make_condition_function(f"lambda {', '.join('_b' + a for a in arg_names)}:{body}", cond)
        cond.spec, cond.fn, cond.after = sc, fn, math.ceil(sc.after * plan.base)
        cond.args = arg_names
        plan.conds.append(cond)
        for iname in arg_names:
            plan.insts[iname].conds.append(cond)
