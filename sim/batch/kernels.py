"""Rule sets compiled to numba: the kernel source, and the loop module written out per rule set.

A rule set's kernel is ``decide(f, latched)``: ``f`` holds one float per fact path the rule set
reads (:func:`sim.batch.layout.fact_slots`: booleans as 0/1, enumerations as their index),
``latched`` the index of the held rule (-1: none), and the result is the deciding rule's
index, or -1 for the default action. It is generated from the checked condition tree
(:mod:`sa_rules.conditions`) the way :func:`sa_rules.conditions.first_match` generates the
scalar engine's function: the first case whose ``when`` holds decides; reached before that,
the latched case whose ``hold_until`` does not hold carries on. Like the scalar emitter, the
source is built from the node kinds alone: paths become slot numbers, literals numbers, so no
character of a rule file reaches the code.

The kernel and the loop (:mod:`sim.batch.loop`, whose ``decide = None`` line it replaces) are
written to one module per rule set in the cache directory and compiled with ``cache=True``:
named by the rule set's sha256 and a hash of the engine's own sources, so that a changed
engine or rule file never meets a stale compiled loop.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

from sa_rules.conditions import Binary, BoolChain, Call, ListLiteral, Literal, Node, PathRef, Unary
from sa_rules.facts import FIELDS
from sa_rules.rules import RuleSet
from sim.batch.layout import fact_slots

_HERE = Path(__file__).parent
_MARKER = "decide = None  # the rule set's kernel, written in by sim.batch.kernels\n"
_ENGINE_FILES = ("core.py", "stages.py", "layout.py", "loop.py", "kernels.py")
_CMP = {"<": "<", "<=": "<=", ">": ">", ">=": ">=", "==": "==", "!=": "!="}
_ARITH = {"+": "+", "-": "-", "*": "*"}
_CALLS = {"abs": "abs", "min": "min", "max": "max"}

_DIV = '''
@njit(cache=True)
def _div(a, b):
    """sa_rules.conditions._div: x / 0 is ±inf, 0 / 0 is 0."""
    if b != 0.0:
        return a / b
    return math.copysign(math.inf, a) if a else 0.0
'''


class _Emitter:
    """numba source for one checked condition tree over the slots ``slot``."""

    def __init__(self, slot: dict[str, int]) -> None:
        self.slot = slot

    def emit(self, node: Node) -> str:
        if isinstance(node, Literal):
            return repr(node.value) if isinstance(node.value, bool) else repr(float(node.value))
        if isinstance(node, PathRef):
            ref = f"f[{self.slot[node.path]}]"
            return f"({ref} != 0.0)" if node.type is bool else ref
        if isinstance(node, Call):
            return f"{_CALLS[node.name]}({', '.join(self.emit(a) for a in node.args)})"
        if isinstance(node, Unary):
            return (
                f"(not {self.emit(node.operand)})"
                if node.op == "not"
                else f"(-{self.emit(node.operand)})"
            )
        if isinstance(node, BoolChain):
            return "(" + f" {node.op} ".join(self.emit(i) for i in node.items) + ")"
        assert isinstance(node, Binary)
        if not node.paths():  # constants only (two strings, say): its value, as the checker has it
            return repr(bool(node.fn({})))
        if node.op == "in":
            assert isinstance(node.right, ListLiteral)
            left = self.emit(node.left)
            items = [self.side(i, node.left) for i in node.right.items]
            return "(" + " or ".join(f"{left} == {v}" for v in items) + ")"
        if node.op == "/":
            return f"_div({self.emit(node.left)}, {self.emit(node.right)})"
        if node.op in _CMP:
            left, right = self.side(node.left, node.right), self.side(node.right, node.left)
            return f"({left} {_CMP[node.op]} {right})"
        return f"({self.emit(node.left)} {_ARITH[node.op]} {self.emit(node.right)})"

    def side(self, node: Node, against: Node) -> str:
        """One side of a comparison: a string literal is compared with an enumeration field
        (the checker made sure), so it becomes the index of the member it names."""
        if isinstance(node, Literal) and isinstance(node.value, str):
            return repr(float([m.value for m in against.type].index(node.value)))
        return self.emit(node)


def kernel_source(rules: RuleSet) -> str:
    """The numba source of ``decide`` for ``rules`` (see the module docstring)."""
    paths, _ = fact_slots(rules)
    em = _Emitter({p: k for k, p in enumerate(paths)})
    lines = ["@njit(cache=True)", "def decide(f, latched):"]
    for k, rule in enumerate(rules.rules):
        lines += [f"    if {em.emit(rule.when.tree)}:", f"        return {k}"]
        if rule.hold_until is not None:
            lines += [
                f"    if latched == {k} and not {em.emit(rule.hold_until.tree)}:",
                f"        return {k}",
            ]
    lines.append("    return -1")
    return _DIV + "\n\n" + "\n".join(lines) + "\n"


def engine_hash() -> str:
    """A hash of the engine's sources and of the fact vocabulary the slots are numbered by."""
    h = hashlib.sha256(repr(list(FIELDS)).encode())
    for name in _ENGINE_FILES:
        h.update((_HERE / name).read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the per-rule-set modules go: ``$SA_RULES_CACHE`` or ``~/.cache/sa-rules``."""
    root = os.environ.get("SA_RULES_CACHE") or Path.home() / ".cache" / "sa-rules"
    return Path(root) / "batch"


_LOADED: dict[str, ModuleType] = {}


def compiled(rules: RuleSet) -> ModuleType:
    """The loop module for ``rules``, written and imported once per process (its ``run`` is
    compiled on first call, or loaded from numba's cache beside the module)."""
    name = f"rules_{rules.sha256[:16]}_{engine_hash()}"
    if name in _LOADED:
        return _LOADED[name]
    path = cache_dir() / f"{name}.py"
    if not path.exists():
        template = (_HERE / "loop.py").read_text()
        assert _MARKER in template
        source = template.replace(_MARKER, kernel_source(rules))
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)  # atomic: parallel workers may write the same module
    spec = importlib.util.spec_from_file_location(f"sa_rules_batch_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    _LOADED[name] = module
    return module
