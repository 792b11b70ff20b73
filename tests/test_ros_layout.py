"""Where the ROS code sits in the import graph, and what it costs the other commands."""

from __future__ import annotations

import subprocess
import sys

import pytest
from test_architecture import imported_modules


def test_interop_sits_between_the_cli_and_the_simulator():
    """cli → interop → sim → sa_rules: nothing below imports interop, interop never the CLI."""
    for pkg in ("sa_rules", "sim"):
        for name, mods in imported_modules(pkg).items():
            assert not {m for m in mods if m.split(".")[0] == "interop"}, f"{pkg}/{name}"
    for name, mods in imported_modules("interop").items():
        assert not {m for m in mods if m.split(".")[0] == "cli"}, f"interop/{name}"


def test_optional_ros_packages_load_only_inside_their_commands():
    """`sa-rules --help` imports neither interop nor rosbags, roslibpy or foxglove."""
    heavy = ("interop", "rosbags", "roslibpy", "foxglove", "websockets", "mcap")
    code = (
        "import sys; from click.testing import CliRunner; from cli.main import main; "
        "CliRunner().invoke(main, ['--help']); CliRunner().invoke(main, ['run', '--help']); "
        f"print(sorted(m for m in {heavy!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("module", "args", "extra"),
    [
        ("rosbags", ["run", "s1", "-r", "independent", "--bag", "x.mcap"], "ros"),
        ("foxglove", ["run", "s1", "-r", "independent", "--live", "--port", "0"], "foxglove"),
        (
            "roslibpy",
            ["bridge", "--rosbridge", "ws://127.0.0.1:9", "--site", "s2", "-r", "independent"],
            "ros",
        ),
    ],
)
def test_missing_extra_is_one_line(monkeypatch, module, args, extra):
    """Without an optional package, the command says which extra to install."""
    from click.testing import CliRunner

    from cli.main import main
    from interop import messages

    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)  # `import module` now fails
    messages.typestore.cache_clear()
    try:
        res = CliRunner().invoke(main, args)
    finally:
        messages.typestore.cache_clear()
    assert res.exit_code == 2
    assert res.output.strip() == f"error: needs the {extra} extra: pip install 'sa-rules[{extra}]'"
