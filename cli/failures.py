"""``stress --failures DIR``: every failing layout as a scenario file, the first few shrunk."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from sa_rules.rules import RuleSet
from sim.parallel import imap
from sim.studies.families import dump_scenario
from sim.studies.results import write_atomic


def write_failures(
    failing: list[dict[str, Any]], rulesets: list[RuleSet], out: Path, limit: int, workers: int
) -> int:
    """Write each failing layout (as ``stress`` saw it) and shrink up to ``limit`` failures per
    rule set and kind; ``failures.jsonl`` lists every failing trial with its replay command."""
    out.mkdir(parents=True, exist_ok=True)
    source = {r.name: r.source for r in rulesets}
    index: list[dict[str, Any]] = []
    jobs: list[tuple[str, str, str, int, int, str]] = []
    quota: dict[tuple[str, str], int] = {}
    for layout in failing:
        path = out / f"{layout['scenario']}.yaml"
        write_atomic(path, layout["text"])
        for r in layout["results"]:
            if r["category"] == "pass":
                continue
            entry = {
                "scenario": path.name,
                "method": r["method"],
                "seed": layout["seed"],
                "trial": r["trial"],
                "category": r["category"],
                "replay": f"sa-rules explain {path} --rules {source[r['method']]} --seed {layout['seed']} --trial {r['trial']}",
                "shrunk": None,
            }
            key = (r["method"], r["category"])
            if quota.get(key, 0) < limit:
                quota[key] = quota.get(key, 0) + 1
                entry["shrunk"] = f"{layout['scenario']}.{r['method']}.{r['category']}.shrunk.yaml"
                jobs.append(
                    (
                        layout["text"],
                        source[r["method"]],
                        r["category"],
                        layout["seed"],
                        r["trial"],
                        str(out / entry["shrunk"]),
                    )
                )
            index.append(entry)
    for _ in imap(_shrink_one, jobs, workers):
        pass
    write_atomic(out / "failures.jsonl", "".join(json.dumps(e) + "\n" for e in index))
    return len(failing)


def _shrink_one(job: tuple[str, str, str, int, int, str]) -> None:
    from sa_rules.rules import load_rules
    from sim.studies.campaign import load_once
    from sim.studies.shrink import shrink

    text, rules_path, kind, seed, trial, target = job
    data = yaml.safe_load(text)
    rules = load_once(rules_path, load_rules)
    result = shrink(data, rules, seed, trial, kind)
    data = {**result.data, "name": result.data["name"] + "_shrunk"}
    header = (
        f"# shrunk from {data['name'][: -len('_shrunk')]}.yaml: still fails ({kind}) under {rules.name}\n"
        f"# replay: sa-rules explain {target} --rules {rules_path} --seed {result.seed} --trial {result.trial}\n"
        f"# steps kept ({len(result.steps)} of {result.tried} tried): {'; '.join(result.steps) or 'none'}\n"
    )
    write_atomic(target, header + dump_scenario(data))
