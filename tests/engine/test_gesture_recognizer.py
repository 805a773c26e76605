"""Each recogniser on scripted 3D tracks with known gestures, including near-misses."""

from __future__ import annotations

import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.gestures import GestureOptions, GestureRecognizer, OneEuroParams
from tracker.gestures.body import BodySample
from tracker.gestures.filters import OneEuroFilter
from tracker.gestures.synthetic import Script
from tracker.types import JOINTS, JointEstimate, Status, TrackResult


def run(script: Script, noise: float = 0.005, seed: int = 7, options=None, setup=None):
    rec = GestureRecognizer(options)
    if setup:
        setup(rec)
    events = []
    for s in script.samples(noise, np.random.default_rng(seed)):
        events += rec.process_sample(s)
    return events, rec


def names(events):
    """The events other than "engage" (which every engaged script starts with)."""
    return [(e.name, e.hand) for e in events if e.name != "engage"]


def actions(events):
    return [e for e in events if e.name != "engage"]


@pytest.mark.parametrize("hand", ["left", "right"])
@pytest.mark.parametrize("name,dist", [("swipe_left", 0.36), ("swipe_right", 0.36),
                                       ("swipe_up", 0.34), ("swipe_down", 0.34),
                                       ("push", 0.26), ("pull", 0.24)])
def test_each_stroke_fires_once_with_its_hand(name, dist, hand):
    s = Script().engage(hand).stroke(name, hand, dist)
    events, rec = run(s)
    assert names(events) == [(name, hand)]
    assert [(e.name, e.hand) for e in events][0] == ("engage", hand)  # engaging is reported
    e = actions(events)[0]
    label = s.labels[-1]
    # within 150 ms of the end; a swipe_up waits for the way back (or up_pending_max_s): a hand
    # raised into a wave may pause first
    late = 15 if name == "swipe_up" else 5
    assert label.start <= e.frame_index <= label.end + late
    assert e.params["distance"] >= (0.3 if name.startswith("swipe") else 0.2)
    assert 0.5 <= e.confidence <= 1.0 and e.params["speed"] > 0


def test_swipe_left_is_the_users_own_left_camera_plus_x():
    s = Script().engage("right")
    s.shift(0.4, right=[0.35, 0, 0])  # camera +x = the user's own left
    s.hold(1.0)
    events, _ = run(s)
    assert names(events) == [("swipe_left", "right")]


@pytest.mark.parametrize("what", ["small", "slow_drift", "diagonal", "fast_but_short"])
def test_stroke_near_misses_fire_nothing(what):
    s = Script().engage("right")
    if what == "small":
        s.stroke("swipe_left", "right", 0.22)
    elif what == "slow_drift":
        s.shift(2.5, right=[0.45, 0, 0]).hold(1.0)
    elif what == "diagonal":
        s.shift(0.4, right=[0.3, -0.25, 0]).hold(1.0)
    else:
        s.stroke("push", "right", 0.15, duration=0.2)
    events, rec = run(s)
    assert rec.engaged
    assert names(events) == []


def test_reaching_for_a_cup_while_not_engaged_fires_nothing():
    s = Script()
    s.hold(0.5)
    cup = s.body.torso + np.array([-0.25, 0.25, -0.45])  # forward and low, on the desk
    s.move(0.7, right=cup).hold(0.8).move(0.7, right=s.body.rest("right")).hold(1.0)
    # ordinary arm movement at the side too
    s.shift(0.4, left=[0.0, -0.35, 0]).shift(0.4, left=[0, 0.35, 0]).hold(1.0)
    events, rec = run(s)
    assert not rec.engaged
    assert names(events) == []


def test_gestures_before_engaging_do_not_fire_and_do_not_leak_later():
    s = Script().stroke("swipe_left", "right", 0.36).engage("right").hold(1.0)
    events, rec = run(s)
    assert rec.engaged and names(events) == []


def test_the_way_back_after_a_swipe_is_not_a_swipe():
    s = Script().engage("right").stroke("swipe_left", "right", 0.4, back=0.35)
    events, _ = run(s)
    assert names(events) == [("swipe_left", "right")]


def test_raise_hand_fires_once_and_is_not_a_swipe_up():
    s = Script().engage("right").raise_hand("right", hold=1.2)
    events, _ = run(s)
    assert names(events) == [("raise_hand", "right")]


def test_a_brief_raise_is_not_raise_hand():
    s = Script().engage("right").raise_hand("right", hold=0.0)
    events, _ = run(s)
    assert "raise_hand" not in [e.name for e in events]


@pytest.mark.parametrize("noise", [0.005, 0.03])
@pytest.mark.parametrize("hand", ["left", "right"])
def test_wave_fires_once(hand, noise):
    """Also: raising the hand into the wave is not a swipe_up, lowering it not a swipe_down."""
    s = Script().engage(hand).wave(hand, amplitude=0.12, swings=6)
    events, _ = run(s, noise=noise)
    assert names(events) == [("wave", hand)]


def test_a_tiny_wave_is_not_a_wave():
    s = Script().engage("right").wave("right", amplitude=0.035, swings=6)
    events, _ = run(s, noise=0.003)
    assert names(events) == []


@pytest.mark.parametrize("name", ["spread", "pinch", "clap"])
def test_two_hand_gestures(name):
    s = Script().engage("right").two_hands(name, change=0.36)
    events, _ = run(s)
    assert names(events) == [(name, "both")]
    e = actions(events)[0]
    late = 5 if name == "clap" else 20  # spread/pinch wait 0.35 s for a faster opposite
    assert s.labels[-1].start <= e.frame_index <= s.labels[-1].end + late


@pytest.mark.parametrize("name", ["spread", "pinch", "clap"])
def test_a_quick_preparation_is_not_a_gesture(name):
    """Hands brought into place in 0.9 s (as the studio does), then the real, faster gesture."""
    s = Script().engage("right").two_hands(name, change=0.45, duration=0.4, prep=0.9)
    events, _ = run(s)
    assert names(events) == [(name, "both")]


def test_one_hand_swipe_is_not_a_spread():
    s = Script().engage("right").move(1.0, left=Script().body.front("left")).hold(1.0)
    s.stroke("swipe_left", "left", 0.36)
    events, _ = run(s)
    assert names(events) == [("swipe_left", "left")]


def test_small_two_hand_change_is_not_a_pinch():
    s = Script().engage("right").two_hands("pinch", change=0.18)
    events, _ = run(s)
    assert names(events) == []


def test_disengage_when_the_hands_drop_and_when_the_person_leaves():
    s = Script().engage("right")
    s.move(0.6, right=s.body.rest("right")).hold(1.5)
    events, rec = run(s)
    assert not rec.engaged and "dropped" in rec.engagement.reason
    s2 = Script().engage("right").leave(1.0)
    _, rec2 = run(s2)
    assert not rec2.engaged and "left" in rec2.engagement.reason
    # after dropping, a swipe at the side fires nothing
    s.shift(0.4, right=[0.36, 0, 0]).hold(1.0)
    events, _ = run(s)
    assert names(events) == []


def test_lock_toggle_blocks_everything():
    s = Script().engage("right").stroke("swipe_left", "right", 0.36)
    events, rec = run(s, setup=lambda r: r.set_locked(True))
    assert events == [] and rec.engagement.locked and not rec.engaged  # not even "engage"
    events, rec = run(s, options=GestureOptions(engage_mode="always"),
                      setup=lambda r: r.toggle_lock())
    assert names(events) == []


def test_engage_mode_always_and_raise_hand():
    s = Script().stroke("swipe_left", "right", 0.36)
    events, _ = run(s, options=GestureOptions(engage_mode="always"))
    assert names(events) == [("swipe_left", "right")]
    s = Script().raise_hand("left", rest=0.0).move(0.6, right=Script().body.front("right")).hold(0.5)
    s.stroke("swipe_left", "right", 0.36)
    events, rec = run(s, options=GestureOptions(engage_mode="raise_hand"))
    assert names(events) == [("swipe_left", "right")]  # the engage gesture is not an action


def test_disabled_and_sensitivity():
    s = Script().engage("right").stroke("swipe_left", "right", 0.22)
    events, _ = run(s, options=GestureOptions(sensitivity={"swipe_left": 1.6}))
    assert names(events) == [("swipe_left", "right")]
    s = Script().engage("right").stroke("swipe_left", "right", 0.36)
    events, _ = run(s, options=GestureOptions(disabled=frozenset({"swipe_left"})))
    assert names(events) == []


def test_tracking_glitch_and_missing_joints_fire_nothing():
    s = Script().engage("right")
    k = int(round(s.t * s.fps))  # engaged, the hand at the chest
    s.hold(3.0)
    samples = s.samples(0.005, np.random.default_rng(3))
    rec = GestureRecognizer()
    events = []
    for i, smp in enumerate(samples):
        j = dict(smp.joints)
        if k + 10 <= i < k + 14:  # the hand jumps 0.5 m for four frames (a wrong blob)
            j["right_hand"] = j["right_hand"] + np.array([0.5, 0.0, 0.0])
        if k + 30 <= i < k + 33:
            j["right_hand"] = None
        if k + 40 <= i < k + 42:
            j["torso"] = None
        events += rec.process_sample(BodySample(smp.frame_index, smp.t, True, j))
    assert names(events) == [] and rec.engaged


def _result(s: BodySample, conf: float, status=Status.TRACKING) -> TrackResult:
    joints = {n: (None if s.get(n) is None else
                  JointEstimate((0.0, 0.0), tuple(s.get(n)), conf)) for n in JOINTS}
    return TrackResult(s.frame_index, s.t, status, joints)


def test_track_results_use_xyz_and_ignore_low_confidence():
    s = Script().engage("right").stroke("swipe_left", "right", 0.36)
    samples = s.samples(0.004, np.random.default_rng(2))
    rec = GestureRecognizer()
    ev = [e for smp in samples for e in rec.process(_result(smp, 0.9))]
    assert [(e.name, e.hand) for e in ev] == [("engage", "right"), ("swipe_left", "right")]
    rec = GestureRecognizer()
    ev = [e for smp in samples for e in rec.process(_result(smp, 0.1))]
    assert ev == [] and not rec.engaged
    rec = GestureRecognizer()
    ev = [e for smp in samples for e in rec.process(_result(smp, 0.9, Status.NO_PERSON))]
    assert ev == []


def _pointer_script(still: float = 2.0):
    s = Script().engage("right")
    s.move(0.5, right=s.body.shoulder("right") + np.array([0.1, 0.1, -0.3]))
    s.hold(still)
    return s


def test_pointer_held_still_has_low_jitter_and_maps_the_users_right_to_screen_right():
    s = _pointer_script(2.0)
    s.shift(0.6, right=[-0.2, 0, 0]).hold(0.5)  # towards the user's right
    rec = GestureRecognizer()
    rec.set_pointer_mode(True)
    xs, raw, t = [], [], []
    for smp in s.samples(0.006, np.random.default_rng(5)):
        rec.process_sample(smp)
        p = rec.pointer
        if p.x is not None:
            xs.append((p.x, p.y))
            raw.append((p.raw_x, p.raw_y))
            t.append(smp.t)
    xs, raw, t = np.array(xs), np.array(raw), np.array(t)
    still = (t > s.t - 3.0) & (t < s.t - 1.3)
    assert xs[still].std(axis=0).max() < 0.5 * raw[still].std(axis=0).max()
    assert abs(xs[still, 0].mean() - 0.5) < 0.1 and abs(xs[still, 1].mean() - 0.5) < 0.1
    assert xs[-1, 0] > xs[still, 0].mean() + 0.2  # moved right on screen
    assert 0.0 < rec.pointer.latency_ms < 200.0


def test_dwell_click_and_push_click():
    s = _pointer_script(1.6)
    events, rec = run(s, noise=0.002, setup=lambda r: r.set_pointer_mode(True))
    assert [e.name for e in actions(events)] == ["dwell_click"]
    assert 0.3 < actions(events)[0].params["x"] < 0.7
    s = _pointer_script(0.5)
    s.shift(0.2, right=[0, 0, -0.12]).hold(0.3)
    events, _ = run(s, noise=0.002, options=GestureOptions(dwell_s=5.0),
                    setup=lambda r: r.set_pointer_mode(True))
    assert [e.name for e in actions(events)] == ["push_click"]
    # with the pointer off, neither fires
    events, _ = run(s, noise=0.002)
    assert [e.name for e in actions(events)] == []


def test_options_are_validated():
    with pytest.raises(ConfigError, match="swipe_distance"):
        GestureOptions(swipe_distance=-1)
    with pytest.raises(ConfigError, match="engage_mode"):
        GestureOptions(engage_mode="dance")
    with pytest.raises(ConfigError, match="unknown gesture"):
        GestureOptions(disabled=frozenset({"moonwalk"}))
    with pytest.raises(ConfigError, match="sensitivity"):
        GestureOptions(sensitivity={"swipe_left": 100})
    with pytest.raises(ConfigError, match="min_cutoff"):
        OneEuroParams(min_cutoff=0)


def test_one_euro_filter_reduces_jitter_and_reports_its_lag():
    rng = np.random.default_rng(0)
    t = np.arange(300) / 30.0
    f = OneEuroFilter(OneEuroParams(1.0, 0.5, 1.0))
    still = [f(np.array([rng.normal(0, 0.01)]), ti)[0] for ti in t[:150]]
    assert np.std(still[30:]) < 0.5 * 0.01
    for ti in t[150:]:
        f(np.array([(ti - t[150]) * 0.5]), ti)  # a ramp
    assert 0.005 < f.lag_s < 0.3
    f2 = OneEuroFilter(OneEuroParams(5.0, 0.5, 1.0))
    for ti in t[150:]:
        f2(np.array([(ti - t[150]) * 0.5]), ti)
    assert f2.lag_s < f.lag_s  # a higher cutoff lags less


def test_signing_like_hands_in_front_do_not_engage():
    """Both hands held in front of the chest (signing, gesturing while talking): no engage."""
    s = Script()
    s.move(0.7, left=s.body.front("left"), right=s.body.front("right")).hold(2.0)
    s.shift(0.4, right=[0.36, 0, 0]).hold(1.0)
    events, rec = run(s)
    assert not rec.engaged and events == []


def test_reset_and_the_live_channel():
    from tracker.gestures import live

    ch = live.enable()
    try:
        rec = GestureRecognizer()
        s = Script().engage("right").stroke("swipe_left", "right", 0.36)
        samples = s.samples(0.005, np.random.default_rng(4))
        k = int(round(s.labels[0].end)) + 5  # just after the engaging wave
        for smp in samples[:k]:
            rec.process_sample(smp)
        st = ch.latest()
        assert st.frame_index == k - 1 and st.engagement.engaged
        ch.send("lock", True)
        ch.send("options", GestureOptions(swipe_distance=0.5))
        for smp in samples[k:]:
            rec.process_sample(smp)
        assert ch.latest().engagement.locked and rec.options.swipe_distance == 0.5
        seq, evs = ch.events_since(0)
        assert [e.name for e in evs] == ["engage"] and seq == 1
        rec.reset()
        assert not rec.engaged and rec.engagement.locked
        # a recogniser created later (the GUI restarted the source) starts with those choices
        later = GestureRecognizer()
        assert later.engagement.locked and later.options.swipe_distance == 0.5
    finally:
        live.disable()


def test_spread_then_pinch_then_clap_after_rests_all_fire():
    """The studio's order: spread, 1.2 s rest, pinch from there, 1.2 s rest, clap, part slowly.
    The rest before the pinch must not make it look like the way back from the spread."""
    s = Script().engage("right")
    c = (s.body.front("left") + s.body.front("right")) / 2
    sh = 0.19

    def at(out):
        return {"left": np.array([sh + out, c[1], c[2]]), "right": np.array([-sh - out, c[1], c[2]])}
    s.move(2.0, **at(0.02)).hold(0.33)
    for name, out, dur in (("spread", 0.26, 0.43), ("pinch", -0.02, 0.43), ("clap", -sh + 0.045, 0.3)):
        t0 = s.t
        s.move(dur, **at(out))
        s.label(name, "both", t0, s.t)
        s.hold(1.2 if name != "clap" else 0.27)
    s.move(1.2, **at(-0.02)).hold(1.2)
    events, _ = run(s, noise=0.004)
    assert names(events) == [("spread", "both"), ("pinch", "both"), ("clap", "both")]


def test_a_torso_reported_at_the_neck_is_replaced_below_the_head():
    """A tracker that puts the torso 0.16 m under the head (the neck) must not stop engaging."""
    s = Script().engage("right").stroke("swipe_left", "right", 0.36)
    rec = GestureRecognizer()
    events = []
    for smp in s.samples(0.004, np.random.default_rng(8)):
        j = dict(smp.joints)
        j["torso"] = j["head"] + np.array([0.0, 0.16, 0.0])
        events += rec.process_sample(BodySample(smp.frame_index, smp.t, True, j))
    assert names(events) == [("swipe_left", "right")] and rec.engaged


# ----------------------------------------------------------------- what a real tracker does
def _edit(samples, frames, fn):
    """The samples with ``fn(joints) -> joints`` applied on the given frame indices."""
    out = []
    for s in samples:
        if s.frame_index in frames:
            s = BodySample.from_arrays(s.frame_index, s.t, fn(dict(s.joints)), s.person)
        out.append(s)
    return out


def _swap(j):
    j["left_hand"], j["right_hand"] = j["right_hand"], j["left_hand"]
    return j


def _feed(samples, options=None):
    rec = GestureRecognizer(options)
    events = []
    for s in samples:
        events += rec.process_sample(s)
    return events, rec


def _stroke_script():
    s = Script().engage("right").hold(0.5)
    t_stroke = s.t
    s.stroke("swipe_left", "right", 0.36)
    return s, int(round(t_stroke * s.fps))


@pytest.mark.parametrize("where", ["rest", "stroke"])
def test_hands_swapping_identity_for_a_few_frames(where):
    s, k = _stroke_script()
    samples = s.samples(0.005, np.random.default_rng(3))
    span = range(k - 15, k - 5) if where == "rest" else range(k + 3, k + 9)
    events, rec = _feed(_edit(samples, set(span), _swap))
    assert names(events) == [("swipe_left", "right")]
    assert rec.swaps == 2  # swapped and swapped back


def test_hands_named_the_wrong_way_round_from_the_start_are_named_by_side():
    s, _ = _stroke_script()
    samples = s.samples(0.005, np.random.default_rng(3))
    events, rec = _feed(_edit(samples, {x.frame_index for x in samples}, _swap))
    assert [(e.name, e.hand) for e in events] == [("engage", "right"), ("swipe_left", "right")]
    assert rec.swaps == 1


def test_a_hand_lost_and_found_again_elsewhere_is_not_a_swipe():
    """Lost for 5 frames (under max_gap_s), then reported 0.35 m to the side (1.75 m/s over
    the gap, under max_hand_speed): without the re-acquisition rule this was a swipe."""
    s = Script().engage("right").hold(2.0)
    samples = s.samples(0.005, np.random.default_rng(4))
    k = len(samples) - 40
    lost = set(range(k - 5, k))

    def gone(j):
        j["right_hand"] = None
        return j

    def elsewhere(j):
        j["right_hand"] = j["right_hand"] + np.array([0.35, 0.0, 0.0])
        return j
    edited = _edit(_edit(samples, lost, gone), set(range(k, len(samples))), elsewhere)
    events, _ = _feed(edited)
    assert names(events) == []
    # the same jump without the gap is a (fast) motion the recogniser does measure
    events, _ = _feed(_edit(samples, set(range(k, len(samples))), elsewhere),
                      GestureOptions(max_hand_speed=20.0))
    assert names(events) == [("swipe_left", "right")]


def test_a_hand_out_of_reach_is_ignored():
    """For two seconds the right hand is reported 2.8 m behind the person (a skin-coloured patch
    on the back wall) with the depth noise of that distance: not the person's hand, so its
    jitter makes no push or pull, and the stroke after it still fires."""
    s = Script().engage("right").hold(2.5)
    k = int(round(s.t * s.fps))
    s.stroke("swipe_left", "right", 0.36)
    samples = s.samples(0.005, np.random.default_rng(5))
    rng = np.random.default_rng(6)

    def far(j):
        j["right_hand"] = j["right_hand"] + np.array([0.6, -0.6, 2.8 + rng.normal(0, 0.12)])
        return j
    edited = _edit(samples, set(range(k - 75, k - 15)), far)
    events, rec = _feed(edited)
    assert names(events) == [("swipe_left", "right")]
    assert rec.rejected == 60
    events, _ = _feed(edited, GestureOptions(max_reach=50.0))  # without the guard
    assert {n for n, _ in names(events)} & {"push", "pull"}


def test_noisy_depth_like_stereo_keeps_precision_and_recall():
    """Depth noise four times the lateral noise (stereo's), on the whole scripted vocabulary."""
    from tracker.evaluation import PredGesture, score_gestures
    from tracker.gestures.bench import _scripted

    run_ = _scripted("gestures", 7, 0.006)
    rng = np.random.default_rng(8)

    def noisy(s):
        j = {k: (None if v is None else v + np.array([0, 0, rng.normal(0, 0.025)]))
             for k, v in s.joints.items()}
        return BodySample.from_arrays(s.frame_index, s.t, j, s.person)
    events, _ = _feed([noisy(s) for s in run_.samples])
    preds = [PredGesture(frame=e.frame_index, t=e.t, name=e.name, hand=e.hand) for e in events]
    score = score_gestures(run_.labels, preds, run_.fps)
    assert score.precision >= 0.95 and score.recall >= 0.95, (score.false_events, score.matches)


def test_dropping_the_hand_to_rest_is_not_a_swipe_down():
    """Engaged, the right hand held at the chest a little in front of the body drops fast to
    hang at the side (0.5 m down): it settles below the torso's centre and at the body, so it is
    no swipe_down; the same drop ending in front of the body is one."""
    def script(end):
        s = Script().engage("right").hold(0.5)
        chest = s.body.torso + np.array([-0.12, -0.2, -0.25])
        s.move(1.2, right=chest).hold(0.8)
        return s.move(0.45, right=end).hold(1.0)
    body = Script().body
    events, _ = run(script(body.rest("right")))
    assert names(events) == []
    events, _ = run(script(body.rest("right")), options=GestureOptions(drop_forward=0.0))
    assert names(events) == [("swipe_down", "right")]  # without the rule
    events, _ = run(script(body.rest("right") + np.array([0.0, -0.1, -0.3])))  # in front
    assert names(events) == [("swipe_down", "right")]


@pytest.mark.parametrize("mode,engage", [("focus_wave", "engage"), ("pose", "engage_pose")])
def test_the_engage_needs_the_other_hand_seen_down(mode, engage):
    """With the other hand lost by the tracker (or dropped as out of reach) it may be anywhere:
    neither the focus wave nor the one-hand-forward, other-hand-down pose is recognised."""
    s = getattr(Script(), engage)("right").stroke("swipe_left", "right", 0.36)
    samples = s.samples(0.005, np.random.default_rng(9))
    opts = GestureOptions(engage_mode=mode)

    def no_left(j):
        j["left_hand"] = None
        return j
    events, rec = _feed(_edit(samples, {x.frame_index for x in samples}, no_left), opts)
    assert events == [] and not rec.engaged
    events, _ = _feed(samples, opts)
    assert [(e.name, e.hand) for e in events] == [("engage", "right"), ("swipe_left", "right")]


# ----------------------------------------------------------------- the focus-wave engage
def _stereo_like(samples, seed=8, depth=0.025):
    rng = np.random.default_rng(seed)
    return [BodySample.from_arrays(
        x.frame_index, x.t, {k: (None if v is None else v + np.array([0, 0, rng.normal(0, depth)]))
                             for k, v in x.joints.items()}, x.person) for x in samples]


@pytest.mark.parametrize("hand", ["left", "right"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_deliberate_focus_wave_engages_with_stereo_like_depth_noise(hand, seed):
    """The default engage: 6 mm noise everywhere plus 25 mm in depth; engaged once, on time,
    and the wave that engaged is not also a wave (nor its raise a swipe_up)."""
    s = Script().engage(hand).hold(1.0)
    label = s.labels[0]
    events, rec = _feed(_stereo_like(s.samples(0.006, np.random.default_rng(seed)), seed))
    assert [(e.name, e.hand) for e in events] == [("engage", hand)] and rec.engaged
    assert label.start <= events[0].frame_index <= label.end + 5
    assert "waved" in rec.engagement.reason


def test_a_coffee_cup_reach_held_in_front_does_not_engage():
    """The studio's ordinary reach that engaged the old default: one hand held 0.43 m in front
    of the chest for 3 s, the other hanging, then picked up and brought back. The engage pose
    takes it for an engage; the focus wave does not, even with stereo-like depth noise."""
    s = Script()
    s.hold(0.5)
    cup = s.body.torso + np.array([-0.1, -0.03, -0.43])
    s.move(0.8, right=cup).hold(3.0).shift(0.5, right=[0, 0.05, 0.1]).hold(1.0)
    s.move(0.8, right=s.body.rest("right")).hold(1.0)
    samples = _stereo_like(s.samples(0.006, np.random.default_rng(4)))
    events, rec = _feed(samples)
    assert events == [] and not rec.engaged
    events, rec = _feed(samples, GestureOptions(engage_mode="pose"))
    assert [e.name for e in events][:1] == ["engage"]  # what the old default did


@pytest.mark.parametrize("what", ["both_hands", "low", "up_and_down", "small", "slow"])
def test_wave_like_ordinary_motion_does_not_engage(what):
    """Signing with both hands raised, waving at chest height, scratching the head (up and
    down), a small flutter and a slow sway of a raised hand: none is a focus wave."""
    s = Script()
    if what == "both_hands":
        s.engage("right")
        s.keys["left"] = [(t, p + np.array([-0.33, -0.78, 0.0]) if t > 0.8 else p)
                          for t, p in s.keys["left"]]  # the left hand raised beside it
    elif what == "low":
        s.move(0.8, right=s.body.front("right") + np.array([0, 0.12, 0]))
        for i in range(6):
            s.shift(0.23, right=[0.18 * (1 if i % 2 == 0 else -1), 0, 0])
    elif what == "up_and_down":
        up = s.body.head + np.array([-0.15, -0.05, -0.1])
        s.move(1.0, right=up)
        for i in range(6):  # diagonally: as much up and down as sideways
            sign = 1 if i % 2 == 0 else -1
            s.move(0.23, right=up + np.array([0.07 * sign, 0.07 * sign, 0]))
    elif what == "small":
        s.engage("right", amplitude=0.03)
    else:
        s.engage("right", swing_s=1.0)
    s.hold(1.0)
    samples = s.samples(0.005, np.random.default_rng(6))
    events, rec = _feed(samples)
    assert events == [] and not rec.engaged
    # the rule that keeps each out (none for a flutter or a sway: the swing is too small, or
    # three reversals take longer than focus_window_s)
    off = {"both_hands": {"focus_other_low": -5.0}, "up_and_down": {"focus_flatness": 100.0},
           "low": {"focus_height": -1.0}}.get(what)
    if off is not None:
        _, rec = _feed(samples, GestureOptions(**off))
        assert rec.engaged


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_scripted_ordinary_reaches_fire_nothing(seed):
    """Twelve random reaches of either hand (bench --script's quiet scenario): no engage."""
    from tracker.gestures.bench import _scripted

    run_ = _scripted("calm", seed, 0.006)
    events, rec = _feed(_stereo_like(run_.samples, seed))
    assert events == [] and not rec.engaged


def test_names_the_tracker_corrects_after_a_refind_are_not_swapped_back():
    """The left hand is lost, found again for two frames where the right hand is (the right
    one reported at the left's place), then the tracker names them right again: that is the
    tracker's own correction, so the recogniser keeps the tracker's names."""
    s, k = _stroke_script()
    samples = s.samples(0.005, np.random.default_rng(12))
    lost = set(range(k - 30, k - 20))

    def gone(j):
        j["left_hand"] = None
        return j
    edited = _edit(_edit(samples, lost, gone), {k - 20, k - 19}, _swap)
    events, rec = _feed(edited)
    assert names(events) == [("swipe_left", "right")] and not rec._swapped
    events, rec = _feed(edited, GestureOptions(swap_established_s=0.0))
    assert rec._swapped  # trusting the names of a hand just found again swaps them wrongly


def test_a_hand_carried_by_the_body_is_no_swipe():
    """Engaged, the person steps 0.4 m to the side in 0.5 s (everything moves with the torso):
    no swipe; the same hand motion with the body still is one (the body-motion guard)."""
    s = Script().engage("right").hold(0.5)
    k = int(round(s.t * s.fps))
    s.hold(0.5).hold(1.5)
    samples = s.samples(0.004, np.random.default_rng(2))
    n = 15  # frames of the step
    out = []
    for x in samples:
        j = dict(x.joints)
        f = min(max(x.frame_index - k, 0), n) / n
        step = np.array([0.4 * (3 * f ** 2 - 2 * f ** 3), 0.0, 0.0])
        if x.frame_index >= k:
            j = {name: (None if v is None else v + step) for name, v in j.items()}
        out.append(BodySample.from_arrays(x.frame_index, x.t, j, x.person))
    events, _ = _feed(out)
    assert names(events) == []
    events, _ = _feed(out, GestureOptions(body_motion_ratio=10.0))  # without the guard
    assert ("swipe_left", "right") in names(events)
