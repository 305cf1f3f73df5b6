"""The schedule of a scenario as the text the container's binary runs (``resources/container.cfg``
after ``plan``): the orchestrator's own plan (``plan.make_plan``: ranks, grids, links, stop
conditions) written out for the container's C loop (``c/container_exec.c``), which does what the
reference loop (``loop.py``) does, call for call.

Layout (whitespace-separated tokens)::

    algorithm gauss-seidel|jacobi  S E base
    instances N
      per instance: rank continuous end period first  nsrc (phase period)*  nout (vr name)*  rec_n
                    nin (vr source)*     source: d PRODUCER OUTPUT | r RING
    rings R
      per ring: producer output delay_ticks jitter_sequence(-1: none)
    jitter J
      per sequence: n draw*              (the numpy draws of the run, fixed at export)
    conditions C
      per condition: after_tick  status  message  ntokens token*   (an RPN program)

Jitter draws come from the same numpy Generator (``[seed, connection index]``) in the same
chunks as ``links.Ring``, as many as the producer publishes before stop: the container's links
see the run's arrival times bit for bit.
"""
from __future__ import annotations

import ast
from pathlib import Path

from ..model import Scenario
from ..problems import ScenarioError

C_DIR = Path(__file__).with_name("c")
FUNCS = {"abs": 1, "min": -1, "max": -1, "sqrt": 1, "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1,
         "atan": 1, "atan2": 2, "exp": 1, "log": 1, "log10": 1, "hypot": -1, "floor": 1, "ceil": 1,
         "degrees": 1, "radians": 1, "isfinite": 1, "isnan": 1}
CONSTS = {"pi": "3.141592653589793", "e": "2.718281828459045", "inf": "inf"}
BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Mod: "%", ast.Pow: "**",
          ast.FloorDiv: "//"}
CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


def _escape(text: str) -> str:
    return "".join(f"%{ord(c):02X}" if c in " \t\r\n%" else c for c in str(text)) or "%00"


def rpn(node, args: dict[str, tuple[int, int]]) -> list[str]:
    """An expression of a stop condition's lambda as RPN tokens; ``args``: argument name ->
    (instance index, output index)."""
    if isinstance(node, ast.Expression):
        return rpn(node.body, args)
    if isinstance(node, ast.Constant):
        return ["c", repr(float(node.value))]
    if isinstance(node, ast.Name):
        if node.id in args:
            return ["v", *map(str, args[node.id])]
        if node.id in CONSTS:
            return ["c", CONSTS[node.id]]
    if isinstance(node, ast.UnaryOp):
        op = {ast.USub: "neg", ast.UAdd: "pos", ast.Not: "not"}[type(node.op)]
        return rpn(node.operand, args) + [op]
    if isinstance(node, ast.BinOp):
        return rpn(node.left, args) + rpn(node.right, args) + [BINOPS[type(node.op)]]
    if isinstance(node, ast.BoolOp):
        out = rpn(node.values[0], args)
        for v in node.values[1:]:
            out += rpn(v, args) + ["and" if isinstance(node.op, ast.And) else "or"]
        return out
    if isinstance(node, ast.Compare):       # a < b < c: (a < b) and (b < c), b evaluated twice (pure)
        terms, left = [], node.left
        for op, right in zip(node.ops, node.comparators):
            terms.append(rpn(left, args) + rpn(right, args) + [CMPOPS[type(op)]])
            left = right
        out = terms[0]
        for t in terms[1:]:
            out += t + ["and"]
        return out
    if isinstance(node, ast.IfExp):
        return rpn(node.body, args) + rpn(node.orelse, args) + rpn(node.test, args) + ["ifelse"]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCS:
        out = []
        for a in node.args:
            out += rpn(a, args)
        return out + ["f", node.func.id, str(len(node.args))]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "bool":
        return rpn(node.args[0], args) + ["truth"]
    raise ValueError(f"cannot compile {ast.dump(node)[:80]}")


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


def _jitter_draws(ring, count: int) -> list[float]:
    """The draws ``links.Ring.publish`` makes for ``count`` publications (chunks of 1024)."""
    out: list[float] = []
    while len(out) < count:
        out.extend((ring.rng.random(1024) * ring.jit).tolist())
    return out[:count]


def _instances_part(plan, names, rings_of) -> list[str]:
    lines = [f"instances {len(names)}"]
    for name in names:
        I = plan.insts[name]
        v = I.spec.fmu.variables
        first = plan.S if I.continuous else plan.S + I.spec.phase_ticks
        src = " ".join(f"{ph} {per}" for ph, per in I.sources)
        ins = []
        for j, var in enumerate(I.in_names):
            d = next(((P, i) for jj, P, i in I.direct if jj == j), None)
            if d is not None:
                ins.append(f"{v[var].vr} d {names.index(d[0].name)} {d[1]}")
            else:
                ring = next(r for jj, r in I.rings if jj == j)
                ins.append(f"{v[var].vr} r {rings_of[id(ring)]}")
        lines.append(" ".join(map(str, [I.rank, int(I.continuous), int(I.end), I.period or 0, first,
                                        len(I.sources), src, len(I.out_names),
                                        " ".join(f"{v[o].vr} {_escape(o)}" for o in I.out_names), I.rec_n, len(ins),
                                        " ".join(ins)])))
    return lines


def plan_text(scen: Scenario) -> tuple[str, list[Path]]:
    """(the serialised plan, the executor's C files for sources/); ScenarioError naming what the
    container cannot run."""
    from .. import algorithms
    from ..model import REAL_TYPES
    from ..plan import make_plan

    problems = []
    for name, inst in scen.instances.items():
        for vn in list(inst.record):
            if inst.fmu.variables[vn].type not in REAL_TYPES:
                problems.append(f"instances.{name}.record: {vn} is {inst.fmu.variables[vn].type}; a container "
                                "records Real outputs only; fix: leave it out of record")
    for c in scen.connections:
        if scen.instances[c.src].fmu.variables[c.src_var].type not in REAL_TYPES:
            problems.append(f"connections[{c.index}]: {c.src}.{c.src_var} -> {c.dst}.{c.dst_var} is not Real; "
                            "a container links Real variables only")
    if problems:
        raise ScenarioError(problems)
    algo = algorithms.get(scen.algorithm)
    plan = make_plan(scen, algo)
    names = list(scen.instances)
    rings, rings_of, jitters = [], {}, []
    for name in names:
        for ring, i in plan.insts[name].pubs:
            rings_of[id(ring)] = len(rings)
            seq = -1
            if ring.jit:
                seq = len(jitters)
                jitters.append(_jitter_draws(ring, _publications(plan.insts[name], plan.S, plan.E)))
            rings.append(f"{names.index(name)} {i} {ring.d} {seq}")
    lines = [f"algorithm {scen.algorithm} {plan.S} {plan.E} {plan.base}"]
    lines += _instances_part(plan, names, rings_of)
    lines += [f"rings {len(rings)}", *rings, f"jitter {len(jitters)}"]
    lines += [f"{len(d)} " + " ".join(map(repr, d)) for d in jitters]
    lines.append(f"conditions {len(plan.conds)}")
    for cond in plan.conds:
        sc = cond.spec
        tree = ast.parse(sc.code, mode="eval").body
        args = {}
        for k, (iname, var) in enumerate(sc.refs):
            args[f"_a{k}"] = (names.index(iname), plan.insts[iname].out_index[var])
        try:
            toks = rpn(tree.body, args)
        except (ValueError, KeyError) as e:
            raise ScenarioError([f"stop_when[{sc.index}]: {sc.expr!r}: a container cannot evaluate it ({e})"]) from None
        lines.append(" ".join([str(cond.after), _escape(sc.status), _escape(sc.message or "-"),
                               _escape(sc.expr), str(len(toks)), *toks]))
    return "\n".join(lines) + "\n", [C_DIR / "container_exec.c"]
