"""``bodydesk bench accuracy`` on a short scene: it tracks and scores, and does not claim
gesture scores it never measured (no recogniser runs there; ``bench gestures`` scores them)."""

from __future__ import annotations

import argparse

from tracker.commands.bench import add_accuracy, run_accuracy


def test_accuracy_bench_leaves_gesture_columns_empty(capsys, tmp_path):
    p = argparse.ArgumentParser()
    add_accuracy(p)
    args = p.parse_args(["--kind", "mono", "--frames", "45", "--scenarios", "gestures",
                         "--configs", "default", "--cache", str(tmp_path)])
    assert run_accuracy(args) == 0
    out = capsys.readouterr().out
    row = [ln for ln in out.splitlines() if ln.startswith("gestures [default]")]
    assert len(row) == 1, out
    cols = row[0].split()
    # head% is a number (the person walks in after the 30 empty frames); gP% and gR% are "-"
    assert cols[-2:] == ["-", "-"], row[0]
    assert "phantom heads: 0 of" in out, out
    assert (tmp_path / "gestures_mono_45_7" / ".complete").exists()


def test_accuracy_bench_renders_the_seed_it_is_given(capsys, tmp_path):
    """``--seed`` renders (and caches) another studio scene; the header names the seed."""
    import numpy as np

    from tracker.commands.bench import render

    p = argparse.ArgumentParser()
    add_accuracy(p)
    for seed in ("7", "11"):
        args = p.parse_args(["--kind", "mono", "--frames", "12", "--scenarios", "calm",
                             "--configs", "default", "--cache", str(tmp_path), "--seed", seed])
        assert run_accuracy(args) == 0
        assert f"seed {seed}, configurations default" in capsys.readouterr().out
    assert (tmp_path / "calm_mono_12_7" / ".complete").exists()
    assert (tmp_path / "calm_mono_12_11" / ".complete").exists()
    a = render("calm", "mono", 12, seed=7, cache=str(tmp_path))[1]  # read back from the cache
    b = render("calm", "mono", 12, seed=11, cache=str(tmp_path))[1]
    assert len(a) == len(b) == 12
    assert not np.array_equal(a[0].color, b[0].color)  # another room, not the same frames again
