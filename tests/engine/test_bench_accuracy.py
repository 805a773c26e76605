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
