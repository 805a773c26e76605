"""Soak, short version: the engine on a looped synthetic clip keeps resident memory flat
(the 20,000-frame run is ``python -m tracker.soak``; numbers in docs/reliability.md)."""

from __future__ import annotations

import numpy as np
import pytest

from tracker.errors import InputError
from tracker.soak import SoakOptions, looped, render_clip, rss_mb, slope_per_1000, soak
from tracker.types import Frame


@pytest.fixture(scope="module")
def clip():
    """40 rendered frames of the calm scene, the person in view (about 10 s to render)."""
    return render_clip(SoakOptions(clip=40, frames=1000, warmup=100))


@pytest.fixture
def tiny_clip():
    rng = np.random.default_rng(3)
    return [Frame(index=i, t=i / 30, color=rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
            for i in range(12)]


def test_slope_of_known_samples():
    s = [(i, 100.0 + 0.002 * i) for i in range(0, 5000, 50)]
    assert slope_per_1000(s) == pytest.approx(2.0)
    assert slope_per_1000([(0, 5.0), (1000, 5.0)]) == 0.0
    assert rss_mb() > 10.0


def test_looped_frames_keep_counting_and_share_arrays(tiny_clip):
    frames = tiny_clip
    out = list(looped(frames, 30))
    assert [f.index for f in out] == list(range(30))
    assert np.all(np.diff([f.t for f in out]) > 0)
    # forwards 0..11, backwards 10..1, forwards again: reused arrays, not copies
    assert out[11].color is frames[11].color and out[12].color is frames[10].color
    assert out[22].color is frames[0].color


def test_a_leak_is_seen(tiny_clip):
    """The measurement can fail: a stand-in engine keeping 2 MB a frame shows up (2000 MB/1000
    in theory; the allocator first reuses memory that earlier tests freed, so the fit can see
    less, but never near zero once the leak outgrows that pool)."""
    kept = []

    def leaky(frame):
        kept.append(np.ones(2_000_000 // 8))  # touched, so resident
        return None

    rep = soak(SoakOptions(frames=600, warmup=100, sample_every=25), process=leaky,
               frames=tiny_clip, calibration=None)
    kept.clear()
    assert 300.0 < rep.slope_mb_per_1000 < 2600.0, rep.summary()


@pytest.mark.slow
def test_engine_memory_is_flat_over_a_looped_clip(clip):
    frames, cal = clip
    rep = soak(SoakOptions(frames=700, warmup=200, sample_every=25), frames=frames,
               calibration=cal)
    print(rep.summary())
    assert rep.statuses.get("tracking", 0) > 500  # the whole pipeline ran, not only "no person"
    # a leak of one 640x480 image a frame would be ~920 MB/1000; of 1 kB a frame, 1 MB/1000
    assert abs(rep.slope_mb_per_1000) < 2.0, rep.summary()
    assert rep.rss_peak_mb - rep.rss_start_mb < 20.0, rep.summary()


def test_options_are_checked():
    with pytest.raises(InputError, match="frames"):
        SoakOptions(frames=0)
    with pytest.raises(InputError, match="too few samples"):
        SoakOptions(frames=400, warmup=300, sample_every=50)
