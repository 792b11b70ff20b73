"""Safe YAML loading that remembers where every value came from.

Rule sets and scenarios are validated by pydantic; when validation fails, the error names the
file, the line of the offending value and its field path. The loader never constructs Python
objects (SafeLoader scalars only) and refuses documents that would expand without bound.
"""

from __future__ import annotations

import hashlib
import math
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from sa_rules.errors import SaRulesError, UnreadableFile, did_you_mean

Path_ = tuple[str | int, ...]
M = TypeVar("M", bound=BaseModel)
MAX_NODES = 200_000
MAX_BYTES = 2_000_000
MAX_YAML_DEPTH = 50
_PLAIN_TAGS = {
    f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")
}


class Located:
    """A parsed YAML document with the line of every mapping key and list item."""

    def __init__(self, data: Any, lines: dict[Path_, int], file: str, sha256: str) -> None:
        self.data = data
        self.lines = lines
        self.file = file
        self.sha256 = sha256
        """Of the file's text: results name the exact rule set and scenario they came from."""

    def line(self, path: Path_) -> int | None:
        """The line of ``path``, or of its closest ancestor that has one."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return self.lines.get((), None)

    def error(self, path: Path_, message: str) -> SaRulesError:
        return SaRulesError(message, file=self.file, line=self.line(path), field=format_path(path))


def format_path(path: Path_) -> str:
    """``('robots', 1, 'goal')`` → ``robots[1].goal``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def read_yaml(path: str | Path) -> Located:
    """Read and parse ``path``; every failure is a one-line :class:`SaRulesError`."""
    path = Path(path)
    file = str(path)
    if path.is_dir():
        raise UnreadableFile("is a directory, expected a YAML file", file=file)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UnreadableFile("file not found", file=file) from None
    except OSError as exc:
        raise UnreadableFile(f"cannot read file ({exc.strerror})", file=file) from None
    if len(raw) > MAX_BYTES:
        raise UnreadableFile(
            f"file is {len(raw)} bytes, larger than the {MAX_BYTES} allowed", file=file
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise UnreadableFile("is not UTF-8 text (binary file?)", file=file) from None
    return parse_yaml(text, file)


def parse_yaml(text: str, file: str = "<string>") -> Located:
    """Parse YAML text with line tracking (safe scalars only)."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        started = exc.context_mark.line + 1 if exc.context_mark else None
        context = f" ({exc.context} on line {started})" if exc.context and started != line else ""
        raise SaRulesError(
            f"YAML syntax error: {exc.problem or exc}{context}", file=file, line=line
        ) from None
    except yaml.YAMLError as exc:
        raise SaRulesError(f"YAML error: {exc}", file=file) from None
    except RecursionError:
        raise SaRulesError(
            f"YAML is nested more than {MAX_YAML_DEPTH} levels deep", file=file
        ) from None
    finally:
        loader.dispose()
    if node is None:
        raise SaRulesError("file is empty, expected a YAML mapping", file=file)
    lines: dict[Path_, int] = {}
    budget = [MAX_NODES]
    data = _convert(node, (), lines, budget, loader, file)
    return Located(data, lines, file, hashlib.sha256(text.encode()).hexdigest())


def _convert(node: yaml.Node, path: Path_, lines, budget, loader, file) -> Any:
    budget[0] -= 1
    if budget[0] < 0:
        raise SaRulesError(
            f"document expands to more than {MAX_NODES} values (alias bomb?)", file=file
        )
    if len(path) > MAX_YAML_DEPTH:  # also stops self-referencing aliases (`a: &a [*a]`)
        raise SaRulesError(
            f"YAML is nested more than {MAX_YAML_DEPTH} levels deep (a self-referencing alias?)",
            file=file,
            line=node.start_mark.line + 1,
        )
    lines.setdefault(path, node.start_mark.line + 1)
    if node.tag not in _PLAIN_TAGS:
        raise SaRulesError(
            f"unsupported YAML tag {node.tag!r} (only plain values, lists and mappings)",
            file=file,
            line=node.start_mark.line + 1,
            field=format_path(path) or None,
        )
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise SaRulesError(
                    "mapping keys must be plain scalars",
                    file=file,
                    line=key_node.start_mark.line + 1,
                    field=format_path(path) or None,
                )
            key = loader.construct_object(key_node)
            if key in out:
                raise SaRulesError(
                    f"duplicate key '{key}'",
                    file=file,
                    line=key_node.start_mark.line + 1,
                    field=format_path(path) or None,
                )
            child = (*path, key)
            lines[child] = key_node.start_mark.line + 1
            out[key] = _convert(value_node, child, lines, budget, loader, file)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [
            _convert(item, (*path, i), lines, budget, loader, file)
            for i, item in enumerate(node.value)
        ]
    try:
        value = loader.construct_object(node)
    except yaml.constructor.ConstructorError as exc:
        raise SaRulesError(
            f"unsupported YAML value ({exc.problem})",
            file=file,
            line=node.start_mark.line + 1,
            field=format_path(path) or None,
        ) from None
    if isinstance(value, float) and not math.isfinite(value):
        raise SaRulesError(
            f"must be a finite number (got {value})",
            file=file,
            line=node.start_mark.line + 1,
            field=format_path(path) or None,
        )
    return value


def validate(model: type[M], doc: Located) -> M:
    """Validate ``doc`` against ``model``; the first problem becomes a located one-liner."""
    spec, problems = validate_all(model, doc)
    if problems:
        raise problems[0]
    assert spec is not None
    return spec


def validate_all(model: type[M], doc: Located) -> tuple[M | None, list[SaRulesError]]:
    """Validate ``doc``: the model, or every problem found as located one-liners.

    An unknown key usually explains a "missing" one (a misspelt name), so unknown keys come
    first.
    """
    if not isinstance(doc.data, dict):
        return None, [
            SaRulesError(
                f"expected a YAML mapping at the top level (got {type(doc.data).__name__})",
                file=doc.file,
                line=1,
            )
        ]
    try:
        return model.model_validate(doc.data), []
    except ValidationError as exc:
        errors = sorted(exc.errors(include_url=False), key=lambda e: e["type"] != "extra_forbidden")
        return None, [_located(err, doc, model) for err in _explained(errors)]


def _explained(errors: list[Any]) -> list[Any]:
    """Drop a "missing" error that a misspelt key beside it explains (``timout_s``)."""
    unknown = {
        (tuple(e["loc"][:-1]), str(e["loc"][-1])) for e in errors if e["type"] == "extra_forbidden"
    }

    def explained(e: Any) -> bool:
        parent, name = tuple(e["loc"][:-1]), str(e["loc"][-1])
        return e["type"] == "missing" and any(
            p == parent and did_you_mean(u, [name]) for p, u in unknown
        )

    return [e for e in errors if not explained(e)]


def _located(err: Any, doc: Located, model: type[BaseModel]) -> SaRulesError:
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    kind = err["type"]
    if kind == "extra_forbidden":
        parent = _model_at(model, loc[:-1])
        known = list(parent.model_fields) if parent else []
        name = str(loc[-1])
        msg = f"unknown key '{name}'{did_you_mean(name, known)}"
        if known and not did_you_mean(name, known):
            msg += f"; expected one of: {', '.join(known)}"
        return doc.error(loc, msg)
    if kind == "missing":
        return doc.error(loc, "required field is missing")
    got = err.get("input")
    message = err["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, ") :]
    if kind in {"enum", "literal_error"}:
        expected = err.get("ctx", {}).get("expected", "")
        choices = [c.strip(" '") for c in expected.replace(" or ", ",").split(",") if c.strip()]
        return doc.error(
            loc, f"must be one of {expected} (got {got!r}){did_you_mean(str(got), choices)}"
        )
    if isinstance(got, (dict, list)) and kind not in {"dict_type", "list_type"}:
        return doc.error(loc, message[0].lower() + message[1:])
    return doc.error(loc, f"{message[0].lower() + message[1:]} (got {got!r})")


def _model_at(model: type[BaseModel], loc: Path_) -> type[BaseModel] | None:
    """The pydantic model class that validates the value at ``loc`` (for key suggestions)."""
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return None
        field = current.model_fields.get(str(part))
        if field is None:
            return None
        current = field.annotation
        for _ in range(3):  # unwrap list[...] / Optional[...] / dict[str, ...]
            args = [a for a in typing.get_args(current) if a is not type(None)]
            if isinstance(current, type) and issubclass(current, BaseModel):
                break
            if not args:
                break
            current = args[-1]
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def kind_of(data: Any) -> str | None:
    """What a parsed file is, told by its keys: 'rule set', 'rule test', 'scenario',
    'scenario family', 'faults' or None."""
    if not isinstance(data, dict):
        return None
    if "family" in data:
        return "scenario family"
    if isinstance(data.get("rules"), str):
        return "rule test"
    if "rules" in data:
        return "rule set"
    if "robots" in data or "depots" in data:  # (a shift site gives depots, not robots)
        return "scenario"
    if "faults" in data:  # (a shift's --faults file: one faults: section)
        return "faults"
    return None


def expect_kind(doc: Located, kind: str) -> None:
    """Refuse a file of another kind with one line that says what it is."""
    found = kind_of(doc.data)
    if found is not None and found != kind:
        raise SaRulesError(f"is a {found} file, not a {kind}", file=doc.file, line=1)
