"""Pictures: `sa-rules plot`, `sa-rules trials --plot`, and what they draw."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image, ImageSequence

from cli import pictures
from cli.main import main
from sim.studies.campaign import aggregate, plan, run_jobs
from sim.trial import run_trial

ROOT = Path(__file__).parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

EXAMPLES = ROOT / "scenarios" / "examples"


def invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def pixels(size_in: tuple[float, float], dpi: int) -> tuple[int, int]:
    return round(size_in[0] * dpi), round(size_in[1] * dpi)


def assert_picture(path: Path, size: tuple[int, int]) -> None:
    """A real PNG of the given pixel size, with something drawn on it."""
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size == size
        rgb = np.asarray(im.convert("RGB")).astype(np.uint32)
    assert rgb.std() > 20, "the picture is (nearly) one colour"
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    assert len(np.unique(packed)) > 100, "too few colours: nothing drawn"


@pytest.fixture(scope="module")
def s1():
    from cli.options import open_rules, open_scenario

    return open_scenario("s1"), open_rules("situation_aware")


def test_plot_writes_the_trial_picture(tmp_path):
    """plot --out writes a PNG of figsize × dpi pixels that is not blank."""
    out = tmp_path / "trial.png"
    res = invoke("plot", "s1", "--rules", "situation_aware", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert_picture(out, pixels(pictures.TRIAL_SIZE_IN, pictures.DPI))
    assert [p.name for p in tmp_path.iterdir()] == ["trial.png"]  # no temporary file left


def test_a_trial_that_backs_off_is_drawn(tmp_path):
    """Every action has a colour: a four-robot layout whose deadlock is broken by backing off."""
    out = tmp_path / "trial.png"
    res = invoke(
        "plot", str(EXAMPLES / "multi_0_106.yaml"), "--rules", "situation_aware",
        "--out", str(out),
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert_picture(out, pixels(pictures.TRIAL_SIZE_IN, pictures.DPI))


def test_drawn_trajectory_is_the_recorded_one(s1):
    """Each robot's drawn line is its initial pose followed by its pose after every tick."""
    sc, rs = s1
    observed: dict[str, list[tuple[float, float]]] = {}

    def observer(t):
        if not observed:
            for rid, obs in t.state.robots.items():
                observed[rid] = [(obs.pose.x, obs.pose.y)]
        for rid, pose in t.poses.items():
            observed[rid].append((pose.x, pose.y))

    rec = run_trial(sc, rs, 0, 0, observer=observer)
    fig = pictures.trial_figure(sc, pictures.record_trial(sc, rs, 0, 0))
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
    for rid, points in observed.items():
        line = lines[f"trajectory:{rid}"]
        assert list(zip(line.get_xdata(), line.get_ydata(), strict=True)) == points
        assert points[0] == pytest.approx(rec["robots"][rid]["initial_pose"][:2], abs=1e-6)
        assert points[-1] == pytest.approx(rec["robots"][rid]["final_pose"][:2], abs=1e-6)


def test_interventions_are_marked_where_the_filter_stopped():
    """In S2 independent the filter holds both robots, and the map marks them where it did."""
    from cli.options import open_rules, open_scenario

    sc = open_scenario("s2")
    rec = pictures.record_trial(sc, open_rules("independent"))
    fig = pictures.trial_figure(sc, rec)
    marks = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
    for rid in rec.ids:
        held = [rec.poses[rid][k] for k, v in enumerate(rec.intervened[rid]) if v]
        assert held, f"{rid} was never stopped"
        assert list(marks[f"interventions:{rid}"].get_xdata()) == [p.x for p in held]


def test_gif_has_one_frame_per_sampled_instant(tmp_path, s1):
    """plot --gif writes an animation with exactly one frame per instant the sampler picks."""
    sc, rs = s1
    out = tmp_path / "trial.gif"
    res = invoke("plot", "s1", "--rules", "situation_aware", "--gif", str(out))
    assert res.exit_code == 0, res.output
    instants = pictures.gif_instants(len(pictures.record_trial(sc, rs).t_s))
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.size == pixels(pictures.GIF_SIZE_IN, pictures.GIF_DPI)
        assert sum(1 for _ in ImageSequence.Iterator(im)) == len(instants)
    assert out.stat().st_size < 3_000_000


def test_gif_sampler_keeps_the_ends_and_caps_the_count():
    """The sampler spreads frames evenly, keeps the first and last instant, never repeats."""
    assert pictures.gif_instants(5) == [0, 1, 2, 3, 4]
    picked = pictures.gif_instants(701, max_frames=90)
    assert len(picked) == 90 and picked[0] == 0 and picked[-1] == 700
    assert picked == sorted(set(picked))


def test_scenario_only_draws_the_layout_without_rules(tmp_path):
    """plot --scenario-only needs no rule set and runs no trial."""
    out = tmp_path / "layout.png"
    res = invoke("plot", "--scenario-only", "s3", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert_picture(out, pixels(pictures.LAYOUT_SIZE_IN, pictures.DPI))


def test_trials_plot_writes_the_summary_chart(tmp_path):
    """trials --plot draws the comparison chart after the campaign."""
    out = tmp_path / "summary.png"
    quick = "-s s1 -s s2 -m fixed_priority -m situation_aware --trials 2 --seeds 1 --workers 1"
    res = invoke("trials", *quick.split(), "--format", "markdown", "--plot", str(out))
    assert res.exit_code == 0, res.output
    assert_picture(out, pixels(pictures.SUMMARY_SIZE_IN, pictures.DPI))


def test_summary_overall_pools_every_trial():
    """The 'overall' bars are the mean and population std over all of a method's trials."""
    from cli.options import open_rules, open_scenario

    scs = [open_scenario("s1"), open_scenario("s3")]
    jobs = plan(scs, [open_rules("independent")], 3, [0, 1])
    records = run_jobs(jobs)
    cells, overall = aggregate(records)
    _, _, data = pictures.summary_table(cells, overall)
    for key, field in (("time_s", "time_s"), ("stops", "stops"), ("conflicts", "conflict")):
        xs = [r[field] for r in records]
        mean = sum(xs) / len(xs)
        std = math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))
        assert data[key][("overall", "independent")] == pytest.approx((mean, std), abs=1e-5)
    assert data["success"][("overall", "independent")][0] == pytest.approx(50.0)


def test_a_failed_write_leaves_no_file(tmp_path):
    """Pictures are written through a temporary file: a failure leaves nothing behind."""
    target = tmp_path / "x.png"

    def half(tmp: str) -> None:
        Path(tmp).write_bytes(PNG_SIGNATURE)
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        pictures._atomic(target, half)
    assert list(tmp_path.iterdir()) == []


def test_help_does_not_import_matplotlib():
    """`sa-rules --help` stays fast: importing the CLI does not import matplotlib."""
    code = "import cli.main, sys; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plot", "s1", "-r", "independent", "--out", "{d}/t.jpg"], "--out: must end in .png"),
        (["plot", "s1", "-r", "independent", "--gif", "{d}/t.png"], "--gif: must end in .gif"),
        (["plot", "s1", "-r", "independent", "--out", "{d}/no/t.png"], "not an existing directory"),
        (["plot", "s1", "-r", "independent"], "give --out FILE.png, --gif FILE.gif, or both"),
        (["plot", "s1", "--out", "{d}/t.png"], "--rules: give the rule set to run"),
        (["plot", "--scenario-only", "s1", "--gif", "{d}/t.gif"], "takes neither --rules nor"),
        (["plot", "--scenario-only", "s1"], "give --out FILE.png for the layout"),
        (["plot", "s9", "-r", "independent", "--out", "{d}/t.png"], "unknown scenario 's9'"),
        (["trials", "--plot", "{d}/summary.svg"], "--plot: must end in .png"),
        (["trials", "--plot", "{d}/no/summary.png"], "--plot: '"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, args, message):
    """A bad path or a missing option is one error line, exit code 2, and no file."""
    res = invoke(*[a.format(d=tmp_path) for a in args])
    assert res.exit_code == 2, res.output
    assert message in res.output and "Traceback" not in res.output
    assert res.output.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def _s3_without_recovery():
    from sim.scenario import parse_scenario

    text = (ROOT / "scenarios" / "s3_blocked_path.yaml").read_text()
    return parse_scenario("\n".join(ln for ln in text.splitlines() if "recovery_path" not in ln))


def _lines(fig) -> dict:
    return {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}


def test_a_planned_detour_is_drawn_from_where_it_was_planned():
    """S3 without its drawn path: the map draws r2's plan, from its origin through its corners;
    S3 itself (a drawn recovery path) has no planned detour to draw."""
    from cli.options import open_rules, open_scenario

    sc = _s3_without_recovery()
    rec = pictures.record_trial(sc, open_rules("situation_aware"))
    (plan,) = rec.detours["r2"]
    line = _lines(pictures.trial_figure(sc, rec))["detour:r2"]
    assert list(zip(line.get_xdata(), line.get_ydata(), strict=True)) == [plan.origin, *plan.path]
    assert line.get_linestyle() == "--"  # the drawn recovery path is dash-dotted
    s3 = open_scenario("s3")
    assert not any(
        g.startswith("detour:")
        for g in _lines(
            pictures.trial_figure(s3, pictures.record_trial(s3, open_rules("situation_aware")))
        )
    )


def test_the_layout_alone_draws_the_detour_planned_from_the_start():
    sc = _s3_without_recovery()
    line = _lines(pictures.layout_figure(sc))["detour:r2"]
    assert (line.get_xdata()[0], line.get_ydata()[0]) == (0.4, 0.8)
    assert (line.get_xdata()[-1], line.get_ydata()[-1]) == (3.6, 0.8)
