"""Name resolution for the shipped rule sets and scenarios (works after a plain ``pip install``)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from sa_rules.errors import SaRulesError, did_you_mean

PAPER_SCENARIOS = ("s1_loaded_priority", "s2_intersection", "s3_blocked_path")
PAPER_METHODS = ("independent", "fixed_priority", "situation_aware")


def shipped(kind: str) -> dict[str, Path]:
    """``{'s1_loaded_priority': path, ...}`` for kind ``'scenarios'``, ``'rules'``,
    ``'families'`` (scenario families, in ``scenarios/families/``) or ``'properties'``
    (properties files for ``verify``, in ``rules/properties/``)."""
    sub = {
        "families": ("scenarios", "families"),
        "sites": ("scenarios", "sites"),
        "properties": ("rules", "properties"),
    }
    root = files(sub[kind][0]).joinpath(sub[kind][1]) if kind in sub else files(kind)
    return {
        p.name[: -len(".yaml")]: Path(str(p))
        for p in root.iterdir()
        if p.name.endswith(".yaml") and p.is_file()
    }


def resolve(kind: str, name: str, field: str | None = None) -> Path:
    """A path as given when it exists, else a shipped file by name or unique prefix (``s1``);
    ``field``: the option the name came from, for the error."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise SaRulesError("file not found", file=name, field=field)
        return p
    table = shipped(kind)
    if name in table:
        return table[name]
    matches = [k for k in table if k.startswith(name.lower())]
    if len(matches) == 1:
        return table[matches[0]]
    noun = {
        "scenarios": "scenario",
        "rules": "rule set",
        "families": "family",
        "sites": "site",
        "properties": "properties file",
    }[kind]
    if len(matches) > 1:
        plural = "families" if kind == "families" else f"{noun}s"
        raise SaRulesError(
            f"'{name}' matches several {plural}: {', '.join(sorted(matches))}", field=field
        )
    raise SaRulesError(
        f"unknown {noun} '{name}'{did_you_mean(name, list(table))}; shipped: {', '.join(sorted(table))}",
        field=field,
    )
