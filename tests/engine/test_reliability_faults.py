"""Faults during a run, as the user meets them (subprocesses with fake cameras through
BODYDESK_FAKE_DEVICES): a camera unplugged, stalled or changing its frame size mid-stream, and
Ctrl-C. `bodydesk track` stops with one message naming the camera and leaves a valid output of
every frame before the fault; `bodydesk record` leaves a valid recording of every frame
captured (unplugging and signals during `record` are in test_record_cmd.py)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tracker.recording import RecordingReader
from tracker.sources.devices import frame_counter

from . import _cli
from ._cli import assert_one_clear_error, interrupt, start, tracked_frames, wait_until


def bodydesk(tmp: Path, fakes: str, *args: str, timeout: float = 90):
    return _cli.bodydesk(*args, cwd=tmp, fakes=fakes, timeout=timeout)


FAULTS = [
    ("unplugged", "0:size=160x120,fps=0,unplug_after=15", "camera:0", 15, "camera 0"),
    ("stalled", "0:size=160x120,fps=0,stall_after=10", "camera:0", 10, "stalled"),
    ("resized", "0:size=160x120,fps=0,resize_after=12,resize_to=80x60", "camera:0", 12,
     "frame size changed"),
    ("stereo-right-unplugged",
     "0:size=160x120,fps=0;1:size=160x120,fps=0,unplug_after=9", "stereo:0,1", 9, "camera 1"),
    ("sbs-resized", "2:size=320x120,fps=0,resize_after=7,resize_to=160x60", "sbs:2", 7,
     "frame size changed"),
]


@pytest.mark.slow
@pytest.mark.parametrize("case", FAULTS, ids=[c[0] for c in FAULTS])
def test_track_stops_with_a_message_and_a_valid_partial_output(tmp_path, case):
    name, fakes, spec, good, needle = case
    out = tmp_path / "t.jsonl"
    t0 = time.monotonic()
    res = bodydesk(tmp_path, fakes, "track", spec, "-o", str(out), "--quiet")
    msg = assert_one_clear_error(res, needle, code=3)  # a DeviceError
    assert time.monotonic() - t0 < 60  # a stall becomes an error, not a hang
    assert f"the output holds the {good} frames before it" in msg, msg
    frames = tracked_frames(out)
    assert [d["frame"] for d in frames] == list(range(good))


@pytest.mark.slow
def test_track_interrupted_leaves_a_valid_output(tmp_path):
    out = tmp_path / "t.jsonl"
    p = start("track", "camera:0", "-o", str(out), "--quiet", cwd=tmp_path,
              fakes="0:size=160x120,fps=30")
    wait_until(p, lambda: len(out.read_text().splitlines()) >= 10, "10 frames were tracked")
    _, err = interrupt(p)
    assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    frames = tracked_frames(out)
    assert len(frames) >= 10 and [d["frame"] for d in frames] == list(range(len(frames)))
    # Ctrl-C stops after the frame in hand: the camera closed, the summary of what was
    # written printed, then "interrupted"
    assert f"tracked {len(frames)} frames" in err, err
    assert err.index("tracked") < err.index("interrupted")


@pytest.mark.slow
@pytest.mark.parametrize("fault, needle", [("stall_after=14", "stalled"),
                                           ("resize_after=14,resize_to=32x24",
                                            "frame size changed")])
def test_record_keeps_every_frame_before_a_stall_or_a_size_change(tmp_path, fault, needle):
    out = tmp_path / "rec"
    res = bodydesk(tmp_path, f"0:size=64x48,fps=0,{fault}", "record", "camera:0", str(out))
    msg = assert_one_clear_error(res, needle, code=3)
    assert f"the 14 frames before it are saved in {out}" in msg, msg
    r = RecordingReader(out)
    assert len(r) == 14 and [frame_counter(f.color) for f in r] == list(range(14))
    assert r.problems == []
