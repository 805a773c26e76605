"""The whole tracker: frames in, the eight control points in 2D and 3D with a state out.

Stages per frame (each built from its frozen options): depth (:mod:`tracker.depth`, none for
one camera), foreground (:mod:`tracker.foreground`), then at a reduced working resolution one
bin-index image (:func:`tracker.histogram.bin_image`) shared by the head and hand particle
filters, face detection (:mod:`tracker.face`) and skin clustering (:mod:`tracker.skin`,
:mod:`tracker.hands`) only while something must be (re)found, and the body model
(:mod:`tracker.body`).

Supervision: ``no_person`` (nothing tracked: faces are looked for on the foreground),
``initialising`` (the head is tracked, a hand is still being found), ``tracking`` (head and
both hands), ``recovering`` (the head was lost: faces are looked for around its last place;
after ``recover_frames`` frames the state falls back to ``no_person``). A target is lost when
its likelihood collapses or it leaves the foreground (:class:`~tracker.target.TargetOptions`);
a hand also when it has sat on the face or on the other hand for ``merge_frames`` frames. Only
one person is tracked: faces are looked for only when the head is not tracked, and a
re-detection prefers the face nearest the last head.

Bad input (a wrong-sized, black or saturated frame, missing or all-NaN depth) never raises:
the frame gets the current state, empty joints and a message, and tracking resumes on good
input.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from .body import BodyModel, BodyOptions, PartObservation
from .calib import Calibration
from .color import packed_colour_index
from .errors import ConfigError
from .face import FaceDetection, FaceDetector, FaceOptions, Region, search_regions
from .foreground import Foreground, ForegroundOptions
from .hands import HandFinder, HandFinderOptions, HandTracker, assign_candidates, hand_options
from .head import (HeadBoxOptions, HeadTracker, depth_support, head_box_from_face,
                   foreground_above, head_options, outline_centre, pick_recheck,
                   recheck_region,
                   silhouette_head)
from .histogram import HistogramOptions, bin_image
from .identity import assign_tips, sides_can_matter
from .skin import SkinModel, SkinOptions
from .target import TargetOptions
from .types import JOINTS, Frame, JointEstimate, Status, TargetView, TrackResult

HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class TrackerOptions:
    """Every setting of the tracker, with nested stage options."""

    work_width: int = 320  # the particle filters and skin clustering run at this width
    histogram: HistogramOptions = field(default_factory=HistogramOptions)
    face: FaceOptions = field(default_factory=FaceOptions)
    skin: SkinOptions = field(default_factory=SkinOptions)
    hand_finder: HandFinderOptions = field(default_factory=HandFinderOptions)
    head: TargetOptions = field(default_factory=head_options)
    hand: TargetOptions = field(default_factory=hand_options)
    body: BodyOptions = field(default_factory=BodyOptions)
    foreground: ForegroundOptions = field(default_factory=ForegroundOptions)
    stereo: object | None = None  # tracker.depth.StereoOptions; None: the depth stage's default
    use_foreground: bool = True
    detect_every: int = 3  # frames between whole-frame face detections (no background yet)
    confirm_detections: int = 2  # consecutive agreeing detections that start the head
    confirm_detections_mono: int = 4  # the same without depth (no background yet)
    alive_change: float = 2.0  # grey levels a 16x16 face crop must change by (no background yet)
    #: when several faces pass the acquisition's tests, one whose core is of the skin's hues
    #: (FaceDetector.skin_share) less than this times the best one's is no face: a bookshelf
    #: that Haar takes for a 160 px face beside a person's 44 px one (its core's median hue
    #: passes, but only 57 % of it is skin, against 100 %; the larger was started: one camera,
    #: `calm` present from frame 0, seed 7, head 57.5 %); 0: off
    face_skin_compete: float = 0.7
    min_foreground_frac: float = 0.01  # of the image: less foreground means nobody is there
    recover_frames: int = 20
    recover_roi: float = 3.0  # re-detection window around the last head, in head sizes
    use_profile: bool = True  # try the profile cascade while recovering
    hand_size: float = 0.45  # hand box half-side, as a fraction of the face box width
    # the palm's centre (HandFinder.palm: its crop, core and gate) is looked for round a box
    # of at least this many hand half-sides (hand_size face widths), whatever the hand
    # tracker's own box: that one shrinks inside a hand's skin to its smallest scale (a box
    # wholly of skin matches the skin histogram best; the studio: median 0.5-0.58 of
    # hand_size, the true hand 1.0-1.3), and the palm's gate shrank with it (RGB-D
    # `gestures` seed 7 left hand: the palm point taken on 16 % of its correct frames, the
    # reported point 11 px past the palm towards the fingers). Only for palm_min_half_kinds:
    # on stereo's and one camera's blobbier skin the larger window lost hand frames
    # (docs/tracker.md Hands, session 10); 0 off
    palm_min_half: float = 1.0
    palm_min_half_kinds: tuple[str, ...] = ("rgbd",)
    find_hands_every: int = 1
    merge_frames: int = 12
    swap_frames: int = 30  # hands crossed this long were named the wrong way round
    # hands crossed although they were never seen clearly uncrossed since one of them was
    # (re)found (no crossing happened: the naming was wrong): swapped after this many frames
    swap_unseen_frames: int = 2
    face_zone: float = 1.0  # a hand within this many face boxes of the face's centre is on it
    face_depth_gap: float = 0.08  # ...and merged with it unless this much nearer (m)
    notip_frames: int = 10  # frames a hand may sit on skin that is no region's far end
    #: ...while no skin region holds both hands (crossed or touching hands need not be on an
    #: end): a tracker left mid-forearm or on the elbow by a hand that moved fast is let go
    #: sooner. 0: notip_frames always
    notip_apart_frames: int = 5
    #: ...for these sources. Measured (`bench accuracy`, seeds 7, 11, 0; docs/benchmarks.md
    #: session 11): hand rates left/right stereo +0.63/+1.69 points, one camera +1.33/+1.51,
    #: mean hand px 2-5 lower on both; RGB-D +0.71/-0.21 with its `skin` rows worse (seed 0
    #: 87.3/67.1 -> 70.9/48.1 %) and elbows +0.35 cm: not taken there
    notip_apart_kinds: tuple[str, ...] = ("stereo", "mono")
    hand_min_skin: float = 0.05  # ...or on a box with less than this share of skin pixels
    # a hand whose box holds no skin (hidden behind the head, lost) is reported at its last
    # place on skin for up to hold_frames, with its confidence scaled by hold_confidence
    hold_frames: int = 45
    hold_confidence: float = 0.3
    merge_distance: float = 0.8  # in hand box sizes
    tip_weight: float = 0.8  # pull of a hand's particles towards its skin region's far end
    tip_sigma: float = 0.6  # in hand box half-sides
    tip_gate: float = 2.0  # a region's hand point further than this (hand sizes) is ignored
    hand_exclusion: float = 0.8  # weight lost by a hand particle on the other hand
    face_exclusion_mono: float = 0.6  # weight lost by a hand particle on the face (no depth)
    head_uv_offset: float = 0.0  # head point below the tracked head box centre, in box heights
    # the head box tracked, from the face box: the head's centre is above the face box's
    # (the eyes are about half-way between chin and crown; Haar frames eyebrows to mouth)
    # and the head (with hair) is wider and taller than the face
    # measured against the studio's true head boxes (six scenarios: width 0.86-1.23, centre
    # -0.09..+0.15 face heights above: the detector's framing spread) and the real Kinect
    # recording's person mask (0.96, 0.13); until session 3: 1.3, 1.6, 0.4
    head_box_up: float = 0.1  # in face box heights
    head_box_w: float = 1.05
    head_box_h: float = 1.3
    # profile boxes, the head's size from depth, the periodic Haar re-check of the head box
    head_box: HeadBoxOptions = field(default_factory=HeadBoxOptions)
    face_width_m: tuple[float, float] = (0.08, 0.30)  # plausible face box widths (with depth)
    #: (with depth, on the foreground) a detection narrower than a face (face_width_m) but
    #: at least this wide (m) is a face *part*: a turned face's eye and cheek (the studio's
    #: three-quarter walk-in: only 27-29 px boxes on a 68 px head for 30 frames). It counts
    #: only where the silhouette at its depth holds a head round it
    #: (tracker.head.silhouette_head: the crown, a head's width, its depth) and the head box
    #: is then the silhouette's (0: no parts). Measured (same tree, same process): RGB-D
    #: lights seed 7 head 92.7 -> 100 %, acquisition 32 -> 5 frames; no phantom head
    face_part_m: float = 0.04
    #: (with depth, on the foreground; the kinds in silhouette_start_kinds) while Haar finds
    #: no face, the head is started from the silhouette alone after this many frames in a row
    #: in which the top of the largest person region holds a head (tracker.head
    #: .silhouette_head at its depth, a person's size below it, wholly in the image, at least
    #: silhouette_min_skin of the box of skin's hues). A face walking in turned sideways is no
    #: Haar face for 20-30 frames. The skin colours wait for a face (no hand is tracked until
    #: then): the face the acquisition's own search and choice find restarts the head as an
    #: acquisition would have started it; a face the head's periodic re-check finds first
    #: gives the skin colours without a restart (Tracker._recheck_head). 0: off. Measured
    #: (`bench accuracy`, seeds 7, 11, 0; docs/benchmarks.md session 11): heads >= 98 % on
    #: 29 -> 30 of 30 RGB-D rows and 28 -> 30 stereo rows (`calm` seed 11 96.2 -> 100 RGB-D,
    #: 94.9 -> 100 stereo; stereo `calm` seed 0 92.3 -> 100, acquisition 33 -> 6 frames), no
    #: phantom head; hand rates RGB-D +0.15/-0.07, stereo +0.97/+0.42 points
    silhouette_start_frames: int = 2
    silhouette_start_kinds: tuple[str, ...] = ("rgbd", "stereo")
    silhouette_min_skin: float = 0.15
    #: ...pixels of skin's hues brighter than this (HSI intensity, 0-1): dark hair has a
    #: skin's hue at a low saturation (black-brown hair at BGR 30, 30, 40 is intensity 0.13;
    #: a dark skin's face in the studio's and the real photos' light is 0.3 or more)
    silhouette_min_intensity: float = 0.2
    #: the person region reaches this many head heights below the crown (a person, not a
    #: blob of wall at a head's width) and holds this many head areas
    silhouette_body_heads: float = 3.0
    silhouette_min_area: float = 6.0
    #: ...parts at the same head within face_part_window frames that start it (2: the
    #: studio's part detections come in every few frames only, acquisition 30 frames)
    face_part_sightings: int = 1
    face_part_window: int = 4
    #: while nobody is tracked, a search that found no face is not repeated on the frames
    #: after it as long as no cell of the frame's 40x30 grey thumbnail has changed by this
    #: many grey levels (the same image gives the same answer: an empty room, the furniture
    #: searched before a background exists), for at most face_idle_max frames (0: always
    #: search)
    face_idle_change: float = 4.0
    face_idle_max: int = 15
    head_relief_m: float = 0.15
    head_top_weight: float = 0.7  # weight lost by a head particle with person above its box
    head_top_margin: float = 1.0  # the face search's band: a face this far below a blob's top
    face_top_margin: float = 0.8  # foreground above a face beyond this (face heights): no head
    #: a face's grey-level contrast in its box's central 60 % (standard deviation over mean):
    #: Haar, equalised, fires on blank wall (stereo leave seed 11: 0.02); faces measure more
    face_min_contrast: float = 0.05
    # (a Haar box's top is mid-forehead: the skull and hair reach ~0.3-0.55 face heights above
    # it; a false box on the neck and chest has the whole face, ~0.95, above it)
    head_top_depth_m: float = 0.35  # ...counting (with depth) only foreground this near the face
    head_top_min_area: float = 4.0  # ...which must then be a person's size (face areas)  # a face must be this much nearer than beside the head
    #: where a head particle looks for person above its box (the on-top term): rows this many
    #: box half-heights above its centre (1: its top edge). A box is a little shorter or
    #: taller than the head (hair, framing); probes just above its edge push a short box up
    #: onto the wall by the difference (the studio's RGB-D heads: 2 px up on every scenario)
    #: (session 4: 1.4/1.6 gave RGB-D cross 4.24 -> 3.94 px but fast 3.28 -> 4.66: kept)
    head_top_rows: tuple[float, float] = (1.15, 1.3)
    skin_refresh: int = 0  # frames between re-learning the skin colours from the face (0: never)
    skin_refresh_min: float = 0.7  # ...while the head matches at least this well
    #: the skin colours are also re-learned from the tracked face (on a frame the head
    #: tracker counts as no miss: its colour score under the new light stays below
    #: skin_refresh_min, the reference being the old light's) when the light has changed
    #: since they were learned: the median ratio, per channel, of the room's colours now to
    #: their colours then (lattice samples outside the foreground both times, a pixel against
    #: itself) is beyond 1 + this either way; the new light is then the reference. A light
    #: going off or a lamp coming on moves the hands' colours out of the face's old Gaussian
    #: (studio `lights`: the right hand lost for 47 frames); 0: off
    skin_relearn_light: float = 0.15
    cut_correlation: float = 0.5  # consecutive thumbnails correlating less: a shot cut
    dark_frame: float = 8.0  # mean grey level below which a frame is unusable
    bright_frame: float = 247.0  # above which likewise
    name: str = "default"
    #: a search whose frontal detections all failed the checks (contrast, depth, on top of
    #: the person) tries the profile cascade where the frontal one had fired (Haar tries it
    #: only where the frontal cascade found nothing): the studio's three-quarter walk-in
    #: behind a yellow sweater's chest detection (calm seed 11)
    profile_after_rejected: bool = True
    #: a skin cluster becomes a hand only where the colour differs from the learned
    #: background on at least this share (most) of its box's skin pixels (0: off). Measured
    #: (stereo leave seed 7): hands 0.89-1.0, the picture beside the head 0.12-0.37
    hand_min_changed: float = 0.3
    #: a free skin cluster within this many hand half-sides of the tracked hand's arm (the
    #: segment from its shoulder to it) is that arm's elbow or forearm: it does not make the
    #: missing hand by swapping names (0: off)
    own_arm_width: float = 1.5
    #: ...for these sources (measured session 7 over three seeds, every scenario: stereo
    #: loses 0.4 points of mean hand rate without it, `leave` seed 11 61.8/81.6 -> 55.6/70.9;
    #: one camera gains 0.8 without it, `fast` seed 11's left hand 74.3 -> 88.9, and RGB-D
    #: 0.1, `leave` seed 0's right 86.2 -> 89.5, every other row the same)
    own_arm_kinds: tuple[str, ...] = ("stereo",)
    #: the acquisition's searches on the foreground run coarse to fine (FaceOptions'
    #: ``coarse_scale_factor``) for these sources. Measured session 9 over three seeds, every
    #: scenario (docs/benchmarks.md, "Session 9"): RGB-D finds the walking-in face earlier
    #: (worst acquisition 34 -> 24 frames, head >= 98 % on two more rows, mean head +0.43
    #: points, hands -1.05) and `bench speed --kind rgbd`'s mean face stage is 1.70 -> 0.86
    #: ms; stereo's noisier silhouettes let the extra chances start a head on a bare
    #: shoulder (`skin` seed 0: head 98.3 -> 29.4 %), so stereo keeps the full search
    coarse_face_kinds: tuple[str, ...] = ("rgbd",)
    #: a held hand (hold_frames) is reported only while this share of its box is foreground
    #: (the real Kinect person turning round: a hand held for 14 frames on the room; 0: off)
    hold_min_foreground: float = 0.2
    #: a tracked hand whose box's skin is the learned background's colour on less than this
    #: share of its pixels counts as off every hand point (notip_frames: then lost): a
    #: skin-coloured wall that stereo's smeared mask holds beside the body (0: off). A hand
    #: come in front of the background reads 0.9-1.0, the studio's pink wall beside the
    #: head 0.3-0.5 (stereo fast seed 0). Measured over the ten scenarios x seeds 7/11/0
    #: (L/R %): stereo fast seed 0 27.5/19.2 -> 44.1/59.8, sign seed 0 left 20.0 -> 31.5,
    #: lights seed 0 right 46.4 -> 51.4, leave seed 11 right 81.6 -> 83.0, no row worse;
    #: RGB-D and one camera unchanged. At 0.8: stereo sign seed 7 -20 and leave seed 7 -16
    #: points; hand_min_changed raised with it to 0.6 or 0.45: leave seed 7 -17 / -21
    track_min_changed: float = 0.6

    def __post_init__(self) -> None:
        if self.work_width < 64:
            raise ConfigError("tracker options: work_width must be >= 64")
        if self.detect_every < 1 or self.confirm_detections < 1 or self.recover_frames < 1:
            raise ConfigError("tracker options: detect_every, confirm_detections and "
                              "recover_frames must be >= 1")
        if not 0 < self.hand_size < 2:
            raise ConfigError("tracker options: hand_size must lie in (0, 2)")
        if not 0 <= self.face_skin_compete <= 1:
            raise ConfigError("tracker options: face_skin_compete lies in [0, 1]")
        if not self.skin_relearn_light >= 0:
            raise ConfigError("tracker options: skin_relearn_light must be >= 0")
        if not self.palm_min_half >= 0:
            raise ConfigError("tracker options: palm_min_half must be >= 0")
        if not set(self.palm_min_half_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ConfigError("tracker options: palm_min_half_kinds among 'rgbd', 'stereo', "
                              "'mono'")
        if self.hold_frames < 0 or not 0 <= self.hold_confidence <= 1:
            raise ConfigError("tracker options: hold_frames >= 0, hold_confidence in [0, 1]")
        if not 0 <= self.hand_exclusion <= 1 or not 0 <= self.face_exclusion_mono <= 1:
            raise ConfigError("tracker options: exclusions lie in [0, 1]")
        if self.silhouette_start_frames < 0 or not 0 <= self.silhouette_min_skin <= 1 \
                or not 0 <= self.silhouette_min_intensity <= 1 \
                or self.silhouette_body_heads < 0 or self.silhouette_min_area < 0 \
                or not set(self.silhouette_start_kinds) <= {"rgbd", "stereo"}:
            raise ConfigError("tracker options: silhouette_start_frames, silhouette_body_heads "
                              "and silhouette_min_area >= 0, silhouette_min_skin and "
                              "silhouette_min_intensity in [0, 1], "
                              "silhouette_start_kinds among 'rgbd', 'stereo' (it needs depth)")
        if self.notip_frames < 1 or self.notip_apart_frames < 0:
            raise ConfigError("tracker options: notip_frames must be >= 1 and "
                              "notip_apart_frames >= 0")
        if not set(self.notip_apart_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ConfigError("tracker options: notip_apart_kinds among 'rgbd', 'stereo', "
                              "'mono'")
        if not self.face_min_contrast >= 0:
            raise ConfigError("tracker options: face_min_contrast must be >= 0")
        if not self.face_top_margin > 0 or not self.head_top_margin > 0:
            raise ConfigError("tracker options: face_top_margin and head_top_margin must be > 0")
        if not set(self.own_arm_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ConfigError("tracker options: own_arm_kinds among 'rgbd', 'stereo', 'mono'")
        if not set(self.coarse_face_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ConfigError("tracker options: coarse_face_kinds among 'rgbd', 'stereo', "
                              "'mono'")
        if not (0 <= self.hand_min_changed <= 1 and 0 <= self.track_min_changed <= 1
                and 0 <= self.hold_min_foreground <= 1):
            raise ConfigError("tracker options: hand_min_changed, track_min_changed and "
                              "hold_min_foreground lie in [0, 1]")

    @staticmethod
    def paper() -> "TrackerOptions":
        """The paper's algorithm as published: a static background learned once (no
        adaptation, no illumination normalisation, the plain AND of the depth and colour
        masks), no depth in the likelihood, 20-bin hue histograms, weights 1/B, no model
        adaptation, no profile cascade, no exclusion between targets, none of the later
        acquisition gates (the head's top check, the hands' colour and own-arm tests), none
        of session 8's hand rules (the folded forearm's front end, the torso rule on a chest
        of the skin's colours), no head started from the silhouette (session 11)."""
        fg = ForegroundOptions(adapt_rate=0.0, depth_adapt_rate=0.0,
                               normalize_illumination=False,
                               strong_depth_margin_m=math.inf)
        paper_target = dict(use_depth=False, paper_weights=True, model_update=0.0)
        return TrackerOptions(
            histogram=HistogramOptions.paper(),
            head=head_options(**paper_target),
            hand=hand_options(**paper_target),
            foreground=fg, use_profile=False, hand_exclusion=0.0, face_exclusion_mono=0.0,
            tip_weight=0.0, head_top_weight=0.0, skin_refresh=0, skin_relearn_light=0.0,
            face_skin_compete=0.0, hand_min_changed=0.0, silhouette_start_frames=0,
            notip_apart_frames=0, track_min_changed=0.0, own_arm_width=0.0, hold_min_foreground=0.0,
            head_box=HeadBoxOptions(metric_weight=0.0, recheck_every=0, top_check_every=0),
            hand_finder=HandFinderOptions(tip_front_m=0.0, torso_clothes=False),
            coarse_face_kinds=(), body=BodyOptions.paper(), name="paper")


def _box_to_full(box, inv: float) -> tuple[float, float, float, float]:
    return tuple(float(v) * inv for v in box)  # type: ignore[return-value]


def _work_mask(fg_full: np.ndarray, ww: int, wh: int) -> np.ndarray:
    """The foreground mask at the working size (nearest neighbour)."""
    return cv2.resize(fg_full.view(np.uint8), (ww, wh), interpolation=cv2.INTER_NEAREST
                      ).view(bool)


def masked_bins(raw_bins: np.ndarray, fg_w: np.ndarray | None, void: int) -> np.ndarray:
    """:func:`~tracker.histogram.bin_image`'s masking step: pixels outside ``fg_w`` get the
    void bin (``raw_bins`` itself without a mask)."""
    if fg_w is None:
        return raw_bins
    if raw_bins.dtype not in (np.uint8, np.uint16):  # (a bin type OpenCV's copy may not take)
        return np.where(fg_w, raw_bins, raw_bins.dtype.type(void))
    # = np.where(fg_w, raw_bins, void): OpenCV's masked copy, ~14x cheaper than numpy's where
    # (0.069 -> 0.005 ms at 320x240 on a tracked frame's mask)
    out = np.full(raw_bins.shape, void, raw_bins.dtype)
    return cv2.copyTo(raw_bins, fg_w.view(np.uint8), out)


def _thumbnail(small: np.ndarray) -> np.ndarray | None:
    """A frame's 40x30 grey thumbnail, zero-mean and unit-length (``None`` when flat), for the
    shot-cut test (:meth:`Tracker._shot_cut`)."""
    g = cv2.resize(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY), (40, 30),
                   interpolation=cv2.INTER_AREA).astype(np.float32).ravel()
    g -= g.mean()
    n = float(np.linalg.norm(g))
    return g / n if n > 1e-3 else None


@dataclass(frozen=True, eq=False)
class PreparedFrame:
    """:meth:`Tracker.prepare`'s result: the work on one frame that needs no tracker state.

    Made in one thread and then only read by the one that tracks (``process``), so its
    arrays are not copied. ``made_for`` holds the options and the stage objects it was made
    with; ``process`` prepares the frame again when they have been replaced since."""

    frame: Frame
    made_for: tuple
    depth_m: np.ndarray | None
    message: str
    small: np.ndarray
    dark: bool  # black or saturated: the frame is skipped
    thumb: np.ndarray | None
    depth_w: np.ndarray | None
    fg_input: object | None  # tracker.foreground.PreparedInput
    fg_error: str
    index: np.ndarray | None
    raw_bins: np.ndarray | None  # every pixel's histogram bin, before the foreground mask
    timings_ms: dict
    # set by tracker.pipelined: the foreground's decision made ahead (with the model after the
    # previous frame's learning), its mask at the working size, the previous frame's learning
    # time and failure, and where to hand this frame's learning
    fg_decision: object | None = None
    fg_w: np.ndarray | None = None
    bins: np.ndarray | None = None  # raw_bins masked with fg_w
    learn_ms: float = 0.0
    learn_error: str = ""
    learn_later: object | None = None

    def fits(self, tracker: "Tracker", frame: Frame) -> bool:
        """Made from ``frame`` with ``tracker``'s current options and stages."""
        return self.frame is frame and all(
            a is b for a, b in zip(self.made_for, (tracker.options, tracker.depth_stage,
                                                   tracker.foreground)))


def _contrast(col: np.ndarray, box: tuple[float, float, float, float]) -> float:
    """Grey-level standard deviation over the mean in the central 60 % of ``box`` (full
    resolution) of the colour image ``col``; 1.0 (no evidence against) for an empty crop."""
    x, y, w, h = box
    H, W = col.shape[:2]
    x0, x1 = int(max(0, x + 0.2 * w)), int(min(W, x + 0.8 * w))
    y0, y1 = int(max(0, y + 0.2 * h)), int(min(H, y + 0.8 * h))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return 1.0
    g = cv2.cvtColor(np.ascontiguousarray(col[y0:y1, x0:x1]), cv2.COLOR_BGR2GRAY)
    mean, std = cv2.meanStdDev(g)
    return float(std[0, 0]) / max(float(mean[0, 0]), 1.0)


class Tracker:
    """``process(frame) -> TrackResult``; ``reset()``, ``relearn_background()``,
    ``update_options(options)``. Not thread-safe: drive it from one thread."""

    def __init__(self, calibration: Calibration, options: TrackerOptions | None = None,
                 seed: int = 0) -> None:
        self.calibration = calibration
        self.seed = seed
        self._build(options or TrackerOptions())

    # ------------------------------------------------------------------ set-up
    def _build(self, options: TrackerOptions) -> None:
        from .depth import make_depth_stage

        self.options = options
        cal = self.calibration
        # one generator per consumer (K-means, head, each hand), all from the tracker's seed:
        # a change in how many numbers one of them draws does not reshuffle the others'
        head_ss, left_ss, right_ss, find_ss = np.random.SeedSequence(self.seed).spawn(4)
        self.rng = np.random.default_rng(find_ss)
        self.W, self.H = cal.width, cal.height
        self.scale = min(1.0, options.work_width / float(self.W))
        self.ww = max(1, int(round(self.W * self.scale)))
        self.wh = max(1, int(round(self.H * self.scale)))
        self.depth_stage = make_depth_stage(cal, options.stereo) if cal.kind != "mono" else None
        self._search_depth: float | None = None  # the person's depth for the stereo search
        self.foreground = Foreground(
            replace(options.foreground, use_depth=options.foreground.use_depth
                    and cal.kind != "mono"), self.W, self.H) if options.use_foreground else None
        self.face = FaceDetector(options.face)
        hf = options.hand_finder
        if cal.kind not in hf.sliver_kinds:  # (measured per source: HandFinderOptions)
            hf = replace(hf, sliver_px=0, tip_reach=0.0)
        self.finder = HandFinder(hf, options.skin)
        self.head = HeadTracker(options.head, options.histogram, np.random.default_rng(head_ss))
        self.hands = {"left_hand": HandTracker("left", options.hand, options.histogram,
                                               np.random.default_rng(left_ss)),
                      "right_hand": HandTracker("right", options.hand, options.histogram,
                                                np.random.default_rng(right_ss))}
        self.body = BodyModel(cal, options.body)
        self._thumb: np.ndarray | None = None
        # per-frame inputs and counters the rules read (set here, not in _reset_state: a
        # reset kept them before, read through getattr defaults)
        self._color_vote: np.ndarray | None = None  # the foreground's colour vote (process)
        self._out_fg: np.ndarray | None = None  # this frame's foreground for _outputs
        self._pair_close = 0  # frames both hand trackers on one hand (_split_pair)
        self._cross_one = 0  # frames crossed, named wrong by one forearm (_check_sides)
        self._reset_state()

    def _reset_state(self) -> None:
        self.status = Status.NO_PERSON
        self.head.reset()
        for h in self.hands.values():
            h.reset()
        self.body.reset()
        self.finder.reset()
        self.skin: SkinModel | None = None
        self._skin_lut: np.ndarray | None = None
        self._pending: list[FaceDetection] = []
        self._pending_crops: list[np.ndarray | None] = []
        self._sil_pending: list[tuple[float, float, float, float]] = []  # silhouette heads
        self._sil_rng: dict | None = None  # the head tracker's random state at that start
        #: the head was started from the silhouette: its skin colours wait for a face
        self.silhouette_started = 0
        self._parts: list[tuple[int, FaceDetection]] = []  # (frame, face part) found lately
        self._since_detect = 10 ** 6
        self._idle_thumb: np.ndarray | None = None  # the frame of the last fruitless search
        self._recover_left = 0
        self._last_head: tuple[float, float, float, float] | None = None  # work px box
        self._last_head_depth: float | None = None
        # the face width (full px) of the latest detection the head box was started or
        # re-centred from: the body model's one-camera distance (the reference box, ref_half,
        # is no measurement once rescaled: its scale is shared with the particles')
        self._face_px: float | None = None
        self._last_hand: dict[str, tuple[float, float] | None] = {h: None for h in HANDS}
        self._merge = {h: 0 for h in HANDS}
        self._notip = {h: 0 for h in HANDS}
        self._good: dict[str, tuple | None] = {h: None for h in HANDS}  # last place on skin
        self._skin_light = None  # the room's lattice samples when the skin was learned
        self.skin_relearned = 0  # re-learnings of the skin colours after a change of light
        self._held = {h: 0 for h in HANDS}  # frames since then
        self._palm: dict[str, tuple[float, float] | None] = {h: None for h in HANDS}
        self._crossed = 0
        self._pair_seen = False  # both hands seen uncrossed since the last naming by position
        self._frames = 0
        self._clusters: list[tuple[float, float]] = []
        self._mirror_next = False  # the next profile search mirrored (_look_for_face)
        self._arm_inputs: tuple = (None, None)  # this frame's (depth_w, fg_w) for arm_mask

    def reset(self) -> None:
        """Forget the person (the background model is kept)."""
        self._reset_state()

    def relearn_background(self) -> None:
        """Learn the background again from the next frames (and forget the person)."""
        if self.foreground is not None:
            self.foreground.relearn()
        self._reset_state()

    def update_options(self, options: TrackerOptions) -> None:
        """Apply new options: rebuilds the stages (the background is learned again)."""
        self._build(options)

    # ------------------------------------------------------------------ per frame
    def _empty(self, frame: Frame | None, message: str, timings=None,
               depth_m=None, fg=None) -> TrackResult:
        return TrackResult(frame_index=getattr(frame, "index", -1), t=float(getattr(frame, "t", 0.0)),
                           status=self.status, joints={j: None for j in JOINTS},
                           depth_m=depth_m, foreground=fg, timings_ms=timings or {},
                           message=message)

    def prepare(self, frame: Frame) -> "PreparedFrame | None":
        """The work on ``frame`` that depends on the frame alone, not on the tracker's state:
        depth, the working-size image and its shot-cut thumbnail, the depth at the working
        size, the foreground stage's inputs and the colour index. ``process(frame, prepared)``
        returns the same result as ``process(frame)`` (stereo: the disparity search follows
        the person's depth that the previous ``process`` call saw); so this may run in another
        thread while
        the previous frame is processed (:mod:`tracker.pipelined`), one call at a time (the
        stereo matcher is not thread-safe). ``None`` for a frame without a BGR colour image of
        the calibration's size (``process`` reports it)."""
        col = getattr(frame, "color", None)
        if (col is None or not isinstance(col, np.ndarray) or col.ndim != 3 or col.shape[2] != 3
                or col.dtype != np.uint8 or col.shape[:2] != (self.H, self.W)):
            return None
        o = self.options
        tm: dict[str, float] = {}
        # ---------------- depth
        t0 = time.perf_counter()
        depth_m = None
        msg = ""
        if self.depth_stage is not None:
            try:
                if self.calibration.kind == "stereo":  # search the person's range only
                    dr = self.depth_stage.process(frame, person_depth_m=self._search_depth)
                else:
                    dr = self.depth_stage.process(frame)
                depth_m = dr.depth_m
                msg = getattr(dr, "message", "") or ""
            except Exception as exc:  # a broken frame must not stop the tracker
                depth_m, msg = None, f"depth failed: {exc}"
            if depth_m is not None and (depth_m.shape != (self.H, self.W)):
                depth_m = None
        tm["depth"] = (time.perf_counter() - t0) * 1e3
        # ---------------- unusable colour, working size
        t0 = time.perf_counter()
        small = cv2.resize(col, (self.ww, self.wh), interpolation=cv2.INTER_AREA)
        sums = cv2.sumElems(small)  # exact integer sums: the same mean as small.mean(), 20x faster
        mean = (sums[0] + sums[1] + sums[2]) / small.size
        dark = mean < o.dark_frame or mean > o.bright_frame
        thumb = depth_w = fg_input = index = None
        fg_error = ""
        if not dark:
            thumb = _thumbnail(small)
            if depth_m is not None:
                step = int(round(1.0 / self.scale))
                dw = depth_m[::step, ::step][: self.wh, : self.ww] if step > 1 else depth_m
                dw = np.ascontiguousarray(dw)  # sampled many times a frame: no strided copies
                if dw.shape == (self.wh, self.ww) and np.isfinite(dw).any():
                    depth_w = dw
        tm["prepare"] = (time.perf_counter() - t0) * 1e3
        if not dark:
            if self.foreground is not None:
                try:
                    fg_input = self.foreground.prepare(
                        col, depth_m, halved=small if small.shape[:2] == (self.H // 2,
                                                                          self.W // 2) else None)
                except Exception as exc:
                    fg_error = f"foreground failed: {exc}"
            t0 = time.perf_counter()
            index = packed_colour_index(small, o.histogram.lut_bits)  # = histogram.colour_index
            raw_bins = bin_image(small, o.histogram, None, index)  # masked in process()
            tm["index"] = (time.perf_counter() - t0) * 1e3
        else:
            raw_bins = None
        return PreparedFrame(frame=frame, made_for=(self.options, self.depth_stage,
                                                    self.foreground),
                             depth_m=depth_m, message=msg, small=small, dark=dark, thumb=thumb,
                             depth_w=depth_w, fg_input=fg_input, fg_error=fg_error, index=index,
                             raw_bins=raw_bins, timings_ms=tm)

    def process(self, frame: Frame, prepared: "PreparedFrame | None" = None) -> TrackResult:
        """Track one frame. ``prepared``: :meth:`prepare`'s result for this frame, made ahead
        (the result is the same; one made before the options changed is made again)."""
        t_start = time.perf_counter()
        tm: dict[str, float] = {}
        col = getattr(frame, "color", None)
        if (col is None or not isinstance(col, np.ndarray) or col.ndim != 3 or col.shape[2] != 3
                or col.dtype != np.uint8):
            return self._empty(frame, "frame without a BGR colour image: skipped")
        if col.shape[1] != self.W or col.shape[0] != self.H:
            return self._empty(frame, f"frame is {col.shape[1]}x{col.shape[0]} but the "
                                      f"calibration is {self.W}x{self.H}: skipped")
        o = self.options
        # ---------------- depth, unusable colour, prepare: the frame alone (see prepare())
        p = prepared
        if p is None or not p.fits(self, frame):
            p = self.prepare(frame)
        # the next frame's stereo search range (prepare): the head's depth before this frame's
        # tracking, set before the worker (tracker.pipelined) may prepare the next frame during
        # this one, so that sequential and pipelined tracking search alike
        self._search_depth = self._last_head_depth if self.head.active else None
        pt = p.timings_ms
        tm["depth"] = pt["depth"]
        depth_m, msg, small, depth_w, index = p.depth_m, p.message, p.small, p.depth_w, p.index
        if p.dark:
            tm["prepare"] = pt["prepare"]
            return self._empty(frame, "black or saturated frame: skipped", tm, depth_m)
        t0 = time.perf_counter()
        if self._shot_cut(p.thumb):
            # a video cut to another scene: the background and the person are new
            if self.foreground is not None:
                self.foreground.relearn()
            self._reset_state()
            msg = "shot cut: background and person forgotten"
        tm["prepare"] = pt["prepare"] + (time.perf_counter() - t0) * 1e3
        # ---------------- foreground
        t0 = time.perf_counter()
        fg_full = fg_w = bins = None
        fg_ready = False
        ahead_ms = p.fg_input.ms if p.fg_input is not None else 0.0
        self._color_vote = None
        if self.foreground is not None:
            hint = self._person_hint()
            if p.fg_error:
                msg = p.fg_error
            else:
                try:
                    dec = p.fg_decision  # decided ahead (tracker.pipelined), if still valid
                    if dec is not None and self.foreground.owns(dec):
                        ahead_ms = dec.ms + p.learn_ms
                        fg_w, bins = p.fg_w, p.bins
                    else:
                        dec = self.foreground.decide(p.fg_input, hint)
                    fg_full, fg_ready = dec.mask, bool(dec.ready)
                    self._color_vote = dec.color_vote  # (_find_hands: the colour changed)
                    if p.learn_later is not None:
                        p.learn_later(dec, hint)  # learned in the worker, before the next frame
                    else:
                        self.foreground.learn(dec, hint)
                except Exception as exc:
                    msg = f"foreground failed: {exc}"
                    fg_full, fg_w, bins, fg_ready = None, None, None, False
            if p.learn_error:
                msg = p.learn_error
        tm["foreground"] = (time.perf_counter() - t0) * 1e3 + ahead_ms
        t0 = time.perf_counter()
        if fg_full is None or not fg_ready:
            fg_w = bins = None
        elif fg_w is None:
            fg_w = _work_mask(fg_full, self.ww, self.wh)
        if bins is None:  # = bin_image(small, o.histogram, fg_w, index)
            bins = masked_bins(p.raw_bins, fg_w, o.histogram.void)
        tm["bins"] = (time.perf_counter() - t0) * 1e3 + pt["index"]
        # ---------------- supervision
        t0 = time.perf_counter()
        self._frames += 1
        if self.head.active:
            self._track_head(bins, depth_w, fg_w, col)
            if self.head.active:
                self._top_check(col, small, bins, depth_w, fg_full, fg_w)
        tm["head"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        if not self.head.active:
            self._look_for_face(col, small, bins, depth_w, fg_full, fg_w, fg_ready)
        elif self.skin is None and not self.head.lost:
            self._skin_wait(col, small, bins, depth_w, fg_full, fg_w, fg_ready)
        tm["face"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        skin = tips = None
        if (self.head.active and o.skin_refresh > 0 and self._frames % o.skin_refresh == 0
                and self.head.state.score >= o.skin_refresh_min):
            self._refresh_skin(col)
        if self.head.active and self.skin is not None and o.skin_relearn_light > 0:
            self._relearn_on_light(col, small, fg_w)
        if self.head.active and self._skin_lut is not None:
            cal, k = self.calibration, self.scale
            skin = self.finder.skin_mask(self._skin_lut, index, fg_w, self._face_box(), depth_w,
                                         self.head.state.depth,
                                         [tuple(h.state.estimate[:2])
                                          for h in self.hands.values() if h.active],
                                         self._shoulders(), (cal.fx * k, cal.cx * k, cal.cy * k))
            self._arm_inputs = (depth_w, fg_w)  # the sleeved forearms' evidence (_arms_agree)
            tips = self.finder.tips(skin, self._hand_half(), self._shoulders(),
                                    [tuple(h.state.estimate[:2] + h.state.estimate[4:6])
                                     for h in self.hands.values() if h.active],
                                    depth_w if cal.kind in self.finder.options.split_kinds
                                    else None,
                                    depth_w if cal.kind in self.finder.options.tip_front_kinds
                                    else None)
        tm["skin"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        if self.head.active:
            self._track_hands(bins, depth_w, tips)
            self._check_sides()
        tm["hands"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        if self.head.active and skin is not None:
            self._find_hands(small, skin, fg_w, index)
        tm["find"] = (time.perf_counter() - t0) * 1e3
        self._update_status()
        t0 = time.perf_counter()
        self.body.observe(depth_w, fg_w, self.scale)  # the 3D model's image evidence
        self._out_fg = fg_w  # (_outputs: a held hand is reported only on the person)
        joints, targets = self._outputs(depth_w is not None)
        tm["body"] = (time.perf_counter() - t0) * 1e3
        tm["total"] = (time.perf_counter() - t_start) * 1e3
        clusters = None
        if self.head.active and self._clusters and not all(h.active for h in self.hands.values()):
            clusters = np.asarray(self._clusters, float) / self.scale
        return TrackResult(frame_index=frame.index, t=float(frame.t), status=self.status,
                           joints=joints, targets=targets, depth_m=depth_m, foreground=fg_full,
                           cluster_centres=clusters, timings_ms=tm, message=msg)

    # ------------------------------------------------------------------ pieces
    def _shot_cut(self, thumb: np.ndarray | None) -> bool:
        """True when this frame is unrelated to the previous one (correlation of their
        :func:`_thumbnail` below ``cut_correlation``; a lighting change keeps the correlation
        high)."""
        prev, self._thumb = self._thumb, thumb
        if prev is None or self._thumb is None:
            return False
        return float(prev @ self._thumb) < self.options.cut_correlation

    def _person_hint(self) -> np.ndarray | None:
        """Boxes of the tracked targets, so that a person present from the start is not
        learned into the background: a bool mask at the foreground's processing size."""
        if not self.head.active:
            return None
        inv = 1.0 / self.scale
        boxes = [self.head.box()] + [h.box() for h in self.hands.values() if h.active]
        bounds = []
        for i, b in enumerate(boxes):
            if b is None:
                continue
            x, y, w, h = _box_to_full(b, inv)
            if i == 0:  # the head box grows to cover hair, neck and the torso below
                x0, x1 = x - 1.5 * w, x + 2.5 * w
                y0, y1 = y - 0.5 * h, self.H
            else:
                x0, x1, y0, y1 = x - 0.5 * w, x + 1.5 * w, y - 0.5 * h, y + 1.5 * h
            bounds.append((int(max(0, x0)), int(max(0, y0)), int(max(0, min(self.W, x1))),
                           int(max(0, min(self.H, y1)))))
        # at the foreground's processing size: the same mask as these boxes filled in a
        # full-size image and shrunk, without making (and shrinking) the full-size image
        return self.foreground.box_hint(bounds)

    def _track_head(self, bins, depth_w, fg_w, col=None) -> None:
        o = self.options
        void = o.histogram.void
        H, W = bins.shape

        def on_top(c, half):
            # the head is the top of the person: foreground just above a particle's box (in its
            # central columns) costs weight
            xs = c[:, :1] + half[:, :1] * np.array([[-0.5, -0.25, 0.0, 0.25, 0.5]])
            ys = c[:, 1:2] - half[:, 1:2] * rows
            xi = np.clip(np.rint(xs).astype(np.intp), 0, W - 1)
            yi = np.rint(ys).astype(np.intp)
            inside = yi >= 0
            yi = np.clip(yi, 0, H - 1)
            above = (bins[yi, xi] != void) & inside
            return 1.0 - o.head_top_weight * above.mean(axis=1)

        hbo = o.head_box
        zh = self.head.state.depth
        r0, r1 = o.head_top_rows
        rows = np.array([[r0, r1, r0, r1, r0]])
        support = None
        if depth_w is not None and zh is not None and o.head.use_depth \
                and hbo.support_weight > 0:
            def support(c, half):
                share = depth_support(depth_w, c, half, zh, hbo.support_gate_m,
                                      hbo.support_grid, hbo.support_core)
                return (1.0 - hbo.support_weight) + hbo.support_weight * share
        top = on_top if (fg_w is not None and o.head_top_weight > 0) else None
        if top is not None and support is not None:
            def pen(c, half):
                return top(c, half) * support(c, half)
        else:
            pen = top or support
        misses = self.head.state.misses
        s = self.head.process(bins, depth_w, pen)
        if s is None:
            return
        self._head_off = False
        if support is not None and hbo.min_support > 0:
            e = s.estimate
            share = depth_support(depth_w, e[None, :2], (e[2:4] * s.ref_half)[None, :], zh,
                                  hbo.support_gate_m, hbo.support_grid, hbo.support_core)[0]
            if share < hbo.min_support:  # the box holds no head: a miss
                s.misses = max(s.misses, misses + 1)
                self._head_off = True
        if (hbo.outline_gain > 0 and self.calibration.kind in hbo.outline_kinds
                and depth_w is not None and fg_w is not None
                and s.depth is not None and not self._head_off and not self.head.lost):
            # the head's centre column: the middle of its silhouette at its depth
            b = self.head.box()
            cx = outline_centre(fg_w, depth_w, s.depth, tuple(s.estimate[:2]), b[2], b[3],
                                hbo.support_gate_m, hbo.outline_widths, hbo.outline_min_rows)
            if cx is not None:
                self.head.adjust((cx, float(s.estimate[1])), (b[2] / 2, b[3] / 2),
                                 hbo.outline_gain)
        self._last_head = self.head.box()
        if s.depth is not None:
            self._last_head_depth = s.depth
        hb = o.head_box
        if (col is not None and not self.head.lost and hb.recheck_every > 0
                and s.age % hb.recheck_every == 0):
            self._recheck_head(col, depth_w, s.age // hb.recheck_every)
            self._last_head = self.head.box()

        if self.head.lost:
            self.head.reset()
            for h in self.hands.values():
                h.reset()
            self.status = Status.RECOVERING
            self._recover_left = self.options.recover_frames
            self._pending = []
            self._since_detect = 10 ** 6

    def _look_for_face(self, col, small, bins, depth_w, fg_full, fg_w, fg_ready) -> None:
        o = self.options
        if self.status == Status.RECOVERING:
            self._recover_left -= 1
            if self._recover_left <= 0:
                self.status = Status.NO_PERSON
                self._last_head = None
        self._since_detect += 1
        if self._since_detect < (1 if fg_ready else o.detect_every):
            return
        if fg_ready and fg_full is not None:
            frac = float(fg_w.mean()) if fg_w is not None else 0.0
            if frac < o.min_foreground_frac:
                self._pending = []
                return
        recovering = self.status == Status.RECOVERING and self._last_head is not None
        thumb = None
        if o.face_idle_change > 0 and not recovering:
            thumb = cv2.resize(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY), (40, 30),
                               interpolation=cv2.INTER_AREA).astype(np.float32)
            if (self._idle_thumb is not None and self._since_detect < o.face_idle_max
                    and float(np.abs(thumb - self._idle_thumb).max()) < o.face_idle_change):
                return  # nothing changed since a search found nothing here
        self._idle_thumb = None
        self._since_detect = 0
        dets = self._search_faces(col, depth_w, fg_full, fg_w, fg_ready, recovering)
        if not dets:
            self._pending = []
            self._idle_thumb = thumb
            if (o.silhouette_start_frames > 0 and fg_ready and fg_w is not None
                    and depth_w is not None and not recovering
                    and self.calibration.kind in o.silhouette_start_kinds):
                self._idle_thumb = None  # (a person may stand still: look again next frame)
                self._silhouette_start(col, bins, fg_w, depth_w)
            return
        self._sil_pending = []
        d = self._pick_face(col, dets, recovering, fg_ready, depth_w)
        if d is not None:
            self._start_head(col, small, bins, depth_w, d)

    def _pick_face(self, col, dets: list[FaceDetection], recovering: bool, fg_ready: bool,
                   depth_w) -> FaceDetection | None:
        """Of this frame's vetted detections (:meth:`_search_faces`, non-empty), the face the
        head starts on now, or None (none near the lost head, a face part or a detection not
        yet confirmed)."""
        o = self.options
        if len(dets) > 1 and o.face_skin_compete > 0:
            shares = [self.face.skin_share(col, d.box) for d in dets]
            dets = [d for d, sh in zip(dets, shares) if sh >= o.face_skin_compete * max(shares)]
        # one person: prefer the face nearest the last head (while recovering), else largest
        if recovering:
            lx, ly, lw, lh = _box_to_full(self._last_head, 1.0 / self.scale)
            lc = (lx + lw / 2, ly + lh / 2)
            dets.sort(key=lambda d: math.hypot(d.centre[0] - lc[0], d.centre[1] - lc[1]))
            near = math.hypot(dets[0].centre[0] - lc[0], dets[0].centre[1] - lc[1])
            if near > o.recover_roi * max(lw, lh):
                dets = []
        if not dets:
            self._pending = []
            return None
        d = dets[0]
        if d.head is not None and not self._part_confirmed(d):
            return None  # a face part not yet seen face_part_sightings times there
        if self._pending:
            p = self._pending[-1]
            ratio = d.box[2] / max(p.box[2], 1e-9)
            if (math.hypot(d.centre[0] - p.centre[0], d.centre[1] - p.centre[1]) > 0.5 * d.box[2]
                    or max(ratio, 1.0 / max(ratio, 1e-9)) > o.face.confirm_size_ratio):
                self._pending = []
        self._pending.append(d)
        # the same place (the first detection's box) in every frame: noise averages out
        self._pending_crops.append(self._face_crop(col, self._pending[0]))
        self._pending_crops = self._pending_crops[-len(self._pending):]
        # near the lost head one detection suffices; on the foreground confirm_foreground (1 by
        # default: Haar finds a face walking in only in every other frame, so a repeat came
        # late); on a whole frame (no background yet) the detection must repeat and be alive:
        # a face moves (the crops differ), a picture or a patterned cushion does not (depth
        # alone does not tell them apart: a sofa stands out from the wall behind it too)
        if recovering:
            need = 1
        elif fg_ready:
            need = o.face.confirm_foreground
        elif depth_w is not None:
            need = o.confirm_detections
        else:
            need = o.confirm_detections_mono
        if len(self._pending) < need:
            return None
        if not (recovering or fg_ready):
            crops = [c for c in self._pending_crops if c is not None]
            if len(crops) < 2 or max(float(np.mean(np.abs(c - crops[0]))) for c in crops[1:]) \
                    < o.alive_change:
                return None
        return d

    def _search_faces(self, col, depth_w, fg_full, fg_w, fg_ready: bool,
                      recovering: bool) -> list[FaceDetection]:
        """The acquisition's face search of this frame: its regions, cascades and steps, and
        the detections that pass its tests (:meth:`_vet_faces`), in order."""
        o = self.options
        inv = 1.0 / self.scale
        # where a face can be (a search costs its area). On the foreground: its bounding box
        # (the place of every face on it), cut off below the lowest band where a face can be
        # (the upper parts of its blobs, search_regions) and kept to the face widths their
        # depth allows; the box's corner stays, so the cascade sees the same image pyramid
        # and equalisation there as in a search of the whole box. Before a background
        # exists, with depth, the upper parts of what is within the band a seated user
        # occupies; colour only, the whole frame.
        fo = o.face
        fx = self.calibration.fx
        lo_w, hi_w = fo.min_face_frac * self.W, fo.max_face_frac * self.W
        parts = o.face_part_m > 0 and fg_ready and fg_w is not None and depth_w is not None
        if fg_ready and fg_w is not None:
            bx, by, bw, bh = cv2.boundingRect(fg_w.view(np.uint8))
            ref = (max(0, int(bx * inv) - 8), max(0, int(by * inv) - 8),
                   min(self.W, int((bx + bw) * inv) + 8), min(self.H, int((by + bh) * inv) + 8))
            widths = ((min(o.face_part_m, o.face_width_m[0]), o.face_width_m[1]) if parts
                      else o.face_width_m)
            bands = search_regions(fg_w, inv, depth_w, fx, widths, o.head_top_margin,
                                   min(lo_w, fo.min_part_frac * self.W) if parts else lo_w,
                                   hi_w, fo.region_pad)
            regions = [Region(ref[0], ref[1], min(ref[2], max(b.x1 for b in bands)),
                              min(ref[3], max(b.y1 for b in bands)),
                              min(b.min_w for b in bands), max(b.max_w for b in bands),
                              ref)] if bands else []
            if regions and regions[0].area > fo.union_area * sum(b.area for b in bands):
                # blobs spread over the image (noisy depth): each band on its own
                regions = [replace(b, ref=ref) for b in bands]
        elif depth_w is not None:
            with np.errstate(invalid="ignore"):
                near = depth_w < o.foreground.max_person_distance_m
            regions = search_regions(near, inv, depth_w, fx, o.face_width_m, o.head_top_margin,
                                     lo_w, hi_w, fo.region_pad, ref=(0, 0, self.W, self.H))
        else:
            regions = [Region(0, 0, self.W, self.H)]
        profile = o.use_profile and (recovering or fg_ready)
        coarse = fg_ready and self.calibration.kind in o.coarse_face_kinds
        mirror_next = self._mirror_next
        self._mirror_next = False
        if fo.profile_alternate and mirror_next:
            flips = (True,)  # the mirrored half of the last search's profile cascade
        else:
            profile = profile and self._frames % fo.profile_every == 0
            flips = (False,) if fo.profile_alternate else (False, True)
        dets = self.face.process_regions(col, regions, fg_full if fg_ready else None,
                                         use_profile=profile, parts=parts,
                                         profile_flips=flips, coarse=coarse)
        # profile_alternate: a search whose frontal and as-is profile cascades found nothing
        # leaves the mirrored profile search to the next one (the same work as both on one
        # frame, but no frame pays for both)
        self._mirror_next = profile and flips == (False,) and not dets
        self._fg_components = None

        def vet(dets):
            return self._vet_faces(dets, col, depth_w, fg_w, relief=not fg_ready, parts=parts,
                                   on_top=fg_ready)

        frontal = [d for d in dets if not d.profile]
        dets = vet(dets)
        if (not dets and frontal and profile and o.profile_after_rejected
                and not (fo.profile_alternate and mirror_next)):
            # the frontal cascade fired only on things that are no face (a patterned
            # sweater's chest): the profile cascade, skipped where it fired, is tried now
            dets = vet(self.face.process_regions(col, regions, fg_full if fg_ready else None,
                                                 use_profile=True, parts=parts,
                                                 profile_flips=flips, use_frontal=False,
                                                 coarse=coarse))
        return dets

    def _top_check(self, col, small, bins, depth_w, fg_full, fg_w) -> None:
        """The head is the top of its person (``HeadBoxOptions.top_check_*``): every
        ``top_check_every`` frames of a head's track, when the person's foreground (at the
        head's depth) runs on above the box for more than ``top_check_heads`` box heights,
        Haar searches the silhouette above it; a face there that passes the acquisition's
        tests (contrast, depth relief and size, the top of its person) restarts the head on
        it. A face-like pattern on a shirt that started the head while the real head was out
        of the image (a person walking in at the image's edge) is left this way; a second
        person's face is not taken (it is not on this person's foreground above the box)."""
        o = self.options
        hb = o.head_box
        st = self.head.state
        if hb.top_check_every <= 0 or fg_w is None or st is None \
                or st.age % hb.top_check_every != 0:
            return
        b = self.head.box()
        if b is None:
            return
        x, y, w, h = b
        cx = x + w / 2
        run = foreground_above(fg_w, depth_w, st.depth, b, hb.top_check_band_m)
        if run <= hb.top_check_heads * h and hb.top_check_side > 0:
            # a box on a shoulder: the neck and head run up beside it
            side = [(foreground_above(fg_w, depth_w, st.depth, (x + k * w, y, w, h),
                                      hb.top_check_band_m), k)
                    for k in (-hb.top_check_side, hb.top_check_side)]
            run, k = max(side)
            cx += k * w
        if run <= hb.top_check_heads * h:
            return
        inv = 1.0 / self.scale
        fw = w / o.head_box_w * inv  # the tracked face's width, full pixels
        lo, hi = hb.top_check_sizes
        reg = Region(int(max(0, (cx - hb.top_check_pad * w) * inv)),
                     int(max(0, (y - run - 0.5 * h) * inv)),
                     int(min(self.W, math.ceil((cx + hb.top_check_pad * w) * inv))),
                     int(min(self.H, math.ceil((y + 0.25 * h) * inv))), lo * fw, hi * fw)
        if reg.x1 - reg.x0 < lo * fw or reg.y1 - reg.y0 < lo * fw:
            return
        dets = self.face.process_regions(col, [reg], fg_full)
        dets = [d for d in dets if d.centre[1] < y * inv]  # above the box's top edge
        self._fg_components = None  # this frame's silhouette for _on_top
        dets = self._vet_faces(dets, col, depth_w, fg_w, relief=False)
        self._fg_components = None
        if dets:
            self._start_head(col, small, bins, depth_w, dets[0])

    def _vet_faces(self, dets: list[FaceDetection], col, depth_w, fg_w, relief: bool,
                   parts: bool = False, on_top: bool = True) -> list[FaceDetection]:
        """The detections that pass the acquisition's tests, in order: contrast (a face has
        eyes, brows and a mouth: not a blank wall), with depth a human face's physical size
        (and with ``relief`` standing out in depth from what is beside it: while no background
        is known the whole frame is searched), a face part only inside a head the silhouette
        holds round it (``parts``), and with ``on_top`` the top of an upright person (a part's
        head is, by silhouette_head's own test at the head's depth)."""
        o = self.options
        if o.face_min_contrast > 0:
            dets = [d for d in dets if _contrast(col, d.box) >= o.face_min_contrast]
        if depth_w is not None:
            dets = [d for d in dets if self._stands_out(d, depth_w, relief=relief, part=parts)]
        if parts:
            dets = [d for d in (self._frame_part(d, fg_w, depth_w) for d in dets)
                    if d is not None]
        if on_top and fg_w is not None:
            dets = [d for d in dets if d.head is not None or self._on_top(d, fg_w, depth_w)]
        return dets

    def _on_top(self, det: FaceDetection, fg_w: np.ndarray, depth_w=None) -> bool:
        """True when the face is at the top of its foreground region: the person region it lies
        on reaches no more than ``face_top_margin`` face heights above it (hair). The paper's
        upright person has the head on top; a face-like pattern on an arm or the chest has
        the rest of the person above it. With depth, a face that fails this is still taken
        when the foreground within ``head_top_depth_m`` of its depth passes it and is a
        person's size there (at least ``head_top_min_area`` face areas, reaching two face
        heights below it): wall that the mask holds (stereo's smeared silhouettes join the
        person to blobs of wall above the head) is not the person, but a face-like patch on
        an arm whose body has no usable depth (stereo's left band) is no person either."""
        s = self.scale
        x, y, w, h = (v * s for v in det.box)
        H, W = fg_w.shape
        o = self.options

        def top_ok(comps, person_size=False):
            n, lab, stats, _ = comps
            patch = lab[int(max(0, y)):int(min(H, y + h)), int(max(0, x)):int(min(W, x + w))]
            ids = patch[patch > 0]
            if ids.size == 0:
                return not person_size
            comp = int(np.bincount(ids).argmax())
            top = stats[comp, cv2.CC_STAT_TOP]
            ok = y - top <= o.face_top_margin * h
            if person_size:
                bottom = top + stats[comp, cv2.CC_STAT_HEIGHT]
                ok = ok and stats[comp, cv2.CC_STAT_AREA] >= o.head_top_min_area * w * h \
                    and bottom >= y + 3 * h
            return ok

        if getattr(self, "_fg_components", None) is None:
            self._fg_components = cv2.connectedComponentsWithStats(fg_w.view(np.uint8),
                                                                   connectivity=8)
        if top_ok(self._fg_components):
            return True
        if depth_w is None or o.head_top_depth_m <= 0:
            return False
        core = depth_w[int(max(0, y + 0.2 * h)):int(min(H, y + 0.8 * h)),
                       int(max(0, x + 0.2 * w)):int(min(W, x + 0.8 * w))]
        core = core[np.isfinite(core)]
        if core.size < 3:
            return False
        z = float(np.median(core))
        with np.errstate(invalid="ignore"):
            near = fg_w & (np.abs(depth_w - z) <= o.head_top_depth_m)
        return top_ok(cv2.connectedComponentsWithStats(near.view(np.uint8), connectivity=8),
                      person_size=True)

    def _frame_part(self, det: FaceDetection, fg_w: np.ndarray,
                    depth_w: np.ndarray) -> FaceDetection | None:
        """``det`` itself when it is a face's size at its depth; a face part (narrower than
        ``face_width_m``) with the head box the silhouette at its depth holds round it
        (:func:`tracker.head.silhouette_head`, the metric head width, the frontal head
        box's aspect), or None when it holds no head there."""
        from .target import box_depths

        s, o = self.scale, self.options
        x, y, w, h = (v * s for v in det.box)
        zz = box_depths(depth_w, np.array([[x + w / 2, y + h / 2]]), np.array([[w / 2, h / 2]]),
                        o.head.depth_grid, o.head.depth_core, o.head.depth_quantile)[0]
        if not np.isfinite(zz):
            return det  # no depth to tell a part from a face (_stands_out lets it pass too)
        z = float(zz)
        if det.box[2] * z / self.calibration.fx >= o.face_width_m[0]:
            return det
        hb = o.head_box
        head_w = hb.head_width_m * self.calibration.fx * s / (z + hb.centre_behind_m)
        got = silhouette_head(fg_w, depth_w, z, (x + w / 2, y + h / 2), head_w,
                              o.head_box_h / o.head_box_w, o.head_top_depth_m)
        if got is None:
            return None
        return replace(det, head=tuple(float(v) / s for v in got))

    def _part_confirmed(self, det: FaceDetection) -> bool:
        """Remember the face part ``det``; True when ``face_part_sightings`` - 1 others were
        found within the last ``face_part_window`` frames whose heads lie within a quarter
        head width of its head and are of a similar width (``confirm_size_ratio``)."""
        o = self.options
        recent = [(f, p) for f, p in self._parts if self._frames - f <= o.face_part_window]
        self._parts = recent + [(self._frames, det)]
        cx, cy, hw, _ = det.head
        same = 0
        for _, p in recent:
            px, py, pw, _ = p.head
            ratio = max(hw, pw) / max(min(hw, pw), 1e-9)
            same += (math.hypot(cx - px, cy - py) <= 0.5 * hw
                     and ratio <= o.face.confirm_size_ratio)
        return same + 1 >= o.face_part_sightings

    def _stands_out(self, det: FaceDetection, depth_w: np.ndarray, relief: bool = True,
                    part: bool = False) -> bool:
        """True unless depth shows the face flush with its surroundings (a picture, a poster):
        the face's median depth must be nearer than the farther of the two regions beside the
        head by ``head_relief_m``; without depth there (holes) the face passes. ``part``:
        a face part (down to ``face_part_m`` wide) passes the physical size test too."""
        s = self.scale
        x, y, w, h = (v * s for v in det.box)
        H, W = depth_w.shape

        def med(x0, x1, q=50):
            x0, x1 = int(max(0, x0)), int(min(W, x1))
            y0, y1 = int(max(0, y + 0.2 * h)), int(min(H, y + 0.8 * h))
            if x1 - x0 < 1 or y1 - y0 < 1:
                return np.nan
            v = depth_w[y0:y1, x0:x1]
            v = v[np.isfinite(v)]
            return float(np.percentile(v, q)) if v.size >= 3 else np.nan

        # the nearer part of the face box (robust to depth that is offset from the colour)
        face = med(x, x + w, 20)
        if not np.isfinite(face):
            return True
        sides = [med(x - 1.1 * w, x - 0.6 * w), med(x + 1.6 * w, x + 2.1 * w)]
        sides = [v for v in sides if np.isfinite(v)]
        if relief and sides and max(sides) - face < self.options.head_relief_m:
            return False
        width_m = det.box[2] * face / self.calibration.fx  # a human face's physical size
        lo, hi = self.options.face_width_m
        if part:
            lo = min(lo, self.options.face_part_m)
        return lo <= width_m <= hi

    @staticmethod
    def _face_crop(col: np.ndarray, d: FaceDetection) -> np.ndarray | None:
        x, y, w, h = (int(round(v)) for v in d.box)
        c = col[max(0, y):max(0, y + h), max(0, x):max(0, x + w)]
        if c.size == 0:
            return None
        g = cv2.cvtColor(c, cv2.COLOR_BGR2GRAY)
        return cv2.resize(g, (16, 16), interpolation=cv2.INTER_AREA).astype(np.float32)

    def _start_head(self, col, small, bins, depth_w, det: FaceDetection | None,
                    head: tuple[float, float, float, float] | None = None) -> None:
        """Start the head on a face detection ``det`` (the skin colours are learned from
        it), or with ``det`` None on the silhouette's ``head`` box (cx, cy, half_w, half_h;
        working pixels; the skin colours wait for a face: :meth:`_learn_skin_from`)."""
        if det is None:
            cx, cy, hw, hh = head
            # (the head tracker's random state, for the restart on the first face)
            self._sil_rng = copy.deepcopy(self.head.rng.bit_generator.state)
        elif det.head is not None:  # a face part: the head box the silhouette holds
            cx, cy, hw, hh = (v * self.scale for v in det.head)
        else:
            cx, cy, hw, hh = self._head_box_for(det, depth_w)
        centre, half = (cx, cy), (hw, hh)
        if not self.head.init(bins, centre, half, depth_w):
            return
        self._face_px = 2 * hw / self.scale / self.options.head_box_w  # the body's face_px
        self.skin = self._skin_lut = None
        if det is not None:
            self._learn_skin_from(col, det.box)
            self._sil_rng = None
        else:
            self.silhouette_started += 1
        self._skin_light = None  # the light the colours were learned in: read next frame
        self._pending = []
        self._sil_pending = []
        self.status = Status.INITIALISING
        self.finder.reset()  # a new person: new clothes
        for hd in self.hands.values():
            hd.reset()
        self._merge = {h: 0 for h in HANDS}
        self._good = {h: None for h in HANDS}
        self._held = {h: 0 for h in HANDS}

    def _learn_skin_from(self, col, box) -> None:
        """The skin colours from the face ``box`` (x, y, w, h; full pixels)."""
        self.skin = SkinModel.from_face(col, box, self.options.skin)
        self._skin_lut = (None if self.skin is None
                          else self.skin.lut(self.options.histogram.lut_bits))
        self._skin_light = None

    def _skin_wait(self, col, small, bins, depth_w, fg_full, fg_w, fg_ready: bool) -> None:
        """A head started from the silhouette waits for a face to learn the skin colours
        from: each frame until then, the acquisition's own search and choice
        (:meth:`_search_faces`, :meth:`_pick_face`); the face an acquisition would have
        started the head on restarts it there (wherever it is: the silhouette's top may have
        been a hand raised above the head)."""
        dets = self._search_faces(col, depth_w, fg_full, fg_w, fg_ready, False)
        d = self._pick_face(col, dets, False, fg_ready, depth_w) if dets else None
        if d is None:
            return
        # the head restarts on the face as an acquisition on it would have started it (its
        # box and reference colours from the face, the skin colours, a new 3D model, the head
        # tracker's random state as at the silhouette's start): the silhouette's head box
        # differs from the face's by a few pixels, and the hands found and tracked round
        # it differed by more (RGB-D `leave` seed 11, `sign` seed 7: 10-25 points)
        if self._sil_rng is not None:
            self.head.rng.bit_generator.state = self._sil_rng
        self.body.reset()
        self._start_head(col, small, bins, depth_w, d)

    def _silhouette_start(self, col, bins, fg_w, depth_w) -> None:
        """(_look_for_face, a search that found no face) Start the head on the silhouette's
        head when it has held one ``silhouette_start_frames`` frames in a row at about the same
        place and size (``silhouette_start_frames``)."""
        o = self.options
        got = self._silhouette_head(col, fg_w, depth_w)
        if got is None:
            self._sil_pending = []
            return
        if self._sil_pending:
            p = self._sil_pending[-1]
            ratio = got[2] / max(p[2], 1e-9)
            if (math.hypot(got[0] - p[0], got[1] - p[1]) > 2.0 * got[2]
                    or max(ratio, 1.0 / max(ratio, 1e-9)) > o.face.confirm_size_ratio):
                self._sil_pending = []
        self._sil_pending.append(got)
        if len(self._sil_pending) >= o.silhouette_start_frames:
            self._start_head(col, None, bins, depth_w, None, got)

    def _silhouette_head(self, col, fg_w, depth_w):
        """The head box (cx, cy, half_w, half_h; working pixels) at the top of the largest
        foreground region, or None (see ``silhouette_start_frames``)."""
        o = self.options
        hb = o.head_box
        # the person: the largest foreground region, then of it what lies at its depth
        # (stereo's smeared depth joins blobs of wall to the silhouette; they are not at it)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(fg_w.view(np.uint8),
                                                            connectivity=8)
        if n < 2:
            return None
        comp = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        zp = depth_w[lab == comp]
        zp = zp[np.isfinite(zp)]
        if zp.size < 20:
            return None
        with np.errstate(invalid="ignore"):
            near = (lab == comp) & (np.abs(depth_w - float(np.median(zp)))
                                    <= o.head_top_depth_m)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(near.view(np.uint8),
                                                            connectivity=8)
        if n < 2:
            return None
        comp = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        top = int(stats[comp, cv2.CC_STAT_TOP])
        H, W = fg_w.shape
        if top <= 1:
            return None  # the head is cut by the image's top edge
        rows = lab[top:top + 3] == comp
        xs = np.flatnonzero(rows.any(axis=0))
        if xs.size == 0:
            return None
        sx = float(np.median(xs))
        # the head's depth: the region's pixels just under the crown
        band = lab[top:top + 12, int(max(0, sx - 6)):int(min(W, sx + 7))] == comp
        zb = depth_w[top:top + 12, int(max(0, sx - 6)):int(min(W, sx + 7))][band]
        zb = zb[np.isfinite(zb)]
        if zb.size < 5:
            return None
        z = float(np.median(zb))
        if not 0.3 <= z <= o.foreground.max_person_distance_m:
            return None
        s = self.scale
        head_w = hb.head_width_m * self.calibration.fx * s / (z + hb.centre_behind_m)
        aspect = o.head_box_h / o.head_box_w
        hh = head_w * aspect
        got = silhouette_head(fg_w, depth_w, z, (sx, top + 0.5 * hh), head_w, aspect,
                              o.head_top_depth_m)
        if got is None:
            return None
        cx, cy, hw, hh2 = got
        if cx - hw < 0 or cx + hw > W or cy + hh2 > H:
            return None  # not wholly in the image (walking in at its edge)
        # a person below it: the region reaches silhouette_body_heads head heights under
        # the crown and holds silhouette_min_area head areas
        bottom = stats[comp, cv2.CC_STAT_TOP] + stats[comp, cv2.CC_STAT_HEIGHT]
        if bottom < top + o.silhouette_body_heads * 2 * hh2 or \
                stats[comp, cv2.CC_STAT_AREA] < o.silhouette_min_area * 4 * hw * hh2:
            return None
        # the head shows skin (a face or an ear turned away, not the back of a head or wall)
        if o.silhouette_min_skin > 0:
            inv = 1.0 / s
            x0, x1 = int(max(0, (cx - hw) * inv)), int(min(self.W, (cx + hw) * inv))
            y0, y1 = int(max(0, (cy - hh2) * inv)), int(min(self.H, (cy + hh2) * inv))
            if x1 - x0 < 4 or y1 - y0 < 4:
                return None
            if self.face.sector_share(col[y0:y1, x0:x1], o.silhouette_min_intensity) \
                    < o.silhouette_min_skin:
                return None
        return got

    def _head_box_for(self, det: FaceDetection, depth_w):
        """The head box (cx, cy, half_w, half_h; working pixels) a face detection implies:
        :func:`tracker.head.head_box_from_face` with the face's depth (the nearer part of its
        box's samples, as the head tracker reads its depth)."""
        from .target import box_depths

        s = self.scale
        o = self.options
        x, y, w, h = (v * s for v in det.box)
        z = None
        if depth_w is not None:
            zz = box_depths(depth_w, np.array([[x + w / 2, y + h / 2]]), np.array([[w / 2, h / 2]]),
                            o.head.depth_grid, o.head.depth_core, o.head.depth_quantile)[0]
            z = float(zz) if np.isfinite(zz) else None
        return head_box_from_face((x, y, w, h), det.profile, o.head_box, z,
                                  self.calibration.fx * s,
                                  (o.head_box_w, o.head_box_h, o.head_box_up))

    def _recheck_head(self, col, depth_w, count: int) -> None:
        """Haar in a small region around the tracked face at the face sizes near its own
        (cheap: the region is a few face widths and the scales few): a detection that agrees
        with the head (near it, at its depth) re-centres and re-sizes the head box by
        ``recheck_gain``. Another face farther off (a second person) is not searched for."""
        from .target import box_depths

        o = self.options
        hb = o.head_box
        fb = self._face_box()
        if fb is None:
            return
        inv = 1.0 / self.scale
        reg = recheck_region(_box_to_full(fb, inv), hb, self.W, self.H)
        prof = (o.use_profile and self.face._profile is not None
                and count % hb.recheck_profile_every == 0)
        dets = self.face.process_regions(col, [reg], None, use_profile=prof,
                                         scale_factor=hb.recheck_scale_factor)
        if not dets:
            return
        cands = [self._head_box_for(d, depth_w) for d in dets]
        st = self.head.state
        depths = None
        if depth_w is not None and st.depth is not None:
            depths = box_depths(depth_w, np.array([c[:2] for c in cands]),
                                np.array([c[2:] for c in cands]), o.head.depth_grid,
                                o.head.depth_core, o.head.depth_quantile)
        b = self.head.box()
        j = pick_recheck(cands, tuple(st.estimate[:2]), b[2], hb, depths, st.depth)
        if j is None:
            return
        c = cands[j]
        self.head.adjust(c[:2], c[2:], hb.recheck_gain, hb.recheck_deadband * b[2])
        self._face_px = 2 * c[2] * inv / o.head_box_w  # the body's face_px
        if self.skin is None:
            # a head started from the silhouette whose re-check finds a face before the skin
            # wait's search does (_skin_wait): the skin colours from it, the head kept (the
            # first form of the silhouette start; left as measured)
            self._learn_skin_from(col, dets[j].box)

    def _face_box(self):
        """The face box (working pixels) implied by the tracked head box."""
        b = self.head.box()
        if b is None:
            return None
        o = self.options
        x, y, w, h = b
        fw, fh = w / o.head_box_w, h / o.head_box_h
        cx, cy = x + w / 2, y + h / 2 + o.head_box_up * fh
        return (cx - fw / 2, cy - fh / 2, fw, fh)

    def _hand_half(self) -> float:
        b = self._face_box()
        return self.options.hand_size * (b[2] if b is not None else 20.0)

    #: lattice step (working pixels) of the room samples that tell a change of light (8: 1200
    #: samples at 320x240; the skin stage's median in `bench speed`: docs/benchmarks.md,
    #: session 10)
    _LIGHT_STEP = 8

    def _room_samples(self, small: np.ndarray, fg_w: np.ndarray | None):
        """(colours (N, 3) float32, room mask (N,)) of the working image on a lattice, the
        room being the pixels outside the foreground that are neither dark nor saturated;
        ``None`` without a foreground."""
        if fg_w is None or fg_w.shape != small.shape[:2]:
            return None
        k = self._LIGHT_STEP
        lat = np.ascontiguousarray(small[k // 2::k, k // 2::k])
        ok = cv2.inRange(lat, (13, 13, 13), (242, 242, 242)) > 0
        ok &= ~fg_w[k // 2::k, k // 2::k]
        return lat.reshape(-1, 3).astype(np.float32), ok.reshape(-1)

    def _relearn_on_light(self, col: np.ndarray, small: np.ndarray,
                          fg_w: np.ndarray | None) -> None:
        """Re-learn the skin colours from the face when the room's light has changed by more
        than the factor 1 + ``skin_relearn_light`` (either way) since they were learned: the
        median ratio, per channel, of the room's colours now to their colours then, over the
        lattice samples that were room both times (a pixel against itself, so what the
        foreground happens to cover does not move it; people and things moving are
        foreground or outvoted)."""
        o = self.options
        now = self._room_samples(small, fg_w)
        if now is None:
            return
        if self._skin_light is None:
            self._skin_light = now
            return
        (c0, ok0), (c1, ok1) = self._skin_light, now
        both = ok0 & ok1
        if int(both.sum()) < 100 or c0.shape != c1.shape:
            return
        r = c1[both] / c0[both]  # (the samples are over 12: no 0)
        ratio = np.partition(r, r.shape[0] // 2, axis=0)[r.shape[0] // 2]  # the median
        lim = 1.0 + o.skin_relearn_light
        if float(ratio.max()) <= lim and float(ratio.min()) >= 1.0 / lim:
            return
        if self.head.state.misses:
            return  # the head tracker itself doubts its box: keep the colours for now
        old = self.skin
        self._refresh_skin(col)
        if self.skin is not old:
            self._skin_light = now
            self.skin_relearned += 1

    def _refresh_skin(self, col: np.ndarray) -> None:
        """Re-learn the skin colours from the tracked face (lighting and white balance drift)."""
        fb = self._face_box()
        if fb is None:
            return
        inv = 1.0 / self.scale
        m = SkinModel.from_face(col, _box_to_full(fb, inv), self.options.skin)
        if m is not None:
            self.skin = m
            self._skin_lut = m.lut(self.options.histogram.lut_bits)

    def _on_face(self, trk, hb, depth_w) -> str:
        """'' (not on the face), 'front' (on the face's box but nearer the camera) or 'merged'
        (on the face, at its depth or without depth to tell)."""
        if hb is None or trk.state is None:
            return ""
        hx, hy, hw, hh = hb
        e = trk.state.estimate
        k = self.options.face_zone
        if not (abs(e[0] - (hx + hw / 2)) < k * hw and abs(e[1] - (hy + hh / 2)) < k * hh):
            return ""
        # the face's depth while no hand covered it (a hand on the face pulls the head's own)
        zh = self.finder.face_z if self.finder.face_z is not None else self.head.state.depth
        zt = trk.state.depth
        if depth_w is not None and zh is not None and zt is not None \
                and zh - zt > self.options.face_depth_gap:
            return "front"
        if depth_w is None and self.finder.options.skin_template \
                and self.finder.zone_skin is not None \
                and self._skin_share(trk) >= self.options.hand_min_skin:
            # without depth: the box holds skin that sticks out of the face's learned shape
            # (HandFinder._zone_stick), a hand beside or below the face, not the face itself
            return "front"
        return "merged"

    def _shoulders(self) -> dict[str, tuple[float, float]]:
        hb = self._face_box()
        fw = hb[2]
        hcx, hcy = hb[0] + hb[2] / 2, hb[1] + hb[3] / 2
        bo = self.options.body
        return {"left": (hcx + bo.shoulder_half_width * fw, hcy + bo.shoulder_drop * fw),
                "right": (hcx - bo.shoulder_half_width * fw, hcy + bo.shoulder_drop * fw)}

    def _skin_share(self, trk) -> float:
        """Share of skin pixels (the last skin mask) in a hand's estimated box."""
        m = self.finder.last_mask
        b = trk.box()
        if m is None or b is None:
            return 1.0
        H, W = m.shape
        x, y, w, h = b
        patch = m[int(max(0, y)):int(max(0, min(H, y + h))),
                  int(max(0, x)):int(max(0, min(W, x + w)))]
        return float(patch.mean()) if patch.size else 0.0

    def _at_tip(self, trk, tip, half: float) -> bool:
        """(hands helper's hook in _track_hands) A hand tracker is on its skin region's hand
        point when its estimate lies within ``tip_reach`` hand sizes of it: pulled by the
        point (``tip_weight``), a tracker on the hand reaches it in a few frames; one that
        stays away sits on something else (mid-forearm, the other arm) even though a hand
        point lies within the gate."""
        r = self.finder.options.tip_reach
        if r <= 0:
            return True
        e = trk.state.estimate
        return math.hypot(e[0] - tip[0], e[1] - tip[1]) <= r * 2 * half

    def _track_hands(self, bins, depth_w, tips) -> None:
        o = self.options
        hb = self._face_box()
        half = self._hand_half()
        taken = self._tip_assignment(tips, half)
        for name, trk in self.hands.items():
            if not trk.active:
                continue
            other = self.hands[HANDS[1 - HANDS.index(name)]]
            tip = None
            if tips is not None and o.tip_weight > 0:
                tip = taken.get(name)
                on_face = self._on_face(trk, hb, depth_w) == "front"
                # a hand is skin: a box with (almost) no skin pixels is on the clothes
                skin_ok = self._skin_share(trk) >= o.hand_min_skin
                if skin_ok and o.track_min_changed > 0 and self.finder.last_mask is not None:
                    skin_ok = self._colour_changed(trk.state.estimate[:2], half,
                                                   self.finder.last_mask, o.track_min_changed)
                self._notip[name] = (0 if ((tip is not None and skin_ok
                                            and self._at_tip(trk, tip, half)) or on_face)
                                     else self._notip[name] + 1)

            def penalty(c, half, other=other, tip=tip):
                f = np.ones(c.shape[0])
                if tip is not None:
                    s2 = (o.tip_sigma * float(np.mean(half))) ** 2
                    d2 = np.sum((c - tip[None]) ** 2, axis=1)
                    f *= (1 - o.tip_weight) + o.tip_weight * np.exp(-0.5 * d2 / s2)
                if o.hand_exclusion > 0 and other.active:
                    oc = other.state.estimate[:2]
                    r = max(1.0, float(np.mean(half)))
                    d2 = np.sum((c - oc[None]) ** 2, axis=1) / (r * r)
                    f *= 1.0 - o.hand_exclusion * np.exp(-0.5 * d2)
                if o.face_exclusion_mono > 0 and depth_w is None and hb is not None:
                    hx, hy, hw, hh = hb
                    inside = ((np.abs(c[:, 0] - (hx + hw / 2)) < hw / 2)
                              & (np.abs(c[:, 1] - (hy + hh / 2)) < hh / 2))
                    f *= np.where(inside, 1.0 - o.face_exclusion_mono, 1.0)
                return f

            trk.process(bins, depth_w, penalty)
            self._last_hand[name] = tuple(trk.state.estimate[:2])
            b = trk.box()
            floor = (o.palm_min_half * half
                     if self.calibration.kind in o.palm_min_half_kinds else 0.0)
            self._palm[name] = self.finder.palm(self._last_hand[name],
                                                max(max(b[2], b[3]) / 2, floor))
            if self.finder.last_mask is not None:
                if self._skin_share(trk) >= o.hand_min_skin:
                    st = trk.state
                    pt = self._palm[name] or st.estimate[:2]
                    self._good[name] = (float(pt[0]), float(pt[1]),
                                        st.depth, float(trk.box()[2]), float(st.score))
                    self._held[name] = 0
                else:
                    self._held[name] += 1
            # merged with the face or the other hand for too long: lost
            e = trk.state.estimate
            merged = self._on_face(trk, hb, depth_w) == "merged"
            if other.active:
                d = math.hypot(e[0] - other.state.estimate[0], e[1] - other.state.estimate[1])
                if d < o.merge_distance * 2 * self._hand_half() and \
                        trk.state.score <= other.state.score:
                    merged = True
            self._merge[name] = self._merge[name] + 1 if merged else 0
            notip = (o.notip_apart_frames if o.notip_apart_frames > 0
                     and self.calibration.kind in o.notip_apart_kinds
                     and not self.finder.last_shared else o.notip_frames)
            if trk.lost or self._merge[name] >= o.merge_frames or self._notip[name] >= notip:
                if self._merge[name] >= o.merge_frames or self._notip[name] >= notip:
                    # it sat on what is no hand (the face, the other hand, skin that is no
                    # arm's end): its last place must not guide the search back there
                    self._last_hand[name] = None
                trk.reset()
                self._merge[name] = 0
                self._notip[name] = 0
        self._split_pair(taken, half)

    def _split_pair(self, taken: dict, half: float) -> None:
        """Both trackers on one hand for ``pair_merge_frames`` frames in a row (within
        ``merge_distance`` hand sizes of each other): the weaker is reset and looked for
        again (:meth:`_find_hands`, away from the other). Weaker: without a hand point while
        the other has one, else the lower score. Before, each counted only the frames it was
        the lower-scoring one, and with the scores alternating neither reached
        ``merge_frames`` (``sign`` RGB-D seed 7: both on the left hand for 45 frames)."""
        o, fo = self.options, self.finder.options
        lh, rh = self.hands["left_hand"], self.hands["right_hand"]
        if fo.pair_merge_frames <= 0 or not (lh.active and rh.active):
            self._pair_close = 0
            return
        e, f = lh.state.estimate, rh.state.estimate
        close = math.hypot(e[0] - f[0], e[1] - f[1]) < o.merge_distance * 2 * half
        self._pair_close = self._pair_close + 1 if close else 0
        if self._pair_close < fo.pair_merge_frames:
            return
        tl, tr = taken.get("left_hand") is not None, taken.get("right_hand") is not None
        if tl != tr:
            weak = "right_hand" if tl else "left_hand"
        else:
            weak = "left_hand" if lh.state.score < rh.state.score else "right_hand"
        self._last_hand[weak] = None  # its place is the other hand's
        self.hands[weak].reset()
        self._merge[weak] = 0
        self._notip[weak] = 0
        self._pair_close = 0

    def _tip_assignment(self, tips, half: float) -> dict[str, np.ndarray]:
        """Each running hand tracker's hand point of this frame: both trackers assigned
        jointly to the points within ``tip_gate`` of their constant-velocity predictions
        (tracker.identity.assign_tips), never both to one point (a point between them goes to
        the nearer; before, each took its nearest unless nearer the other's estimate)."""
        o = self.options
        if not tips or o.tip_weight <= 0:
            return {}
        preds = [tuple(self.hands[h].state.estimate[:2] + self.hands[h].state.estimate[4:6])
                 if self.hands[h].active else None for h in HANDS]
        gate = o.tip_gate * 2 * half
        fo = self.finder.options
        sides = None
        hb = self._face_box()
        if fo.tip_side_cost > 0 and hb is not None and all(p is not None for p in preds):
            near = [i for i, t in enumerate(tips) if any(math.dist(t, p) < gate for p in preds)]
            apart = fo.tip_side_apart * half
            if len(near) >= 2 and all(math.dist(tips[i], tips[j]) >= apart
                                      for i in near for j in near if i < j) \
                    and sides_can_matter(preds, tips, gate, near, fo.tip_side_cost * 2 * half):
                # two hand points within reach of the trackers, apart (hands crossing), where
                # some pattern of arm evidence would change the distances' answer: each
                # point's forearm names its arm (HandFinder.arm_side: +1 the person's left)
                arms = self.finder.arm_mask(*self._arm_inputs, hb)
                side = np.zeros(len(tips))
                for i in near:
                    side[i] = self.finder.arm_side(tuple(tips[i]), half, hb[0] + hb[2] / 2, arms)
                # trusted only when it names both arms, one point each (a forearm hidden
                # by the other hand's, hands held together: one or both unknown or alike)
                if np.count_nonzero(side > 0) == 1 and np.count_nonzero(side < 0) == 1:
                    sides = [side if h == "left_hand" else -side for h in HANDS]
        got = assign_tips(preds, tips, gate, sides, fo.tip_side_cost * 2 * half)
        return {h: np.asarray(tips[i], float) for h, i in zip(HANDS, got) if i is not None}

    def _check_sides(self) -> None:
        """Position constraint over time: facing the camera, the person's left hand is on the
        image's right. Hands crossed for longer than ``swap_frames`` (a crossing gesture is
        brief) mean the two were named the wrong way round: swap them."""
        lh, rh = self.hands["left_hand"], self.hands["right_hand"]
        if not (lh.active and rh.active):
            self._crossed = 0
            if not (lh.active or rh.active):
                self._pair_seen = False
            return
        margin = self._hand_half()
        crossed = lh.state.estimate[0] + margin < rh.state.estimate[0]
        fo = self.finder.options
        if crossed:
            agree = self._arms_agree(lh, rh)
            if agree > 0:
                crossed = False  # the forearms lead to their own elbows: crossed for real
            # crossed in the image and both forearms lead to the other side's elbow: the
            # trackers came out of a crossing on each other's hands (uncrossed hands named
            # the wrong way round); before, they waited swap_frames (1 s) for it
            self._cross_wrong = (getattr(self, "_cross_wrong", 0) + 1
                                 if crossed and agree <= -2 else 0)
            # one-sided: one forearm names the other side, the other forearm nothing, frame
            # after frame (cross RGB-D seed 11 frames 237-262: the right tracker lagged and
            # took the uncrossing left hand, the left its right hand, named wrong 26 frames)
            self._cross_one = self._cross_one + 1 if crossed and agree <= -1 else 0
        else:
            self._cross_wrong = 0
            self._cross_one = 0
        self._crossed = self._crossed + 1 if crossed else 0
        if lh.state.estimate[0] - margin > rh.state.estimate[0]:
            self._pair_seen = True
        limit = (self.options.swap_frames if self._pair_seen
                 else self.options.swap_unseen_frames)
        # uncrossed, but both forearms lead to the other side's elbow at arm_wrong_checks
        # checks in a row: named the wrong way round
        if not crossed and fo.arm_check_every > 0 and self._frames % fo.arm_check_every == 0:
            self._arm_wrong = (getattr(self, "_arm_wrong", 0) + 1
                               if self._arms_agree(lh, rh, floor=-2) <= -2 else 0)
        elif crossed:
            self._arm_wrong = 0
        wrong = (getattr(self, "_arm_wrong", 0) >= max(1, fo.arm_wrong_checks)
                 or (fo.cross_wrong_frames > 0
                     and getattr(self, "_cross_wrong", 0) >= fo.cross_wrong_frames)
                 or (fo.cross_one_sided_frames > 0
                     and self._cross_one >= fo.cross_one_sided_frames))
        if self._crossed >= limit or wrong:
            self._arm_wrong = 0
            self._cross_wrong = 0
            self._cross_one = 0
            lh.state, rh.state = rh.state, lh.state
            self._good = {"left_hand": self._good["right_hand"],
                          "right_hand": self._good["left_hand"]}
            self._held = {"left_hand": self._held["right_hand"],
                          "right_hand": self._held["left_hand"]}
            self._merge = {"left_hand": self._merge["right_hand"],
                           "right_hand": self._merge["left_hand"]}
            self._palm = {"left_hand": self._palm["right_hand"],
                          "right_hand": self._palm["left_hand"]}
            self._notip = {"left_hand": self._notip["right_hand"],
                           "right_hand": self._notip["left_hand"]}
            self._crossed = 0

    def _arms_agree(self, *trackers, floor: int | None = None) -> int:
        """How many more of the given hand trackers' bare forearms lead to their own side's
        elbow than to the other's (HandFinder.arm_side; 0 without forearms to see). With
        ``floor``, only whether the score is at most ``floor`` is wanted: once the trackers left
        cannot bring it down to ``floor`` (each counts -1 at most) the score so far, above it,
        is returned without looking at their forearms."""
        hb = self._face_box()
        if hb is None:
            return 0
        half, mid = self._hand_half(), hb[0] + hb[2] / 2
        arms = self.finder.arm_mask(*self._arm_inputs, hb)
        score = 0
        for k, t in enumerate(trackers):
            if floor is not None and score - (len(trackers) - k) > floor:
                return score
            if t.active:
                side = self.finder.arm_side(tuple(t.state.estimate[:2]), half, mid, arms)
                score += side if t.side == "left" else -side
        return score

    def _find_hands(self, small, skin, fg_w, index) -> None:
        missing = [h for h in HANDS if not self.hands[h].active]
        if not missing or self.skin is None:
            return
        if self._frames % self.options.find_hands_every:
            return
        hb = self._face_box()
        half = self._hand_half()
        hcx = hb[0] + hb[2] / 2
        cands = self.finder.process(skin, half, self._shoulders(), self.rng)
        self._clusters = [c.cluster.centre for c in cands]
        if self.options.hand_min_changed > 0:
            cands = [c for c in cands if self._colour_changed(c.centre, half, skin)]
        if not cands:
            return
        taken = [tuple(self.hands[h].state.estimate[:2]) for h in HANDS if self.hands[h].active]
        # a hand's last place guides its re-detection only if it was lost recently
        assign = assign_candidates([c.centre for c in cands], hcx, missing,
                                   {h: self._last_hand[h] for h in missing}, taken,
                                   min_sep=2.0 * half)
        if len(missing) == 1 and not assign \
                and self._arms_agree(self.hands[HANDS[1 - HANDS.index(missing[0])]]) <= 0:
            # the one hand tracked may carry the wrong name: the free candidate on the other
            # side of it is the missing hand's only if names are swapped (position constraint;
            # not when the tracked hand's forearm leads to its own side's elbow)
            have = HANDS[1 - HANDS.index(missing[0])]
            tx = self.hands[have].state.estimate[0]
            own = self._shoulders()["left" if have == "left_hand" else "right"]
            for j, c in enumerate(cands):
                far = all(math.hypot(c.centre[0] - t[0], c.centre[1] - t[1]) >= 2.0 * half
                          for t in taken)
                if far and abs(c.centre[0] - tx) > half and \
                        (c.centre[0] > tx) == (missing[0] == "right_hand") and \
                        not self._on_own_arm(c.centre, own,
                                             tuple(self.hands[have].state.estimate[:2]), half):
                    # the candidate is where the tracked hand should be: swap, then take it
                    self.hands[missing[0]].state = self.hands[have].state
                    self.hands[have].state = None
                    self._good[missing[0]], self._good[have] = self._good[have], None
                    self._held[missing[0]], self._held[have] = self._held[have], 0
                    self._palm[missing[0]], self._palm[have] = self._palm[have], None
                    self._last_hand[missing[0]] = self._last_hand[have]
                    assign = {have: j}
                    break
        bins = None
        for name, j in assign.items():
            if bins is None:  # the hands' reference histograms hold skin pixels only
                bins = bin_image(small, self.options.histogram, skin, index)
            c = cands[j].centre
            self._pair_seen = False  # a new hand: its name is not yet confirmed
            self.hands[name].init(bins, c, (half, half), None)
            self._last_hand[name] = c
            self._merge[name] = 0
            self._held[name] = 0
            self._palm[name] = None

    def _held_on_person(self, g) -> bool:
        """A held hand's last place ``g`` (working px: u, v, depth, width, ...) is still on
        the person: at least ``hold_min_foreground`` of its box is foreground (the person
        turned or walked away from it: no hand is reported on the room). True without a
        foreground."""
        fg = self._out_fg
        k = self.options.hold_min_foreground
        if fg is None or k <= 0:
            return True
        H, W = fg.shape
        r = max(1.0, 0.5 * float(g[3]))
        x0, x1 = int(max(0, g[0] - r)), int(min(W, g[0] + r + 1))
        y0, y1 = int(max(0, g[1] - r)), int(min(H, g[1] + r + 1))
        if x1 <= x0 or y1 <= y0:
            return False
        return float(fg[y0:y1, x0:x1].mean()) >= k

    def _on_own_arm(self, point, shoulder, hand, half: float) -> bool:
        """True when ``point`` lies on the tracked ``hand``'s own arm: within
        ``own_arm_width`` hand half-sides of the segment from its ``shoulder`` to it (its
        elbow or bare forearm, which is no other hand whatever side of it it is on)."""
        k = self.options.own_arm_width
        if k <= 0 or self.calibration.kind not in self.options.own_arm_kinds:
            return False
        p, a, b = (np.asarray(v, float) for v in (point, shoulder, hand))
        ab = b - a
        t = float(np.clip(np.dot(p - a, ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0))
        return float(np.hypot(*(p - (a + t * ab)))) <= k * half

    def _colour_changed(self, centre, half: float, skin: np.ndarray,
                        k: float | None = None) -> bool:
        """False when the skin in the hand box round ``centre`` (working pixels) is the
        learned background's colour on less than ``k`` (default ``hand_min_changed``) of its
        pixels: a skin-coloured picture that the mask holds through depth alone (stereo's
        smeared depth beside the head), not a hand that came in front of the background. True
        without a colour model (its vote abstains where nothing was learned)."""
        vote = self._color_vote
        if vote is None:
            return True
        H, W = skin.shape
        x0, x1 = int(max(0, centre[0] - half)), int(min(W, centre[0] + half + 1))
        y0, y1 = int(max(0, centre[1] - half)), int(min(H, centre[1] + half + 1))
        ys, xs = np.nonzero(skin[y0:y1, x0:x1])
        if xs.size == 0:
            return True
        vh, vw = vote.shape
        vy = np.minimum(((ys + y0 + 0.5) * vh / H).astype(np.intp), vh - 1)
        vx = np.minimum(((xs + x0 + 0.5) * vw / W).astype(np.intp), vw - 1)
        return float(vote[vy, vx].mean()) >= (self.options.hand_min_changed if k is None else k)

    def _update_status(self) -> None:
        if self.head.active:
            self.status = (Status.TRACKING if all(h.active for h in self.hands.values())
                           else Status.INITIALISING)
        elif self.status not in (Status.RECOVERING,):
            self.status = Status.NO_PERSON

    # ------------------------------------------------------------------ output
    def _outputs(self, have_depth: bool):
        inv = 1.0 / self.scale
        joints: dict[str, JointEstimate | None] = {j: None for j in JOINTS}
        targets = []
        if not self.head.active:
            return joints, ()
        hs = self.head.state
        if hs.misses > 0 and (hs.fg_share < self.options.head.min_foreground
                              or getattr(self, "_head_off", False)):
            # the head's box has left the person (no foreground in it: they walked out); until
            # the miss count declares it lost, report nothing rather than a phantom head
            return joints, ()
        o = self.options

        def obs(trk, is_head=False):
            st = trk.state
            e = st.estimate
            b = trk.box()
            u, v = e[0] * inv, e[1] * inv
            palm = None if is_head else self._palm.get(trk.name)
            if palm is not None:  # a hand: the palm's centre of its skin (tracker.hands)
                u, v = palm[0] * inv, palm[1] * inv
            if is_head:
                v += o.head_uv_offset * b[3] * inv
            conf = float(np.clip(st.score, 0.0, 1.0))
            targets.append(TargetView(
                name=trk.name, box=_box_to_full(b, inv),
                particles=np.ascontiguousarray(st.particles[:, :2] * inv),
                weights=st.weights.copy(), depth_m=st.depth))
            w_px = b[2] * inv / (o.head_box_w if is_head else 1.0)  # the head: its face's width
            return PartObservation((float(u), float(v)),
                                   st.depth if have_depth else None, conf,
                                   width_px=float(w_px))

        head = obs(self.head, True)
        parts = {h: (obs(t) if t.active else None) for h, t in self.hands.items()}
        for h, t in self.hands.items():
            g = self._good[h]
            if not t.active and g is not None:
                self._held[h] += 1  # (an active hand counts in _track_hands)
            if g is not None and 0 < self._held[h] <= o.hold_frames \
                    and self._held_on_person(g):
                parts[h] = PartObservation((g[0] * inv, g[1] * inv), g[2] if have_depth else None,
                                           float(np.clip(g[4], 0, 1)) * o.hold_confidence,
                                           width_px=g[3] * inv)
        res = self.body.process(head, parts["left_hand"], parts["right_hand"],
                                face_px=self._face_px)  # the latest detection's face
        for name, r in res.items():
            if r is None:
                continue
            uv, xyz, c = r
            joints[name] = JointEstimate(uv=(float(uv[0]), float(uv[1])),
                                         xyz=None if xyz is None else tuple(float(x) for x in xyz),
                                         confidence=float(np.clip(c, 0.0, 1.0)))
        return joints, tuple(targets)
