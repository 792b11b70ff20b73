"""The committed JSON Schemas are the ones the models generate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main

ROOT = Path(__file__).parents[1]


@pytest.mark.parametrize(
    ("kind", "file"),
    [
        ("rules", "rules.schema.json"),
        ("scenario", "scenario.schema.json"),
        ("family", "family.schema.json"),
        ("results", "results.schema.json"),
    ],
)
def test_committed_schema_is_current(kind, file):
    """schemas/*.json equal `sa-rules schema KIND` (regenerate them when a model changes)."""
    res = CliRunner().invoke(main, ["schema", kind])
    assert res.exit_code == 0
    assert json.loads(res.output) == json.loads((ROOT / "schemas" / file).read_text())


@pytest.mark.parametrize("folder", ["rules", "scenarios", "scenarios/families", "scenarios/sites"])
def test_shipped_files_point_editors_at_the_schema(folder):
    """Every shipped YAML file starts with the yaml-language-server schema line."""
    up = "../" * len(Path(folder).parts)
    for path in (ROOT / folder).glob("*.yaml"):
        assert path.read_text().startswith(f"# yaml-language-server: $schema={up}schemas/")
