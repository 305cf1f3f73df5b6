"""Stop expressions compiled for the C executor: the stack machine of ``cexec.h`` (``CX_E_*``).

:func:`compile_expr` turns a stop condition's compiled lambda (``StopCondition.code``, the
restricted Python of ``conditions.py``) into ``(op, inst, idx, value)`` tuples that the
executor evaluates with Python's float semantics (truth ``!= 0``, NaN true; ``and`` / ``or``
give an operand; chained comparisons as ``and``; ``%`` and ``//`` as CPython's float
operators; every case where Python raises is handed back to the host: ``CX_DEFER``).
It raises :class:`NotCompilable` for what the stack machine does not do the same way: an
integer operation whose exact result might leave the doubles (two integer operands of
``+ - * % // **``, a negated integer that is not a literal, an integer literal beyond 2**53),
``hypot`` (CPython's own algorithm), a constant that is not a number.
"""
from __future__ import annotations

import ast
import math

# opcodes: the enum of cexec.h, in its order
(CONST, VAR, NEG, NOT, ADD, SUB, MUL, DIV, MOD, FLOORDIV, POW, LT, LE, GT, GE, EQ, NE,
 ABS, SQRT, SIN, COS, TAN, ASIN, ACOS, ATAN, EXP, LOG, LOG10, FLOOR, CEIL, DEGREES, RADIANS,
 ISFINITE, ISNAN, ATAN2, MIN, MAX, JUMP_IF_FALSE_OR_POP, JUMP_IF_TRUE_OR_POP, POP_JUMP_IF_FALSE,
 JUMP) = range(1, 42)

_BIN = {ast.Add: ADD, ast.Sub: SUB, ast.Mult: MUL, ast.Div: DIV, ast.Mod: MOD, ast.FloorDiv: FLOORDIV,
        ast.Pow: POW}
_CMP = {ast.Lt: LT, ast.LtE: LE, ast.Gt: GT, ast.GtE: GE, ast.Eq: EQ, ast.NotEq: NE}
_FN1 = {"abs": ABS, "sqrt": SQRT, "sin": SIN, "cos": COS, "tan": TAN, "asin": ASIN, "acos": ACOS,
        "atan": ATAN, "exp": EXP, "log": LOG, "log10": LOG10, "floor": FLOOR, "ceil": CEIL,
        "degrees": DEGREES, "radians": RADIANS, "isfinite": ISFINITE, "isnan": ISNAN}
_INT_RESULT = {"floor", "ceil", "isfinite", "isnan"}     # Python ints (bool is an int)
_CONSTS = {"pi": math.pi, "e": math.e, "inf": math.inf}
_MAX_EXACT = 2 ** 53


class NotCompilable(ValueError):
    """The expression has an operation the stack machine would not do as Python does."""


def compile_expr(code: str, refs: list, var: dict) -> list[tuple[int, int, int, float]]:
    """``code``: ``lambda _a0, ...: bool(EXPR)``; ``refs[k]`` the (instance, variable) of
    ``_ak``; ``var[(instance, variable)]`` -> (instance index, output index)."""
    lam = ast.parse(code, mode="eval").body
    if not isinstance(lam, ast.Lambda):
        raise NotCompilable("not a lambda")
    body = lam.body
    if isinstance(body, ast.Call) and isinstance(body.func, ast.Name) and body.func.id == "bool":
        body = body.args[0]
    out: list[list] = []
    _Compiler(out, refs, var).emit(body)
    return [tuple(o) for o in out]


class _Compiler:
    def __init__(self, out, refs, var):
        self.out, self.refs, self.var = out, refs, var

    def op(self, code, inst=0, idx=0, value=0.0) -> int:
        self.out.append([code, inst, idx, float(value)])
        return len(self.out) - 1

    def patch(self, at: int) -> None:
        self.out[at][2] = len(self.out)

    def emit(self, n) -> str:
        """Emit ``n``; its static type: "f" a float, "i" an int (bool included), "m" either."""
        visit = getattr(self, f"_{type(n).__name__}", None)
        if visit is None:
            raise NotCompilable(type(n).__name__)
        return visit(n)

    def _Constant(self, n) -> str:
        v = n.value
        if isinstance(v, bool) or isinstance(v, int):
            if abs(int(v)) > _MAX_EXACT:
                raise NotCompilable(f"the integer {v} is beyond 2**53")
            self.op(CONST, value=float(v))
            return "i"
        if isinstance(v, float):
            self.op(CONST, value=v)
            return "f"
        raise NotCompilable(f"the constant {v!r}")

    def _Name(self, n) -> str:
        if n.id in _CONSTS:
            self.op(CONST, value=_CONSTS[n.id])
            return "f"
        if n.id.startswith("_a") and n.id[2:].isdigit():
            inst, idx = self.var[tuple(self.refs[int(n.id[2:])])]
            self.op(VAR, inst, idx)
            return "f"
        raise NotCompilable(f"the name {n.id!r}")

    def _UnaryOp(self, n) -> str:
        if isinstance(n.op, ast.USub) and isinstance(n.operand, ast.Constant) and type(n.operand.value) in (int, bool):
            return self.emit(ast.Constant(-n.operand.value))     # Python's -int: no -0.0
        t = self.emit(n.operand)
        if isinstance(n.op, ast.UAdd):
            return t
        if isinstance(n.op, ast.Not):
            self.op(NOT)
            return "i"
        if isinstance(n.op, ast.USub):
            if t != "f":
                raise NotCompilable("a negated integer (its zero has no sign)")
            self.op(NEG)
            return "f"
        raise NotCompilable(type(n.op).__name__)

    def _BinOp(self, n) -> str:
        code = _BIN.get(type(n.op))
        if code is None:
            raise NotCompilable(type(n.op).__name__)
        ta, tb = self.emit(n.left), self.emit(n.right)
        if ta != "f" and tb != "f" and code != DIV:
            raise NotCompilable("integer arithmetic (exact in Python, rounded in doubles)")
        self.op(code)
        return "f"

    def _BoolOp(self, n) -> str:
        jump = JUMP_IF_FALSE_OR_POP if isinstance(n.op, ast.And) else JUMP_IF_TRUE_OR_POP
        types, jumps = set(), []
        for k, v in enumerate(n.values):
            types.add(self.emit(v))
            if k < len(n.values) - 1:
                jumps.append(self.op(jump))
        for j in jumps:
            self.patch(j)
        return types.pop() if len(types) == 1 else "m"

    def _Compare(self, n) -> str:
        # a < b < c is (a < b) and (b < c): b has no side effect, c is evaluated only if
        # a < b, as in Python; the result is a bool either way
        jumps = []
        left = n.left
        for k, (cop, right) in enumerate(zip(n.ops, n.comparators)):
            code = _CMP.get(type(cop))
            if code is None:
                raise NotCompilable(type(cop).__name__)
            self.emit(left)
            self.emit(right)
            self.op(code)
            if k < len(n.ops) - 1:
                jumps.append(self.op(JUMP_IF_FALSE_OR_POP))
            left = right
        for j in jumps:
            self.patch(j)
        return "i"

    def _IfExp(self, n) -> str:
        self.emit(n.test)
        j = self.op(POP_JUMP_IF_FALSE)
        ta = self.emit(n.body)
        end = self.op(JUMP)
        self.patch(j)
        tb = self.emit(n.orelse)
        self.patch(end)
        return ta if ta == tb else "m"

    def _Call(self, n) -> str:
        if not isinstance(n.func, ast.Name) or n.keywords:
            raise NotCompilable("a call")
        name, args = n.func.id, n.args
        if name in ("min", "max"):
            if len(args) < 2:
                raise NotCompilable(f"{name} of {len(args)} argument(s)")
            types = {self.emit(a) for a in args}
            self.op(MIN if name == "min" else MAX, idx=len(args))
            return types.pop() if len(types) == 1 else "m"
        if name == "atan2" and len(args) == 2:
            self.emit(args[0])
            self.emit(args[1])
            self.op(ATAN2)
            return "f"
        if name in _FN1 and len(args) == 1:
            t = self.emit(args[0])
            self.op(_FN1[name])
            if name == "abs":
                return t
            return "i" if name in _INT_RESULT else "f"
        raise NotCompilable(f"the call {name}()")
