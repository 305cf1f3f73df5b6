"""The dataflow graph of the discrete start-of-step instances (stepsemantics.py): their order
and the algebraic-loop check (an instance with standard semantics breaks a loop: a consumer
reads its outputs of the current point, computed by its previous step)."""
from __future__ import annotations

from .model import InstanceSpec, Scenario


def feeds_through(inst: InstanceSpec, out_var: str, in_var: str) -> bool:
    deps = inst.fmu.dependencies.get(out_var, None)
    if out_var not in inst.fmu.dependencies:
        return True
    return deps is None or in_var in deps


def dataflow_order(scen: Scenario) -> list[str]:
    """Topological order of the discrete instances over their zero-delay
    direct-feedthrough connections; raises ValueError naming a loop."""
    names = [n for n, i in scen.instances.items() if not i.end_of_step]
    edges: dict[str, set[str]] = {n: set() for n in names}
    # an edge src -> dst exists when a value written by src at t can be read by dst at t
    # and dst's outputs depend on that input (dst's output at t depends on src at t)
    for c in scen.connections:
        if c.src not in edges or c.dst not in edges or c.delay > 0:
            continue
        edges[c.src].add(c.dst)
    # For ordering, every zero-delay connection orders producer before consumer.
    # A cycle matters only when every consumer on it feeds the value through to the
    # output that closes the cycle; without ModelStructure information we assume it does.
    state: dict[str, int] = {}
    order: list[str] = []
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(edges[n], key=names.index):
            if state.get(m) == 1:
                loop = stack[stack.index(m):] + [m]
                if _loop_feeds_through(scen, loop):
                    raise ValueError("algebraic loop among direct-feedthrough instances: "
                                     + " -> ".join(loop))
                continue
            if state.get(m) is None:
                visit(m)
        stack.pop()
        state[n] = 2
        order.append(n)

    for n in names:
        if state.get(n) is None:
            visit(n)
    order.reverse()
    return order


def _loop_feeds_through(scen: Scenario, loop: list[str]) -> bool:
    # loop = [a, b, c, a]: check that for each consecutive (prev -> cur -> next), some
    # connection prev->cur enters an input that a connected output cur->next depends on
    for k in range(1, len(loop) - 1 + 1):
        prev, cur = loop[k - 1], loop[k]
        nxt = loop[k + 1] if k + 1 < len(loop) else loop[1]
        ins = [c.dst_var for c in scen.connections if c.src == prev and c.dst == cur and c.delay == 0]
        outs = [c.src_var for c in scen.connections if c.src == cur and c.dst == nxt and c.delay == 0]
        inst = scen.instances[cur]
        if not any(feeds_through(inst, o, i) for o in outs for i in ins):
            return False
    return True
