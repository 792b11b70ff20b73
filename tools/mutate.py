"""A small deterministic mutation sampler: which small changes to a module do its tests miss?

    python tools/mutate.py sim/studies/shrink.py --tests tests/test_stress.py tests/test_shrink.py \
        --n 15 --seed 0 [--timeout 300] [--json]
    python tools/mutate.py sim/studies/shrink.py --list          # every candidate site, no test runs

The module is parsed with ``ast`` and every candidate site listed, in source order: a
comparison flipped (``<``/``<=``, ``>``/``>=``, ``==``/``!=``, ``is``/``is not``, ``in``/
``not in``), an arithmetic operator swapped (``+``/``-``, ``*``/``/``, ``//``/``*``, also in
``+=``), a number changed (0 -> 1, 1 -> 0, n -> n + 1; x.y -> x.y + 1, 0.0 -> 1.0), ``and``/
``or``, ``not x`` -> ``x``, ``True``/``False``. A site whose change would not compile is not a
candidate. ``--n`` of them are sampled with ``random.Random(seed)``, so the sample depends only
on the module's text and the seed. Each is applied in turn by rewriting the file's text at
that place only (the rest byte-identical), the tests are run (``python -m pytest -x -q -p
no:cacheprovider``) and the original file is written back, always (also on Ctrl-C). A mutant
is *killed* when the tests fail, or time out (said so), *survived* when they pass.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
import io
import json
import os
import random
import signal
import subprocess
import sys
import time
import tokenize
from dataclasses import asdict, dataclass
from pathlib import Path

FLIP = {"<": "<=", "<=": "<", ">": ">=", ">=": ">", "==": "!=", "!=": "==", "is": "is not",
        "is not": "is", "in": "not in", "not in": "in", "+": "-", "-": "+", "*": "/", "/": "*",
        "//": "*", "+=": "-=", "-=": "+=", "and": "or", "or": "and"}  # fmt: skip


@dataclass(frozen=True)
class Site:
    line: int
    col: int
    """1-based line, 0-based character column of the text replaced."""
    start: int
    end: int
    """Character offsets of the replaced text in the file."""
    old: str
    new: str

    def label(self) -> str:
        return f"{self.line}:{self.col} {self.old!r} -> {self.new!r}"


def sites(text: str) -> list[Site]:
    """Every candidate mutation of ``text``, in source order (deterministic)."""
    lines = text.splitlines(keepends=True)
    starts = [0]
    for ln in lines:
        starts.append(starts[-1] + len(ln))

    def offset(line: int, col: int) -> int:  # tokenize's (line, character column)
        return starts[line - 1] + col

    def ast_pos(line: int, byte_col: int) -> tuple[int, int]:  # ast columns count UTF-8 bytes
        return line, len(lines[line - 1].encode()[:byte_col].decode())

    toks = [t for t in tokenize.generate_tokens(io.StringIO(text).readline)
            if t.type in (tokenize.OP, tokenize.NAME) and t.string not in "()"]  # fmt: skip

    def operator_between(a: ast.AST, b: ast.AST) -> tuple:
        """The span of the operator tokens after node ``a`` and before node ``b`` (none inside
        an f-string: tokenize sees one string there)."""
        lo = ast_pos(a.end_lineno, a.end_col_offset)
        hi = ast_pos(b.lineno, b.col_offset)
        between = [t for t in toks if lo <= t.start and t.end <= hi]
        return (between[0].start, between[-1].end) if between else (None, None)

    out: list[Site] = []

    def add(start: tuple[int, int], end: tuple[int, int], new: str | None = None) -> None:
        """Replace the text from ``start`` to ``end`` by ``new`` (None: the operator's flip)."""
        s, e = offset(*start), offset(*end)
        new = FLIP.get(text[s:e]) if new is None else new
        if new is not None:  # an operator with no counterpart (%, **, @, bits) is no site
            out.append(Site(start[0], start[1], s, e, text[s:e], new))

    def flip(a: ast.AST, b: ast.AST) -> None:
        """The operator after node ``a`` and before node ``b`` (its tokens: none inside an
        f-string before Python 3.12, where tokenize sees one string)."""
        lo, hi = ast_pos(a.end_lineno, a.end_col_offset), ast_pos(b.lineno, b.col_offset)
        between = [t for t in toks if lo <= t.start and t.end <= hi]
        if between:
            add(between[0].start, between[-1].end)

    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Compare):
            for left, right in zip([node.left, *node.comparators], node.comparators, strict=False):
                flip(left, right)
        elif isinstance(node, ast.BinOp):
            flip(node.left, node.right)
        elif isinstance(node, ast.AugAssign):
            flip(node.target, node.value)
        elif isinstance(node, ast.BoolOp):
            for left, right in zip(node.values, node.values[1:], strict=False):
                flip(left, right)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            line, col = ast_pos(node.lineno, node.col_offset)  # `not` and the spaces after it
            after = lines[line - 1][col + 3 :]
            add((line, col), (line, col + 3 + len(after) - len(after.lstrip(" "))), "")
        elif isinstance(node, ast.Constant) and type(node.value) in (bool, int, float):
            v = node.value
            if isinstance(v, bool):
                new = str(not v)
            elif isinstance(v, int):
                new = {0: "1", 1: "0"}.get(v, str(v + 1))
            else:
                new = "1.0" if v == 0 else repr(v + 1)
            start = ast_pos(node.lineno, node.col_offset)
            end = ast_pos(node.end_lineno, node.end_col_offset)
            if _is_literal(text[offset(*start) : offset(*end)], v):  # ast's place is right
                add(start, end, new)
    done = []
    for site in sorted(out, key=lambda s: (s.start, s.end, s.new)):
        mutated = apply(text, site)
        try:
            compile(mutated, "<mutant>", "exec")
        except SyntaxError:
            continue
        done.append(site)
    return done


def _is_literal(source: str, value: object) -> bool:
    try:
        return ast.literal_eval(source) == value
    except (ValueError, SyntaxError):
        return False


def apply(text: str, site: Site) -> str:
    return text[: site.start] + site.new + text[site.end :]


def sample(text: str, n: int, seed: int) -> list[Site]:
    """``n`` sites drawn with ``random.Random(seed)``, in source order."""
    every = sites(text)
    return sorted(random.Random(seed).sample(every, min(n, len(every))), key=lambda s: s.start)


def run_tests(tests: list[str], timeout: float) -> tuple[str, float]:
    """'passed', 'failed' or 'timeout' for one pytest run, and its time."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            start_new_session=True)  # fmt: skip
    try:
        rc = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return "timeout", time.perf_counter() - t0
    except BaseException:  # Ctrl-C: the test run goes too
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise
    return ("passed" if rc == 0 else "failed"), time.perf_counter() - t0


def write(path: Path, data: bytes) -> None:
    path.write_bytes(data)
    pyc = Path(importlib.util.cache_from_source(str(path)))
    pyc.unlink(missing_ok=True)  # never a stale compiled copy of another text of the module


def interrupted(signum, frame):
    raise KeyboardInterrupt  # so that a kill restores the module as Ctrl-C does


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", type=Path)
    ap.add_argument("--tests", nargs="+", default=[])
    ap.add_argument("--n", type=int, default=15)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=None,
                    help="seconds per test run (default: 3 x the unmutated run + 30)")  # fmt: skip
    ap.add_argument("--list", action="store_true", help="print every site and exit")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    original = args.module.read_bytes()
    text = original.decode()
    if args.list:
        for s in sites(text):
            print(f"{args.module}:{s.label()}")
        return 0
    if not args.tests:
        ap.error("--tests is required unless --list")
    chosen = sample(text, args.n, args.seed)
    status, base = run_tests(args.tests, 3600)
    if status != "passed":
        print(f"the tests do not pass on the unmutated module ({status})", file=sys.stderr)
        return 2
    timeout = args.timeout or 3 * base + 30
    signal.signal(signal.SIGTERM, interrupted)
    results = []
    try:
        for s in chosen:
            write(args.module, apply(text, s).encode())
            status, secs = run_tests(args.tests, timeout)
            write(args.module, original)
            outcome = {"passed": "survived", "failed": "killed", "timeout": "killed (timeout)"}
            results.append({**asdict(s), "outcome": outcome[status], "seconds": round(secs, 1)})
            if not args.json:
                print(f"{args.module}:{s.label()}  {outcome[status]}", flush=True)
    except KeyboardInterrupt:
        write(args.module, original)
        print(f"interrupted: {args.module} is restored", file=sys.stderr)
        return 130
    finally:
        write(args.module, original)
    killed = sum(r["outcome"] != "survived" for r in results)
    if args.json:
        print(json.dumps({"module": str(args.module), "seed": args.seed, "tests": args.tests,
                          "killed": killed, "total": len(results), "mutants": results}, indent=1))  # fmt: skip
    else:
        print(f"killed {killed} of {len(results)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
