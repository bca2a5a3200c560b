"""A tiny tracer: record scalar arithmetic once, replay it on (N,) arrays.

Used to generate the linearized equations of a spacecraft description once
(docs/spacecraft.md, "Derivation"): the formulas are run on :class:`Node`
values; constants fold (0 x = 0, 1 x = x), equal sub-expressions are shared
(hash-consing, a common-subexpression elimination), and the resulting tape is
replayed with numpy for N designs at once. Exact: the same arithmetic as
evaluating the formulas directly, with fewer operations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Tape", "Node", "is_traced", "is_zero", "sqrt"]


class Node:
    """One recorded value (an index into its tape)."""

    __slots__ = ("tape", "i")

    def __init__(self, tape: "Tape", i: int):
        self.tape = tape
        self.i = i

    def __add__(self, o):
        return self.tape.op("+", self, o)

    def __radd__(self, o):
        return self.tape.op("+", o, self)

    def __sub__(self, o):
        return self.tape.op("-", self, o)

    def __rsub__(self, o):
        return self.tape.op("-", o, self)

    def __mul__(self, o):
        return self.tape.op("*", self, o)

    def __rmul__(self, o):
        return self.tape.op("*", o, self)

    def __truediv__(self, o):
        return self.tape.op("/", self, o)

    def __rtruediv__(self, o):
        return self.tape.op("/", o, self)

    def __pow__(self, o):
        return self.tape.op("**", self, o)

    def __rpow__(self, o):
        return self.tape.op("**", o, self)

    def __neg__(self):
        return self.tape.op("*", -1.0, self)

    def __pos__(self):
        return self

    def sqrt(self):
        return self.tape.op("sqrt", self, None)


def is_traced(x) -> bool:
    """Whether ``x`` is a recorded value (a :class:`Node`) rather than a plain number or array.

    Parameters
    ----------
    x : Node, float or ndarray
    """
    return isinstance(x, Node)


def is_zero(x) -> bool:
    """Whether ``x`` folded to the constant 0 on the tape (a structural zero; a traced value is not).

    Parameters
    ----------
    x : Node or float
    """
    return not isinstance(x, Node) and x == 0.0


def sqrt(x):
    """The square root of a recorded value (recorded) or of a number or array (numpy).

    Parameters
    ----------
    x : Node, float or ndarray
    """
    return x.sqrt() if isinstance(x, Node) else np.sqrt(x)


def _key(x):
    return ("n", x.i) if isinstance(x, Node) else ("c", float(x))


class Tape:
    """The recorded operations; inputs are named variables."""

    def __init__(self):
        self.ops: list[tuple] = []  # (op, a, b), operands are ("n", i) or ("c", value)
        self.inputs: dict[str, int] = {}
        self._seen: dict[tuple, Node] = {}

    def var(self, name: str) -> Node:
        """An input variable."""
        if name not in self.inputs:
            self.inputs[name] = len(self.ops)
            self.ops.append(("in", name, None))
        return Node(self, self.inputs[name])

    def op(self, op, a, b):
        ca, cb = not isinstance(a, Node), not isinstance(b, Node)
        if op == "sqrt":
            if ca:
                return float(np.sqrt(a))
        elif ca and cb:
            return {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b, "/": lambda: a / b,
                    "**": lambda: a**b}[op]()
        elif op == "+":
            if ca and a == 0:
                return b
            if cb and b == 0:
                return a
        elif op == "-":
            if cb and b == 0:
                return a
            if not ca and not cb and a.i == b.i:
                return 0.0
        elif op == "*":
            if (ca and a == 0) or (cb and b == 0):
                return 0.0
            if ca and a == 1:
                return b
            if cb and b == 1:
                return a
        elif op == "/":
            if ca and a == 0:
                return 0.0
            if cb and b == 1:
                return a
        elif op == "**":
            if cb and b == 1:
                return a
            if cb and b == 0:
                return 1.0
        if op in ("+", "*") and _key(a) > _key(b):  # commutative: one order
            a, b = b, a
        key = (op, _key(a), _key(b) if b is not None else None)
        hit = self._seen.get(key)
        if hit is not None:
            return hit
        node = Node(self, len(self.ops))
        self.ops.append(key)
        self._seen[key] = node
        return node

    def compile(self, outputs: list, broadcast: bool = True):
        """A function ``f(values: dict of name -> (N,) array, N) -> list of arrays``.

        Only the operations the outputs need are kept. Constant outputs are
        broadcast to (N,) arrays, or left as floats with ``broadcast=False``.
        """
        need = set()
        stack = [o.i for o in outputs if isinstance(o, Node)]
        while stack:
            i = stack.pop()
            if i in need:
                continue
            need.add(i)
            op = self.ops[i]
            if op[0] != "in":
                for operand in op[1:]:
                    if operand is not None and operand[0] == "n":
                        stack.append(operand[1])
        order = sorted(need)
        ops = [(i, self.ops[i]) for i in order]
        outs = [("n", o.i) if isinstance(o, Node) else ("c", float(o)) for o in outputs]
        keep = {x[1] for x in outs if x[0] == "n"}
        last: dict[int, int] = {}
        for step, (i, (op, a, b)) in enumerate(ops):
            for x in (a, b):
                if op != "in" and x is not None and x[0] == "n":
                    last[x[1]] = step
        # registers freed after their last use: large batches stay in cache-sized working sets
        free = [[j for j in (a, b) if op != "in" and j is not None and j[0] == "n"
                 and last.get(j[1]) == step and j[1] not in keep] for step, (i, (op, a, b)) in enumerate(ops)]
        # generated Python source, one numpy operation per line, each register deleted after its last use
        def ref(x):
            return f"r{x[1]}" if x[0] == "n" else repr(x[1])

        lines = ["def run(values, n):"]
        for (i, (op, a, b)), f in zip(ops, free):
            if op == "in":
                lines.append(f"    r{i} = values[{a!r}]")
            elif op == "sqrt":
                lines.append(f"    r{i} = sqrt({ref(a)})")
            else:
                lines.append(f"    r{i} = {ref(a)} {op} {ref(b)}")
            gone = sorted({j[1] for j in f})
            if gone:
                lines.append("    del " + ", ".join(f"r{j}" for j in gone))
        items = ", ".join(ref(o) if o[0] == "n" or not broadcast else f"full(n, {o[1]!r})" for o in outs)
        lines.append(f"    return [{items}]")
        namespace = {"sqrt": np.sqrt, "full": np.full}
        exec(compile("\n".join(lines), "<ggopt generated linearization>", "exec"), namespace)  # noqa: S102
        run = namespace["run"]
        run.source = "\n".join(lines)
        run.n_ops = len(ops)
        run.ops, run.outs = ops, outs  # the program itself: (i, (op, a, b)) and the outputs' operands
        return run
