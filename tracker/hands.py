"""Hand finding (skin clustering, section 3.4) and the hand trackers.

:class:`HandFinder` turns the face's skin model into hand candidates: skin AND foreground minus
the (enlarged) face box, the self-reducing K-means of :mod:`tracker.skin`, and per cluster the
hand point, which is the part of the blob farthest from the shoulder (with short sleeves the
forearm is skin too; the hand is at its far end). Candidates are named left/right by the
position constraints, or matched to the hands' last positions when re-detecting after a loss.

Hands move faster than the head: :func:`hand_options` has a faster, noisier motion model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .clothes import TorsoSurface, torso_surface
from .histogram import HistogramOptions
from .particles import MotionModel
from .skin import Cluster, SkinModel, SkinOptions, name_hands, reducing_kmeans
from .target import TargetOptions, TargetTracker


def hand_options(**overrides) -> TargetOptions:
    """The hands' defaults: a faster, noisier motion model than the head's."""
    base = TargetOptions(
        n_particles=120,
        motion=MotionModel(pos_noise=8.0, vel_noise=3.0, scale_noise=0.03, damping=0.9,
                           min_scale=0.5, max_scale=2.0),
        colour_lambda=20.0, sigma_depth_m=0.12, model_update=0.02, update_min_bc=0.6,
        lost_bc=0.3, lost_frames=8, min_foreground=0.2)
    return replace(base, **overrides)


class HandTracker(TargetTracker):
    def __init__(self, side: str, options: TargetOptions, hist: HistogramOptions,
                 rng: np.random.Generator) -> None:
        super().__init__(f"{side}_hand", options, hist, rng)
        self.side = side


@dataclass(frozen=True)
class HandFinderOptions:
    face_margin: float = 1.3  # the face box, scaled by this, is removed from the skin mask
    # with depth only skin at the head's depth is removed there, so the zone can be wider (a
    # tracked head box a little off the face leaves no face skin behind)
    face_margin_depth: float = 1.8
    # a skin region longer than tip_elongation hand lengths is an arm: its hand is the last
    # hand length (tip_length hand-box sides) at the end of the region's main axis that is
    # farther from the shoulder; a shorter region is a hand and its centroid the hand point
    tip_length: float = 1.2
    tip_elongation: float = 1.4
    max_points: int = 3000  # skin pixels subsampled for K-means
    # a skin-coloured pixel whose colour (clothes_bits per channel) is at least clothes_min of
    # the person's clothing and face_ratio times more common there than on the face is the
    # clothing (a beige shirt), not a hand. The clothing is the chest box below the neck
    # (chest_width face widths wide, chest_height face heights high); both colour shares are
    # learned at clothes_rate a frame (the chest's only while no hand is on it)
    face_ratio: float = 1.0
    chest_width: float = 1.6
    chest_height: float = 1.5
    # ...and the lap/trousers: a box hips_below face heights under the chest box, hips_width
    # face widths wide and chest_height high (a sitting person's desk is no foreground: skipped)
    hips_below: float = 2.0
    hips_width: float = 1.0
    clothes_rate: float = 0.05
    clothes_min: float = 0.02
    clothes_bits: int = 4
    # with depth, a pixel of the clothing's colours that is more than clothes_front_m nearer
    # than the clothing's surface (the median depth of the chest and hip boxes, learned with
    # their colours) is an arm or a hand in front of the body, not the clothing (a bare arm
    # across a beige shirt has the shirt's colours; a forearm is 6-8 cm thick); 0: off.
    # Off by default: one number for the body's surface fails a person walking in turned
    # sideways (the near side of the torso is kept as skin), and with it the studio's RGB-D
    # `skin` left hand fell from 92 to 41 % (seed 7, with reach_m); 0.08 is the tested value
    clothes_front_m: float = 0.0
    # with depth, skin farther than reach_m in 3D from the nearer shoulder is no hand of this
    # person (a standing person's legs, a second person beside): an adult's shoulder to hand
    # centre is 0.35 statures (0.6 m at 1.70 m, 0.68 m at 1.95 m), plus half a hand and the
    # shoulder's own error; the shoulders lie at the head's depth. 0: off.
    # Off by default: 0.8 is the tested value, but on stereo `skin` (seed 7) it removed the
    # person's own hands (L/R 83/64 -> 41/16 %: stereo depth and the shoulders' image points
    # from face widths are not good to a few cm); RGB-D unchanged (seeds 7, 12)
    reach_m: float = 0.0
    # the neck below the face is skin at the head's depth: this much (face heights) below the
    # chin and this wide (face widths) is removed with the face
    neck_below: float = 1.0
    neck_width: float = 1.0
    forehead: float = 0.5  # face heights above the face box removed too (forehead, hairline)
    # with depth, skin in the face/neck zone that is this much nearer than the head is a hand
    # in front of it (sign language, a hand at the chin) and is kept
    front_gap_m: float = 0.05
    # with depth, skin farther than the head by more than this is no hand of the person's (a
    # floor, a wall or furniture seen past the body: hands reach forwards, not far behind)
    behind_m: float = 0.35
    # ...and a skin region with depth for less than this share of its pixels is a gap seen
    # past the body (depth shadows between the legs, beside the arms), not a hand
    min_depth_share: float = 0.2
    # a hand is a blob, not a line: the skin mask is opened with a disc of sliver_px pixels
    # (0 or 1: off). Colours mixed at the person's outline (a blue shirt against a beige wall:
    # anti-aliasing, demosaicing, stereo's wall pixels beside the body) are skin-coloured lines
    # 1-2 px wide whatever the person's size, and their ends held a hand tracker (stereo
    # `intruder` seed 11: the right hand sat on the arm's outline for 180 frames)
    sliver_px: int = 3
    # a hand tracker farther than tip_reach hand sizes from its region's hand point (the tip
    # it is pulled to) counts as on no region's end (notip_frames later it is lost and found
    # again): on stereo `leave` (seed 7) the right hand's tracker sat mid-forearm for 70
    # frames, 1.5 hand sizes from the arm's end, while the other tracker held that end and a
    # stray skin speck within the gate kept it alive. 0: any hand point within the gate
    tip_reach: float = 1.0
    #: sliver_px and tip_reach apply to these sources only (tracker.pipeline builds the finder
    #: without them elsewhere). Measured with `bench accuracy --against` on seeds 7 and 11
    #: (docs/tracker.md, Hands, session 5): on stereo, whose foreground holds wall pixels
    #: beside the body, they gain 3.6 points of hand rate on the mean of both seeds (fast seed
    #: 11 left 0 -> 87 %, intruder seed 11); on RGB-D, whose depth cuts the person at the
    #: colour's edges, they lose 3.0 (sign seed 7 right 87 -> 57 %). With one camera they
    #: gain 3.6 points over calm, fast, cross and both seeds (fast seed 7 left 42 -> 70 %) but
    #: moved mono `cross` seed 11's head 3D error from 22 to 108 cm (not diagnosed)
    sliver_kinds: tuple[str, ...] = ("stereo", "mono")
    # the reported hand point is the palm's centre (palm_centre) of the skin region under the
    # hand's box grown palm_grow times, from the pixels at least palm_top of the thickest
    palm_point: bool = True
    # the far end of an arm's skin is found along the region from the point nearest the
    # shoulder (geodesic_from), not along its main axis
    geodesic_tip: bool = True
    #: with depth (the kinds in tip_front_kinds): an arm's skin region whose other end (along
    #: the region, :func:`arm_near_end`) is this much nearer the camera than its far end from
    #: the shoulder gives that other end. A person facing the camera holds the hand in front
    #: of the elbow; folded up with the hand by the shoulder or in front of the chest, the
    #: far end from the shoulder is the elbow (RGB-D `intruder` seed 7). 0: off
    tip_front_m: float = 0.10
    #: ... only where the shoulder does not tell the ends apart: the other end at least this
    #: share of the far end's distance from the nearer shoulder (an arm held out sideways and
    #: a little back has its hand behind the elbow, far from the shoulder: RGB-D `cross` seed
    #: 11 frames 249-267; walking past side-on, likewise)
    #: (a gate on the far end's distance from the shoulder instead, within 5.5 hand
    #: half-sides, i.e. where it could be an elbow: RGB-D +1.09 points but stereo +0.61 with
    #: `leave` seed 11 -15; both gates together: RGB-D +0.50; this one: +0.79 and +0.81)
    tip_front_ratio: float = 0.6
    tip_front_kinds: tuple[str, ...] = ("rgbd", "stereo")
    palm_grow: float = 1.5
    palm_top: float = 0.8
    # a K-means cluster's hand candidate is taken on its main connected skin region, whole
    # (when the count falls to 1 the one cluster holds every region: a hand and specks of
    # skin colour between the legs, and its far end was a speck)
    region_candidates: bool = True
    # a skin region holding both tracked hands (their predictions within two_hand_gate hand
    # half-sides of its pixels) gives a hand point at each of its arm's ends away from the
    # shoulders
    # (arm_ends) instead of one far end
    two_hand_ends: bool = True
    two_hand_gate: float = 1.0
    two_hand_branch: float = 0.7  # a hand's own branch, in hand lengths (arm_ends)
    two_hand_shoulders: bool = False  # ...and only both arms bare up to the shoulders
    #: ...and only when the two hand points lie at least this many hand lengths apart (two
    #: ends nearer than that are one hand's: fingers and thumb, or a motion-blurred hand's
    #: smear). Two touching hands' centres are a hand's width apart, 0.8 of a length; on
    #: RGB-D `gestures` seed 11 one bare arm gave both hand trackers their start 6 px (0.3
    #: lengths) apart, and the left hand's tracker held the right hand for the whole clip
    two_hand_apart: float = 0.5
    # ...and without two such ends no hand point at all (the hands are over each other; off:
    # a tracker wrongly on the other hand's arm then blinded both, cross walk-in; measured
    # over cross RGB-D/stereo seeds 7/11: mean hand 51.5 % on, 55.2 % off)
    two_hand_blind: bool = False
    # ...and with depth that region is first cut where its depth steps by more than
    # split_depth_m (an arm crossing in front of the other stands out by about its own
    # thickness, 6-10 cm; a hand's own relief is 2-3 cm): each forearm is then its own piece
    # and its hand the piece's far end from its shoulder (hands raised crossed at the face:
    # the hand behind the other's forearm was no end of the joint region; 0: off). Off by
    # default since session 7: measured at 5 cm over all ten scenarios x seeds 7/11/0 (RGB-D,
    # opencv-python-headless 4.14), it changed only `skin` seed 7 (70.0/99.6 -> 62.6/78.3 %:
    # a skin-coloured shirt is one region with both hands, and its cut pieces got hand points)
    # and `leave` seed 11's right hand (79.1 -> 81.3); `cross` unchanged on all three seeds
    split_depth_m: float = 0.0
    split_kinds: tuple[str, ...] = ("rgbd",)  # stereo's depth steps are smeared and false
    # both hand trackers this many frames on one hand (within the tracker's merge_distance):
    # the weaker is looked for again (Tracker._split_pair; 0: off)
    pair_merge_frames: int = 12
    # which arm a hand is on, from its bare forearm (arm_side): the elbow is put arm_reach
    # hand lengths (tip_length boxes) from the hand along the forearm seen 1-2 hand lengths
    # from it (half a hand plus the forearm: ~35 cm; a hand length is 1.2 boxes of 0.9 face
    # widths: 16 cm with a 15 cm face, 13 cm with the studio's 12.4 cm Haar faces); it is on
    # the person's left when more than arm_margin hand half-sides right of the face's centre
    # in the image (elbows rarely cross the body's midline; hands do)
    arm_sides: bool = True
    arm_reach: float = 2.5
    arm_margin: float = 0.5
    arm_coherence: float = 0.8  # ...from a forearm seen in one direction (arm_side)
    arm_thin: float = 0.3  # ...and a sleeve no wider (robust std across, hand lengths)
    # with depth, a sleeved forearm is the foreground more than arm_front_m in front of the
    # chest's surface (the arm_chest_quantile of the foreground's depths in the clothing's
    # chest box: the surface behind hands held there; a forearm is 6-8 cm thick); 0: skin only
    arm_front_m: float = 0.06
    arm_chest_quantile: float = 0.75
    # frames between checks of uncrossed hands' names by their forearms (both forearms
    # leading to the other side's elbow: the names are swapped); 0: never
    arm_check_every: int = 5
    arm_wrong_checks: int = 1  # ...at this many checks in a row
    # hands crossed in the image whose forearms both lead to the other side's elbow this many
    # frames in a row were named the wrong way round (they came out of a crossing on each
    # other's hands): swapped; 0: off (then only after TrackerOptions.swap_frames)
    cross_wrong_frames: int = 2
    # ...or one forearm leads to the other side's elbow and the other's is unknown (its hand
    # on the other arm's end: an elbow of the X, or the forearm hidden) for this many frames
    # in a row, never leading to its own (0: off)
    cross_one_sided_frames: int = 6
    # two hand points within reach of both trackers: each +-1 of a point's forearm evidence
    # (arm_side: its elbow on the tracker's own side or the other's) takes this many hand
    # sizes off or onto the point's distance in the trackers' joint assignment; 0: off
    tip_side_cost: float = 0.5
    # ...only for points at least this many hand half-sides apart (touching hands' forearms
    # are followed onto the other arm: studio `sign` seed 7, hands over each other at the
    # chest, both named and both wrong; on real signing 78 % of hands 4 half-sides apart are
    # named, almost none wrongly)
    tip_side_apart: float = 4.0
    # ...and only within palm_max_shift box half-sides of the tracker's estimate (the palm
    # lies 0.3-0.4 half-sides from the skin's centroid; farther is another blob's thickness)
    palm_max_shift: float = 0.6
    # occlusion by depth in the face/neck zone: the zone's surface (depth relative to the
    # head's, in template_cells columns x rows that move and scale with the face box) is
    # learned at template_rate a frame while both hands are tracked at least template_clear
    # face widths away from the zone; then a skin pixel there more than template_gap_m nearer
    # than the learned surface is a hand in front of the face, chin or neck (a hand touching
    # the chin is only 3-4 cm nearer than the face; the neck lies behind the chin). The
    # head's depth of that moment is kept as the zone's reference (a hand covering the face
    # pulls the head's own depth onto the hand)
    face_template: bool = True
    template_cells: tuple[int, int] = (8, 12)
    template_rate: float = 0.1
    template_gap_m: float = 0.025
    # the reference follows the head's depth while it changes by at most this a frame (a
    # person walking: 1.5 m/s is 5 cm a frame at 30 frames/s); a larger jump is a hand
    template_follow_m: float = 0.05
    template_open: int = 3  # px: the nearer pixels' opening (a hand is no 1-2 px sliver)
    template_quantile: float = 0.02  # of a cell's depths: its surface (the nearest, robustly)
    template_clear: float = 0.5
    # without depth the zone's skin is learned instead (its share of skin pixels in the same
    # cells, at template_rate while the zone is clear): a skin pixel in a cell that held less
    # than skin_template_max skin is a hand sticking out of the face's and neck's own shape
    # (a hand at the chin is wider than the neck), and stays; unlearned cells are removed
    skin_template: bool = True
    skin_template_max: float = 0.25
    # with depth, the clothing's colours are removed only on the torso (tracker.clothes): in
    # its column (torso_half_width face widths either side of the face's centre, from the
    # chin down) and not more than the gap nearer than its surface (a plane fitted robustly
    # to the chest rows' foreground depths, one to the rows from the hips down; the gap is
    # torso_gap_sd robust standard deviations of the surface's residuals, at least
    # torso_gap_m). A shirt of the skin's colours taught the clothing rule the hands' colours
    # too: the hands beside the body and in front of it went with it (RGB-D `skin` seed 11
    # 0.0/11.6 %). False: anywhere (the rule without depth).
    # On every chest it lost more than it gained (session 6: bench accuracy, tree of 011cd6b
    # vs dad0f05, L/R %: RGB-D `skin` seed 11 0.0/11.6 -> 96.1/91.4 and stereo `fast` seed 7
    # +9/+4, but RGB-D `intruder` seed 7 83.6/81.5 -> 56.5/61.6, `leave` seed 11 left 73.9 ->
    # 6.3, stereo seed 11 `cross` 71.4/45.0 -> 58.1/27.3, `leave` 55.6/70.9 -> 41.0/28.4): a
    # hand resting on or hanging over the torso lies on its surface (docs/tracker.md). So it
    # runs only where the chest is of the skin's colours (torso_skin_chest_only, session 8)
    torso_clothes: bool = True
    torso_half_width: float = 1.0
    torso_gap_m: float = 0.05
    torso_gap_sd: float = 2.5
    torso_points: int = 1500  # foreground pixels with depth at most, per plane
    # ...and every skin-coloured pixel on the torso's surface is removed, not only the
    # clothing's colours (a shirt of the skin's colours left specks of the face's own colours
    # on the chest, and a hand tracker sat on them)
    torso_any_colour: bool = True
    # ...when at least torso_skin_share of the chest rows' foreground in the column is of the
    # skin's colours (a shirt of the skin's colours, a bare chest); otherwise a hand resting
    # against the body or before it by less than the gap (stereo's depth spreads onto it)
    # was removed (studio seed 7: stereo `calm` left 93 -> 63 %, RGB-D `sign` 80 -> 63 %)
    torso_skin_share: float = 0.5
    #: the torso rule only where the chest is of the skin's colours (torso_skin_share); on
    #: any other chest the clothing's colours go anywhere, as with the rule off. Ten scenarios
    #: x seeds 7/11/0 against the rule off (session 8): RGB-D +2.37 points (`skin` seed 11
    #: 0.0/0.0 -> 88.4/82.0 %, seed 0 34.2/54.0 -> 92.0/63.7, seed 7 right 100 -> 67.4: a
    #: tracker on the bare shoulders during the walk-in; `intruder` seed 7 -1.7), stereo
    #: +2.04 (`skin` seeds 11/0/7 only: 6.9/3.4 -> 82.3/51.9, 39.1/29.4 -> 94.1/42.4,
    #: 86.7/81.5 -> 89.7/70.4)
    torso_skin_chest_only: bool = True

    def __post_init__(self) -> None:
        if (self.face_margin < 1 or self.face_margin_depth < 1 or self.tip_length <= 0
                or self.tip_elongation < 1
                or self.max_points < 10):
            raise ValueError("HandFinderOptions: face_margin >= 1, tip_length > 0, "
                             "tip_elongation >= 1, max_points >= 10")
        if self.chest_width <= 0 or self.chest_height <= 0 or not 0 < self.clothes_rate <= 1 \
                or self.hips_below < 0 or self.hips_width <= 0 \
                or not 0 <= self.clothes_min < 1 or not 1 <= self.clothes_bits <= 8 \
                or self.clothes_front_m < 0 or self.reach_m < 0:
            raise ValueError("HandFinderOptions: chest_width, chest_height > 0, clothes_rate "
                             "in (0, 1], clothes_front_m, reach_m >= 0")
        if self.neck_below < 0 or self.neck_width < 0 or self.forehead < 0 \
                or self.front_gap_m <= 0 \
                or self.behind_m <= 0 or not 0 <= self.min_depth_share <= 1 \
                or self.sliver_px < 0 or self.tip_reach < 0 \
                or not set(self.sliver_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ValueError("HandFinderOptions: neck_below, neck_width, sliver_px, tip_reach >= 0, "
                             "front_gap_m, behind_m > 0, sliver_kinds among 'rgbd', 'stereo', "
                             "'mono'")
        if self.palm_grow < 1 or not 0 < self.palm_top <= 1 or self.palm_max_shift <= 0:
            raise ValueError("HandFinderOptions: palm_grow >= 1, palm_top in (0, 1]")
        if self.two_hand_gate < 0 or self.two_hand_branch < 0 or self.arm_reach <= 0 \
                or self.two_hand_apart < 0 \
                or self.arm_margin < 0 or not 0 <= self.arm_coherence <= 1 \
                or self.arm_thin <= 0 \
                or self.arm_front_m < 0 or not 0 <= self.arm_chest_quantile <= 1 \
                or self.arm_check_every < 0 or self.cross_wrong_frames < 0 \
                or self.cross_one_sided_frames < 0 \
                or self.tip_side_cost < 0 or self.tip_side_apart < 0 \
                or self.split_depth_m < 0 or self.pair_merge_frames < 0 \
                or not set(self.split_kinds) <= {"rgbd", "stereo", "mono"}:
            raise ValueError("HandFinderOptions: two_hand_gate, two_hand_branch, "
                             "two_hand_apart, arm_margin, split_depth_m, pair_merge_frames, "
                             "cross_one_sided_frames >= 0, arm_reach > 0, split_kinds among "
                             "'rgbd', 'stereo', 'mono'")
        if self.tip_front_m < 0 or self.tip_front_ratio < 0 \
                or not set(self.tip_front_kinds) <= {"rgbd", "stereo"}:
            raise ValueError("HandFinderOptions: tip_front_m, tip_front_ratio >= 0, "
                             "tip_front_kinds among 'rgbd', 'stereo' (the kinds with depth)")
        if min(self.template_cells) < 1 or not 0 < self.template_rate <= 1 \
                or self.template_gap_m <= 0 or self.template_clear < 0 \
                or not 0 <= self.template_quantile <= 1 or self.template_follow_m < 0 \
                or not 0 <= self.skin_template_max <= 1:
            raise ValueError("HandFinderOptions: template_cells >= 1, template_rate in (0, 1], "
                             "template_gap_m > 0, template_clear >= 0, template_quantile, "
                             "skin_template_max in [0, 1]")
        if self.torso_half_width <= 0 or self.torso_gap_m <= 0 or self.torso_gap_sd < 0 \
                or self.torso_points < 10 or not 0 <= self.torso_skin_share <= 1:
            raise ValueError("HandFinderOptions: torso_half_width, torso_gap_m > 0, "
                             "torso_gap_sd >= 0, torso_points >= 10, torso_skin_share in [0, 1]")


@dataclass(frozen=True)
class HandCandidate:
    centre: tuple[float, float]
    cluster: Cluster


class HandFinder:
    """Skin regions -> hand points (working-resolution pixels).

    :meth:`skin_mask` combines the face's skin colours (a look-up table over quantised
    colours, built once per skin model), the foreground, the face-vs-person ratio histogram
    and removes the face box; :meth:`process` runs the self-reducing K-means on it (for
    (re)initialisation); :meth:`tips` gives, per connected skin region, its hand point, cheaply,
    every frame (the hand trackers are drawn towards it)."""

    def __init__(self, options: HandFinderOptions | None = None,
                 skin: SkinOptions | None = None) -> None:
        self.options = options or HandFinderOptions()
        self.skin = skin or SkinOptions()
        self.last_mask: np.ndarray | None = None  # the last skin mask (working resolution)
        #: the last :meth:`tips` found a skin region holding both tracked hands (crossed or
        #: touching: neither need be on a region's end)
        self.last_shared = False
        self.clothes: np.ndarray | None = None  # colour shares of the clothing...
        self.face: np.ndarray | None = None  # ...and of the face
        self._parts: list[np.ndarray | None] = [None, None]  # chest, hips
        self._parts_z: list[float | None] = [None, None]  # their surfaces' depths (m)
        self.zone_depth: np.ndarray | None = None  # (rows, cols) learned zone surface - head
        self.zone_known: np.ndarray | None = None  # (rows, cols) bool
        self.face_z: float | None = None  # the head's depth while the zone was seen clear
        self._head_z: float | None = None  # the head's depth of the last frame
        self.zone_skin: np.ndarray | None = None  # (rows, cols) learned skin share, no depth

    def reset(self) -> None:
        """Forget the person's clothing and face colours and the face zone's surface."""
        self.clothes = self.face = None
        self._parts = [None, None]
        self._parts_z = [None, None]
        self.zone_depth = self.zone_known = None
        self.face_z = self._head_z = None
        self.zone_skin = None

    def _zone_cells(self, zone: np.ndarray, box: tuple[float, float, float, float],
                    bounds: tuple[int, int, int, int] | None):
        """The zone's crop (x0, y0, x1, y1: ``bounds`` widened by the opening's margin, clipped
        to the image), its pixels (ys, xs) and each pixel's template cell of ``box``."""
        o = self.options
        cols, rows = o.template_cells
        bx0, by0, bx1, by1 = box
        H, W = zone.shape
        r = max(1, o.template_open)  # a margin: the opening near the crop's edge is unchanged
        zx0, zy0, zx1, zy1 = bounds if bounds is not None else (0, 0, W, H)
        zx0, zy0 = max(0, zx0 - r), max(0, zy0 - r)
        zx1, zy1 = min(W, zx1 + r), min(H, zy1 + r)
        ys, xs = np.nonzero(zone[zy0:zy1, zx0:zx1])
        ys, xs = ys + zy0, xs + zx0
        ix = np.clip(((xs - bx0) * cols / max(1e-6, bx1 - bx0)).astype(np.intp), 0, cols - 1)
        iy = np.clip(((ys - by0) * rows / max(1e-6, by1 - by0)).astype(np.intp), 0, rows - 1)
        return (zx0, zy0, zx1, zy1), ys, xs, iy * cols + ix

    def _open_blobs(self, out: np.ndarray, crop: tuple[int, int, int, int]) -> np.ndarray:
        """``out`` opened within ``crop`` by ``template_open`` (a hand is a blob: no slivers
        along the face's edges); a crop wholly outside the image is left as it is."""
        k = self.options.template_open
        zx0, zy0, zx1, zy1 = crop
        if k > 1 and zx1 > zx0 and zy1 > zy0:
            import cv2

            part = np.ascontiguousarray(out[zy0:zy1, zx0:zx1])
            out[zy0:zy1, zx0:zx1] = cv2.morphologyEx(part.view(np.uint8), cv2.MORPH_OPEN,
                                                     np.ones((k, k), np.uint8)).view(bool)
        return out

    def _zone_front(self, zone: np.ndarray, depth: np.ndarray, head_depth: float,
                    box: tuple[float, float, float, float], clear: bool,
                    fg: np.ndarray | None,
                    bounds: tuple[int, int, int, int] | None = None) -> tuple[np.ndarray, float]:
        """The zone's pixels nearer than the face's learned surface (a hand in front of it),
        and the reference depth used; learns the surface first when ``clear``. ``bounds`` =
        (x0, y0, x1, y1): where the zone lies (the work is done on that crop)."""
        o = self.options
        cols, rows = o.template_cells
        if self.zone_depth is None:
            self.zone_depth = np.zeros((rows, cols))
            self.zone_known = np.zeros((rows, cols), bool)
        crop, ys, xs, cell = self._zone_cells(zone, box, bounds)
        z = depth[ys, xs]
        if clear:
            ok = np.isfinite(z)
            if fg is not None:
                ok &= fg[ys, xs]
            n = np.bincount(cell[ok], minlength=rows * cols)
            if n.any():
                # each cell's nearest surface (its template_quantile): a cell on the cheek's
                # edge also holds the shoulder behind it, and a hand must be in front of both
                c, zz = cell[ok], z[ok] - head_depth
                order = np.lexsort((zz, c))
                start = np.concatenate(([0], np.cumsum(n)[:-1]))
                pick = start + np.floor(o.template_quantile * np.maximum(n - 1, 0)).astype(np.intp)
                has1 = n > 0
                mean = np.zeros(rows * cols)
                mean[has1] = zz[order][pick[has1]]
                has = has1.reshape(rows, cols)
                mean = mean.reshape(rows, cols)
                old = self.zone_known
                a = o.template_rate
                self.zone_depth = np.where(has & old, (1 - a) * self.zone_depth + a * mean,
                                           np.where(has, mean, self.zone_depth))
                self.zone_known = old | has
            self.face_z = head_depth
        elif self.face_z is not None and self._head_z is not None \
                and abs(head_depth - self._head_z) <= o.template_follow_m:
            # the person moves (walks in, leans): the reference follows the head's depth; a
            # jump is the head's box reading a hand in front of the face: not followed
            self.face_z += head_depth - self._head_z
        self._head_z = head_depth
        ref = self.face_z if self.face_z is not None else head_depth
        known = self.zone_known.reshape(-1)[cell]
        surface = np.where(known, ref + self.zone_depth.reshape(-1)[cell] - o.template_gap_m,
                           ref - o.front_gap_m)
        with np.errstate(invalid="ignore"):
            front = z < surface
        out = np.zeros_like(zone)
        out[ys[front], xs[front]] = True
        return self._open_blobs(out, crop), ref

    def _zone_stick(self, zone: np.ndarray, m: np.ndarray,
                    box: tuple[float, float, float, float], clear: bool,
                    bounds: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """(no depth) The zone's skin pixels in cells that held little skin while the zone was
        clear (a hand sticking out of the face's and neck's shape); learns the cells' skin
        shares first when ``clear``. ``bounds`` = (x0, y0, x1, y1): where the zone lies."""
        o = self.options
        cols, rows = o.template_cells
        crop, ys, xs, cell = self._zone_cells(zone, box, bounds)
        on = m[ys, xs]
        if clear:
            n = np.bincount(cell, minlength=rows * cols)
            k = np.bincount(cell[on], minlength=rows * cols)
            share = np.where(n > 0, k / np.maximum(n, 1), np.nan).reshape(rows, cols)
            a = o.template_rate
            old = self.zone_skin
            self.zone_skin = share if old is None else np.where(
                np.isfinite(old) & np.isfinite(share), (1 - a) * old + a * share,
                np.where(np.isfinite(share), share, old))
        out = np.zeros_like(zone)
        if self.zone_skin is None:
            return out
        learned = self.zone_skin.reshape(-1)[cell]
        with np.errstate(invalid="ignore"):
            stick = on & (learned < o.skin_template_max)  # NaN (never seen): removed
        out[ys[stick], xs[stick]] = True
        return self._open_blobs(out, crop)

    def _coarse(self, index: np.ndarray, bits: int) -> np.ndarray:
        cb = min(self.options.clothes_bits, bits)
        k, full = bits - cb, (1 << bits) - 1
        b, g, r = index >> (2 * bits), (index >> bits) & full, index & full
        return ((b >> k) << (2 * cb)) | ((g >> k) << cb) | (r >> k)

    def _share(self, index: np.ndarray, bits: int, box, fg) -> np.ndarray | None:
        H, W = index.shape
        x0, y0, x1, y1 = (int(max(0, min(lim, v))) for v, lim in zip(box, (W, H, W, H)))
        if x1 <= x0 or y1 <= y0:
            return None
        c = self._coarse(index[y0:y1, x0:x1], bits)
        if fg is not None:
            f = fg[y0:y1, x0:x1]
            if f.mean() < 0.3:
                return None  # mostly background: out of view or not the person
            c = c[f]
        n = 1 << (3 * min(self.options.clothes_bits, bits))
        return np.bincount(c.ravel(), minlength=n).astype(np.float64) / max(1, c.size)

    def _learn_clothes(self, index, bits, fg, head_box, hands, depth=None) -> None:
        o = self.options
        x, y, w, h = head_box
        cx, cy = x + w / 2, y + h / 2
        a = o.clothes_rate
        face = self._share(index, bits, (cx - w / 4, cy - h / 4, cx + w / 4, cy + h / 4), None)
        if face is not None:
            self.face = face if self.face is None else (1 - a) * self.face + a * face
        y0 = y + h + o.neck_below * h
        y1 = y0 + o.chest_height * h
        boxes = [(cx - o.chest_width * w / 2, y0, cx + o.chest_width * w / 2, y1),
                 (cx - o.hips_width * w / 2, y1 + o.hips_below * h, cx + o.hips_width * w / 2,
                  y1 + (o.hips_below + o.chest_height) * h)]
        for k, (x0, y0, x1, y1) in enumerate(boxes):
            if any(x0 <= hx <= x1 and y0 <= hy <= y1 for hx, hy in hands):
                continue  # a hand in front of the body is no clothing
            c = self._share(index, bits, (x0, y0, x1, y1), fg)
            if c is not None:
                old = self._parts[k]
                self._parts[k] = c if old is None else (1 - a) * old + a * c
                if depth is not None and o.clothes_front_m > 0:
                    z = _box_median(depth, (x0, y0, x1, y1), fg)
                    if z is not None:
                        oz = self._parts_z[k]
                        self._parts_z[k] = z if oz is None else (1 - a) * oz + a * z
        known = [c for c in self._parts if c is not None]
        self.clothes = np.stack(known) if known else None

    def _torso(self, depth, fg, head_box) -> TorsoSurface:
        """The torso's column and depth surface below the face box (tracker.clothes)."""
        o = self.options
        x, y, w, h = head_box
        y0 = y + h + o.neck_below * h
        # from the face zone's bottom (skin_mask's zone, with depth): the zone's own depth rule
        # judges a hand at the chin or on the neck
        top = y + h / 2 + o.face_margin_depth * h * 0.75
        return torso_surface(depth, fg, head_box, o.torso_half_width, top,
                             (y0, y0 + o.chest_height * h), o.torso_gap_m, o.torso_gap_sd,
                             o.torso_points)

    def _skin_torso(self, skin: np.ndarray, fg: np.ndarray | None, torso: TorsoSurface) -> bool:
        """Whether the torso's column (its chest rows) is mostly of the skin's colours
        (``torso_skin_share`` of its foreground): a shirt of the skin's colours or a bare
        chest."""
        H, W = skin.shape
        x0, x1 = int(max(0, torso.x0)), int(min(W, torso.x1 + 1))
        y0, y1 = int(max(0, torso.top)), int(min(H, torso.split))
        if x1 <= x0 or y1 <= y0:
            return False
        s = skin[y0:y1, x0:x1]
        if fg is not None:
            f = fg[y0:y1, x0:x1]
            return bool(f.any()) and s[f].mean() >= self.options.torso_skin_share
        return s.mean() >= self.options.torso_skin_share

    def skin_mask(self, skin_lut: np.ndarray, index: np.ndarray, foreground: np.ndarray | None,
                  head_box: tuple[float, float, float, float] | None,
                  depth: np.ndarray | None = None, head_depth: float | None = None,
                  hands: list[tuple[float, float]] = (),
                  shoulders: dict[str, tuple[float, float]] | None = None,
                  camera: tuple[float, float, float] | None = None) -> np.ndarray:
        """Skin pixels that may be a hand. The face box (scaled by ``face_margin``) and the
        neck below it are removed; with ``depth`` and the head's ``head_depth`` only the pixels
        of that zone that are not ``front_gap_m`` nearer than the head (a hand in front of the
        face stays), and skin more than ``behind_m`` behind the head is dropped; with the
        ``shoulders`` (working pixels, at the head's depth) and ``camera`` = (focal length,
        cx, cy) in working pixels, so is skin beyond ``reach_m`` (3D) of both shoulders."""
        m = skin_lut[index]
        lut_mask = m.copy() if self.options.torso_clothes and self.options.torso_any_colour \
            else m  # (the skin colours before the rules: the torso's gate)
        has_depth = depth is not None and head_depth is not None and depth.shape == m.shape
        if foreground is not None:
            m &= foreground
        pix = None  # (ys, xs) of m's pixels once listed (kept in step with m)
        if head_box is not None and self.options.face_ratio > 0:
            bits = int(round(np.log2(skin_lut.size) / 3))
            self._learn_clothes(index, bits, foreground, head_box, hands,
                                depth if has_depth else None)
            if self.clothes is not None and self.face is not None:
                clothing = np.any((self.clothes >= self.options.clothes_min)
                                  & (self.clothes > self.options.face_ratio * self.face[None]),
                                  axis=0)
                if clothing.any():
                    ys, xs = np.nonzero(m)
                    drop = clothing[self._coarse(index[ys, xs], bits)]
                    if has_depth and self.options.torso_clothes:
                        # the column alone first (no depth planes): the chest's colours
                        # decide whether the planes are fitted at all (they cost ~0.9 ms)
                        skin_chest = self.options.torso_any_colour and self._skin_torso(
                            lut_mask, foreground, self._torso(None, foreground, head_box))
                        if skin_chest:
                            drop = np.ones_like(drop)
                        if drop.any() and (skin_chest
                                           or not self.options.torso_skin_chest_only):
                            torso = self._torso(depth, foreground, head_box)
                            drop[drop] = torso.on_torso(xs[drop], ys[drop],
                                                        depth[ys[drop], xs[drop]])
                    zc = [z for z in self._parts_z if z is not None]
                    if has_depth and zc and self.options.clothes_front_m > 0:
                        # nearer than the clothing's surface: an arm or hand in front of it
                        with np.errstate(invalid="ignore"):
                            drop &= ~(depth[ys, xs] < min(zc) - self.options.clothes_front_m)
                    m[ys[drop], xs[drop]] = False
                    pix = (ys[~drop], xs[~drop])
        if head_box is not None:
            o = self.options
            x, y, w, h = head_box
            use_depth = depth is not None and head_depth is not None and depth.shape == m.shape
            k = o.face_margin_depth if use_depth else o.face_margin
            cx, cy = x + w / 2, y + h / 2
            H, W = m.shape
            zone = np.zeros_like(m)
            x0, x1 = int(max(0, cx - k * w / 2)), int(min(W, cx + k * w / 2))
            y0 = int(max(0, cy - k * h / 2 - o.forehead * h))
            y1 = int(min(H, cy + k * h * 0.75))
            zone[y0:y1, x0:x1] = True
            nx0 = int(max(0, cx - o.neck_width * w / 2))
            nx1 = int(min(W, cx + o.neck_width * w / 2))
            ny0, ny1 = int(max(0, y1)), int(max(0, min(H, cy + h / 2 + o.neck_below * h)))
            zone[ny0:ny1, nx0:nx1] = True
            # the zone is clear when both hands are tracked away from it
            gx, gy = o.template_clear * w, o.template_clear * h
            box = (cx - k * w / 2, y0, cx + k * w / 2, max(y1, ny1))
            clear = len(hands) >= 2 and all(
                not (box[0] - gx <= hx <= box[2] + gx and box[1] - gy <= hy <= box[3] + gy)
                for hx, hy in hands)
            if use_depth and o.face_template:
                front, head_depth = self._zone_front(
                    zone, depth, head_depth, box, clear, foreground,
                    (min(x0, nx0), y0, max(x1, nx1), max(y1, ny1)))
                zone &= ~front
            elif use_depth:
                with np.errstate(invalid="ignore"):
                    zone &= ~(depth < head_depth - o.front_gap_m)
            elif o.skin_template:
                zone &= ~self._zone_stick(zone, m, box, clear,
                                          (min(x0, nx0), y0, max(x1, nx1), max(y1, ny1)))
            zx0, zx1, zy1 = min(x0, nx0), max(x1, nx1), max(y1, ny1)  # the zone's extent
            m[y0:zy1, zx0:zx1] &= ~zone[y0:zy1, zx0:zx1]
            if pix is not None and has_depth:  # (the list serves the depth rules below)
                keep = ~zone[pix]
                pix = (pix[0][keep], pix[1][keep])
        if self.options.sliver_px > 1:
            m = self._no_slivers(m)
            if pix is not None:  # (the list kept in step: only the opened mask's pixels)
                keep = m[pix]
                pix = (pix[0][keep], pix[1][keep])
        if depth is not None and head_depth is not None and depth.shape == m.shape:
            # on the skin pixels only (a few % of the image), one list for all three rules
            ys, xs = pix if pix is not None else np.nonzero(m)
            z = depth[ys, xs]
            with np.errstate(invalid="ignore"):
                drop = z > head_depth + self.options.behind_m  # NaN (a hole) stays
            if self.options.reach_m > 0 and shoulders and camera is not None:
                drop |= _far_points(xs, ys, z, head_depth, shoulders, camera,
                                    self.options.reach_m)
            if drop.any():
                m[ys[drop], xs[drop]] = False
                keep = ~drop
                ys, xs, z = ys[keep], xs[keep], z[keep]
            if self.options.min_depth_share > 0 and xs.size:
                import cv2

                n, lab = cv2.connectedComponents(m.view(np.uint8), connectivity=8)
                reg = lab[ys, xs]
                total = np.bincount(reg, minlength=n)
                valid = np.bincount(reg[np.isfinite(z)], minlength=n)
                bad = valid < self.options.min_depth_share * total
                bad[0] = False
                if bad.any():
                    drop = bad[reg]
                    m[ys[drop], xs[drop]] = False
        self.last_mask = m
        return m

    def _no_slivers(self, m: np.ndarray) -> np.ndarray:
        """``m`` opened with a ``sliver_px`` disc: skin-coloured lines 1-2 px wide (colours
        mixed at the person's outline) are no hand."""
        import cv2

        k = self.options.sliver_px
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        return cv2.morphologyEx(m.view(np.uint8), cv2.MORPH_OPEN, ker).view(bool)

    def process(self, m: np.ndarray, hand_half: float,
                shoulders: dict[str, tuple[float, float]],
                rng: np.random.Generator) -> list[HandCandidate]:
        """The paper's K-means hand candidates of a skin mask (largest two regions)."""
        import cv2

        ys, xs = np.nonzero(m)
        area = (2 * hand_half) ** 2
        min_size = max(4, int(self.skin.min_cluster_frac * area))
        if len(xs) < min_size:
            return []
        _, comp = cv2.connectedComponents(m.view(np.uint8), connectivity=8)
        reg = comp[ys, xs]
        pts = np.stack([xs, ys], axis=1).astype(np.float64)
        step = 1
        if len(pts) > self.options.max_points:
            step = int(np.ceil(len(pts) / self.options.max_points))
            pts, reg = pts[::step], reg[::step]
        clusters = reducing_kmeans(pts, self.skin.k_max, rng, min_size=max(2, min_size // step),
                                   merge_factor=self.skin.merge_factor,
                                   iters=self.skin.kmeans_iters, regions=reg)
        if not self.options.region_candidates:
            return [HandCandidate(self._tip(c.points, c.centre, hand_half, shoulders), c)
                    for c in clusters[:2]]
        length = self.options.tip_length * 2 * hand_half
        two = ((lambda p: arm_ends(p, length, shoulders,
                                   min_branch=self.options.two_hand_branch,
                                   both_shoulders=self.options.two_hand_shoulders,
                                   min_apart=self.options.two_hand_apart))
               if self.options.two_hand_ends else None)
        return region_candidates(clusters, comp, min_size, 2,
                                 lambda p, c: self._tip(p, c, hand_half, shoulders), two)

    def tips(self, m: np.ndarray, hand_half: float,
             shoulders: dict[str, tuple[float, float]],
             hands: list[tuple[float, float]] = (),
             depth: np.ndarray | None = None,
             front_depth: np.ndarray | None = None) -> list[tuple[float, float]]:
        """One hand point per connected skin region big enough to be a hand; for a region
        that holds both tracked ``hands`` (their predicted points): one per piece of it
        apart in ``depth`` (:func:`depth_pieces`, the mask's metres), else two when it has
        two arm's ends away from the shoulders (:func:`arm_ends`: crossed bare forearms are
        one X of skin, and its one far end was the crossing). With ``front_depth`` (the
        mask's metres) an arm's region may give its other end instead of its far end from
        the shoulder (``tip_front_m``: a forearm folded up with the hand by the shoulder)."""
        import cv2

        area = (2 * hand_half) ** 2
        min_size = max(4, int(self.skin.min_cluster_frac * area))
        n, lab, stats, cents = cv2.connectedComponentsWithStats(m.view(np.uint8),
                                                                connectivity=8)
        out = []
        big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_size]
        length = self.options.tip_length * 2 * hand_half
        self.last_shared = False
        for i in big:
            c = (float(cents[i][0]), float(cents[i][1]))
            x, y = stats[i, cv2.CC_STAT_LEFT], stats[i, cv2.CC_STAT_TOP]
            w, h = stats[i, cv2.CC_STAT_WIDTH], stats[i, cv2.CC_STAT_HEIGHT]
            if math.hypot(w, h) <= self.options.tip_elongation * length:
                out.append(c)  # no longer than a hand: the hand itself
                continue
            yy, xx = np.nonzero(lab[y:y + h, x:x + w] == i)
            pts = np.stack([xx + x, yy + y], axis=1).astype(np.float64)
            if self.options.two_hand_ends and len(hands) >= 2 and shoulders and sum(
                    _on_region(lab, i, hp, self.options.two_hand_gate * hand_half)
                    for hp in hands) >= 2:
                self.last_shared = True
                pieces = depth_pieces(lab[y:y + h, x:x + w] == i,
                                      None if depth is None else depth[y:y + h, x:x + w],
                                      self.options.split_depth_m, min_size)
                if len(pieces) >= 2:
                    # forearms over each other at different depths: one hand point a piece
                    for q in pieces:
                        q = q + (x, y)
                        out.append(self._tip(q, tuple(q.mean(axis=0)), hand_half, shoulders))
                    continue
                ends = arm_ends(pts, length, shoulders,
                                min_branch=self.options.two_hand_branch,
                                both_shoulders=self.options.two_hand_shoulders,
                                min_apart=self.options.two_hand_apart)
                if len(ends) >= 2:
                    out.extend(ends)
                    continue
                if self.options.two_hand_blind:
                    # both hands in one region without two arm's ends (hands over each
                    # other): its one far end is neither hand; they coast on their motion
                    continue
            tip = self._tip(pts, c, hand_half, shoulders)
            if front_depth is not None and self.options.tip_front_m > 0 and shoulders and (
                    sum(_on_region(lab, i, hp, self.options.two_hand_gate * hand_half)
                        for hp in hands) < 2):
                # (not on a region holding both tracked hands: crossed forearms, whose ends'
                # depths are the two arms', not one arm's hand and elbow: stereo `cross`
                # seed 11 frames 230-250 renamed both hands)
                tip = self._front_tip(pts, c, tip, hand_half, shoulders, front_depth,
                                      lab[y:y + h, x:x + w] == i, (x, y))
            out.append(tip)
        return out

    def _front_tip(self, pts: np.ndarray, centre: tuple[float, float],
                   tip: tuple[float, float], hand_half: float,
                   shoulders: dict[str, tuple[float, float]], depth: np.ndarray,
                   region: np.ndarray, corner: tuple[int, int]) -> tuple[float, float]:
        """``tip`` (an arm region's far end from the shoulder nearer its ``centre``), or the
        region's other end when that is about as far from the shoulder (``tip_front_ratio``)
        and ``tip_front_m`` nearer the camera (each end's depth: the median over the region's
        pixels within half a hand side of its point; ``region`` the region's crop at
        ``corner`` of the mask, ``depth`` the mask's metres)."""
        o = self.options
        if depth.shape[0] < corner[1] + region.shape[0] or \
                depth.shape[1] < corner[0] + region.shape[1]:
            return tip
        length = o.tip_length * 2 * hand_half
        other = arm_near_end(pts, length, tip)
        if other is None:
            return tip
        sh = min(shoulders.values(),
                 key=lambda s: (s[0] - centre[0]) ** 2 + (s[1] - centre[1]) ** 2)
        if math.hypot(other[0] - sh[0], other[1] - sh[1]) < \
                o.tip_front_ratio * math.hypot(tip[0] - sh[0], tip[1] - sh[1]):
            return tip  # the shoulder tells the ends apart
        x0, y0 = corner
        crop = depth[y0:y0 + region.shape[0], x0:x0 + region.shape[1]]
        r = max(2, int(round(0.5 * hand_half)))

        def end_depth(p):
            u, v = int(round(p[0])) - x0, int(round(p[1])) - y0
            sl = (slice(max(0, v - r), v + r + 1), slice(max(0, u - r), u + r + 1))
            z = crop[sl][region[sl]]
            z = z[np.isfinite(z)]
            return float(np.median(z)) if z.size else math.nan

        z_tip, z_other = end_depth(tip), end_depth(other)
        if z_other < z_tip - o.tip_front_m:  # (NaN: no)
            return other
        return tip

    def palm(self, centre: tuple[float, float], half: float) -> tuple[float, float] | None:
        """The palm's centre of the last skin mask under a hand box (:func:`palm_centre`);
        ``None`` when off, without a mask or without skin there."""
        o = self.options
        if not o.palm_point or self.last_mask is None:
            return None
        p = palm_centre(self.last_mask, centre, half, o.palm_grow, o.palm_top)
        if p is None or math.hypot(p[0] - centre[0], p[1] - centre[1]) > o.palm_max_shift * half:
            return None  # the thickest skin near the box is not this hand's palm (a blob beside)
        return p

    def arm_mask(self, depth: np.ndarray | None, fg: np.ndarray | None,
                 head_box: tuple[float, float, float, float] | None) -> np.ndarray | None:
        """With depth: the foreground in front of the chest's surface (sleeved forearms held
        across the body), for :meth:`arm_side`; ``None`` without depth or a chest to see."""
        o = self.options
        if depth is None or fg is None or head_box is None or o.arm_front_m <= 0 \
                or depth.shape != fg.shape:
            return None
        x, y, w, h = head_box
        cx = x + w / 2
        y0 = y + h + o.neck_below * h
        H, W = depth.shape
        x0, x1 = int(max(0, cx - o.chest_width * w / 2)), int(min(W, cx + o.chest_width * w / 2))
        y0, y1 = int(max(0, y0)), int(min(H, y0 + o.chest_height * h))
        if x1 <= x0 or y1 <= y0:
            return None
        z = depth[y0:y1, x0:x1][fg[y0:y1, x0:x1]]
        z = z[np.isfinite(z)]
        if z.size < 0.1 * (x1 - x0) * (y1 - y0):
            return None
        chest = float(np.quantile(z, o.arm_chest_quantile))
        with np.errstate(invalid="ignore"):
            return fg & (depth < chest - o.arm_front_m)

    def arm_side(self, point: tuple[float, float], hand_half: float, midline_x: float,
                 arms: np.ndarray | None = None) -> int:
        """+1: the hand at ``point`` is on the person's left arm, -1: the right, 0: unknown
        (:func:`arm_side` on the last skin mask; if that does not tell, with the sleeved
        ``arms`` of :meth:`arm_mask` too, where the forearm must then be thin: stereo's depth
        spreads round hands held together into a blob in front of the chest)."""
        o = self.options
        if not o.arm_sides or self.last_mask is None:
            return 0
        length = o.tip_length * 2 * hand_half
        args = (length, midline_x, o.arm_reach * length, o.arm_margin * hand_half,
                o.arm_coherence)
        side = arm_side(self.last_mask, point, *args)
        if side or arms is None or arms.shape != self.last_mask.shape:
            return side
        return arm_side(self.last_mask | arms, point, *args, o.arm_thin)

    def _tip(self, points: np.ndarray, centre: tuple[float, float], hand_half: float,
             shoulders: dict[str, tuple[float, float]]) -> tuple[float, float]:
        return arm_tip(points, centre, self.options.tip_length * 2 * hand_half,
                       self.options.tip_elongation, shoulders, self.options.geodesic_tip)


def geodesic_from(points: np.ndarray, root: int,
                  limit: float = math.inf) -> np.ndarray | None:
    """Path length (8-connected steps) inside the pixel set ``points`` ((M, 2) integer x, y)
    from ``points[root]`` to every point; ``None`` when the set is not connected (a
    subsampled cluster). Grown by repeated dilations of a small crop with a 5x5 disc (2 px a
    step: half the iterations of 3x3 steps; a hand's cap is ~20 px long). With a finite
    ``limit`` the growth stops there: points farther than ``limit`` are NaN and ``None`` is
    never returned (for callers that look no farther, on a connected set)."""
    import cv2

    p = points.astype(np.intp)
    x0, y0 = p.min(axis=0)
    w, h = p.max(axis=0) - (x0, y0) + 1
    region = np.zeros((h + 2, w + 2), np.uint8)
    region[p[:, 1] - y0 + 1, p[:, 0] - x0 + 1] = 1
    dist = np.full(region.shape, -1, np.int32)
    front = np.zeros_like(region)
    front[p[root, 1] - y0 + 1, p[root, 0] - x0 + 1] = 1
    reached = front.copy()
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    step = 0
    dist[front > 0] = 0
    while True:
        step += 1
        if 2 * step > limit:
            break
        grown = cv2.dilate(reached, k) & region
        new = grown & (1 - reached)
        if not new.any():
            break
        dist[new > 0] = 2 * step
        reached = grown
    d = dist[p[:, 1] - y0 + 1, p[:, 0] - x0 + 1]
    if limit == math.inf and (d < 0).mean() > 0.1:
        return None
    return np.where(d < 0, np.nan, d.astype(np.float64))


def arm_tip(points: np.ndarray, centre: tuple[float, float], length: float, elongation: float,
            shoulders: dict[str, tuple[float, float]],
            geodesic: bool = False) -> tuple[float, float]:
    """The hand point of a skin region's (M, 2) ``points``: the region's centroid when it is
    no longer than ``elongation`` hand ``length``s along its main axis (a hand), else the
    centroid of the last hand length at the axis end farther from the nearer shoulder (a bare
    forearm ends in its hand; the hand's centre lies half a hand length from the end)."""
    if len(points) < 3 or not shoulders:
        return centre
    c = points.mean(axis=0)
    d = points - c
    cov = d.T @ d / len(points)
    _, vecs = np.linalg.eigh(cov)
    axis = vecs[:, -1]
    t = d @ axis
    lo, hi = float(t.min()), float(t.max())
    if hi - lo <= elongation * length:
        return float(c[0]), float(c[1])
    sh = min(shoulders.values(), key=lambda s: (s[0] - c[0]) ** 2 + (s[1] - c[1]) ** 2)
    if geodesic:
        # along the arm, not across: the region's point nearest the shoulder is where the
        # arm comes from; the hand is the end farthest from it along the region (an arm bent
        # with the hand at the face has its elbow farther from the shoulder than the hand)
        root = int(np.argmin(np.hypot(points[:, 0] - sh[0], points[:, 1] - sh[1])))
        g = geodesic_from(points, root)
        if g is not None:
            gmax = float(np.nanmax(g))
            with np.errstate(invalid="ignore"):
                cap = g >= gmax - length
            if gmax > elongation * length and cap.any():
                # the piece of that last hand length holding the farthest point: two ends
                # about as far (both hands of an X of bare forearms) are two pieces, and
                # their mean was the crossing, on neither hand
                cap = cap_piece(points, cap, int(np.nanargmax(g)))
                p = points[cap].mean(axis=0)
                return float(p[0]), float(p[1])
    ends = [points[int(np.argmin(t))], points[int(np.argmax(t))]]
    far = [math.hypot(e[0] - sh[0], e[1] - sh[1]) for e in ends]
    cap = t <= lo + length if far[0] > far[1] else t >= hi - length
    p = points[cap].mean(axis=0)
    return float(p[0]), float(p[1])


def arm_near_end(points: np.ndarray, length: float,
                 tip: tuple[float, float]) -> tuple[float, float] | None:
    """The other end of an arm's skin region from its hand point ``tip``: the centroid of the
    last hand ``length`` of the region's (M, 2) ``points`` farthest from ``tip`` along the
    region (geodesic, from the point nearest ``tip``); ``None`` when the region is not
    connected or holds no two hand lengths between its ends."""
    root = int(np.argmin(np.hypot(points[:, 0] - tip[0], points[:, 1] - tip[1])))
    g = geodesic_from(points, root)
    if g is None:
        return None
    gmax = float(np.nanmax(g))
    with np.errstate(invalid="ignore"):
        cap = g >= gmax - length
    if gmax <= 2 * length or not cap.any():
        return None
    cap = cap_piece(points, cap, int(np.nanargmax(g)))
    p = points[cap].mean(axis=0)
    return float(p[0]), float(p[1])


def depth_pieces(region: np.ndarray, depth: np.ndarray | None, gap: float,
                 min_size: int) -> list[np.ndarray]:
    """The pieces of the boolean ``region`` (a crop) cut where its ``depth`` (metres, NaN
    unknown, same crop) steps by more than ``gap`` between 4-neighbours: the farther pixel of
    each such pair is dropped, so an arm seen behind the other is parted from it. Each piece
    of at least ``min_size`` pixels as (M, 2) integer x, y crop points, largest first; ``[]``
    when the region is not cut into two such pieces (one depth, no depth, ``gap`` 0)."""
    import cv2

    if depth is None or gap <= 0 or depth.shape != region.shape:
        return []
    z = np.where(region, depth, np.nan)
    far = np.zeros(region.shape, bool)
    with np.errstate(invalid="ignore"):
        dx = z[:, 1:] - z[:, :-1]  # > gap: the right pixel is the farther
        dy = z[1:, :] - z[:-1, :]
        far[:, 1:] |= dx > gap
        far[:, :-1] |= dx < -gap
        far[1:, :] |= dy > gap
        far[:-1, :] |= dy < -gap
    if not far.any():
        return []
    keep = (region & ~far).view(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(keep, connectivity=4)
    big = [k for k in range(1, n) if stats[k, cv2.CC_STAT_AREA] >= min_size]
    if len(big) < 2:
        return []
    big.sort(key=lambda k: -stats[k, cv2.CC_STAT_AREA])
    out = []
    for k in big:
        yy, xx = np.nonzero(lab == k)
        out.append(np.stack([xx, yy], axis=1).astype(np.float64))
    return out


def cap_pieces(points: np.ndarray, cap: np.ndarray) -> list[np.ndarray]:
    """The 8-connected pieces of the pixels ``points[cap]`` ((M, 2) integer x, y; ``cap`` a
    boolean mask over them), each as a boolean mask over ``points``, largest first."""
    import cv2

    idx = np.flatnonzero(cap)
    if idx.size == 0:
        return []
    q = points[idx].astype(np.intp)
    x0, y0 = q.min(axis=0)
    w, h = q.max(axis=0) - (x0, y0) + 1
    img = np.zeros((h, w), np.uint8)
    img[q[:, 1] - y0, q[:, 0] - x0] = 1
    n, lab = cv2.connectedComponents(img, connectivity=8)
    lab = lab[q[:, 1] - y0, q[:, 0] - x0]
    sizes = np.bincount(lab, minlength=n)
    out = []
    for k in sorted(range(1, n), key=lambda k: -sizes[k]):
        piece = np.zeros(len(points), bool)
        piece[idx[lab == k]] = True
        out.append(piece)
    return out


def cap_piece(points: np.ndarray, cap: np.ndarray, seed: int) -> np.ndarray:
    """The piece of :func:`cap_pieces` that holds ``points[seed]`` (``cap`` if none does)."""
    for piece in cap_pieces(points, cap):
        if piece[seed]:
            return piece
    return cap


def _box_median(depth: np.ndarray, box, fg: np.ndarray | None) -> float | None:
    """Median finite depth of the (foreground) pixels in ``box`` = (x0, y0, x1, y1)."""
    H, W = depth.shape
    x0, y0, x1, y1 = (int(max(0, min(lim, v))) for v, lim in zip(box, (W, H, W, H)))
    if x1 <= x0 or y1 <= y0:
        return None
    z = depth[y0:y1, x0:x1]
    if fg is not None:
        z = z[fg[y0:y1, x0:x1]]
    z = z[np.isfinite(z)]
    return float(np.median(z)) if z.size else None


def beyond_reach(m: np.ndarray, depth: np.ndarray, head_depth: float,
                 shoulders: dict[str, tuple[float, float]],
                 camera: tuple[float, float, float], reach_m: float) -> np.ndarray:
    """The pixels of mask ``m`` whose 3D point (``depth``, pinhole ``camera`` = (f, cx, cy))
    lies farther than ``reach_m`` from every shoulder (image points at ``head_depth``). A pixel
    without depth is kept (the mask's depth-share rule judges its region)."""
    out = np.zeros_like(m)
    ys, xs = np.nonzero(m)
    far = _far_points(xs, ys, depth[ys, xs], head_depth, shoulders, camera, reach_m)
    out[ys[far], xs[far]] = True
    return out


def _far_points(xs: np.ndarray, ys: np.ndarray, z: np.ndarray, head_depth: float,
                shoulders: dict[str, tuple[float, float]], camera: tuple[float, float, float],
                reach_m: float) -> np.ndarray:
    """:func:`beyond_reach` for pixels given as coordinate lists with their depths ``z``."""
    f, cx, cy = camera
    if xs.size == 0 or not shoulders:
        return np.zeros(xs.shape, bool)
    X, Y = (xs - cx) * z / f, (ys - cy) * z / f
    best = np.full(xs.shape, np.inf)
    for su, sv in shoulders.values():
        sx, sy = (su - cx) * head_depth / f, (sv - cy) * head_depth / f
        best = np.minimum(best, (X - sx) ** 2 + (Y - sy) ** 2 + (z - head_depth) ** 2)
    with np.errstate(invalid="ignore"):
        return best > reach_m * reach_m  # NaN (no depth): False


#: what cv2.distanceTransform gives where no zero pixel exists at all (FLT_MAX)
_NO_EDGE = 1e30

def palm_centre(mask: np.ndarray, centre: tuple[float, float], half: float,
                grow: float = 1.5, top: float = 0.8,
                min_pixels: int = 4) -> tuple[float, float] | None:
    """The palm's centre of the skin under a hand box (working pixels), or ``None``.

    In the box ``centre`` +- ``grow * half``, the connected skin region of ``mask`` that
    covers most of the box's core is taken; its palm is its thickest part: the pixels whose
    distance to the region's edge (a distance transform) is at least ``top`` times the
    largest, averaged. Fingers and the wrist are thinner than the palm, so this is the hand's
    centre, where the skin's centroid lies towards the fingertips (the studio measured the
    tracked point 7-8 px along the forearm past the true centre at 640 px)."""
    import cv2

    H, W = mask.shape
    r = grow * half
    x0, x1 = int(max(0, math.floor(centre[0] - r))), int(min(W, math.ceil(centre[0] + r) + 1))
    y0, y1 = int(max(0, math.floor(centre[1] - r))), int(min(H, math.ceil(centre[1] + r) + 1))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    crop = np.ascontiguousarray(mask[y0:y1, x0:x1]).view(np.uint8)
    n, lab = cv2.connectedComponents(crop, connectivity=8)
    if n < 2:
        return None
    # the region that covers most of the box's core (the hand the box is on)
    cx0, cx1 = int(max(0, centre[0] - half / 2 - x0)), int(max(0, centre[0] + half / 2 - x0 + 1))
    cy0, cy1 = int(max(0, centre[1] - half / 2 - y0)), int(max(0, centre[1] + half / 2 - y0 + 1))
    core = lab[cy0:cy1, cx0:cx1]
    ids = core[core > 0]
    if ids.size < min_pixels:
        return None
    region = lab == int(np.bincount(ids).argmax())
    # (OpenCV counts no pixel outside the image as an edge: a hand cut by the crop is not thin)
    dist = cv2.distanceTransform(region.view(np.uint8), cv2.DIST_L2, 5)
    dmax = float(dist.max())
    if not dmax < _NO_EDGE:  # no pixel of the crop is off the region: no thickest point
        return None
    ym, xm = np.unravel_index(int(np.argmax(dist)), dist.shape)
    ys, xs = np.nonzero(dist >= top * dmax)
    # only the plateau around the thickest point (within its own radius): two thick parts
    # (a palm and a fist of skin-coloured clothing) do not average to a point between them
    near = np.hypot(xs - xm, ys - ym) <= dmax
    ys, xs = ys[near], xs[near]
    w = dist[ys, xs]
    return (float(x0 + np.sum(xs * w) / w.sum()), float(y0 + np.sum(ys * w) / w.sum()))


def _on_region(labels: np.ndarray, i: int, point: tuple[float, float], r: float) -> bool:
    """True when region ``i`` of the label image has a pixel within ``r`` (a square) of
    ``point``."""
    H, W = labels.shape
    x0, x1 = int(max(0, point[0] - r)), int(min(W, point[0] + r + 1))
    y0, y1 = int(max(0, point[1] - r)), int(min(H, point[1] + r + 1))
    return x1 > x0 and y1 > y0 and bool((labels[y0:y1, x0:x1] == i).any())


def arm_ends(points: np.ndarray, length: float, shoulders: dict[str, tuple[float, float]],
             max_ends: int = 6, min_branch: float = 0.7, attach: float = 1.5,
             both_shoulders: bool = False,
             min_apart: float = 0.0) -> list[tuple[float, float]]:
    """The two hands of a skin region made of both bare arms ((M, 2) integer ``points``),
    or ``[]``.

    The region's ends are found by farthest-point sampling of the path length inside it
    (:func:`geodesic_from`) from its point nearest a shoulder: each next end is the point
    farthest from all ends so far, while that is at least ``length`` (a hand length). Ends
    within ``attach * length`` of a shoulder are where an arm comes from (a shoulder's
    estimate is a few cm off; bare upper arms end there); with ``both_shoulders`` the region
    must have one at each shoulder (both arms bare up to the shoulders). The hands are the two
    other ends with the longest own branches (how far along the region an end is from where
    its path parts from the others', the tree's Gromov product), each at least ``min_branch
    * length`` (an elbow's corner of an X is a short bump), each with its hand point: the
    centroid of the region within ``length`` of the end along the region. ``[]`` without two,
    or when the two hand points lie less than ``min_apart * length`` apart (one hand's ends).
    Known limit: measured on synthetic arms, a hand beyond the crossing has a branch of only
    0.7-1.3 hand lengths, and the corner of an arm folded to the chin 1.1-1.5, so one folded
    arm can give a "pair" (its hand and its elbow) unless ``both_shoulders``; the callers only
    ask when both tracked hands are at the region."""
    if len(points) < 3 or len(shoulders) < 2:
        return []
    sh = np.asarray(list(shoulders.values()), float)
    d_all = np.hypot(points[:, None, 0] - sh[None, :, 0], points[:, None, 1] - sh[None, :, 1])
    d_sh = d_all.min(axis=1)
    root = int(np.argmin(d_sh))
    g = geodesic_from(points, root)
    if g is None:
        return []
    dist = np.where(np.isnan(g), -1.0, g)
    ends, caps = [root], [g]
    while len(ends) < max_ends:
        j = int(np.argmax(dist))
        if dist[j] < length:
            break
        gj = geodesic_from(points, j)
        if gj is None:
            break
        ends.append(j)
        caps.append(gj)
        dist = np.fmin(dist, np.where(np.isnan(gj), np.inf, gj))
    attached = [k for k in range(len(ends)) if d_sh[ends[k]] < attach * length]
    if both_shoulders and len({int(np.argmin(d_all[ends[k]])) for k in attached}) < 2:
        return []  # not both arms up to their shoulders
    D = np.array([[caps[i][ends[j]] for j in range(len(ends))] for i in range(len(ends))])
    D = np.where(np.isnan(D), np.inf, D)

    def branch(k: int) -> float:
        others = [j for j in range(1, len(ends)) if j != k]
        b = [(D[k, 0] + D[k, j] - D[j, 0]) / 2 for j in others]
        return float(min(b)) if b else float(D[k, 0])

    free = [(branch(k), k) for k in range(1, len(ends)) if k not in attached]
    hands = [k for b, k in sorted(free, reverse=True)[:2] if b >= min_branch * length]
    if len(hands) < 2:
        return []
    out = []
    for k in hands:
        cap = caps[k] <= length
        p = points[cap].mean(axis=0)
        out.append((float(p[0]), float(p[1])))
    if math.dist(out[0], out[1]) < min_apart * length:
        return []
    return out


def arm_side(mask: np.ndarray, point: tuple[float, float], length: float, midline_x: float,
             reach: float, margin: float, coherence: float = 0.8,
             thin: float = math.inf) -> int:
    """Which arm the hand at ``point`` (working pixels) is on, from its bare forearm in the
    skin ``mask``: +1 the person's left (its elbow is on the image's right of ``midline_x``
    by more than ``margin``), -1 the right, 0 unknown.

    The hand's skin region is followed from the point (:func:`geodesic_from`); the forearm
    is its part 1-2 hand ``length``s along the region from the hand, and the elbow is put
    ``reach`` from the hand in the forearm's direction; unknown unless that part lies in one
    direction (its mean offset from the hand at least ``coherence`` of its points' mean
    distance: hands touching at the midline have both forearms there) and is thin (its robust
    spread across that direction at most ``thin`` hand lengths: a forearm, not a blob). Hands
    cross the
    body's midline (arms crossed, signing); elbows hardly do, so this names a crossed hand
    where its image side does not. Unknown without a forearm of skin (long sleeves) or with
    the point off skin. Real signing hand positions (RWTH-BOSTON-104) with arms put on them:
    0-3 % of crossed hands named wrong, 38 % named, 78 % of those apart by 4 half-sides."""
    import cv2

    H, W = mask.shape
    r = int(math.ceil(2.5 * length))
    px, py = int(round(point[0])), int(round(point[1]))
    x0, x1, y0, y1 = max(0, px - r), min(W, px + r + 1), max(0, py - r), min(H, py + r + 1)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return 0
    crop = np.ascontiguousarray(mask[y0:y1, x0:x1]).view(np.uint8)
    n, lab = cv2.connectedComponents(crop, connectivity=8)
    if n < 2:
        return 0
    ys, xs = np.nonzero(lab)
    d = np.hypot(xs + x0 - point[0], ys + y0 - point[1])
    k = int(np.argmin(d))
    if d[k] > length / 2:
        return 0  # the hand's point is not on skin
    sel = lab[ys, xs] == lab[ys[k], xs[k]]
    pts = np.stack([xs[sel] + x0, ys[sel] + y0], axis=1)
    root = int(np.argmin(np.hypot(pts[:, 0] - point[0], pts[:, 1] - point[1])))
    # (one 8-connected piece: every point is reached; none farther than 2 lengths is used)
    g = geodesic_from(pts, root, limit=2 * length)
    if g is None:
        return 0
    with np.errstate(invalid="ignore"):
        fore = (g >= length) & (g <= 2 * length)
    if np.count_nonzero(fore) < length:  # less than a one-pixel line of a hand's length
        return 0
    v = pts[fore] - np.asarray(point, float)
    f = v.mean(axis=0)
    nf = float(np.hypot(f[0], f[1]))
    if nf < length / 2 or nf < coherence * float(np.mean(np.hypot(v[:, 0], v[:, 1]))):
        return 0  # no forearm in one direction (the other hand's arm is there too)
    across = (v @ np.array([-f[1], f[0]])) / nf
    # robust spread (MAD): the other arm crossing this forearm is a few outliers, a blob not
    if 1.4826 * float(np.median(np.abs(across - np.median(across)))) > thin * length:
        return 0  # a blob, not a forearm (stereo's depth spread round hands held together)
    ex = point[0] + f[0] / nf * reach
    return 1 if ex > midline_x + margin else -1 if ex < midline_x - margin else 0


def region_candidates(clusters: list[Cluster], labels: np.ndarray, min_size: int, n: int,
                      tip, two=None) -> list[HandCandidate]:
    """Up to ``n`` hand candidates, one per connected skin region, from K-means ``clusters``
    (largest first; their points are pixels of the label image ``labels``).

    Each cluster stands for the connected region (``labels``, the label image) most of its
    points lie in; the candidate is ``tip(region_points, region_centroid)`` of that region's
    full pixel set, so that stray specks a cluster took along (at K = 1 the cluster holds every
    region) neither move its centre nor become its far end. Regions under ``min_size`` pixels
    are no hand; a region is taken once. ``two(region_points)``, if given, may find two hands
    in one region (:func:`arm_ends`: crossed bare arms): each is then a candidate."""
    out: list[HandCandidate] = []
    seen: set[int] = set()
    for c in clusters:
        if len(out) >= n:
            break
        q = c.points.astype(np.intp)
        regs = labels[q[:, 1], q[:, 0]]
        regs = regs[regs > 0]
        if regs.size == 0:
            continue
        r = int(np.bincount(regs).argmax())
        if r in seen:
            continue
        seen.add(r)
        ys, xs = np.nonzero(labels == r)
        if len(xs) < min_size:
            continue
        p = np.stack([xs, ys], axis=1).astype(np.float64)
        centre = p.mean(axis=0)
        radius = float(np.sqrt(np.mean(np.sum((p - centre) ** 2, axis=1))))
        cl = Cluster((float(centre[0]), float(centre[1])), len(p), radius, p)
        pair = two(p) if two is not None else []
        if len(pair) >= 2:
            out.extend(HandCandidate(e, cl) for e in pair[:max(1, n - len(out))])
        else:
            out.append(HandCandidate(tip(p, cl.centre), cl))
    return out


def assign_candidates(cands: list[tuple[float, float]], head_x: float,
                      missing: list[str], last: dict[str, tuple[float, float] | None],
                      taken: list[tuple[float, float]], min_sep: float) -> dict[str, int]:
    """Which candidate each missing hand takes.

    Candidates within ``min_sep`` of a hand still tracked (``taken``) are ignored. A hand with
    a recent position takes the nearest candidate; the others are named by position
    constraints (person's left = image right).
    """
    free = [i for i, c in enumerate(cands)
            if all(np.hypot(c[0] - t[0], c[1] - t[1]) >= min_sep for t in taken)]
    if not free or not missing:
        return {}
    out: dict[str, int] = {}
    guided = [h for h in missing if last.get(h) is not None]
    for h in guided:
        lp = last[h]
        if not free:
            break
        j = min(free, key=lambda i: np.hypot(cands[i][0] - lp[0], cands[i][1] - lp[1]))
        out[h] = j
        free.remove(j)
    rest = [h for h in missing if h not in out]
    if rest and free:
        named = name_hands([cands[i] for i in free], head_x)
        for h in rest:
            if h in named:
                out[h] = free[named[h]]
        if len(rest) == 1 and rest[0] not in out and len(free) >= 1:
            # a single remaining hand: take the free candidate on its side of the head, if any
            side_ok = [i for i in free if (cands[i][0] >= head_x) == (rest[0] == "left_hand")]
            if side_ok:
                out[rest[0]] = side_ok[0]
    return out
