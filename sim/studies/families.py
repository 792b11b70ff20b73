"""Scenario families (``scenarios/families/*.yaml``): scenario templates whose numbers are drawn.

A family file is a scenario file whose values may be *expressions*: distributions
(``uniform(a, b)``, ``normal(mu, sigma)`` — clipped, ``choice([...])``, ``randint(a, b)``),
arithmetic over named values (``let``), and derived geometry (``polar``, ``toward``,
``heading``, ``before_zone``: a waiting point a distance before the zone along a route). The
robots are a list of templates, or ``count`` copies of one template (``each``) numbered by
``i`` (0-based) out of ``n``. Expressions are parsed with :mod:`ast` and evaluated by a
whitelist of node kinds and functions here: text from a file is never executed.

Sampling is a pure function of (family, seed, index): every random draw reads one number in
[0, 1) from a *source*; :class:`RandomSource` takes them from ``numpy.random.default_rng([seed,
index, attempt])``, so the same sample comes out on any worker, and a search can steer the
draws by name (:class:`sim.studies.search.CrossEntropy`). A sample that breaks a scenario's geometry
rules (a start inside an obstacle, a goal outside the walls, …) or a family ``require`` is
rejected and drawn again, and the reason is counted, as Scenic's ``require`` does.
"""

from __future__ import annotations

import ast
import hashlib
import math
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field

from sa_rules.errors import SaRulesError, did_you_mean
from sa_rules.geometry import Rect, inside, segment_hits_rect
from sa_rules.loading import Located, Path_, format_path, read_yaml, validate
from sim.scenario import Scenario, ScenarioFile, assemble, geometry_problems, prepare

MAX_EXPRESSION = 400
MAX_ROBOTS = 8
"""The most robots a family sample may have (the oracle's cost grows with their orders)."""
LIST_FIELDS = {"zones": "z", "obstacles": ""}
"""Scenario lists a family may give as ``{count, let, each}`` (copies numbered by i of n),
and the id prefix of their items (z1 … zn; obstacles have none)."""
MAX_ITEMS = 64
CHECK_SAMPLES = 20
"""Layouts ``sa-rules check`` draws from a family to find mistakes that only sampling shows."""
IDENT = r"^[a-z][a-z0-9_]{0,31}$"


class SamplingError(SaRulesError):
    """A family that cannot make valid layouts often enough."""


# ---------------------------------------------------------------- expressions


class Source:
    """Where random draws come from: one number in [0, 1) per named draw, remembered."""

    def __init__(self, seed: int, index: int, attempt: int) -> None:
        self.rng = np.random.default_rng([seed, index, attempt])
        self.drawn: dict[str, float] = {}

    def u(self, name: str) -> float:
        u = self.draw(name)
        self.drawn[name] = u
        return u

    def draw(self, name: str) -> float:
        raise NotImplementedError


class RandomSource(Source):
    """Plain random sampling: every draw uniform."""

    def draw(self, name: str) -> float:
        return float(self.rng.random())


class _Rand:
    """The random functions: each turns one uniform number into a draw."""

    @staticmethod
    def uniform(u: float, a: float, b: float) -> float:
        _need(a < b, "uniform(a, b) needs a < b", a, b)
        return a + u * (b - a)

    @staticmethod
    def normal(u: float, mu: float, sigma: float, lo: float | None = None, hi: float | None = None):
        _need(sigma > 0, "normal(mu, sigma) needs sigma > 0", mu, sigma)
        lo = mu - 3 * sigma if lo is None else lo
        hi = mu + 3 * sigma if hi is None else hi
        _need(lo < hi, "normal(mu, sigma, lo, hi) needs lo < hi", lo, hi)
        d = NormalDist(mu, sigma)
        a, b = d.cdf(lo), d.cdf(hi)
        return min(max(d.inv_cdf(min(max(a + u * (b - a), 1e-12), 1 - 1e-12)), lo), hi)

    @staticmethod
    def choice(u: float, options: list) -> Any:
        _need(
            isinstance(options, list) and len(options) > 0,
            "choice([...]) needs a non-empty list",
            options,
        )
        return options[min(int(u * len(options)), len(options) - 1)]

    @staticmethod
    def randint(u: float, a: int, b: int) -> int:
        _need(
            isinstance(a, int) and isinstance(b, int) and a <= b,
            "randint(a, b) needs integers a <= b",
            a,
            b,
        )
        return a + min(int(u * (b - a + 1)), b - a)


RANDOM: dict[str, Callable[..., Any]] = {
    "uniform": _Rand.uniform,
    "normal": _Rand.normal,
    "choice": _Rand.choice,
    "randint": _Rand.randint,
}


def _need(ok: bool, message: str, *got: Any) -> None:
    if not ok:
        raise ValueError(f"{message} (got {', '.join(_show(g) for g in got)})")


def _show(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v)


def _point(p: Any, what: str) -> tuple[float, float]:
    if not (isinstance(p, (list, tuple)) and len(p) == 2 and all(_is_num(c) for c in p)):
        raise ValueError(f"{what} must be a point [x, y] (got {p!r})")
    return float(p[0]), float(p[1])


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _polar(c: Any, r: float, deg: float) -> list[float]:
    x, y = _point(c, "polar(centre, r, deg): centre")
    a = math.radians(deg)
    return [x + r * math.cos(a), y + r * math.sin(a)]


def _toward(p: Any, q: Any, d: float) -> list[float]:
    (x0, y0), (x1, y1) = _point(p, "toward(p, q, d): p"), _point(q, "toward(p, q, d): q")
    length = math.hypot(x1 - x0, y1 - y0)
    _need(length > 0, "toward(p, q, d) needs p != q", p, q)
    return [x0 + (x1 - x0) * d / length, y0 + (y1 - y0) * d / length]


def _heading(p: Any, q: Any) -> float:
    (x0, y0), (x1, y1) = _point(p, "heading(p, q): p"), _point(q, "heading(p, q): q")
    _need((x0, y0) != (x1, y1), "heading(p, q) needs p != q", p, q)
    return math.degrees(math.atan2(y1 - y0, x1 - x0))


def _before_zone(zone: Rect | None, p: Any, q: Any, d: float) -> list[float]:
    """The point ``d`` before the segment p → q enters the zone (bisection on the entry)."""
    if zone is None:
        raise ValueError("before_zone() needs the scenario's zone, which is not known here")
    (x0, y0), (x1, y1) = _point(p, "before_zone(p, q, d): p"), _point(q, "before_zone(p, q, d): q")
    if inside(x0, y0, zone) or not segment_hits_rect(x0, y0, x1, y1, zone):
        raise ValueError(
            f"before_zone(p, q, d): the segment {[x0, y0]} → {[x1, y1]} does not enter the zone from outside"
        )
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = (lo + hi) / 2
        if segment_hits_rect(x0, y0, x0 + (x1 - x0) * mid, y0 + (y1 - y0) * mid, zone):
            hi = mid
        else:
            lo = mid
    entry = [x0 + (x1 - x0) * hi, y0 + (y1 - y0) * hi]
    return _toward(entry, [x0, y0], d)


PURE: dict[str, Callable[..., Any]] = {
    "abs": abs,
    "min": min,
    "max": max,
    "round": round,
    "sqrt": math.sqrt,
    "sin": lambda deg: math.sin(math.radians(deg)),
    "cos": lambda deg: math.cos(math.radians(deg)),
    "polar": _polar,
    "toward": _toward,
    "heading": _heading,
}
FUNCTIONS = sorted([*RANDOM, *PURE, "before_zone"])
_BIN = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.FloorDiv: lambda a, b: a // b,
    ast.Mod: lambda a, b: a % b,
}
_CMP = {
    ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b,
    ast.Gt: lambda a, b: a > b,
    ast.GtE: lambda a, b: a >= b,
    ast.Eq: lambda a, b: a == b,
    ast.NotEq: lambda a, b: a != b,
}
_PLAIN_NODES = (
    ast.Name, ast.Load, ast.List, ast.Tuple, ast.Subscript, ast.BoolOp, ast.And, ast.Or, ast.IfExp,
    ast.operator, ast.cmpop, ast.unaryop,
)  # fmt: skip
_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class Expr:
    """A parsed expression with the names of its random draws (``where#k``)."""

    text: str
    tree: ast.expr
    where: str

    def names(self) -> set[str]:
        funcs = {id(n.func) for n in ast.walk(self.tree) if isinstance(n, ast.Call)}
        return {n.id for n in ast.walk(self.tree) if isinstance(n, ast.Name) and id(n) not in funcs}


def parse_expression(text: str, where: str) -> Expr:
    """Parse and check the shape of an expression; raises ValueError with the reason."""
    if len(text) > MAX_EXPRESSION:
        raise ValueError(f"expression longer than {MAX_EXPRESSION} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        hint = (
            "; in a flow collection ({...} or [...]) quote an expression that has commas"
            if "never closed" in exc.msg
            else ""
        )
        raise ValueError(f"cannot parse expression {text!r} ({exc.msg}){hint}") from None
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.keywords:
                raise ValueError(
                    f"only plain calls such as uniform(0, 1) are allowed (in {text!r})"
                )
            if node.func.id not in FUNCTIONS:
                raise ValueError(
                    f"unknown function '{node.func.id}'{did_you_mean(node.func.id, FUNCTIONS)}; "
                    f"known: {', '.join(FUNCTIONS)}"
                )
        elif isinstance(node, ast.Constant):
            if node.value is not None and not isinstance(node.value, (int, float, str, bool)):
                raise ValueError(f"unsupported constant {node.value!r}")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BIN:
                raise ValueError(f"operator not allowed in {text!r} (only + - * /)")
        elif isinstance(node, ast.Compare):
            if not all(type(o) in _CMP for o in node.ops):
                raise ValueError(f"comparison not allowed in {text!r}")
        elif isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, (ast.USub, ast.UAdd, ast.Not)):
                raise ValueError(f"operator not allowed in {text!r}")
        elif not isinstance(node, _PLAIN_NODES):
            raise ValueError(
                f"'{type(node).__name__}' is not allowed in a family expression ({text!r})"
            )
    return Expr(text, tree, where)


class Evaluator:
    """Evaluates expressions over named values, drawing random numbers from a source."""

    def __init__(self, source: Source, zone: Rect | None = None) -> None:
        self.source = source
        self.zone = zone

    def __call__(self, expr: Expr, names: dict[str, Any]) -> Any:
        self.count = 0
        self.expr = expr
        return self._eval(expr.tree, names)

    def _eval(self, node: ast.expr, env: dict[str, Any]) -> Any:
        ev = self._eval
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in env:
                raise ValueError(f"unknown name '{node.id}'{did_you_mean(node.id, list(env))}")
            return env[node.id]
        if isinstance(node, (ast.List, ast.Tuple)):
            return [ev(e, env) for e in node.elts]
        if isinstance(node, ast.BinOp):
            a, b = ev(node.left, env), ev(node.right, env)
            if not (_is_num(a) and _is_num(b)):
                raise ValueError(f"arithmetic needs numbers (got {a!r} and {b!r})")
            if isinstance(node.op, (ast.Div, ast.FloorDiv, ast.Mod)) and b == 0:
                raise ValueError(f"division by zero in {self.expr.text!r}")
            return _BIN[type(node.op)](a, b)
        if isinstance(node, ast.UnaryOp):
            v = ev(node.operand, env)
            if isinstance(node.op, ast.Not):
                return not v
            if not _is_num(v):
                raise ValueError(f"a sign needs a number (got {v!r})")
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Compare):
            left = ev(node.left, env)
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = ev(comp, env)
                if not _CMP[type(op)](left, right):
                    return False
                left = right
            return True
        if isinstance(node, ast.BoolOp):
            values = (ev(v, env) for v in node.values)
            return all(values) if isinstance(node.op, ast.And) else any(values)
        if isinstance(node, ast.IfExp):
            return ev(node.body, env) if ev(node.test, env) else ev(node.orelse, env)
        if isinstance(node, ast.Subscript):
            seq, key = ev(node.value, env), ev(node.slice, env)
            if (
                not isinstance(seq, list)
                or not isinstance(key, int)
                or not -len(seq) <= key < len(seq)
            ):
                raise ValueError(f"cannot index {seq!r} with {key!r}")
            return seq[key]
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        name = node.func.id
        args = [ev(a, env) for a in node.args]
        if name in RANDOM:
            draw = f"{self.expr.where}#{self.count}"
            self.count += 1
            fn = RANDOM[name]
            return _call(name, fn, [self.source.u(draw), *args], shift=1)
        if name == "before_zone":
            return _call(name, _before_zone, [self.zone, *args], shift=1)
        return _call(name, PURE[name], args)


def _call(name: str, fn: Callable[..., Any], args: list, shift: int = 0) -> Any:
    try:
        return fn(*args)
    except TypeError:
        raise ValueError(f"{name}() got {len(args) - shift} arguments that do not fit it") from None


# ---------------------------------------------------------------- the family file


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RobotsTemplate(_Strict):
    count: int | str = Field(
        description="Number of robots, 2–8: a number or an expression such as randint(3, 4)."
    )
    let: dict[str, Any] = Field(
        default_factory=dict,
        description="Named values drawn for each robot i = 0 … n-1, in order, before its fields.",
    )
    each: dict[str, Any] = Field(
        description="One robot's scenario fields (see the scenario schema), whose values may be expressions over i, n and the names in scope; ids are r1 … rn unless given."
    )


class FamilyFile(_Strict):
    """A scenario family: a seeded generator of scenario files."""

    family: str = Field(
        pattern=IDENT,
        description="The family's name (at most 32 of a-z, 0-9, _); samples are named FAMILY_SEED_INDEX.",
    )
    title: str = Field(max_length=120)
    description: str = Field("", max_length=2000)
    let: dict[str, Any] = Field(
        default_factory=dict,
        description="Named values, drawn in order; later ones and every field may use earlier ones.",
    )
    require: list[str] = Field(
        default_factory=list,
        description="Conditions over the named values every sample must meet (else it is drawn again, and the reason counted).",
    )
    scenario: dict[str, Any] = Field(
        description="The scenario's fields except name, title and robots (see the scenario schema); values may be expressions."
    )
    robots: list[dict[str, Any]] | RobotsTemplate = Field(
        description="The robots: a list of templates, or {count, let, each} for count copies of one template."
    )
    max_invalid_share: float = Field(
        0.9,
        gt=0.0,
        lt=1.0,
        description="Give up (with the commonest reason) when more than this share of draws is invalid.",
    )


TEXT_FIELDS = {"name", "title", "description", "id"}


class Family:
    """A loaded family: its file, with every expression parsed and checked for shape."""

    def __init__(self, spec: FamilyFile, doc: Located) -> None:
        self.spec, self.doc = spec, doc
        self.name, self.source, self.sha256 = spec.family, doc.file, doc.sha256
        self.exprs: dict[Path_, Expr] = {}
        for key in ("name", "title", "robots"):
            if key in spec.scenario:
                raise doc.error(("scenario", key), f"is set by the family; remove '{key}' here")
        self._parse(("let",), spec.let, names_only=True)
        self.lists: dict[str, RobotsTemplate] = {}
        for key, value in spec.scenario.items():
            if key in LIST_FIELDS and isinstance(value, dict):
                if not set(value) <= {"count", "let", "each"} or "each" not in value:
                    raise doc.error(("scenario", key), "must be a list, or {count, let, each}")
                self.lists[key] = RobotsTemplate.model_validate(value)
                self._parse(("scenario", key, "let"), self.lists[key].let, names_only=True)
        self._parse(("scenario",), spec.scenario)
        for k, text in enumerate(spec.require):
            self._expr(("require", k), text)
        if isinstance(spec.robots, RobotsTemplate):
            t = spec.robots
            if isinstance(t.count, str):
                self._expr(("robots", "count"), t.count)
            elif not 2 <= t.count <= MAX_ROBOTS:
                raise doc.error(("robots", "count"), f"must be 2–{MAX_ROBOTS} (got {t.count})")
            self._parse(("robots", "let"), t.let, names_only=True)
            self._parse(("robots", "each"), t.each)
        else:
            if not 2 <= len(spec.robots) <= MAX_ROBOTS:
                raise doc.error(
                    ("robots",), f"needs 2–{MAX_ROBOTS} robots (got {len(spec.robots)})"
                )
            for i, r in enumerate(spec.robots):
                self._parse(("robots", i), r)
        self._check_names()

    def _parse(self, path: Path_, value: Any, names_only: bool = False) -> None:
        if names_only:
            for name in value:
                if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", str(name)) or name in FUNCTIONS:
                    raise self.doc.error(
                        (*path, name), "must be a plain name that is not a function's"
                    )
        if isinstance(value, dict):
            for k, v in value.items():
                self._parse((*path, k), v)
        elif isinstance(value, list):
            for k, v in enumerate(value):
                self._parse((*path, k), v)
        elif isinstance(value, str) and not names_only:
            self._expr(path, value)

    def _expr(self, path: Path_, text: str) -> None:
        last = path[-1]
        literal = _WORD.match(text) is not None  # a bare word: a name in scope, else itself
        if last in TEXT_FIELDS:
            if not literal and re.match(r"^\s*[A-Za-z_]\w*\s*\(", text):
                raise self.doc.error(path, f"expects plain text, not an expression (got {text!r})")
            return
        try:
            self.exprs[path] = parse_expression(text, format_path(path))
        except ValueError as exc:
            if literal:
                return
            raise self.doc.error(path, str(exc)) from None

    def _check_names(self) -> None:
        """Every name an expression uses is defined before it (bare words excepted)."""
        known = {"pi"}
        order: list[tuple[Path_, set[str]]] = []
        for name in self.spec.let:
            order.append((("let", name), set(known)))
            known.add(name)
        robot_names = known | {"i", "n"}
        for key, t in self.lists.items():
            names = set(known | {"i", "n"})
            for name in t.let:
                order.append((("scenario", key, "let", name), set(names)))
                names.add(name)
            order.append((("scenario", key, "count"), set(known)))
            for path in self.exprs:
                if path[:3] == ("scenario", key, "each"):
                    order.append((path, names))
        if isinstance(self.spec.robots, RobotsTemplate):
            for name in self.spec.robots.let:
                order.append((("robots", "let", name), set(robot_names)))
                robot_names.add(name)
        for path, expr in self.exprs.items():
            scope = next((s for p, s in order if p == path), None)
            if scope is None:
                scope = robot_names if path[0] == "robots" else known
            if path[0] == "robots" and path[1] == "count":
                scope = known
            if isinstance(expr.tree, ast.Name):  # a bare word: a name in scope, else itself
                continue
            for name in sorted(expr.names() - scope):
                raise self.doc.error(
                    path,
                    f"unknown name '{name}'{did_you_mean(name, sorted(scope))} in {expr.text!r}",
                )

    # ------------------------------------------------------------ sampling

    def sample_data(self, source: Source) -> dict[str, Any]:
        """One draw of the template as a plain scenario mapping (not yet validated)."""
        ev = Evaluator(source)
        env: dict[str, Any] = {"pi": math.pi}
        for name in self.spec.let:
            env[name] = self._value(("let", name), self.spec.let[name], env, ev)
        for k, text in enumerate(self.spec.require):
            if not self._value(("require", k), text, env, ev):
                raise _Rejected(f"require[{k}]: {text}")
        data = {
            "name": "",
            "title": "",
            "description": "",
            **{
                k: self._items(k, env, ev)
                if k in self.lists
                else self._value(("scenario", k), v, env, ev)
                for k, v in self.spec.scenario.items()
            },
        }
        zone = data.get("zone")
        if isinstance(zone, dict) and "center" in zone:
            try:
                ev.zone = Rect.centered(
                    *_point(zone["center"], "zone.center"),
                    float(zone["length_m"]),
                    float(zone["width_m"]),
                )
            except (KeyError, TypeError, ValueError):
                ev.zone = None
        robots = []
        t = self.spec.robots
        if isinstance(t, RobotsTemplate):
            n = (
                self._value(("robots", "count"), t.count, env, ev)
                if isinstance(t.count, str)
                else t.count
            )
            if not (isinstance(n, int) and 2 <= n <= MAX_ROBOTS):
                raise self.doc.error(
                    ("robots", "count"), f"must give 2–{MAX_ROBOTS} robots (got {n!r})"
                )
            for i in range(n):
                renv = {**env, "i": i, "n": n}
                for name in t.let:
                    renv[name] = self._value(
                        ("robots", "let", name), t.let[name], renv, ev, robot=i
                    )
                r = {
                    k: self._value(("robots", "each", k), v, renv, ev, robot=i)
                    for k, v in t.each.items()
                }
                robots.append({"id": f"r{i + 1}", **r} if "id" not in r else r)
        else:
            renv = {**env, "n": len(t)}
            for i, tmpl in enumerate(t):
                renv["i"] = i
                robots.append(
                    {k: self._value(("robots", i, k), v, renv, ev) for k, v in tmpl.items()}
                )
        data["robots"] = robots
        return data

    def _items(self, key: str, env: dict[str, Any], ev: Evaluator) -> list[Any]:
        """A scenario list given as {count, let, each}: its n items, numbered by i."""
        t = self.lists[key]
        n = (
            self._value(("scenario", key, "count"), t.count, env, ev)
            if isinstance(t.count, str)
            else t.count
        )
        if not (isinstance(n, int) and 0 <= n <= MAX_ITEMS):
            raise self.doc.error(
                ("scenario", key, "count"), f"must give 0–{MAX_ITEMS} items (got {n!r})"
            )
        items = []
        for i in range(n):
            ienv = {**env, "i": i, "n": n}
            for name in t.let:
                ienv[name] = self._value(
                    ("scenario", key, "let", name), t.let[name], ienv, ev, item=(key, i)
                )
            item = {
                k: self._value(("scenario", key, "each", k), v, ienv, ev, item=(key, i))
                for k, v in t.each.items()
            }
            prefix = LIST_FIELDS[key]
            items.append(
                {"id": f"{prefix}{i + 1}", **item} if prefix and "id" not in item else item
            )
        return items

    def _value(
        self,
        path: Path_,
        value: Any,
        env: dict[str, Any],
        ev: Evaluator,
        robot: int | None = None,
        item: tuple[str, int] | None = None,
    ) -> Any:
        if isinstance(value, dict):
            return {k: self._value((*path, k), v, env, ev, robot, item) for k, v in value.items()}
        if isinstance(value, list):
            return [self._value((*path, k), v, env, ev, robot, item) for k, v in enumerate(value)]
        expr = self.exprs.get(path) if isinstance(value, str) else None
        if expr is None:
            return value
        if isinstance(expr.tree, ast.Name) and expr.tree.id not in env:
            return value  # a bare word that names nothing: the text itself (arm: sensing)
        if robot is not None:  # each robot draws under its own names
            expr = Expr(expr.text, expr.tree, f"robots[{robot}].{format_path(path[2:])}")
        elif item is not None:  # and each item of a list
            expr = Expr(expr.text, expr.tree, f"{item[0]}[{item[1]}].{format_path(path[3:])}")
        try:
            return rounded(ev(expr, env))
        except ValueError as exc:
            raise self.doc.error(path, str(exc)) from None
        except (ArithmeticError, OverflowError) as exc:
            raise self.doc.error(path, f"{exc} in {expr.text!r}") from None

    def sample(
        self, seed: int, index: int, source_for: Callable[[int], Source] | None = None
    ) -> Sample:
        """The scenario of (seed, index): draws until one passes every geometry check."""
        rejected: Counter[str] = Counter()
        share = self.spec.max_invalid_share
        attempts = math.ceil(math.log(1e-4) / math.log(share))  # P(giving up wrongly) = 1e-4
        for attempt in range(attempts):
            source = source_for(attempt) if source_for else RandomSource(seed, index, attempt)
            try:
                data = self.named(self.sample_data(source), seed, index)
                scenario = self.scenario_from(data, seed, index)
            except _Rejected as why:
                rejected[str(why)] += 1
                continue
            return Sample(self, seed, index, data, scenario, rejected, source.drawn)
        raise SamplingError(
            f"more than {share:.0%} of draws are invalid (max_invalid_share): no valid layout in "
            f"{attempts} draws at seed {seed} index {index}; commonest reason: "
            f"{rejected.most_common(1)[0][0]}",
            file=self.source,
        )

    def named(self, data: dict[str, Any], seed: int, index: int) -> dict[str, Any]:
        """The sample's scenario mapping with its name, title and description, numbers tidied."""
        return rounded(
            {
                **data,
                "name": f"{self.name}_{seed}_{index}",
                "title": f"{self.spec.title} (seed {seed}, sample {index})",
                "description": f"Sampled from family '{self.name}' (sha256 {self.sha256[:12]}), "
                f"seed {seed}, index {index}.",
            }
        )

    def scenario_from(self, data: dict[str, Any], seed: int, index: int) -> Scenario:
        """Validate a sample: the template's mistakes are errors, bad luck a rejection.

        The mapping is validated as it is (its file text, :meth:`Sample.text`, parses back to
        the same values: numbers are tidied to 0.1 mm first), which spares a YAML round trip.
        """
        doc = Located(data, {}, f"{self.name} sample", "")
        try:
            spec = validate(ScenarioFile, doc)
        except SaRulesError as exc:  # a type or range the template got wrong: name its line
            raise self._template_error(exc) from None
        try:
            spec, occupancy = prepare(spec, doc)
        except SaRulesError as exc:
            raise self._template_error(exc) from None
        problems = geometry_problems(spec, doc, occupancy)
        if problems:
            raise _Rejected(_reason(problems[0]))
        identity = hashlib.sha256(f"{self.sha256} {seed} {index}".encode()).hexdigest()
        try:
            return assemble(spec, doc, occupancy, f"{self.source}#{seed}:{index}", identity)
        except SaRulesError as exc:  # a route that cannot be planned
            raise _Rejected(_reason(exc)) from None

    def header(self, seed: int, index: int) -> str:
        return (
            f"# generated by: sa-rules generate {self.name} --seed {seed} (sample {index})\n"
            f"# family file {Path(self.source).name}, sha256 {self.sha256}\n"
        )

    def _template_error(self, exc: SaRulesError) -> SaRulesError:
        path = exc.field or ""
        m = re.match(r"^robots\[(\d+)\](.*)$", path)
        if m and isinstance(self.spec.robots, RobotsTemplate):
            tpath = f"robots.each{m.group(2)}"
        elif m:
            tpath = path
        else:
            tpath = f"scenario.{path}" if path else "scenario"
        line = self.doc.line(_parse_path(tpath))
        return SaRulesError(f"in a sample: {exc.message}", file=self.source, line=line, field=tpath)


class _Rejected(Exception):
    """A sample that breaks a geometry rule or a ``require``: drawn again."""


def _reason(err: SaRulesError) -> str:
    """A rejection reason without the sampled numbers, so that equal reasons count together."""
    message = re.sub(r"\s*\(got .*\)$|\s*\(centres .*\)$", "", err.message)
    return f"{err.field}: {message}" if err.field else message


def _parse_path(text: str) -> Path_:
    out: list[str | int] = []
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", text):
        out.append(int(part[1:-1]) if part.startswith("[") else part)
    return tuple(out)


def rounded(v: Any, digits: int = 4) -> Any:
    """Every float in ``v`` (through lists and mappings) rounded to ``digits`` decimals, -0.0
    made 0.0; ints and bools kept. Four digits (0.1 mm) keep sample files readable and exact."""
    if isinstance(v, float):
        r = round(v, digits)
        return 0.0 if r == 0 else r
    if isinstance(v, list):
        return [rounded(x, digits) for x in v]
    if isinstance(v, dict):
        return {k: rounded(x, digits) for k, x in v.items()}
    return v


def dump_scenario(data: dict[str, Any]) -> str:
    return yaml.safe_dump(
        rounded(data), sort_keys=False, default_flow_style=None, width=100, allow_unicode=True
    )


@dataclass
class Sample:
    """One sampled layout: its scenario mapping and the loaded scenario."""

    family: Family
    seed: int
    index: int
    data: dict[str, Any]
    scenario: Scenario
    rejected: Counter[str] = field(default_factory=Counter)
    """Why earlier draws of this sample were refused."""
    draws: dict[str, float] = field(default_factory=dict)
    """The uniform number behind each random draw, by name (what a search steers)."""

    @property
    def text(self) -> str:
        """The sample as an ordinary scenario file."""
        return self.family.header(self.seed, self.index) + dump_scenario(self.data)


def load_family(path: str | Path) -> Family:
    doc = read_yaml(path)
    if not (isinstance(doc.data, dict) and "family" in doc.data):
        raise SaRulesError("is not a scenario family (no 'family' key)", file=doc.file, line=1)
    return Family(validate(FamilyFile, doc), doc)
