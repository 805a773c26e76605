"""The skin colours are re-learned from the face when the room's light changes
(``TrackerOptions.skin_relearn_light``, docs/tracker.md Hands).

The skin model is the face's (hue, saturation) Gaussian, learned when the head starts. A light
going off or a lamp of another colour coming on moves every skin colour out of it; the hands'
skin then thins out and the trackers lose them (studio `lights`: the right hand lost for 47
frames). A change of light is read from the room, pixel against pixel: the median ratio of
the colours outside the foreground now to the same pixels' colours when the skin was learned
(the room's mean colour would move whenever the foreground covers another part of it)."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.pipeline import Tracker, TrackerOptions, _box_to_full
from tracker.types import Frame


N, CHANGE = 70, 50
WARM = np.array([0.62, 0.9, 1.25])  # B, G, R: a warmer, dimmer light (a lamp instead)


@pytest.fixture(scope="module")
def clip():
    """The first N frames of the studio's 300-frame `calm`, the person in view from frame 0
    (the background is completed round them by frame ~30)."""
    from tracker.synth import SyntheticSource

    src = SyntheticSource("calm", kind="rgbd", frames=300, seed=0, present=True)
    frames = [src.render(i) for i in range(N)]
    return src.calibration, frames


def _relit(frames):
    out = []
    for f in frames:
        if f.index >= CHANGE:
            col = np.clip(f.color.astype(np.float32) * WARM, 0, 255).astype(np.uint8)
            f = Frame(index=f.index, t=f.t, color=col, depth=f.depth)
        out.append(f)
    return out


def _run(cal, frames, options):
    """(re-learn frames, face-core skin shares, hand-skin pixel counts) a frame."""
    tr = Tracker(cal, options, seed=0)
    at, face, skin = [], [], []
    for f in frames:
        n = tr.skin_relearned
        tr.process(f)
        if tr.skin_relearned > n:
            at.append(f.index)
        if tr.head.active and tr.skin is not None:
            x, y, w, h = _box_to_full(tr._face_box(), 1.0 / tr.scale)
            core = f.color[int(y + 0.3 * h):int(y + 0.7 * h), int(x + 0.3 * w):int(x + 0.7 * w)]
            face.append(float(tr.skin.mask(core).mean()))
            m = tr.finder.last_mask
            skin.append(0 if m is None else int(m.sum()))
        else:
            face.append(np.nan)
            skin.append(0)
    return at, np.array(face), np.array(skin)


@pytest.mark.slow
def test_the_skin_is_not_relearned_while_the_light_stays(clip):
    cal, frames = clip
    at, face, _ = _run(cal, frames, TrackerOptions())
    assert at == []
    assert np.nanmedian(face[10:]) > 0.7  # the face fits its own colours


@pytest.mark.slow
def test_a_change_of_light_has_the_skin_relearned_from_the_face(clip):
    cal, frames = clip
    relit = _relit(frames)
    at, face, skin = _run(cal, relit, TrackerOptions())
    off_at, off_face, off_skin = _run(cal, relit, replace(TrackerOptions(),
                                                            skin_relearn_light=0.0))
    assert off_at == []
    assert len(at) >= 1 and all(CHANGE <= i <= CHANGE + 3 for i in at[:1])
    after = slice(CHANGE + 4, N)
    # the face fits the colours again; with the old ones it does not
    assert np.nanmedian(face[after]) > 0.7
    assert np.nanmedian(face[after]) > np.nanmedian(off_face[after]) + 0.2
    # and the hands' skin is back to what it was before the change (the old colours lose
    # most of it)
    before = np.median(skin[CHANGE - 8:CHANGE])
    assert np.median(skin[after]) > 0.6 * before
    assert np.median(skin[after]) > 1.5 * np.median(off_skin[after])


def test_the_option_is_validated_and_off_in_the_paper_configuration():
    with pytest.raises(ConfigError):
        TrackerOptions(skin_relearn_light=-0.1)
    assert TrackerOptions.paper().skin_relearn_light == 0.0


def _bare_tracker(cal):
    """A tracker whose head is tracked (no miss) and whose skin re-learning is counted."""
    from types import SimpleNamespace

    tr = Tracker(cal, TrackerOptions(), seed=0)
    tr.head = SimpleNamespace(state=SimpleNamespace(misses=0), active=True)
    tr.skin = object()

    def refresh(col):
        tr.skin = object()

    tr._refresh_skin = refresh
    return tr


def test_the_light_is_read_pixel_against_pixel_not_from_what_the_foreground_leaves():
    from tracker.synth import SyntheticSource

    tr = _bare_tracker(SyntheticSource("calm", kind="rgbd", frames=1, seed=0).calibration)
    rng = np.random.default_rng(3)
    h, w = 240, 320
    room = rng.integers(30, 90, (h, w, 3)).astype(np.uint8)
    room[:, w // 2:] += 120  # a bright wall on the right, a dark shelf on the left
    fg = np.zeros((h, w), bool)
    fg[60:, 40:120] = True  # the person in front of the shelf
    tr._relearn_on_light(None, room, fg)  # the reference
    # the person walks over to the bright wall: the room's mean colour outside them drops by
    # a quarter, but no pixel of the room changed
    fg2 = np.zeros((h, w), bool)
    fg2[20:, 170:300] = True
    outside = [room[~m].reshape(-1, 3).mean(axis=0) for m in (fg, fg2)]
    assert np.all(outside[1] < 0.85 * outside[0])
    tr._relearn_on_light(None, room, fg2)
    assert tr.skin_relearned == 0
    # the light dims by 30 %: re-learned once, and the new light is the reference
    dim = (room * 0.7).astype(np.uint8)
    tr._relearn_on_light(None, dim, fg2)
    assert tr.skin_relearned == 1
    tr._relearn_on_light(None, dim, fg)
    assert tr.skin_relearned == 1
    # a change while the head tracker counts a miss waits for a frame without one
    warm = np.clip(dim * WARM, 0, 255).astype(np.uint8)
    tr.head.state.misses = 1
    tr._relearn_on_light(None, warm, fg)
    assert tr.skin_relearned == 1
    tr.head.state.misses = 0
    tr._relearn_on_light(None, warm, fg)
    assert tr.skin_relearned == 2
    # without a foreground (no background learned yet) nothing is read
    tr._relearn_on_light(None, room, None)
    assert tr.skin_relearned == 2
