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
    pubs N (ring out)*      rings N (delay jitter sequence)*
    draws N (n draw*)*                             the jitter draws of the run, per distinct sequence
    conds N (after first n status message expr)*      cond_list N index*
    expr N (op inst idx value)*

Values that must round-trip (step sizes, constants, draws) are written with ``repr``.  A link
with jitter gets the draws the run makes (``links.Ring``: its numpy Generator seeded with
``[seed, connection index]``, blocks of ``links.DRAW_BLOCK``), as many as its producer publishes
before stop, fixed at export; the executor asks for them block by block (``CX_DRAWS``).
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


def _publications(I, S: int, E: int) -> int:
    """How many values instance I publishes before stop (one per step)."""
    if not I.continuous:
        first = S + I.spec.phase_ticks
        return 0 if first >= E else (E - 1 - first) // I.period + 1
    n, t = 0, S
    while t < E:
        n += 1
        t = I.next_point(t, E)
    return n


def _draws(cp) -> tuple[list[list[float]], list[int]]:
    """(the distinct draw sequences, per ring its sequence or -1): each jittered ring's draws for
    every publication of its producer, in the blocks ``links.Ring`` draws them."""
    from ..links import DRAW_BLOCK

    S, E = cp.plan.start, cp.plan.stop
    producer = {}
    for I in cp.insts:
        for ring, _ in I.pubs:
            producer[id(ring)] = I
    seqs, seq_of = [], []
    for ring in cp.rings:
        if not ring.jit:
            seq_of.append(-1)
            continue
        n = _publications(producer[id(ring)], S, E)
        d: list[float] = []
        while len(d) < n:
            d.extend((ring.rng.random(DRAW_BLOCK) * ring.jit).tolist())
        if d in seqs:
            seq_of.append(seqs.index(d))
        else:
            seq_of.append(len(seqs))
            seqs.append(d)
    return seqs, seq_of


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
    seqs, seq_of = _draws(cp)
    lines += [f"rings {len(rings)}"] + [f"{r.delay} {r.jitter!r} {seq_of[k]}" for k, r in enumerate(rings)]
    lines += [f"draws {len(seqs)}"] + [f"{len(d)} " + " ".join(map(repr, d)) for d in seqs]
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
        raise ScenarioError([f"the scenario's setup failed: {e.message}; fix: run it (quadfmu run) and "
                             "fix what its run.json names"]) from None
    with prepared:
        cp = make_plan(prepared.run, prepared.run.algorithm)
        if isinstance(cp, str):
            raise ScenarioError([f"{scen.name}: the C executor cannot run this scenario: {cp}; a container "
                                 "runs its schedule with it; fix: change what it names"])
        text = serialise(cp, scen)
    sources = sorted(CEXEC_DIR.glob("*.c")) + sorted(CEXEC_DIR.glob("*.h")) + [C_DIR / "container_exec.c"]
    return text, sources
