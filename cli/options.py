"""The options and arguments that several ``sa-rules`` commands share, and the loading of the
files they name: one module below every command module, so that none imports another."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import click

from sa_rules.errors import SaRulesError


def one_trial(command=None, *, rules_required: bool = True):
    """The arguments that name one trial: SCENARIO, --rules, --seed, --trial."""

    def apply(command):
        for decorate in reversed([
            click.argument("scenario"),
            click.option("--rules", "-r", "rules", required=rules_required, metavar="METHOD", help="Rule set: shipped name or path."),
            click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Base seed."),
            click.option("--trial", default=0, show_default=True, type=click.IntRange(min=0), help="Trial index within the seed."),
        ]):  # fmt: skip
            command = decorate(command)
        return command

    return apply(command) if command is not None else apply


def open_scenario(name: str):
    from sim.catalog import resolve
    from sim.scenario import load_scenario

    return load_scenario(resolve("scenarios", name))


def distinct(items: list, noun: str) -> list:
    """Drop repeats of the same file; refuse two files that share a name (their cells would merge)."""
    by_name: dict[str, Any] = {}
    for item in items:
        seen = by_name.setdefault(item.name, item)
        if Path(seen.source).resolve() != Path(item.source).resolve():
            raise SaRulesError(
                f"two {noun} files are both named '{item.name}': {seen.source} and {item.source}; "
                "rename one (the 'name' key) so their results stay apart"
            )
    return list(by_name.values())


def open_rules(name: str):
    from sa_rules.rules import load_rules
    from sim.catalog import resolve

    return load_rules(resolve("rules", name))


def output_path(path: Path | None, suffixes: tuple[str, ...], option: str) -> Path | None:
    """Check an output path before any work is done: its suffix, and a writable directory."""
    if path is None:
        return None
    if path.suffix.lower() not in suffixes:
        names = ", ".join(suffixes[:-1]) + (" or " if len(suffixes) > 1 else "") + suffixes[-1]
        raise SaRulesError(f"must end in {names} (got '{path.name}')", field=option)
    if not path.parent.is_dir():
        raise SaRulesError(f"'{path.parent}' is not an existing directory", field=option)
    if not os.access(path.parent, os.W_OK):
        raise SaRulesError(f"directory '{path.parent}' is not writable", field=option)
    return path


def _check_dask(ctx, param, value: str | None) -> str | None:
    """Refuse a missing extra or a malformed address before a log or any work is started."""
    if value is not None:
        from sim.parallel import check_dask

        check_dask(value)
    return value


def pool_options(command):
    """--workers and --dask: where a campaign-like command's trials run."""
    for decorate in reversed([
        click.option("--workers", default=None, type=click.IntRange(min=1), help="Worker processes (with --dask local: the LocalCluster's). Default: the machine's cores."),
        click.option("--dask", metavar="ADDRESS|local", callback=_check_dask, help="Run on Dask: a scheduler at tcp://HOST:PORT, or 'local' (a LocalCluster of --workers processes). Needs the dask extra."),
    ]):  # fmt: skip
        command = decorate(command)
    return command


engine_option = click.option(
    "--engine",
    type=click.Choice(["auto", "batch", "scalar"]),
    default="auto",
    show_default=True,
    help="batch: the compiled engine (needs the fast extra: numba), records identical to the "
    "scalar one's; auto: batch where it is installed and supports the scenario, else scalar.",
)
