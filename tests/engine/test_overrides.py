"""Tracker options changed by dotted path (tracker.overrides; ``--set`` of ``bodydesk bench
accuracy`` and ``bodydesk track``): the measurement of one option's effect is a command of
the project, and every mistake is one clear message."""

import pytest

from tracker.errors import ConfigError
from tracker.overrides import apply_overrides, parse_override
from tracker.pipeline import TrackerOptions

from ._cli import assert_one_clear_error, bodydesk


def test_overrides_reach_nested_options_and_keep_the_rest():
    base = TrackerOptions()
    o = apply_overrides(base, ["hand_finder.tip_front_m=0", "hand_finder.torso_clothes=false",
                               "work_width=256", "foreground.adapt_rate=0.05",
                               'hand_finder.tip_front_kinds=["rgbd"]'])
    assert o.hand_finder.tip_front_m == 0.0 and isinstance(o.hand_finder.tip_front_m, float)
    assert o.hand_finder.torso_clothes is False and o.work_width == 256
    assert o.foreground.adapt_rate == 0.05 and o.hand_finder.tip_front_kinds == ("rgbd",)
    # everything else as it was, and the original untouched (frozen dataclasses)
    assert o.hand_finder.tip_front_ratio == base.hand_finder.tip_front_ratio
    assert o.histogram == base.histogram and base.hand_finder.tip_front_m > 0
    assert apply_overrides(base, []) == base and apply_overrides(base, None) == base
    # applied in turn: the last one wins
    assert apply_overrides(base, ["work_width=256", "work_width=200"]).work_width == 200
    assert parse_override(" a.b = 1.5 ") == (["a", "b"], 1.5)
    assert parse_override("name=paper") == (["name"], "paper")


@pytest.mark.parametrize("text, says", [
    ("hand_finder.nope=1", "HandFinderOptions has no option 'nope'"),
    ("work_width=0.5", "work_width is int (320), not 0.5"),
    ("hand_finder.torso_clothes=1", "torso_clothes is bool"),
    ("hand_finder=3", "hand_finder is a group of options"),
    ("name=3", "name is str ('default'), not 3"),
    ("work_width.x=3", "work_width is no group of options"),
    ("n_particles", "write OPTION=VALUE"),
    ("=3", "write OPTION=VALUE"),
    ("hand_finder.tip_front_m=-1", "tip_front_m, tip_front_ratio >= 0"),  # its own validation
    ("work_width=10", "work_width must be >= 64"),
])
def test_a_wrong_override_is_one_clear_message(text, says):
    with pytest.raises(ConfigError) as e:
        apply_overrides(TrackerOptions(), [text])
    assert e.value.message.startswith(f"--set {text}:") and says in e.value.message, \
        e.value.message


def test_bench_accuracy_runs_with_the_override_and_says_so(tmp_path):
    res = bodydesk("bench", "accuracy", "--kind", "rgbd", "--scenarios", "calm", "--frames",
                   "8", "--configs", "default", "--set", "hand_finder.tip_front_m=0",
                   cwd=tmp_path, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "options changed: hand_finder.tip_front_m=0" in res.stdout
    # a wrong one stops before anything is rendered, with one message and exit 2
    res = bodydesk("bench", "accuracy", "--scenarios", "calm", "--frames", "8",
                   "--set", "hand_finder.nope=1", cwd=tmp_path)
    assert_one_clear_error(res, "hand_finder.nope=1", code=2)
    assert "== " not in res.stdout
    res = bodydesk("bench", "accuracy", "--against", "HEAD", "--set", "work_width=256",
                   cwd=tmp_path)
    assert_one_clear_error(res, "--set", code=2)


def test_track_takes_overrides_too(tmp_path):
    out = tmp_path / "t.jsonl"
    res = bodydesk("track", "synthetic:calm", "--frames", "3", "-o", str(out), "--quiet",
                   "--set", "work_width=256", cwd=tmp_path, timeout=120)
    assert res.returncode == 0, res.stderr
    assert len(out.read_text().splitlines()) == 3
    res = bodydesk("track", "synthetic:calm", "--frames", "3", "-o", str(tmp_path / "u.jsonl"),
                   "--set", "foreground.adapt_rate=x", cwd=tmp_path)
    assert_one_clear_error(res, "foreground.adapt_rate=x", code=2)
    assert not (tmp_path / "u.jsonl").exists()
