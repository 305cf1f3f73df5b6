"""Stop conditions: the expression compiler (a safe subset of Python) and the validator.

Bounded by construction: ``**`` is float power (``math.pow``: a huge power overflows at once
instead of computing a big integer for hours with signals waiting), integer literals are
bounded, every constant sub-expression is evaluated at load (an error there is a load
problem), only numeric constants are allowed and one trial evaluation finds type errors
(``min(x)``, ``sqrt(x, y)``) at load.  At run time a domain error (division by zero, ``sqrt``
or ``log`` of a negative, an overflow) does not escape: the condition records it on its
holder (``Cond.error``) and reports true, and the loop ends the run "failed" naming the
condition, the error and the time (``loop.condition``)."""
from __future__ import annotations

import ast
import math
import re
from fractions import Fraction

from .model import NUMERIC_TYPES, STOP_KEYS, InstanceSpec, StopCondition
from .problems import Problems

# names usable in stop_when expressions (besides instance.variable references)
SAFE_FUNCS = {
    "abs": abs, "min": min, "max": max,
    **{n: getattr(math, n) for n in ("sqrt", "sin", "cos", "tan", "asin", "acos", "atan",
                                     "atan2", "exp", "log", "log10", "hypot", "floor",
                                     "ceil", "degrees", "radians", "isfinite", "isnan")},
    "pi": math.pi, "e": math.e, "inf": math.inf,
}


_ALLOWED_NODES = (ast.Expression, ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Call,
                  ast.Constant, ast.Name, ast.Attribute, ast.Load, ast.And, ast.Or, ast.Not,
                  ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Mod, ast.Pow, ast.FloorDiv, ast.USub,
                  ast.UAdd, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.IfExp)


_NUMBER = NUMERIC_TYPES
MAX_EXPR_CHARS = 10_000
MAX_LITERAL = 2 ** 64       # integer literals beyond this (a 5000-digit number) are refused
# what a condition's evaluation may raise: recorded as the condition's error, never raised
RUNTIME_ERRORS = (ArithmeticError, ValueError, TypeError)


def _pow(a, b):
    """``a ** b`` of a stop expression: float power (OverflowError at once, never a big int)."""
    return math.pow(a, b)


def compile_condition(expr: str, known: dict[str, set[str]], types: dict | None = None):
    """Parse a stop expression; return (lambda_source, refs) or raise ValueError.

    ``inst.var`` (or ``inst.a.b`` for a variable named ``a.b``) becomes an
    argument; only arithmetic, comparisons, boolean operators and the
    functions in SAFE_FUNCS are allowed."""
    if len(expr) > MAX_EXPR_CHARS:
        raise ValueError(f"the expression has {len(expr)} characters, more than {MAX_EXPR_CHARS}")
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as e:
        raise ValueError(f"syntax error in {expr!r}: {e.msg}") from None
    except (ValueError, RecursionError, MemoryError) as e:   # too deep, a literal too long
        raise ValueError(f"cannot parse {expr[:60]!r}: {type(e).__name__} {e}".strip()) from None
    t = _References(known, types or {})
    try:
        new = t.visit(tree)
    except RecursionError:
        raise ValueError(f"{expr[:60]!r} is nested too deeply") from None
    if not t.refs:
        raise ValueError(f"{expr!r} references no INSTANCE.VARIABLE")
    _fold_constants(new.body, expr)
    body = ast.unparse(new)
    args = ", ".join(f"_a{i}" for i in range(len(t.refs)))
    src = f"lambda {args}: bool({body})"
    trial = _Holder()
    make_condition_function(src, trial)(*([1.0] * len(t.refs)))
    if isinstance(trial.error, TypeError):
        raise ValueError(f"{expr!r}: {trial.error}")
    return src, t.refs


class _Holder:
    error: BaseException | None = None


def _env(holder) -> dict:
    return {"__builtins__": {"bool": bool}, **SAFE_FUNCS, "_pow": _pow, "_holder": holder}


def _fold_constants(node, expr: str) -> None:
    """Evaluate every sub-expression that references no variable; its error is a load problem."""
    if isinstance(node, ast.expr) and not isinstance(node, (ast.Constant, ast.Name)) and not any(
            isinstance(n, ast.Name) and n.id.startswith("_a") for n in ast.walk(node)):
        sub = ast.unparse(node)
        try:
            eval(compile(ast.fix_missing_locations(ast.Expression(node)), "<stop_when>", "eval"), _env(None))
        except RUNTIME_ERRORS as e:
            raise ValueError(f"{sub!r} in {expr!r} cannot be evaluated: {type(e).__name__}: {e}") from None
        return
    for child in ast.iter_child_nodes(node):
        _fold_constants(child, expr)


def _dotted(node) -> list[str] | None:
    names = []
    while isinstance(node, ast.Attribute):
        names.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        names.append(node.id)
        return list(reversed(names))
    return None


class _References(ast.NodeTransformer):
    """Replaces each ``INST.VAR`` by an argument ``_aK`` (``refs[K]``); refuses anything else
    but the allowed nodes, names and calls."""

    def __init__(self, known: dict[str, set[str]], types: dict):
        self.known = known
        self.types = types      # {instance: {variable: type}}: names of the wrong type
        self.refs: list[tuple[str, str]] = []

    def visit_Attribute(self, node):
        d = _dotted(node)
        if d is None or d[0] not in self.known:
            raise ValueError(f"{ast.unparse(node)!r} is not INSTANCE.VARIABLE "
                             f"(instances: {', '.join(sorted(self.known))})")
        return self._ref(d[0], ".".join(d[1:]), node)

    def visit_Subscript(self, node):
        """An FMI 3.0 array element ``INST.y[2]`` / ``INST.A[1, 2]`` (1-based, integer literals)."""
        d = _dotted(node.value)
        elts = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        if d is None or d[0] not in self.known or len(d) < 2 or not all(
                isinstance(e, ast.Constant) and type(e.value) is int for e in elts):
            raise ValueError(f"{ast.unparse(node)!r} is not INSTANCE.ARRAY[i] or INSTANCE.ARRAY[i, j] "
                             "with integer indices")
        return self._ref(d[0], f"{'.'.join(d[1:])}[{','.join(str(e.value) for e in elts)}]", node)

    def _ref(self, inst: str, var: str, node):
        known, refs = self.known, self.refs
        if var not in known[inst]:
            t = self.types.get(inst, {}).get(var)
            if t is not None:
                raise ValueError(f"{inst}.{var} is {t}{' (an array)' if t in _NUMBER else ''}; "
                                 "stop conditions take numeric and Boolean scalars or array elements")
            raise ValueError(f"{inst!r} has no numeric variable {var!r}")
        key = (inst, var)
        if key not in refs:
            refs.append(key)
        return ast.copy_location(ast.Name(id=f"_a{refs.index(key)}", ctx=ast.Load()), node)

    def visit_BinOp(self, node):
        node = self.generic_visit(node)
        if isinstance(node.op, ast.Pow):   # float power: bounded time whatever the operands
            return ast.copy_location(ast.Call(func=ast.Name(id="_pow", ctx=ast.Load()),
                                              args=[node.left, node.right], keywords=[]), node)
        return node

    def visit_Constant(self, node):
        v = node.value
        if type(v) not in (int, float, bool):
            raise ValueError(f"constant {v!r} not allowed (stop expressions compare numbers)")
        if type(v) is int and abs(v) > MAX_LITERAL:
            raise ValueError(f"integer literal of {len(str(abs(v)))} digits not allowed (at most 2**64)")
        return node

    def visit_Name(self, node):
        if node.id not in SAFE_FUNCS:
            if node.id in self.known:
                raise ValueError(f"{node.id!r} is an instance; write {node.id}.VARIABLE")
            raise ValueError(f"unknown name {node.id!r} (allowed functions: "
                             f"{', '.join(sorted(SAFE_FUNCS))})")
        return node

    def visit_Call(self, node):
        if not isinstance(node.func, ast.Name) or node.func.id not in SAFE_FUNCS or node.keywords:
            raise ValueError(f"call {ast.unparse(node.func)!r} not allowed (allowed: "
                             f"{', '.join(sorted(SAFE_FUNCS))})")
        node.args = [self.visit(a) for a in node.args]
        return node

    def generic_visit(self, node):
        if not isinstance(node, _ALLOWED_NODES):
            raise ValueError(f"{type(node).__name__} not allowed in a stop expression")
        return super().generic_visit(node)


def make_condition_function(src: str, holder=None):
    """The function of a compiled condition ``lambda ARGS: BODY``: BODY's value, or, when its
    evaluation raises a domain error (RUNTIME_ERRORS), True with the error stored on
    ``holder.error`` (the loop then ends the run naming it)."""
    head, body = src.split(":", 1)
    code = (f"def _stop({head[len('lambda'):].strip()}):\n"
            f"    try:\n        return {body.strip()}\n"
            f"    except _errors as e:\n        _holder.error = e\n        return True\n")
    env = _env(holder if holder is not None else _Holder())
    env["_errors"] = RUNTIME_ERRORS
    exec(compile(code, "<stop_when>", "exec"), env)
    return env["_stop"]



def validate_stop_conditions(raw: dict, instances: dict[str, InstanceSpec], raw_insts: dict,
                             P: Problems) -> list[StopCondition]:
    """The compiled ``stop_when`` conditions of ``raw``; every problem is added to ``P``
    (expressions are compiled only when every instance loaded: their names are known)."""
    stop_when: list[StopCondition] = []
    raw_stop = raw.get("stop_when", [])
    if isinstance(raw_stop, dict):
        raw_stop = [raw_stop]
    if not isinstance(raw_stop, list):
        P.add(("stop_when",), "stop_when must be a list of tables", "write [[stop_when]] with expr = \"...\"")
        raw_stop = []
    known = {n: {v.name for v in i.fmu.variables.values() if v.type in NUMERIC_TYPES and not v.shape}
             for n, i in instances.items()}
    known_all = {n: {v.name: v.type for v in i.fmu.variables.values()} for n, i in instances.items()}
    for i, s in enumerate(raw_stop):
        cond = _stop_condition(i, s, known, instances and len(instances) == len(raw_insts), P, known_all)
        if cond is not None:
            stop_when.append(cond)
    return stop_when


def _stop_condition(i: int, s, known: dict[str, set[str]], compile_it: bool,
                    P: Problems, known_all: dict | None = None) -> StopCondition | None:
    keys = ("stop_when", i)
    if isinstance(s, str):
        s = {"expr": s}
    if not isinstance(s, dict) or "expr" not in s:
        P.add(keys, "a stop condition needs expr", "write { expr = \"plant.z > 0.05\", status = \"crashed\" }")
        return None
    for k in s:
        if k not in STOP_KEYS:
            P.add(keys + (k,), f"unknown key {k!r}", f"use one of {', '.join(sorted(STOP_KEYS))}")
    after = P.frac(keys + ("after",), s.get("after", 0), "after") or Fraction(0)
    status = s.get("status", "stopped")
    if not isinstance(status, str) or not re.match(r"^[A-Za-z_][\w-]*$", status):
        P.add(keys + ("status",), f"status must be a word, got {status!r}", "write e.g. status = \"crashed\"")
        status = "stopped"
    if status in ("completed", "running", "interrupted"):
        P.add(keys + ("status",), f"status {status!r} is reserved", "use e.g. \"crashed\" or \"stopped\"")
    if not isinstance(s["expr"], str):
        P.add(keys + ("expr",), "expr must be a string", "write expr = \"plant.z > 0.05\"")
        return None
    if not compile_it:
        return None
    try:
        src, refs = compile_condition(s["expr"], known, known_all)
        make_condition_function(src)
    except ValueError as e:
        P.add(keys + ("expr",), str(e), "write a comparison of INSTANCE.VARIABLE values, "
              "e.g. \"abs(plant.phi) > 1.396\"", needle=s["expr"])
        return None
    return StopCondition(i, s["expr"], after, status, str(s.get("message", "")), refs, src)
