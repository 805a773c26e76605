"""tracker.pipelined: the two-thread runner yields exactly what the sequential tracker does."""

import threading

import numpy as np
import pytest

from tracker.pipeline import Tracker, TrackerOptions
from tracker.pipelined import track_pipelined
from tracker.types import Frame

from ._clips import studio_clip


def _clip(kind, n, width, height, present=True):
    return studio_clip(kind, n, width, height, present)


def _same(a, b):
    """Every field of two TrackResults except the timings."""
    assert a.frame_index == b.frame_index and a.t == b.t
    assert a.status == b.status and a.message == b.message
    assert a.frame_json() == b.frame_json()
    assert len(a.targets) == len(b.targets)
    for ta, tb in zip(a.targets, b.targets):
        assert (ta.name, ta.box, ta.depth_m) == (tb.name, tb.box, tb.depth_m)
        np.testing.assert_array_equal(ta.particles, tb.particles)
        np.testing.assert_array_equal(ta.weights, tb.weights)
    for x, y in ((a.depth_m, b.depth_m), (a.foreground, b.foreground),
                 (a.cluster_centres, b.cluster_centres)):
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y)


def _bad_frames(cal, frames):
    """The clip with a black frame, a wrong-sized one, one without depth and a shot cut to an
    unrelated picture spliced in."""
    h, w = cal.height, cal.width
    i0 = frames[-1].index + 1
    rng = np.random.default_rng(1)
    other = rng.integers(0, 255, (h // 8, w // 8, 3), dtype=np.uint8).repeat(8, 0).repeat(8, 1)
    extra = [Frame(i0, i0 / 30, np.zeros((h, w, 3), np.uint8), frames[0].depth, frames[0].right),
             Frame(i0 + 1, (i0 + 1) / 30, np.zeros((h // 2, w // 2, 3), np.uint8)),
             Frame(i0 + 2, (i0 + 2) / 30, frames[-1].color, None, None),
             Frame(i0 + 3, (i0 + 3) / 30, np.ascontiguousarray(other), frames[0].depth,
                   None if frames[0].right is None else np.ascontiguousarray(other))]
    return frames[:len(frames) // 2] + extra + frames[len(frames) // 2:]


@pytest.mark.parametrize("kind,n,size", [("rgbd", 40, (640, 480)), ("stereo", 16, (640, 480))])
def test_pipelined_equals_sequential(kind, n, size):
    cal, frames = _clip(kind, n, *size)
    frames = _bad_frames(cal, frames)
    seq = Tracker(cal, TrackerOptions(), seed=0)
    expected = [seq.process(f) for f in frames]
    # the person is there from frame 0: the head is tracked, so the foreground gets a person
    # hint from the tracker (the feedback that must stay in order)
    assert any(r.joints["head"] is not None for r in expected)
    assert any(r.message.startswith("shot cut") for r in expected)
    par = Tracker(cal, TrackerOptions(), seed=0)
    got = list(track_pipelined(par, frames))
    assert len(got) == len(expected)
    for a, b in zip(expected, got):
        _same(a, b)
    # the per-stage timings are still reported (the prepared part measured in the worker)
    assert {"depth", "prepare", "foreground", "bins", "total"} <= set(got[0].timings_ms)


def test_options_changed_between_frames():
    """A command between frames (new options: the stages are rebuilt) makes the frame that the
    worker prepared with the old stages stale; it is prepared again, so the results still equal
    the sequential tracker's given the same command at the same frame."""
    cal, frames = _clip("rgbd", 24, 320, 240)
    new = TrackerOptions(detect_every=2)
    seq = Tracker(cal, TrackerOptions(), seed=0)
    expected = []
    for i, f in enumerate(frames):
        if i == 10:
            seq.update_options(new)
        expected.append(seq.process(f))
    par = Tracker(cal, TrackerOptions(), seed=0)
    calls = []
    real_prepare = par.prepare

    def counting_prepare(frame):
        calls.append((frame.index, threading.current_thread() is threading.main_thread()))
        return real_prepare(frame)

    par.prepare = counting_prepare
    got = []
    for i, r in enumerate(track_pipelined(par, frames)):
        got.append(r)
        if i == 9:
            par.update_options(new)
    for a, b in zip(expected, got):
        _same(a, b)
    # frame 10 was prepared ahead in the worker, then again in this thread with the new stages
    assert (10, False) in calls and (10, True) in calls
    assert sum(1 for _, main in calls if main) == 1


def test_prepared_frame_for_another_frame_is_not_used():
    cal, frames = _clip("rgbd", 3, 320, 240)
    tr = Tracker(cal, TrackerOptions(), seed=0)
    p0 = tr.prepare(frames[0])
    assert p0.fits(tr, frames[0]) and not p0.fits(tr, frames[1])
    ref = Tracker(cal, TrackerOptions(), seed=0)
    _same(ref.process(frames[0]), tr.process(frames[0], p0))
    # a prepared result for frame 0 handed with frame 1 is ignored (frame 1 is prepared anew)
    _same(ref.process(frames[1]), tr.process(frames[1], p0))


def test_bad_colour_is_not_prepared():
    cal, _ = _clip("rgbd", 1, 320, 240)
    tr = Tracker(cal, TrackerOptions(), seed=0)
    assert tr.prepare(Frame(0, 0.0, np.zeros((10, 10, 3), np.uint8))) is None
    assert tr.prepare(Frame(0, 0.0, np.zeros((240, 320), np.uint8))) is None
    assert list(track_pipelined(tr, [])) == []
    r = list(track_pipelined(tr, [Frame(0, 0.0, np.zeros((10, 10, 3), np.uint8))]))
    assert len(r) == 1 and "skipped" in r[0].message


def test_track_command_output_is_the_same_pipelined_and_sequential(shared_data, tmp_path):
    """`bodydesk track --pipelined` gives the same file as the default one-thread tracker
    (a real face video: colour only, so the foreground is decided in the calling thread with
    the hint, and learned in the worker)."""
    from app.cli import main

    video = shared_data / "face_video_and_photos_face_recognition" / "short_hamilton_clip.mp4"
    outs = []
    for extra in ([], ["--pipelined"]):
        out = tmp_path / f"t{len(extra)}.jsonl"
        assert main(["track", f"video:{video}", "--output", str(out), "--frames", "30",
                     "--quiet", *extra]) == 0
        outs.append(out.read_text())
    assert outs[0] == outs[1] and len(outs[0].splitlines()) == 30
    assert '"head":{' in outs[0]  # the person was tracked


def test_pipelined_soak_keeps_memory_flat():
    """The worker's prepared frames do not pile up: a short soak through the pipelined runner
    (a leak of one 320x240 colour image a frame would be ~230 MB per 1000 frames)."""
    from tracker.soak import SoakOptions, soak

    rep = soak(SoakOptions(frames=600, clip=12, width=320, height=240, warmup=200,
                           sample_every=50, pipelined=True))
    assert sum(rep.statuses.values()) == 600
    assert rep.slope_mb_per_1000 < 30.0


def test_bench_speed_reports_both_runners(capsys):
    """`bodydesk bench speed` times the sequential and the pipelined tracker on the same frames
    and prints each thread's CPU time (the idle-machine bound)."""
    from app.cli import main

    assert main(["bench", "speed", "--kind", "rgbd", "--frames", "14",
                 "--configs", "default"]) == 0
    out = capsys.readouterr().out
    for label in ("end-to-end fps", "pipelined fps", "pipelined/sequential", "main thread CPU",
                  "worker thread CPU", "idle-machine bound", "stage (median ms)",
                  "user's runner (bodydesk track, GUI): sequential"):
        assert label in out
    user = [line for line in out.splitlines() if line.startswith("user's runner")]
    assert len(user) == 1 and float(user[0].split("sequential, ")[1].split()[0]) > 0
    fps = [float(line.split()[-1]) for line in out.splitlines()
           if line.startswith("pipelined/sequential")]
    assert len(fps) == 1 and fps[0] > 0


def test_switch_interval_same_results_and_restored():
    """track_pipelined(switch_interval=S) yields what the sequential tracker does, runs with
    the interpreter's switch interval at S and puts the previous one back when it ends (also
    when closed early); a non-positive interval is refused."""
    import sys

    cal, frames = _clip("rgbd", 12, 320, 240)
    tr = Tracker(cal, TrackerOptions(), seed=0)
    seq = [tr.process(f) for f in frames]
    before = sys.getswitchinterval()
    seen = []
    gen = track_pipelined(Tracker(cal, TrackerOptions(), seed=0), frames, switch_interval=0.0007)
    out = []
    for r in gen:
        seen.append(sys.getswitchinterval())
        out.append(r)
    assert sys.getswitchinterval() == before
    assert all(abs(s - 0.0007) < 1e-9 for s in seen) and len(out) == len(seq)
    for a, b in zip(seq, out):
        _same(a, b)
    gen = track_pipelined(Tracker(cal, TrackerOptions(), seed=0), frames, switch_interval=0.001)
    next(gen)
    assert abs(sys.getswitchinterval() - 0.001) < 1e-9
    gen.close()
    assert sys.getswitchinterval() == before
    with pytest.raises(ValueError):
        next(track_pipelined(Tracker(cal, TrackerOptions(), seed=0), frames, switch_interval=0))
