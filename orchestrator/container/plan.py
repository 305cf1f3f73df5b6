"""The schedule of a scenario for the container's binary: the C executor's plan
(``orchestrator/cexec``: ``planner.make_plan`` of the run set up as ``run_scenario`` sets it up)
written as text after ``plan`` in ``resources/container.cfg``; ``c/container_exec.c`` reads it
back into the ``cx_plan`` and ``cx_instance`` structures of ``cexec.h`` and runs it with the
same ``cexec.c`` the orchestrator's native runs use.

Layout (whitespace-separated tokens; ``cexec.h`` has the meaning of every field)::

    cexec ABI n_inst base start stop T L cycles
    instances: per instance  fmi n_in in_vr* n_out (out_vr name)* n_rec first_pub n_pub first_cond n_cond
    head N (tick first_op n_ops reach steps)*      cycle N ...      tail N ...
    ops N (kind inst a b c h)*
    pubs N (ring out)*
    rings N (lm_params fields* s_hi s_lo i_hi i_lo tpos spike_left bad last sent n_trace trace*)*
    conds N (after first n status message expr)*      cond_list N index*
    expr N (op inst idx value)*

Values that must round-trip (step sizes, constants, link parameters) are written with ``repr``.
A ring is the planner's ``cx_ring_plan``: the link model's ``lm_params`` (``_LINK_FIELDS``, the
trace apart) and its generator's state at the start (64-bit halves as signed integers), so the
executor draws every arrival itself (``linkmodel.c``, the twin of ``linkmodel.py``); ``sent``
is the send tick of the value it holds before the first point.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from ..model import Scenario
from ..problems import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
C_DIR = Path(__file__).with_name("c")
CEXEC_DIR = ROOT / "cexec"


def _escape(text: str) -> str:
    return "".join(f"%{ord(c):02X}" if c in " \t\r\n%" else c for c in str(text)) or "%00"


def _items(p, name: str, typ) -> list:
    n = getattr(p, f"n_{name}")
    return list((typ * n).from_address(getattr(p, name))) if n else []


def _points(p, name: str, Point) -> list[str]:
    pts = _items(p, name, Point)
    return [f"{name} {len(pts)}"] + [f"{q.tick} {q.first_op} {q.n_ops} {q.reach} {q.steps}" for q in pts]


_LINK_FIELDS = ("delay_ticks", "jitter_ticks", "ticks_per_second", "random", "loss_model", "loss", "p_gb", "p_bg",
                "loss_good", "loss_bad", "dist", "delay_mean", "delay_std", "delay_median", "delay_sigma",
                "spike_p", "spike_delay", "spike_len", "order")


def _s64(v: int) -> int:
    """A 64-bit unsigned half as the signed integer of the same bits (the reader's strtoll)."""
    return v - (1 << 64) if v >= 1 << 63 else v


def _ring_lines(cp, rings) -> list[str]:
    """Per ring: its link model and state (the planner's ``cx_ring_plan``), the send tick of
    the held value and the trace's delays."""
    sent = {}
    for r, _a, t, _v in cp.ring_init:
        if r in sent:
            raise ScenarioError([f"link {r} has history before the first point; fix: export the scenario "
                                 "before any point runs"])
        sent[r] = t
    lines = []
    for k, r in enumerate(rings):
        lp, g = r.p, r.g
        trace = [lp.trace[j] for j in range(lp.trace_n)]
        vals = [repr(getattr(lp, n)) for n in _LINK_FIELDS]
        vals += [str(_s64(v)) for v in (g.s_hi, g.s_lo, g.i_hi, g.i_lo)]
        vals += [str(r.tpos), str(r.spike_left), str(r.bad), repr(r.last), str(sent.get(k, cp.plan.start)),
                 str(len(trace))] + [repr(d) for d in trace]
        lines.append(" ".join(vals))
    return lines


def serialise(cp, scen: Scenario) -> str:
    """The planner's plan ``cp`` as the configuration's text."""
    from ..cexec import Cond, ExprOp, Op, Point, Pub, RingPlan

    p = cp.plan
    lines = [f"cexec {p.abi} {p.n_inst} {p.base} {p.start} {p.stop} {p.T} {p.L} {p.cycles}"]
    for k, I in enumerate(cp.insts):
        ci = cp.cinsts[k]
        in_vr = list((ctypes.c_uint32 * ci.n_in).from_address(ci.in_vr)) if ci.n_in else []
        out_vr = list((ctypes.c_uint32 * ci.n_out).from_address(ci.out_vr)) if ci.n_out else []
        outs = " ".join(f"{vr} {_escape(n)}" for vr, n in zip(out_vr, I.out_names))
        lines.append(" ".join(map(str, [ci.fmi, ci.n_in, *in_vr, ci.n_out, outs, ci.n_rec if ci.rows else 0,
                                        ci.first_pub, ci.n_pub, ci.first_cond, ci.n_cond])))
    for name in ("head", "cycle", "tail"):
        lines += _points(p, name, Point)
    ops = _items(p, "ops", Op)
    lines += [f"ops {len(ops)}"] + [f"{o.kind} {o.inst} {o.a} {o.b} {o.c} {o.h!r}" for o in ops]
    pubs = _items(p, "pubs", Pub)
    lines += [f"pubs {len(pubs)}"] + [f"{u.ring} {u.out}" for u in pubs]
    rings = _items(p, "rings", RingPlan)
    lines += [f"rings {len(rings)}"] + _ring_lines(cp, rings)
    conds = _items(p, "conds", Cond)
    lines.append(f"conds {len(conds)}")
    for c, sc in zip(conds, scen.stop_when):
        lines.append(f"{c.after} {c.first} {c.n} {_escape(sc.status)} {_escape(sc.message or '-')} "
                     f"{_escape(sc.expr)}")
    cl = _items(p, "cond_list", ctypes.c_int32)
    lines += [f"cond_list {len(cl)}", " ".join(map(str, cl))]
    ex = _items(p, "expr", ExprOp)
    lines += [f"expr {len(ex)}"] + [f"{e.op} {e.inst} {e.idx} {e.value!r}" for e in ex]
    return "\n".join(lines) + "\n"


def plan_text(scen: Scenario) -> tuple[str, list[Path]]:
    """(the serialised plan, the executor's C files for sources/); ScenarioError naming what the
    C executor cannot run."""
    from ..cexec.planner import make_plan
    from ..loop import Stop
    from ..scheduler import prepared_run

    try:
        prepared = prepared_run(scen)
    except Stop as e:
        raise ScenarioError([f"the scenario's setup failed: {e.message}; fix: run the scenario and "
                             "fix what its run.json names"]) from None
    with prepared:
        cp = make_plan(prepared.run, prepared.run.algorithm)
        if isinstance(cp, str):
            raise ScenarioError([f"{scen.name}: the C executor cannot run this scenario: {cp}; a container "
                                 "runs its schedule with it; fix: change what it names"])
        text = serialise(cp, scen)
    from ..cexec import SOURCES

    sources = [CEXEC_DIR / n for n in SOURCES] + sorted(CEXEC_DIR.glob("*.h")) + [C_DIR / "container_exec.c"]
    return text, sources
