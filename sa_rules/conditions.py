"""The rule condition language: a tiny typed expression language, compiled once at load.

A condition reads the situation state through dotted field paths and combines them with
``and``/``or``/``not``, comparisons and arithmetic::

    self.zone.approaching and not self.has_priority and other.zone.distance_m < 1.0
    self.arm in ['sensing', 'waiting']

There is no ``eval``: text is tokenised and parsed into a small tree, every path and literal is
type-checked against the declared vocabulary (see :mod:`sa_rules.facts`), and the tree is
compiled into plain closures. A tree can also explain itself: for a condition that is false it
names the first clause that failed and the values that made it fail.

Division by 0 does not raise (``x / 0`` is ±inf, ``0 / 0`` is 0), so it is caught before the
trial: a divisor that is always 0 fails the load, one that can be 0 (a field whose declared
range includes 0, unguarded by an earlier clause) is a ``check`` problem (:attr:`Condition.
divisors`), and ``explain`` names the divisions by 0 a decision met (:meth:`Condition.undefined`)
by walking the tree apart from the generated function, which stays as it was.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, NamedTuple

from sa_rules.errors import did_you_mean

MAX_LENGTH = 2_000
MAX_DEPTH = 40
MAX_CHAIN = 100
MAX_NUMBER = 1e9

Facts = Mapping[str, Any]
FieldType = type  # bool, float, int or an Enum subclass

_TOKEN = re.compile(
    r"""\s*(?:
        (?P<number>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)
      | (?P<string>'[^'\\]*'|"[^"\\]*")
      | (?P<name>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)
      | (?P<op>==|!=|<=|>=|<|>|\+|-|\*|/|\(|\)|\[|\]|,)
    )""",
    re.VERBOSE,
)
KEYWORDS = {"and", "or", "not", "true", "false", "in"}
FUNCTIONS: dict[str, Callable[..., float]] = {"abs": abs, "min": min, "max": max}


class ConditionError(ValueError):
    """A condition that cannot be parsed or type-checked; ``column`` is 1-based."""

    def __init__(self, message: str, column: int | None = None) -> None:
        self.message = message
        self.column = column
        super().__init__(message + (f" (at column {column})" if column else ""))


@dataclass(frozen=True)
class Token:
    kind: str
    text: str
    pos: int


def tokenize(text: str) -> list[Token]:
    if len(text) > MAX_LENGTH:
        raise ConditionError(f"condition is {len(text)} characters long, at most {MAX_LENGTH}")
    tokens, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            at = len(text) - len(text[pos:].lstrip())
            raise ConditionError(f"unexpected character {text[at]!r}", at + 1)
        kind = m.lastgroup or ""
        tok = m.group(kind)
        start = m.start(kind)
        if kind == "name" and tok in KEYWORDS:
            kind = tok
        tokens.append(Token(kind, tok, start))
        pos = m.end()
    tokens.append(Token("end", "", len(text)))
    return tokens


# --------------------------------------------------------------------------- the tree


@dataclass
class Node:
    start: int
    end: int
    type: Any = None
    fn: Callable[[Facts], Any] = field(default=None, repr=False)  # type: ignore[assignment]

    def paths(self) -> list[str]:
        return []


@dataclass
class Literal(Node):
    value: Any = None


@dataclass
class ListLiteral(Node):
    items: list[Literal] = field(default_factory=list)


@dataclass
class PathRef(Node):
    path: str = ""

    def paths(self) -> list[str]:
        return [self.path]


@dataclass
class Call(Node):
    name: str = ""
    args: list[Node] = field(default_factory=list)

    def paths(self) -> list[str]:
        return [p for a in self.args for p in a.paths()]


@dataclass
class Unary(Node):
    op: str = ""
    operand: Node = None  # type: ignore[assignment]

    def paths(self) -> list[str]:
        return self.operand.paths()


@dataclass
class Binary(Node):
    op: str = ""
    left: Node = None  # type: ignore[assignment]
    right: Node = None  # type: ignore[assignment]

    def paths(self) -> list[str]:
        return self.left.paths() + self.right.paths()


@dataclass
class BoolChain(Node):
    op: str = ""  # 'and' | 'or'
    items: list[Node] = field(default_factory=list)

    def paths(self) -> list[str]:
        return [p for i in self.items for p in i.paths()]


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.i = 0
        self.depth = 0

    @property
    def tok(self) -> Token:
        return self.tokens[self.i]

    def take(self, kind: str | None = None, text: str | None = None) -> Token:
        tok = self.tok
        if (kind and tok.kind != kind) or (text and tok.text != text):
            want = text or kind
            found = tok.text or "end of condition"
            raise ConditionError(f"expected {want!r}, found {found!r}", tok.pos + 1)
        self.i += 1
        return tok

    def at(self, *texts: str) -> bool:
        return self.tok.kind in texts or (self.tok.kind == "op" and self.tok.text in texts)

    def parse(self) -> Node:
        if self.tok.kind == "end":
            raise ConditionError("condition is empty")
        node = self.expr()
        if self.tok.kind != "end":
            raise ConditionError(f"unexpected {self.tok.text!r}", self.tok.pos + 1)
        return node

    def _nest(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ConditionError(f"condition is nested more than {MAX_DEPTH} levels deep")

    def expr(self) -> Node:
        return self.chain("or", self.and_expr)

    def and_expr(self) -> Node:
        return self.chain("and", self.not_expr)

    def chain(self, op: str, sub: Callable[[], Node]) -> Node:
        first = sub()
        items = [first]
        while self.at(op):
            self.take(op)
            items.append(sub())
        if len(items) == 1:
            return first
        return BoolChain(first.start, items[-1].end, op=op, items=items)

    def not_expr(self) -> Node:
        if self.at("not"):
            tok = self.take("not")
            self._nest()
            operand = self.not_expr()
            self.depth -= 1
            return Unary(tok.pos, operand.end, op="not", operand=operand)
        return self.comparison()

    def comparison(self) -> Node:
        left = self.sum()
        if self.at("==", "!=", "<", "<=", ">", ">="):
            op = self.take().text
            right = self.sum()
            return Binary(left.start, right.end, op=op, left=left, right=right)
        if self.at("in"):
            self.take("in")
            right = self.list_literal()
            return Binary(left.start, right.end, op="in", left=left, right=right)
        return left

    def sum(self) -> Node:
        return self.arithmetic(("+", "-"), self.term)

    def term(self) -> Node:
        return self.arithmetic(("*", "/"), self.unary)

    def arithmetic(self, ops: tuple[str, str], sub: Callable[[], Node]) -> Node:
        """A left-associative chain of ``ops`` over ``sub`` expressions."""
        node = sub()
        count = 0
        while self.at(*ops):
            op = self.take().text
            count += 1
            if count > MAX_CHAIN:  # the tree nests one level per operator: bound it
                raise ConditionError(
                    f"more than {MAX_CHAIN} operators in one chain", self.tok.pos + 1
                )
            right = sub()
            node = Binary(node.start, right.end, op=op, left=node, right=right)
        return node

    def unary(self) -> Node:
        if self.at("-"):
            tok = self.take()
            self._nest()
            operand = self.unary()
            self.depth -= 1
            return Unary(tok.pos, operand.end, op="-", operand=operand)
        return self.atom()

    def list_literal(self) -> ListLiteral:
        start = self.take("op", "[").pos
        items: list[Literal] = []
        while not self.at("]"):
            atom = self.atom()
            if not isinstance(atom, Literal):
                raise ConditionError("a list after 'in' may hold only literals", atom.start + 1)
            items.append(atom)
            if not self.at("]"):
                self.take("op", ",")
        end = self.take("op", "]").pos + 1
        if not items:
            raise ConditionError("the list after 'in' is empty", start + 1)
        return ListLiteral(start, end, items=items)

    def atom(self) -> Node:
        tok = self.tok
        end = tok.pos + len(tok.text)
        if tok.kind == "number":
            self.take()
            value = float(tok.text)
            if not math.isfinite(value) or abs(value) > MAX_NUMBER:
                raise ConditionError(
                    f"number {tok.text} is out of range (|x| ≤ {MAX_NUMBER:g})", tok.pos + 1
                )
            return Literal(tok.pos, end, value=value)
        if tok.kind == "string":
            self.take()
            return Literal(tok.pos, end, value=tok.text[1:-1])
        if tok.kind in ("true", "false"):
            self.take()
            return Literal(tok.pos, end, value=tok.kind == "true")
        if tok.kind == "name":
            self.take()
            if self.at("("):
                return self.call(tok)
            return PathRef(tok.pos, end, path=tok.text)
        if self.at("("):
            self.take()
            self._nest()
            node = self.expr()
            self.depth -= 1
            close = self.take("op", ")")
            node.start, node.end = tok.pos, close.pos + 1
            return node
        found = tok.text or "end of condition"
        raise ConditionError(f"expected a value, a field or '(' but found {found!r}", tok.pos + 1)

    def call(self, name: Token) -> Node:
        if name.text not in FUNCTIONS:
            raise ConditionError(
                f"unknown function '{name.text}'{did_you_mean(name.text, list(FUNCTIONS))}; "
                f"available: {', '.join(FUNCTIONS)}",
                name.pos + 1,
            )
        self.take("op", "(")
        self._nest()
        args = [self.expr()]
        while self.at(","):
            self.take()
            args.append(self.expr())
        self.depth -= 1
        close = self.take("op", ")")
        return Call(name.pos, close.pos + 1, name=name.text, args=args)


# --------------------------------------------------------------------------- type check + compile


def _type_name(t: Any) -> str:
    if isinstance(t, type) and issubclass(t, Enum):
        return f"one of {[m.value for m in t]}"
    return {bool: "boolean", float: "number", str: "string"}.get(t, str(t))


class _Checker:
    def __init__(self, text: str, fields: Mapping[str, FieldType]) -> None:
        self.text = text
        self.fields = fields

    def fail(self, node: Node, message: str) -> ConditionError:
        return ConditionError(message, node.start + 1)

    def src(self, node: Node) -> str:
        return self.text[node.start : node.end]

    def check(self, node: Node) -> Any:  # noqa: C901 - one case per node kind
        if isinstance(node, Literal):
            node.type = (
                bool
                if isinstance(node.value, bool)
                else (str if isinstance(node.value, str) else float)
            )
            value = node.value
            node.fn = lambda f: value
        elif isinstance(node, PathRef):
            t = self.fields.get(node.path)
            if t is None:
                raise self.fail(node, self.unknown(node.path))
            node.type = float if t is int else t
            key = node.path
            node.fn = lambda f: f[key]
        elif isinstance(node, Call):
            for a in node.args:
                if self.check(a) is not float:
                    raise self.fail(
                        a, f"{node.name}() takes numbers, '{self.src(a)}' is {_type_name(a.type)}"
                    )
            if node.name == "abs" and len(node.args) != 1:
                raise self.fail(node, "abs() takes exactly one argument")
            if node.name in ("min", "max") and len(node.args) < 2:
                raise self.fail(node, f"{node.name}() takes at least two arguments")
            fns = [a.fn for a in node.args]
            impl = FUNCTIONS[node.name]
            node.type = float
            node.fn = (
                (lambda f: impl(fns[0](f)))
                if node.name == "abs"
                else (lambda f: impl(g(f) for g in fns))
            )
        elif isinstance(node, Unary):
            t = self.check(node.operand)
            inner = node.operand.fn
            if node.op == "not":
                self.expect(node.operand, bool, "'not' needs a boolean")
                node.type, node.fn = bool, (lambda f: not inner(f))
            else:
                self.expect(node.operand, float, "'-' needs a number")
                node.type, node.fn = float, (lambda f: -inner(f))
            del t
        elif isinstance(node, BoolChain):
            for item in node.items:
                self.check(item)
                self.expect(item, bool, f"'{node.op}' needs booleans on both sides")
            node.type = bool
            node.fn = _chain(node.op, [i.fn for i in node.items])
        elif isinstance(node, Binary):
            self.binary(node)
        else:  # pragma: no cover - the parser makes no other nodes
            raise self.fail(node, "unsupported expression")
        return node.type

    def binary(self, node: Binary) -> None:
        lt = self.check(node.left)
        lf = node.left.fn
        op = node.op
        if op == "in":
            assert isinstance(node.right, ListLiteral)
            values = [item.value for item in node.right.items]
            for item in node.right.items:
                self.literal_against(lt, item, node.left)
            allowed = frozenset(values)
            node.type, node.fn = bool, (lambda f: lf(f) in allowed)
            return
        rt = self.check(node.right)
        rf = node.right.fn
        if op in ("+", "-", "*", "/"):
            self.expect(node.left, float, f"'{op}' needs numbers")
            self.expect(node.right, float, f"'{op}' needs numbers")
            node.type = float
            node.fn = {
                "+": lambda f: lf(f) + rf(f),
                "-": lambda f: lf(f) - rf(f),
                "*": lambda f: lf(f) * rf(f),
                "/": lambda f: _div(lf(f), rf(f)),
            }[op]
            return
        if op in ("<", "<=", ">", ">="):
            self.expect(node.left, float, f"'{op}' compares numbers")
            self.expect(node.right, float, f"'{op}' compares numbers")
        else:  # == and !=
            if isinstance(node.right, Literal) and not isinstance(node.left, Literal):
                self.literal_against(lt, node.right, node.left)
            elif isinstance(node.left, Literal) and not isinstance(node.right, Literal):
                self.literal_against(rt, node.left, node.right)
            elif not _compatible(lt, rt):
                raise self.fail(
                    node,
                    f"cannot compare '{self.src(node.left)}' ({_type_name(lt)}) "
                    f"with '{self.src(node.right)}' ({_type_name(rt)})",
                )
        node.type = bool
        node.fn = {
            "<": lambda f: lf(f) < rf(f),
            "<=": lambda f: lf(f) <= rf(f),
            ">": lambda f: lf(f) > rf(f),
            ">=": lambda f: lf(f) >= rf(f),
            "==": lambda f: lf(f) == rf(f),
            "!=": lambda f: lf(f) != rf(f),
        }[op]

    def literal_against(self, t: Any, lit: Literal, other: Node) -> None:
        """Check that a literal is a valid value for the type of ``other``."""
        if isinstance(t, type) and issubclass(t, Enum):
            choices = [m.value for m in t]
            if lit.value not in choices:
                raise self.fail(
                    lit,
                    f"'{self.src(other)}' is {_type_name(t)}, not {lit.value!r}"
                    + did_you_mean(str(lit.value), choices),
                )
            return
        lit_t = (
            bool if isinstance(lit.value, bool) else (str if isinstance(lit.value, str) else float)
        )
        if lit_t is not t:
            raise self.fail(
                lit,
                f"'{self.src(other)}' is {_type_name(t)}, cannot compare it with {self.src(lit)}",
            )

    def expect(self, node: Node, t: Any, message: str) -> None:
        if node.type is not t:
            raise self.fail(node, f"{message}; '{self.src(node)}' is {_type_name(node.type)}")

    def unknown(self, path: str) -> str:
        hint = did_you_mean(path, list(self.fields))
        if not hint:
            prefix = path.split(".")[0]
            near = sorted(p for p in self.fields if p.startswith(prefix + "."))
            if near:
                hint = f"; fields under '{prefix}': {', '.join(near)}"
        return f"unknown field '{path}'{hint}"


def _chain(op: str, fns: list[Callable[[Facts], Any]]) -> Callable[[Facts], Any]:
    """Fold ``a and b and c`` into nested two-operand closures (short-circuiting, no generator)."""
    fn = fns[0]
    for g in fns[1:]:
        if op == "and":
            fn = (lambda a, b: lambda f: a(f) and b(f))(fn, g)
        else:
            fn = (lambda a, b: lambda f: a(f) or b(f))(fn, g)
    return fn


def _div(a: float, b: float) -> float:
    return a / b if b != 0.0 else math.copysign(math.inf, a) if a else 0.0


def _compatible(a: Any, b: Any) -> bool:
    if a is b:
        return True
    enum_like = (str,)
    return (isinstance(a, type) and issubclass(a, Enum) and b in enum_like) or (
        isinstance(b, type) and issubclass(b, Enum) and a in enum_like
    )


# --------------------------------------------------------------------------- generated code

# Whitelists: only these spellings of operators and functions are ever written into the source.
_CMP = {"<": "<", "<=": "<=", ">": ">", ">=": ">=", "==": "==", "!=": "!="}
_ARITH = {"+": ("+", 5), "-": ("-", 5), "*": ("*", 6)}
_CALLS = {"abs": "abs", "min": "min", "max": "max"}
_ATOM = 8  # precedence levels: or 1, and 2, not 3, comparisons 4, + - 5, * 6, unary - 7


class _Emitter:
    """Python source of one function for a type-checked tree (the fast form of a condition).

    The source is built from the node kinds alone: operators come from the fixed tables above,
    and every literal and field path is handed to the function as a named constant (``_c0``,
    ``_c1``, ...), so no character of the condition's text reaches the code. Parentheses are
    written only where Python's precedence differs from the tree, so that a long chain stays
    flat. The closures of the checker stay the reference: a test keeps the two equal.
    """

    def __init__(self) -> None:
        self.constants: dict[str, Any] = {}

    def const(self, value: Any) -> str:
        name = f"_c{len(self.constants)}"
        self.constants[name] = value
        return name

    def operand(self, node: Node, at_least: int) -> str:
        src, level = self.emit(node)
        return src if level >= at_least else f"({src})"

    def emit(self, node: Node) -> tuple[str, int]:
        if isinstance(node, Literal):
            return self.const(node.value), _ATOM
        if isinstance(node, PathRef):
            return f"f[{self.const(node.path)}]", _ATOM
        if isinstance(node, Call):
            fn = _CALLS[node.name]
            return f"{fn}({', '.join(self.emit(a)[0] for a in node.args)})", _ATOM
        if isinstance(node, Unary):
            if node.op == "not":
                return "not " + self.operand(node.operand, 3), 3
            return "-" + self.operand(node.operand, 7), 7
        if isinstance(node, BoolChain):
            level = {"or": 1, "and": 2}[node.op]
            return f" {node.op} ".join(self.operand(i, level + 1) for i in node.items), level
        assert isinstance(node, Binary)
        if node.op == "in":
            allowed = self.const(frozenset(i.value for i in node.right.items))  # type: ignore[attr-defined]
            return f"{self.operand(node.left, 5)} in {allowed}", 4
        if node.op == "/":
            return f"_div({self.emit(node.left)[0]}, {self.emit(node.right)[0]})", _ATOM
        if node.op in _CMP:
            return f"{self.operand(node.left, 5)} {_CMP[node.op]} {self.operand(node.right, 5)}", 4
        op, level = _ARITH[node.op]
        return f"{self.operand(node.left, level)} {op} {self.operand(node.right, level + 1)}", level


def _generate(tree: Node, name: str = "<sa-rules condition>") -> Callable[[Facts], Any]:
    """One plain function for the whole tree; the closures when Python's compiler refuses it.

    (A condition within the language's limits can still nest deeper than CPython's parser
    allows once ``/`` chains become calls; such a pathological tree keeps its closures.)
    """
    emitter = _Emitter()
    try:
        body, _ = emitter.emit(tree)
        return _run(f"_fn = lambda f: {body}", name, emitter.constants)
    except (SyntaxError, RecursionError, MemoryError):
        return tree.fn


def _run(source: str, name: str, constants: dict[str, Any]) -> Any:
    """Compile generated ``source`` that defines ``_fn``, with no builtins but the language's."""
    code = compile(source, name, "exec")
    namespace = {"__builtins__": {}, "abs": abs, "min": min, "max": max, "_div": _div, **constants}
    exec(code, namespace)  # noqa: S102 - generated source, see _Emitter
    return namespace["_fn"]


def first_match(
    cases: list[tuple[Condition, Condition | None, Any, Any, Any]],
    default: Any,
    name: str = "<sa-rules rule set>",
) -> Callable[[Facts, Any], Any]:
    """One generated function for an ordered list of latching cases.

    Each case is ``(when, hold_until, key, fires, carries)``. ``fn(facts, latched)`` returns
    the ``fires`` of the first case whose ``when`` holds, or, if before that the case whose
    ``key`` is ``latched`` is reached and its ``hold_until`` does not hold, its ``carries``;
    else ``default``. A rule set of any size is then one call per robot and tick, each
    condition an inline expression that stops at its first false clause. A tree Python's
    compiler refuses falls back to a loop over the conditions' own functions.
    """
    emitter = _Emitter()
    lines = ["def _fn(f, latched):"]
    try:
        for when, hold, key, fires, carries in cases:
            lines.append(f"    if {emitter.emit(when.tree)[0]}:")
            lines.append(f"        return {emitter.const(fires)}")
            if hold is not None:
                release = emitter.operand(hold.tree, 3)
                lines.append(f"    if latched == {emitter.const(key)} and not {release}:")
                lines.append(f"        return {emitter.const(carries)}")
        lines.append(f"    return {emitter.const(default)}")
        return _run("\n".join(lines) + "\n", name, emitter.constants)
    except (SyntaxError, RecursionError, MemoryError):
        pass

    def loop(facts: Facts, latched: Any) -> Any:
        for when, hold, key, fires, carries in cases:
            if when.fn(facts):
                return fires
            if hold is not None and key == latched and not hold.fn(facts):
                return carries
        return default

    return loop


# --------------------------------------------------------------------------- division by zero

Ranges = Mapping[str, tuple[float, float]]
"""The declared range [lo, hi] of a number field; a field not listed may take any value."""

_MIRROR = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}
_NEGATE = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}


class _Range(NamedTuple):
    """What a number expression can be: within [lo, hi], and 0 or not (a guard can exclude 0
    from inside the interval: ``x != 0``)."""

    lo: float
    hi: float
    zero: bool

    @staticmethod
    def of(lo: float, hi: float, zero: bool = True) -> _Range:
        return _Range(lo, hi, zero and lo <= 0.0 <= hi)


@dataclass(frozen=True)
class Divisor:
    """A divisor that is 0 always (``always``) or for some values of the fields it reads."""

    quotient: str
    """The source of the division, ``a / b``."""
    text: str
    """The source of the divisor ``b``."""
    column: int
    paths: tuple[str, ...]
    always: bool


class _Divisors:
    """Every divisor of a tree that can be 0, reading each one in evaluation order: a clause
    of an ``and`` that holds (of an ``or`` that fails) narrows the fields for the clauses after
    it, so ``self.v_mps > 0 and d / self.v_mps < 5`` is known safe."""

    def __init__(self, text: str, ranges: Ranges) -> None:
        self.text = text
        self.ranges = ranges
        self.found: list[Divisor] = []

    def walk(self, node: Node, known: dict[str, _Range]) -> None:
        if isinstance(node, BoolChain):
            known = dict(known)
            for item in node.items:
                self.walk(item, known)
                known = self.narrow(item, node.op == "and", known)
        elif isinstance(node, Unary):
            self.walk(node.operand, known)
        elif isinstance(node, Call):
            for a in node.args:
                self.walk(a, known)
        elif isinstance(node, Binary) and node.op != "in":
            self.walk(node.left, known)
            self.walk(node.right, known)
            if node.op == "/":
                r = self.range(node.right, known)
                if r.zero:
                    right = node.right
                    self.found.append(
                        Divisor(
                            self.text[node.start : node.end],
                            self.text[right.start : right.end],
                            right.start + 1,
                            tuple(dict.fromkeys(right.paths())),
                            r.lo == r.hi == 0.0,
                        )
                    )

    def range(self, node: Node, known: Mapping[str, _Range]) -> _Range:  # noqa: C901 - per kind
        if isinstance(node, Literal):
            v = float(node.value)
            return _Range(v, v, v == 0.0)
        if isinstance(node, PathRef):
            if node.path in known:
                return known[node.path]
            lo, hi = self.ranges.get(node.path, (-math.inf, math.inf))
            return _Range.of(lo, hi)
        if isinstance(node, Unary):
            r = self.range(node.operand, known)
            return _Range(-r.hi, -r.lo, r.zero)
        if isinstance(node, Call):
            rs = [self.range(a, known) for a in node.args]
            if node.name == "abs":
                (r,) = rs
                if r.lo >= 0.0:
                    return r
                if r.hi <= 0.0:
                    return _Range(-r.hi, -r.lo, r.zero)
                return _Range(0.0, max(-r.lo, r.hi), r.zero)
            pick = min if node.name == "min" else max
            lo, hi = pick(r.lo for r in rs), pick(r.hi for r in rs)
            return _Range.of(lo, hi, any(r.zero for r in rs))
        assert isinstance(node, Binary)
        a, b = self.range(node.left, known), self.range(node.right, known)
        if node.op == "+":
            return _Range.of(a.lo + b.lo, a.hi + b.hi)
        if node.op == "-":
            return _Range.of(a.lo - b.hi, a.hi - b.lo)
        if node.op == "*":
            if (a.lo == a.hi == 0.0) or (b.lo == b.hi == 0.0):
                return _Range(0.0, 0.0, True)
            ends = [0.0 if math.isnan(p) else p for p in (x * y for x in a[:2] for y in b[:2])]
            return _Range.of(min(ends), max(ends), a.zero or b.zero)
        # "/": a zero divisor makes ±inf, or 0 when the dividend is 0 too
        if b.zero or b.lo <= 0.0 <= b.hi:
            return _Range(-math.inf, math.inf, a.zero)
        ends = [x / y for x in a[:2] for y in b[:2]]
        if any(math.isnan(q) for q in ends):
            return _Range(-math.inf, math.inf, a.zero)
        return _Range.of(min(ends), max(ends), a.zero)

    def narrow(self, node: Node, holds: bool, known: dict[str, _Range]) -> dict[str, _Range]:
        """``known`` once ``node`` is known to be ``holds`` (true or false)."""
        if isinstance(node, Unary) and node.op == "not":
            return self.narrow(node.operand, not holds, known)
        if isinstance(node, BoolChain):
            if holds != (node.op == "and"):  # one of the items, unknown which: nothing learnt
                return known
            for item in node.items:
                known = self.narrow(item, holds, known)
            return known
        if not isinstance(node, Binary) or node.op not in _MIRROR:
            return known
        op, subject, other = node.op, node.left, node.right
        if isinstance(subject, Literal):
            op, subject, other = _MIRROR[op], other, subject
        if not isinstance(other, Literal) or isinstance(other.value, (bool, str)):
            return known
        op, c = (op if holds else _NEGATE[op]), float(other.value)
        if isinstance(subject, Call) and subject.name == "abs":
            subject = subject.args[0]
            if not isinstance(subject, PathRef):
                return known
            excludes = (op == ">" and c >= 0) or (op == ">=" and c > 0) or (op, c) == ("!=", 0)
            r = self.range(subject, known)
            if excludes:
                return {**known, subject.path: _Range(r.lo, r.hi, False)}
            if (op, c) in (("==", 0), ("<=", 0)):
                return {**known, subject.path: _Range(0.0, 0.0, True)}
            return known
        if not isinstance(subject, PathRef):
            return known
        r = self.range(subject, known)
        lo, hi, zero = r
        if op in (">", ">="):
            lo = max(lo, c)
            zero = zero and not (op == ">" and c == 0)
        elif op in ("<", "<="):
            hi = min(hi, c)
            zero = zero and not (op == "<" and c == 0)
        elif op == "==":
            lo = hi = c
        elif c == 0:  # != 0
            zero = False
        return {**known, subject.path: _Range.of(lo, hi, zero)}


def divisors(tree: Node, text: str, ranges: Ranges | None = None) -> list[Divisor]:
    """The divisors of a checked tree that can be 0, in source order."""
    finder = _Divisors(text, ranges or {})
    finder.walk(tree, {})
    return finder.found


def _constant_overflow(node: Node, text: str) -> ConditionError | None:
    """A number computed from constants alone that is not finite (``1e9 * 1e9 * ...``)."""
    if node.type is float and not node.paths():
        value = node.fn({})
        if not math.isfinite(value):
            return ConditionError(
                f"'{text[node.start : node.end]}' is {value} (numbers must stay within "
                f"±{MAX_NUMBER:g})",
                node.start + 1,
            )
        return None
    children: list[Node] = []
    if isinstance(node, BoolChain):
        children = node.items
    elif isinstance(node, Unary):
        children = [node.operand]
    elif isinstance(node, Call):
        children = node.args
    elif isinstance(node, Binary) and node.op != "in":
        children = [node.left, node.right]
    for child in children:
        found = _constant_overflow(child, text)
        if found is not None:
            return found
    return None


_COMPARE: dict[str, Callable[[Any, Any], bool]] = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}
_ARITHMETIC: dict[str, Callable[[float, float], float]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": lambda a, b: _div(a, b),
}


@dataclass(frozen=True)
class Undefined:
    """A value computed while evaluating a condition that is not what arithmetic means: a
    division by 0 (``±inf``, or 0 for ``0 / 0``), or a non-finite number a comparison read."""

    expr: str
    value: float
    by_zero: bool


class _Tracer:
    """Evaluates a tree as its function does (the same short-circuits), noting every
    :class:`Undefined` value on the way; for ``explain`` only, never on the hot path."""

    def __init__(self, text: str, facts: Facts) -> None:
        self.text = text
        self.facts = facts
        self.found: dict[tuple[str, str], Undefined] = {}

    def note(self, node: Node, value: float, by_zero: bool) -> None:
        expr = self.text[node.start : node.end]
        self.found.setdefault((expr, repr(value)), Undefined(expr, value, by_zero))

    def eval(self, node: Node) -> Any:
        if isinstance(node, Literal):
            return node.value
        if isinstance(node, PathRef):
            return self.facts[node.path]
        if isinstance(node, BoolChain):
            value: Any = None
            for item in node.items:
                value = self.eval(item)
                if bool(value) != (node.op == "and"):
                    break
            return value
        if isinstance(node, Unary):
            v = self.eval(node.operand)
            return (not v) if node.op == "not" else -v
        if isinstance(node, Call):
            args = [self.eval(a) for a in node.args]
            return abs(args[0]) if node.name == "abs" else FUNCTIONS[node.name](args)
        assert isinstance(node, Binary)
        left = self.eval(node.left)
        if node.op == "in":
            return left in {i.value for i in node.right.items}  # type: ignore[attr-defined]
        right = self.eval(node.right)
        if node.op in _ARITHMETIC:
            value = _ARITHMETIC[node.op](left, right)
            if node.op == "/" and right == 0.0:
                self.note(node, value, True)
            return value
        for side, v in ((node.left, left), (node.right, right)):
            if isinstance(v, float) and not math.isfinite(v):
                self.note(side, v, False)
        return _COMPARE[node.op](left, right)


# --------------------------------------------------------------------------- public API


@dataclass(frozen=True)
class WhyNot:
    """The first clause of a false condition that failed, with the values it read."""

    clause: str
    values: dict[str, Any]

    def render(self) -> str:
        vals = ", ".join(f"{k} = {_fmt(v)}" for k, v in self.values.items())
        return f"{self.clause}" + (f"  [{vals}]" if vals else "")


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.3f}".rstrip("0").rstrip(".") if math.isfinite(v) else str(v)
    if isinstance(v, Enum):
        return repr(v.value)
    return repr(v)


class Condition:
    """A compiled, type-checked boolean condition.

    ``fn`` is its fast form: one generated function of the facts, truthy when it holds.
    """

    __slots__ = ("text", "tree", "fn", "divisors", "_arithmetic")

    def __init__(
        self, text: str, fields: Mapping[str, FieldType], ranges: Ranges | None = None
    ) -> None:
        text = str(text)
        self.text = text
        tree = _Parser(text).parse()
        _Checker(text, fields).check(tree)
        if tree.type is not bool:
            raise ConditionError(
                f"a condition must be true or false, '{text}' is {_type_name(tree.type)}"
            )
        found = divisors(tree, text, ranges)
        for d in found:
            if d.always:
                raise ConditionError(
                    f"'{d.quotient}' divides by zero"
                    + ("" if d.text == "0" else f": '{d.text}' is always 0 here"),
                    d.column,
                )
        overflow = _constant_overflow(tree, text)
        if overflow is not None:
            raise overflow
        self.tree = tree
        self.fn = _generate(tree)
        self.divisors: tuple[Divisor, ...] = tuple(found)
        """The divisors that can be 0 for some values of the fields they read (``check``)."""
        self._arithmetic = any(c in text for c in "*/")

    def __call__(self, facts: Facts) -> bool:
        return bool(self.fn(facts))

    @property
    def paths(self) -> list[str]:
        return list(dict.fromkeys(self.tree.paths()))

    @property
    def conjuncts(self) -> list[str]:
        """The source text of each top-level ``and`` clause (the whole text if there is none)."""
        tree = self.tree
        items = tree.items if isinstance(tree, BoolChain) and tree.op == "and" else [tree]
        return [self.text[i.start : i.end] for i in items]

    @property
    def constant(self) -> bool | None:
        """The condition's value when it reads no field at all, else ``None``."""
        return bool(self.fn({})) if not self.tree.paths() else None

    def undefined(self, facts: Facts) -> list[Undefined]:
        """The divisions by 0 and non-finite numbers met in evaluating the condition on
        ``facts``, in evaluation order (for ``explain``; the fast form is not involved)."""
        if not self._arithmetic:  # only '*' overflows and '/' divides by 0
            return []
        tracer = _Tracer(self.text, facts)
        tracer.eval(self.tree)
        return list(tracer.found.values())

    def why_not(self, facts: Facts) -> WhyNot | None:
        """``None`` when the condition holds; else the first failing clause and its values."""
        if self(facts):
            return None
        node = self.tree
        while True:
            if isinstance(node, BoolChain) and node.op == "and":
                node = next(i for i in node.items if not i.fn(facts))
                continue
            break
        clause = self.text[node.start : node.end]
        return WhyNot(clause, {p: facts[p] for p in dict.fromkeys(node.paths())})
