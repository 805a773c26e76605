"""``SyntheticSource``: rendered frames with exact ground truth, behind the common Source interface.

Per seed the studio draws a room, a person (size, skin tone, clothes), the camera(s) and the
light; the static room is ray-cast once per camera, and each frame only the people's screen
region is cast again (z-buffered against the room) and run through the sensor models. A frame is
a pure function of (scenario, seed, kind, present, frame index): seeking and re-reading give
identical images.
"""

from __future__ import annotations

import math
import time
import threading
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..calib import Calibration
from ..errors import InputError
from ..types import JOINTS, KINDS, Frame, GestureLabel, GroundTruthFrame, GroundTruthJoint
from ..sources.base import Source, SourceInfo
from .appearance import Look, sample_look
from .body import BodyDims, Skeleton, pose_skeleton
from .camera import VirtualCamera
from .geometry import ELLIPSOID, rot_x, rot_z, segments_hit_prims, transform_prims
from .render import Lighting, PersonLayer, render_people, render_people_shared
from .room import Room, build_room, render_room
from .scenarios import SCENARIOS, Plan, Stage, build_plan, check_scenario
from .sensor import ColorSensor, DepthSensor

FPS = 30.0
BOXED = ("head", "left_hand", "right_hand")
#: which primitives' pixels count as seeing a point-like joint
JOINT_GROUPS = {
    "torso": {"torso"},
    "left_shoulder": {"left_shoulder", "left_upper_arm", "torso"},
    "right_shoulder": {"right_shoulder", "right_upper_arm", "torso"},
    "left_elbow": {"left_upper_arm", "left_forearm"},
    "right_elbow": {"right_upper_arm", "right_forearm"},
    "head": {"head"},
    "left_hand": {"left_hand"},
    "right_hand": {"right_hand"},
}


@dataclass(frozen=True)
class StudioOptions:
    """Knobs of the studio that are not the scenario's."""

    exposure_target: float = 0.2  # linear mid-grey the auto exposure aims the room's median at
    shutter: float = 0.5  # exposure time as a share of the frame interval (motion blur)
    mono_jpeg_quality: tuple[int, int] = (78, 92)  # a webcam's MJPEG quality range (0, 0: none)
    blur_step_px: float = 4.0  # a hand moving more than this during the exposure adds a sub-sample
    max_subsamples: int = 5
    # a primitive whose image (and texture) moves less than this during the exposure is drawn
    # once per frame, not once per sub-frame (blur that small is lost in the lens's blur)
    still_px: float = 0.25
    # render a stereo rig's two cameras at the same time (the right one on a second thread;
    # numpy and OpenCV release the GIL while they work): the same bytes and CPU time, less wall
    # time when a second core is free
    parallel_views: bool = True
    min_visible_px: int = 3  # a head or hand with fewer visible pixels counts as occluded
    head_row_offset: float = 0.23  # the camera aims the head this share of the height above centre
    shadow_strength: float = 0.8  # share of the direct light the people's shadows take away
    shadow_step: int = 8  # pixels between the shadow rays (then interpolated and blurred)
    shadow_blur: float = 4.0  # penumbra, pixels
    depth_scale: float = 0.001

    def __post_init__(self) -> None:
        if not (0 < self.exposure_target < 1 and 0 <= self.shutter <= 1 and self.blur_step_px > 0
                and self.max_subsamples >= 1 and self.min_visible_px >= 1 and self.depth_scale > 0
                and self.still_px >= 0):
            raise ValueError("StudioOptions: a value is out of range")


class _View:
    """One camera of the rig with its room render and sensor."""

    def __init__(self, cam: VirtualCamera, R_wc: np.ndarray, t_wc: np.ndarray, room: Room) -> None:
        self.cam, self.R_wc, self.t_wc = cam, R_wc, t_wc
        self.bg_color, self.bg_z, self.bg_dropout, self.bg_direct = render_room(room, cam, R_wc, t_wc)
        fp = np.zeros((cam.ch, cam.cw), bool)
        if cam.map_x is None:
            fp[:] = True
        else:
            fp[np.clip(np.round(cam.map_y), 0, cam.ch - 1).astype(int),
               np.clip(np.round(cam.map_x), 0, cam.cw - 1).astype(int)] = True
        self.footprint = fp
        if cam.map_x is not None:
            # remap's own fixed-point form of the maps (what it converts float maps to on every
            # call: the same bytes), and a canvas-sized copy of the room that the people's region
            # is composited into in place and restored after each frame
            self.map1, self.map2 = cv2.convertMaps(cam.map_x, cam.map_y, cv2.CV_16SC2)
            self.scratch = self.bg_color.copy()
            # maps that grow along rows and down columns bound a raw box's canvas box by its edges
            self.monotone = bool((np.diff(cam.map_x, axis=1) > 0).all()
                                 and (np.diff(cam.map_y, axis=0) > 0).all())
        self.light: Lighting | None = None
        self.sensor: ColorSensor | None = None
        self.cache_key = None
        self.cache_full = self.cache_sig = self.cache_mult = None
        self.frame_buf: np.ndarray | None = None

    def prepare_shadows(self, step: int) -> None:
        """A coarse grid of the room's points, for casting the people's shadows."""
        cam = self.cam
        gu = np.arange(step // 2, cam.cw, step)
        gv = np.arange(step // 2, cam.ch, step)
        z = self.bg_z[np.ix_(gv, gu)]
        X = cam.xn[gu][None, :] * z
        Y = cam.yn[gv][:, None] * z
        self.grid_shape = (len(gv), len(gu))
        self.grid_step = step
        self.grid_P = np.stack([X, Y, z], axis=-1).reshape(-1, 3).astype(np.float32)
        self.grid_direct = self.bg_direct[np.ix_(gv, gu)].ravel()
        self.grid_D = self.grid_dd = self.grid_U = None  # from the light, on first use

    def shadow(self, prims, strength: float, blur: float):
        """The people's soft shadow on the room: (canvas box, darkening factor in [0, 1]) or None."""
        if not prims or self.light is None:
            return None
        L = self.light.light_pos.astype(np.float32)
        if self.grid_D is None:  # segments from the light to the room's grid points
            D = self.grid_P - L
            dd = np.maximum(np.einsum("ij,ij->i", D, D), np.float32(1e-9))
            self.grid_D, self.grid_dd, self.grid_U = D, dd, D / np.sqrt(dd)[:, None]
        D, dd = self.grid_D, self.grid_dd
        # bounding spheres: an ellipsoid's centre and largest radius, a capsule's middle
        ell = np.array([p.kind == ELLIPSOID for p in prims])
        E0 = np.array([p.c if e else p.a for p, e in zip(prims, ell)], np.float64)
        E1 = np.array([p.c if e else p.b for p, e in zip(prims, ell)], np.float64)
        rr = np.array([0.0 if e else p.r for p, e in zip(prims, ell)])
        if ell.any():
            rr[ell] = np.array([p.radii for p, e in zip(prims, ell) if e], np.float64).max(axis=1)
        C = 0.5 * (E0 + E1)
        R = rr + 0.5 * np.linalg.norm(E1 - E0, axis=1)
        cen = C.mean(axis=0).astype(np.float32)
        rad = float(np.max(np.linalg.norm(C - cen, axis=1) + R))
        # the segments that pass within `rad` of the people's centre: the squared distance of
        # the nearest point is |L - cen|^2 - (D . (cen - L))^2 / |D|^2
        dw = D @ (cen - L)
        sp = dw / dd
        wl = cen - L
        dist2 = np.float32(wl @ wl) - dw * sp
        cand = np.nonzero((sp > 0) & (sp < 1) & (dist2 < rad * rad) & (self.grid_direct > 0.02))[0]
        if cand.size == 0:
            return None
        Dc = D[cand]
        # which segments point into each primitive's bounding sphere (as seen from the light):
        # only those get the exact test
        W = C - L.astype(np.float64)
        dist = np.linalg.norm(W, axis=1)
        inside = dist <= R
        cos_half = np.sqrt(np.clip(1.0 - (R / np.maximum(dist, 1e-9)) ** 2, 0.0, 1.0))
        toward = ((W / np.maximum(dist, 1e-9)[:, None]).astype(np.float32) @ self.grid_U[cand].T
                  > (cos_half - 1e-4).astype(np.float32)[:, None])
        toward[inside] = True
        kk, jj = np.nonzero(toward)  # the (primitive, segment) pairs to test, all at once
        hit = np.zeros(cand.size, bool)
        hit[jj[segments_hit_prims(L, Dc[jj], kk, prims, ell)]] = True
        if not hit.any():
            return None
        gh, gw = self.grid_shape
        coarse = np.zeros(gh * gw, np.float32)
        coarse[cand[hit]] = 1.0
        coarse = coarse.reshape(gh, gw)
        rows = np.nonzero(coarse.any(axis=1))[0]
        cols = np.nonzero(coarse.any(axis=0))[0]
        st = self.grid_step
        pad = 2 + int(math.ceil(3 * blur / st))
        r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, gh)
        c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, gw)
        sub = coarse[r0:r1, c0:c1]
        u0, v0 = c0 * st, r0 * st
        u1, v1 = min(c1 * st, self.cam.cw), min(r1 * st, self.cam.ch)
        fine = cv2.resize(sub, (c1 * st - u0, r1 * st - v0), interpolation=cv2.INTER_LINEAR)
        fine = cv2.GaussianBlur(fine, (0, 0), blur)[: v1 - v0, : u1 - u0]
        fine *= np.float32(strength) * self.bg_direct[v0:v1, u0:u1]
        return (u0, v0, u1, v1), 1.0 - fine

    def prepare_color(self) -> None:
        """Blur and vignette the static room once (after the sensor exists)."""
        o = self.sensor.o
        raw = self.cam.to_raw(self.bg_color)
        bv = cv2.GaussianBlur(raw, (0, 0), o.blur_sigma) if o.blur_sigma > 0 else raw.copy()
        self.bg_bv = bv * self.sensor.vignette
        self.blur_margin = int(math.ceil(3 * o.blur_sigma)) + 1

    def prepare_depth(self, ds: DepthSensor) -> None:
        o = ds.o
        z = self.bg_z
        self.kz2_bg = (np.float32(o.noise_k) * z * z).astype(np.float32)
        self.static_bad = ds.shadow(z) | (z < o.min_range) | (z > o.max_range)
        self.thr_bg = np.where(ds.edges(z), np.float32(o.edge_hole_prob),
                               self.bg_dropout + np.float32(o.dropout_prob)).astype(np.float32)
        fb = self.cam.fx * o.projector_baseline
        self.shadow_reach = int(math.ceil(fb * (1 / o.min_range - 1 / o.max_range)))

    def raw_bbox_of_canvas(self, u0: int, v0: int, u1: int, v1: int) -> tuple[int, int, int, int] | None:
        """Raw-image box of the pixels whose canvas position falls in the canvas box."""
        cam = self.cam
        # the box's outline mapped to raw pixels bounds the raw image of its inside
        nu, nv = max((u1 - u0) // 4, 2), max((v1 - v0) // 4, 2)
        tu, tv = np.linspace(u0, u1, nu), np.linspace(v0, v1, nv)
        us = np.concatenate([tu, tu, np.full(nv, float(u0)), np.full(nv, float(u1))])
        vs = np.concatenate([np.full(nu, float(v0)), np.full(nu, float(v1)), tv, tv])
        raw = cam.canvas_to_raw(us, vs)
        x0, y0 = np.floor(raw.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(raw.max(axis=0)).astype(int) + 3
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, cam.width), min(y1, cam.height)
        if x0 >= x1 or y0 >= y1:
            return None
        return int(x0), int(y0), int(x1), int(y1)


def composite_into(patch: np.ndarray, bgz: np.ndarray, C: tuple[int, int, int, int],
                   layer: PersonLayer) -> None:
    """Paint ``layer`` into ``patch`` (the canvas rectangle ``C``) where it is nearer than the room."""
    cu0, cv0, cu1, cv1 = C
    u0, v0, u1, v1 = layer.roi
    a0, b0 = max(u0, cu0), max(v0, cv0)
    a1, b1 = min(u1, cu1), min(v1, cv1)
    if a0 >= a1 or b0 >= b1:
        return
    lz = layer.z[b0 - v0:b1 - v0, a0 - u0:a1 - u0]
    m = lz < bgz[b0 - cv0:b1 - cv0, a0 - cu0:a1 - cu0]
    # cv2.copyTo writes into the view in place (and beats a broadcast numpy mask)
    cv2.copyTo(layer.color[b0 - v0:b1 - v0, a0 - u0:a1 - u0], m.view(np.uint8),
               patch[b0 - cv0:b1 - cv0, a0 - cu0:a1 - cu0])


def _interp(ch: dict[str, np.ndarray], f: float) -> dict[str, float]:
    n = len(ch["x"])
    f = min(max(f, 0.0), n - 1.0)
    i0 = int(math.floor(f))
    i1 = min(i0 + 1, n - 1)
    w = f - i0
    out = {k: float(v[i0] * (1 - w) + v[i1] * w) for k, v in ch.items()}
    out["present"] = float(ch["present"][int(round(f))])
    return out


class SyntheticSource(Source):
    """A rendered scenario (see :data:`SCENARIOS`) seen by an ``rgbd``, ``stereo`` or ``mono`` camera.

    ``frames`` is the length (``None``: the scenario's natural length, e.g. the whole gesture
    script); ``loop`` restarts at the end; ``realtime`` paces :meth:`read` at 30 frames a second.
    """

    def __init__(self, scenario: str, kind: str = "rgbd", frames: int | None = 300, seed: int = 0,
                 present: bool = False, loop: bool = False, realtime: bool = False,
                 width: int = 640, height: int = 480, options: StudioOptions = StudioOptions()) -> None:
        check_scenario(scenario)
        if kind not in KINDS:
            raise InputError(f"unknown synthetic camera kind {kind!r}; choose one of {', '.join(KINDS)}")
        if frames is not None and int(frames) < 1:
            raise InputError(f"synthetic:{scenario}: frames must be at least 1, got {frames}")
        if width < 64 or height < 48:
            raise InputError(f"synthetic:{scenario}: the image size {width}x{height} is too small")
        self.scenario, self.kind, self.seed, self.present = scenario, kind, int(seed), bool(present)
        self.loop, self.realtime, self.o = bool(loop), bool(realtime), options
        self.width, self.height = int(width), int(height)
        sidx = SCENARIOS.index(scenario)
        world = np.random.default_rng([self.seed, sidx, 7001])
        camrng = np.random.default_rng([self.seed, 7002, KINDS.index(kind)])
        self._noise_key = [self.seed, sidx, KINDS.index(kind), int(self.present)]
        # ---- world: camera pose, the person, the room
        cam_h = float(world.uniform(1.35, 1.55))
        pitch_jitter = math.radians(world.uniform(-2.0, 2.0))
        roll = math.radians(world.uniform(-1.5, 1.5))
        self.camera_height = cam_h
        self.dims = BodyDims.sample(world)
        skin_scn = scenario == "skin"
        self.look: Look = sample_look(world, beige=skin_scn, short_sleeves=True if skin_scn else None)
        self.other_dims = BodyDims.sample(world)
        self.other_look: Look = sample_look(world)
        self.room = build_room(world, cam_h, skin=self.look.skin if skin_scn else None)
        near, far = {"calm": (1.2, 2.0), "sign": (1.3, 1.9), "gestures": (1.3, 1.9)}.get(scenario, (1.2, 2.5))
        person_z = float(world.uniform(near, far))
        person_z = min(person_z, self.room.back_z - 0.9)
        # aim the camera so that the head sits about a quarter down the image (a desk camera
        # framing the upper body), plus some per-seed jitter
        head_h = self.dims.hip_height + self.dims.spine + 0.19 * self.dims.scale
        elevation = math.atan2(head_h - cam_h, person_z)
        above_axis = math.atan(options.head_row_offset * self.height / (0.84 * self.width))
        pitch = float(np.clip(above_axis - elevation + pitch_jitter, math.radians(-8), math.radians(12)))
        self.R_cam = rot_z(roll) @ rot_x(pitch)  # world -> left/colour camera
        # ---- cameras
        intrinsics, cams = self._cameras(camrng)
        self.views = [_View(c, R_wc, t_wc, self.room) for c, R_wc, t_wc in cams]
        fx = self.views[0].cam.fx
        stage = Stage(fx=fx, width=self.width, back_z=self.room.back_z, person_z=person_z,
                      person_x=float(world.uniform(-0.15, 0.15)) * person_z)
        self.plan: Plan = build_plan(scenario, self.dims, world, stage, self.present, frames)
        self.n = self.plan.n
        # ---- light and sensors
        wb = np.array([world.uniform(0.82, 1.15), 1.0, world.uniform(0.82, 1.15)], np.float32)
        lum = np.median(self.views[0].bg_color.mean(axis=2))
        exposure = float(np.clip(options.exposure_target / max(lum, 1e-3), 0.3, 6.0))
        for k, v in enumerate(self.views):
            lp = v.R_wc @ self.room.light_pos + v.t_wc
            up = v.R_wc @ np.array([0.0, -1.0, 0.0])
            v.light = Lighting(light_pos=lp, power=self.room.light_power, ambient=self.room.ambient, up=up)
            rng_s = np.random.default_rng([self.seed, sidx, 7003 + k])
            v.sensor = ColorSensor(self.width, self.height, wb * (1 + 0.02 * k) * exposure, rng_s)
            v.prepare_color()
            v.prepare_shadows(options.shadow_step)
        lo, hi = options.mono_jpeg_quality
        self._jpeg_quality = int(camrng.integers(lo, hi + 1)) if hi > 0 else 0
        self.depth_sensor = None
        if kind == "rgbd":
            v = self.views[0]
            self.depth_sensor = DepthSensor(v.cam.fx, self.width, self.height,
                                            np.random.default_rng([self.seed, sidx, 7010]))
            v.prepare_depth(self.depth_sensor)
        self.calibration = self._calibration(intrinsics)
        query = [f"kind={kind}"] if kind != "rgbd" else []
        query += [f"seed={self.seed}"] if self.seed else []
        query += [f"frames={int(frames)}"] if frames is not None and int(frames) != 300 else []
        query += ["present=1"] if self.present else []
        spec = f"synthetic:{scenario}" + ("?" + "&".join(query) if query else "")
        desc = (f"synthetic scenario '{scenario}' ({kind}, seed {self.seed}"
                f"{', present from the start' if self.present else ''}), {self.width}x{self.height}")
        self.info = SourceInfo(spec=spec, kind=kind, description=desc, live=False,
                               frames=None if self.loop else self.n, fps=FPS)
        self._index = 0
        self._gt_cache: dict[int, GroundTruthFrame] = {}
        self._layer_cache: dict[int, tuple] = {}
        self._skel_cache: dict[float, tuple] = {}
        self._t0: float | None = None

    # ------------------------------------------------------------------ set-up
    def _cameras(self, rng: np.random.Generator):
        W, H = self.width, self.height
        s = W / 640.0
        if self.kind == "rgbd":
            fx = rng.uniform(515, 535) * s
            K = np.array([[fx, 0, (W - 1) / 2 + rng.uniform(-4, 4) * s],
                          [0, fx * rng.uniform(0.998, 1.002), (H - 1) / 2 + rng.uniform(-4, 4) * s],
                          [0, 0, 1]])
            D = np.zeros(5)
            return (K, D, None), [(VirtualCamera(K, D, W, H), self.R_cam, np.zeros(3))]
        if self.kind == "mono":
            fx = rng.uniform(560, 640) * s
            K = np.array([[fx, 0, (W - 1) / 2 + rng.uniform(-8, 8) * s],
                          [0, fx * rng.uniform(0.995, 1.005), (H - 1) / 2 + rng.uniform(-8, 8) * s],
                          [0, 0, 1]])
            D = np.array([rng.uniform(-0.12, -0.03), rng.uniform(0.0, 0.08), rng.uniform(-5e-4, 5e-4),
                          rng.uniform(-5e-4, 5e-4), 0.0])
            return (K, D, None), [(VirtualCamera(K, D, W, H), self.R_cam, np.zeros(3))]
        fx = rng.uniform(540, 600) * s
        K1 = np.array([[fx, 0, (W - 1) / 2 + rng.uniform(-8, 8) * s],
                       [0, fx * rng.uniform(0.997, 1.003), (H - 1) / 2 + rng.uniform(-8, 8) * s], [0, 0, 1]])
        fx2 = fx * rng.uniform(0.99, 1.01)
        K2 = np.array([[fx2, 0, (W - 1) / 2 + rng.uniform(-8, 8) * s],
                       [0, fx2 * rng.uniform(0.997, 1.003), (H - 1) / 2 + rng.uniform(-8, 8) * s], [0, 0, 1]])

        def dist():
            return np.array([rng.uniform(-0.25, -0.1), rng.uniform(0.02, 0.1), rng.uniform(-1e-3, 1e-3),
                             rng.uniform(-1e-3, 1e-3), 0.0])

        D1, D2 = dist(), dist()
        baseline = rng.uniform(0.06, 0.12)
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        ang = math.radians(rng.uniform(0.5, 1.5))
        R, _ = cv2.Rodrigues(axis * ang)
        C2 = np.array([baseline, rng.uniform(-0.003, 0.003), rng.uniform(-0.003, 0.003)])
        T = -R @ C2
        cam1 = VirtualCamera(K1, D1, W, H)
        cam2 = VirtualCamera(K2, D2, W, H)
        return ((K1, D1, (K2, D2, R, T)),
                [(cam1, self.R_cam, np.zeros(3)), (cam2, R @ self.R_cam, T)])

    def _calibration(self, intrinsics) -> Calibration:
        Kl, Dl, extra = intrinsics
        meta = {"synthetic": f"{self.scenario} seed {self.seed}"}
        if self.kind == "rgbd":
            return Calibration(kind="rgbd", width=self.width, height=self.height, K=_ro(Kl), D=_ro(Dl),
                               depth_scale=self.o.depth_scale, meta=meta).validate("synthetic calibration")
        if self.kind == "mono":
            return Calibration(kind="mono", width=self.width, height=self.height, K=_ro(Kl), D=_ro(Dl),
                               meta=meta).validate("synthetic calibration")
        K2, D2, R, T = extra
        return Calibration(kind="stereo", width=self.width, height=self.height, K=_ro(Kl), D=_ro(Dl),
                           K2=_ro(K2), D2=_ro(D2), R=_ro(R), T=_ro(T), meta=meta
                           ).validate("synthetic calibration")

    # ------------------------------------------------------------------ people
    def _skeletons(self, f: float) -> tuple[Skeleton | None, Skeleton | None]:
        key = float(f)
        hit = self._skel_cache.get(key)
        if hit is None:
            hit = self._skel_cache[key] = self._pose(key)
            if len(self._skel_cache) > 8:
                self._skel_cache.pop(next(iter(self._skel_cache)))
        return hit

    def _pose(self, f: float) -> tuple[Skeleton | None, Skeleton | None]:
        p = _interp(self.plan.main, f)
        main = None
        if p["present"] > 0.5:
            main = pose_skeleton(p, self.dims, self.R_cam, self.camera_height, self.look.short_sleeves, 0)
        other = None
        if self.plan.other is not None:
            q = _interp(self.plan.other, f)
            if q["present"] > 0.5:
                other = pose_skeleton(q, self.other_dims, self.R_cam, self.camera_height,
                                      self.other_look.short_sleeves, 1)
        return main, other

    def _prims(self, view: _View, k: int, skels) -> list:
        prims = []
        for s in skels:
            if s is not None:
                prims.extend(s.prims)
        if k > 0:
            Rv = view.R_wc @ self.R_cam.T
            prims = transform_prims(prims, Rv, view.t_wc)
        return prims

    def _layer(self, view: _View, k: int, skels) -> PersonLayer:
        return render_people(view.cam, self._prims(view, k, skels), {0: self.look, 1: self.other_look},
                             view.light, silhouette_parts=BOXED if k == 0 else ())

    def _layers(self, view: _View, k: int, times: list[float], sk_at: dict, f: float) -> list[PersonLayer]:
        """The people's layer at each sub-frame time; the primitives that stay still during the
        exposure (by ``still_px``) are drawn once, at the frame's own time ``f``."""
        if len(times) == 1:
            return [self._layer(view, k, sk_at[times[0]])]
        per_t = [self._prims(view, k, sk_at[t]) for t in times]
        mid = self._prims(view, k, sk_at[f]) if f not in times else per_t[times.index(f)]
        still = self._still(view, per_t[0], per_t[-1], mid) if self.o.still_px > 0 else None
        looks = {0: self.look, 1: self.other_look}
        sil = BOXED if k == 0 else ()
        if still is None or not still.any():
            return [render_people(view.cam, pr, looks, view.light, silhouette_parts=sil) for pr in per_t]
        return render_people_shared(view.cam, [p for p, st in zip(mid, still) if st],
                                    [[p for p, st in zip(pr, still) if not st] for pr in per_t],
                                    looks, view.light, silhouette_parts=sil)

    def _still(self, view: _View, a: list, b: list, mid: list) -> np.ndarray | None:
        """Which primitives move less than ``still_px`` canvas pixels between the exposure's first
        and last sub-frame (``a``, ``b``): their points (an ellipsoid's centre and axis ends, a
        capsule's ends) and, for the body-textured materials, those points carried by the body's
        texture frame. ``None`` when the lists do not match (someone enters or leaves)."""
        if not (len(a) == len(b) == len(mid)) or any(
                not (p.kind == q.kind == m.kind and p.part == q.part == m.part
                     and p.owner == q.owner == m.owner) for p, q, m in zip(a, b, mid)):
            return None
        cam = view.cam
        pa, pb, npts = [], [], []
        for p, q in zip(a, b):
            if p.kind == ELLIPSOID:
                ea = [p.c] + [p.c + p.R[:, j] * p.radii[j] for j in range(3)]
                eb = [q.c] + [q.c + q.R[:, j] * q.radii[j] for j in range(3)]
            else:
                ea, eb = [p.a, p.b], [q.a, q.b]
            if p.material in ("shirt", "skin") and p.tex_o is not None:
                # the same surface points, moved with the texture frame from a to b
                eb = eb + [q.tex_o + q.tex_R @ (p.tex_R.T @ (x - p.tex_o)) for x in ea]
                ea = ea + ea
            pa.extend(ea)
            pb.extend(eb)
            npts.append(len(ea))
        A = np.array(pa)
        B = np.array(pb)
        if (A[:, 2] <= 0.05).any() or (B[:, 2] <= 0.05).any():
            return None
        d = np.hypot(cam.fx * (A[:, 0] / A[:, 2] - B[:, 0] / B[:, 2]),
                     cam.fy * (A[:, 1] / A[:, 2] - B[:, 1] / B[:, 2]))
        ends = np.cumsum(npts)
        moved = np.maximum.reduceat(d, ends - np.asarray(npts))
        return moved < self.o.still_px

    def _subsamples(self, i: int, main: Skeleton | None) -> list[float]:
        if main is None or self.o.shutter <= 0:
            return [float(i)]
        half = 0.5 * self.o.shutter
        # image motion during the exposure, from the neighbouring frames (cached skeletons)
        a, _ = self._skeletons(float(max(i - 1, 0)))
        b, _ = self._skeletons(float(min(i + 1, self.n - 1)))
        if a is None or b is None:
            return [float(i)]
        cam = self.views[0].cam
        names = ("left_hand", "right_hand", "head")
        ua = cam.project(np.array([a.joints[k] for k in names]))
        ub = cam.project(np.array([b.joints[k] for k in names]))
        disp = float(np.max(np.hypot(*(ua - ub).T))) * self.o.shutter / 2.0
        n = int(np.clip(math.ceil(disp / self.o.blur_step_px), 1, self.o.max_subsamples))
        if n == 1:
            return [float(i)]
        return list(i - half + (np.arange(n) + 0.5) * (2 * half / n))

    # ------------------------------------------------------------------ frames
    @property
    def seekable(self) -> bool:
        return True

    def seek(self, index: int) -> None:
        if not 0 <= int(index) < self.n:
            raise InputError(f"{self.info.spec}: frame {index} is outside 0..{self.n - 1}")
        self._index = int(index)
        self._t0 = None

    def __len__(self) -> int:
        return self.n

    def read(self) -> Frame | None:
        if self._index >= self.n:
            if not self.loop:
                return None
            self._index = 0
        i = self._index
        self._index += 1
        if self.realtime:
            now = time.monotonic()
            if self._t0 is None:
                self._t0 = now - i / FPS
            wait = self._t0 + i / FPS - now
            if wait > 0:
                time.sleep(wait)
        return self.render(i)

    def render(self, i: int) -> Frame:
        """Frame ``i`` (its people's layer is kept a few frames for :meth:`ground_truth`)."""
        if not 0 <= i < self.n:
            raise InputError(f"{self.info.spec}: frame {i} is outside 0..{self.n - 1}")
        rng = np.random.default_rng(self._noise_key + [i])
        main, other = self._skeletons(float(i))
        times = self._subsamples(i, main)
        sk_at = {float(i): (main, other)}
        for t in times:
            if t not in sk_at:
                sk_at[t] = self._skeletons(t)
        gain = 1.0 if self.plan.gain is None else float(self.plan.gain[i])
        tint = None if self.plan.tint is None else np.asarray(self.plan.tint[i], np.float32)
        ramp = None if self.plan.ramp is None else float(self.plan.ramp[i])
        # the random fields in the order one view after the other would draw them (so that the
        # views can be rendered at the same time and the bytes stay the same)
        noises = []
        depth_fields = None
        for k, view in enumerate(self.views):
            noises.append(view.sensor.noise.draw(rng))
            if k == 0 and self.kind == "rgbd":
                depth_fields = (self.depth_sensor.noise.draw(rng), self.depth_sensor.uniform.draw(rng))
        jobs = [(k, view) for k, view in enumerate(self.views)]
        side: dict = {}
        thread = None
        if len(jobs) > 1 and self.o.parallel_views:
            # the right camera on a second thread for this frame only (started and joined here:
            # nothing outlives the call)
            k1, v1 = jobs.pop()

            def work() -> None:
                try:
                    side["out"] = self._view_image(v1, k1, times, sk_at, float(i), noises[k1],
                                                   gain, tint, ramp)
                except BaseException as exc:  # re-raised in the caller's thread
                    side["error"] = exc

            thread = threading.Thread(target=work, name="studio-right-view", daemon=True)
            thread.start()
        try:
            out = [self._view_image(v, k, times, sk_at, float(i), noises[k], gain, tint, ramp)
                   for k, v in jobs]
        finally:
            if thread is not None:
                thread.join()
        if thread is not None:
            if "error" in side:
                raise side["error"]
            out.append(side["out"])
        images = [img for _, img in out]
        layers = out[0][0]
        gt_layer = layers[times.index(float(i))] if float(i) in times else None
        depth = None
        if self.kind == "rgbd":
            depth = self._capture_depth(self.views[0], layers[len(layers) // 2], *depth_fields)
        if gt_layer is not None:  # the ground truth is worked out when asked for
            self._layer_cache[i] = (main, gt_layer)
            if len(self._layer_cache) > 4:
                self._layer_cache.pop(next(iter(self._layer_cache)))
        return Frame(index=i, t=i / FPS, color=images[0], depth=depth,
                     right=images[1] if self.kind == "stereo" else None)

    def _view_image(self, view: _View, k: int, times: list[float], sk_at: dict, f: float,
                    noise: np.ndarray, gain: float, tint, ramp) -> tuple[list[PersonLayer], np.ndarray]:
        """One camera's people layers and colour image (touches only this view's state)."""
        layers = self._layers(view, k, times, sk_at, f)
        img = self._capture_color(view, layers, noise, gain, tint, ramp)
        if self.kind == "mono" and self._jpeg_quality:
            # a webcam's MJPEG stream: blocky chroma and ringing at edges
            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self._jpeg_quality])
            img = cv2.imdecode(buf, cv2.IMREAD_COLOR) if ok else img
        return layers, img

    # ------------------------------------------------------------------ sensors
    def _ramp(self, ramp: float | None) -> np.ndarray | None:
        if ramp is None or abs(ramp) < 1e-3:
            return None
        x = np.linspace(-1, 1, self.width, dtype=np.float32)
        return (1 + np.float32(ramp) * x)[None, :]

    def _capture_color(self, view: _View, layers: list[PersonLayer], noise: np.ndarray,
                       gain: float, tint: np.ndarray | None, ramp: float | None) -> np.ndarray:
        """The static room's pre-blurred raw image, with only the people's region redone."""
        sen = view.sensor
        o = sen.o
        g = sen.wb * np.float32(gain * o.exposure)
        if tint is not None:
            g = g * tint
        rp = self._ramp(ramp)
        key = (tuple(np.round(g, 7)), None if rp is None else round(float(ramp), 7))
        if view.cache_key != key:
            full = view.bg_bv * g[None, None, :]
            if rp is not None:
                full *= rp[..., None]
            sig = full * np.float32(o.shot_noise)
            sig += np.float32(o.read_noise ** 2)
            cv2.sqrt(sig, sig)
            mult = np.repeat(sen.vignette, 3, axis=2) * g[None, None, :]  # vignetting x gains
            if rp is not None:
                mult *= rp[..., None]
            view.cache_key, view.cache_full, view.cache_sig = key, full, sig
            view.cache_mult = mult
        redo = None  # (rows, cols, linear signal, noise sigma) of the people's region
        rois = [ly.roi for ly in layers if ly.roi is not None]
        shadow = None
        if rois and self.o.shadow_strength > 0:
            shadow = view.shadow(layers[len(layers) // 2].prims, self.o.shadow_strength,
                                 self.o.shadow_blur)
            if shadow is not None:
                rois.append(shadow[0])
        if rois:
            u0 = min(r[0] for r in rois)
            v0 = min(r[1] for r in rois)
            u1 = max(r[2] for r in rois)
            v1 = max(r[3] for r in rois)
            cam = view.cam
            m = view.blur_margin
            # the raw pixels that see the people's canvas region (plus the blur's reach)
            if cam.map_x is None:
                R = (max(u0 - m, 0), max(v0 - m, 0), min(u1 + m, cam.width), min(v1 + m, cam.height))
            else:
                hit = view.raw_bbox_of_canvas(u0, v0, u1, v1)
                if hit is None:
                    R = None
                else:
                    R = (max(hit[0] - m, 0), max(hit[1] - m, 0), min(hit[2] + m, cam.width),
                         min(hit[3] + m, cam.height))
            if R is not None:
                ru0, rv0, ru1, rv1 = R
                if cam.map_x is None:
                    C = R
                else:
                    mx = cam.map_x[rv0:rv1, ru0:ru1]
                    my = cam.map_y[rv0:rv1, ru0:ru1]
                    if view.monotone:
                        xlo, xhi, ylo, yhi = mx[:, 0].min(), mx[:, -1].max(), my[0].min(), my[-1].max()
                    else:
                        xlo, xhi, ylo, yhi = mx.min(), mx.max(), my.min(), my.max()
                    C = (max(int(xlo) - 1, 0), max(int(ylo) - 1, 0),
                         min(int(xhi) + 3, cam.cw), min(int(yhi) + 3, cam.ch))
                cu0, cv0, cu1, cv1 = C
                bgc = view.bg_color[cv0:cv1, cu0:cu1]
                bgz = view.bg_z[cv0:cv1, cu0:cu1]
                # the patch the people are painted into: the canvas copy's region (restored
                # below), else a private copy of the room where the shadow falls
                work = None if cam.map_x is None else view.scratch[cv0:cv1, cu0:cu1]
                try:
                    own = work is not None  # is `base` private (free to paint into)?
                    base = bgc if work is None else work
                    if shadow is not None:
                        (su0, sv0, su1, sv1), fac = shadow
                        a0, b0, a1, b1 = max(su0, cu0), max(sv0, cv0), min(su1, cu1), min(sv1, cv1)
                        if a0 < a1 and b0 < b1:
                            if not own:
                                base = base.copy()
                                own = True
                            base[b0 - cv0:b1 - cv0, a0 - cu0:a1 - cu0] *= fac[b0 - sv0:b1 - sv0,
                                                                              a0 - su0:a1 - su0, None]
                    acc = None
                    for j, ly in enumerate(layers):
                        patch = base if own and j == len(layers) - 1 else base.copy()
                        if ly.roi is not None:
                            composite_into(patch, bgz, C, ly)
                        if acc is None:
                            acc = patch
                        else:
                            acc += patch
                    if len(layers) > 1:
                        acc *= np.float32(1.0 / len(layers))
                    if work is not None:
                        if acc is not work:
                            np.copyto(work, acc)
                        acc = cv2.remap(view.scratch, view.map1[rv0:rv1, ru0:ru1],
                                        view.map2[rv0:rv1, ru0:ru1], cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_REPLICATE)
                finally:
                    if work is not None:
                        np.copyto(work, bgc)
                if o.blur_sigma > 0:
                    acc = cv2.GaussianBlur(acc, (0, 0), o.blur_sigma)
                # keep the interior the blur saw completely (or the image border)
                iu0 = ru0 if ru0 == 0 else ru0 + m
                iv0 = rv0 if rv0 == 0 else rv0 + m
                iu1 = ru1 if ru1 == cam.width else ru1 - m
                iv1 = rv1 if rv1 == cam.height else rv1 - m
                if iu1 > iu0 and iv1 > iv0:
                    part = acc[iv0 - rv0:iv1 - rv0, iu0 - ru0:iu1 - ru0]
                    np.multiply(part, view.cache_mult[iv0:iv1, iu0:iu1], out=part)
                    ps = part * np.float32(o.shot_noise)
                    ps += np.float32(o.read_noise ** 2)
                    cv2.sqrt(ps, ps)
                    redo = (slice(iv0, iv1), slice(iu0, iu1), part, ps)
        if view.frame_buf is None:  # one float image per view, reused every frame
            view.frame_buf = np.empty(view.cache_sig.shape, np.float32)
        img = cv2.multiply(view.cache_sig, noise, dst=view.frame_buf)  # the room's noise, then its signal
        img += view.cache_full
        if redo is not None:  # the people's region: its own signal and noise level
            rows, cols, part, ps = redo
            out = img[rows, cols]
            np.multiply(ps, noise[rows, cols], out=out)
            out += part
        # clip at a tiny positive level rather than 0: np.power is much slower on zeros, and
        # anything below (0.5 / 255) ** 2.2 still becomes 0
        np.maximum(img, np.float32(1e-12), out=img)
        np.power(img, np.float32(1 / 2.2), out=img)  # (a little faster than cv2.pow, same bytes)
        return cv2.convertScaleAbs(img, alpha=255.0)

    def _capture_depth(self, view: _View, layer: PersonLayer, N: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Depth over the precomputed room; ``N``, ``U``: this frame's normal and uniform fields."""
        ds = self.depth_sensor
        o = ds.o
        noisy = view.kz2_bg * N
        noisy += view.bg_z
        bad = view.static_bad | (U < view.thr_bg)
        if layer.roi is not None:
            u0, v0, u1, v1 = layer.roi
            m = layer.z < view.bg_z[v0:v1, u0:u1]
            if m.any():
                r0, r1 = max(v0 - 2, 0), min(v1 + 2, self.height)
                c0, c1 = max(u0 - view.shadow_reach - 2, 0), min(u1 + 2, self.width)
                z = view.bg_z[r0:r1, c0:c1].copy()
                pm = np.zeros(z.shape, bool)
                pm[v0 - r0:v1 - r0, u0 - c0:u1 - c0] = m
                z[pm] = layer.z[m]
                n = N[r0:r1, c0:c1]
                noisy[r0:r1, c0:c1] = z + np.float32(o.noise_k) * z * z * n
                edges = ds.edges(z)
                thr = np.where(edges, np.float32(o.edge_hole_prob),
                               np.where(pm, np.float32(o.dropout_prob), view.thr_bg[r0:r1, c0:c1]))
                bad[r0:r1, c0:c1] = (ds.shadow(z) | (U[r0:r1, c0:c1] < thr) | (z < o.min_range)
                                     | (z > o.max_range))
        if o.disparity_subpixel > 0:
            # structured light measures disparity in 1/N pixel steps: depth comes in layers
            # z^2 / (f b N) apart (about 2.9e-3 z^2 m for a Kinect)
            c = np.float32(view.cam.fx * o.projector_baseline * o.disparity_subpixel)
            np.maximum(noisy, np.float32(0.05), out=noisy)
            q = np.round(c / noisy)
            np.maximum(q, np.float32(1.0), out=q)
            noisy = c / q
        noisy *= np.float32(1.0 / self.o.depth_scale)
        noisy += np.float32(0.5)
        np.clip(noisy, 0, 65535, out=noisy)
        d = noisy.astype(np.uint16)
        d[bad] = 0
        return d

    # ------------------------------------------------------------------ ground truth
    def _ground_truth(self, i: int, main: Skeleton | None, layer: PersonLayer) -> GroundTruthFrame:
        if main is None or layer.roi is None:
            return GroundTruthFrame(frame=i, person=False, joints={})
        # a person entirely outside the image (walking in or out) is not in the frame
        own = np.zeros(len(layer.prims) + 1, bool)
        own[:len(layer.prims)] = [p.owner == 0 for p in layer.prims]
        u0, v0, u1, v1 = layer.roi
        seen = int(np.count_nonzero(own[layer.pid] & self.views[0].footprint[v0:v1, u0:u1]))
        if seen < self.o.min_visible_px:
            return GroundTruthFrame(frame=i, person=False, joints={})
        cam = self.views[0].cam
        W, H = self.width, self.height
        joints = {}
        for name in JOINTS:
            xyz = main.joints[name]
            uv = cam.project(xyz[None])[0]
            inside = bool(0 <= uv[0] <= W - 1 and 0 <= uv[1] <= H - 1 and xyz[2] > 0)
            box = None
            visible = False
            if layer.roi is not None:
                u0, v0, u1, v1 = layer.roi
                mask = layer.part_mask(JOINT_GROUPS[name])
                if name in BOXED:
                    sil = layer.silhouettes.get(name)
                    vis_px = int(np.count_nonzero(mask & self.views[0].footprint[v0:v1, u0:u1]))
                    if sil is not None:
                        raw = cam.canvas_to_raw(sil[0], sil[1])
                        ok = (raw[:, 0] >= -0.5) & (raw[:, 0] < W - 0.5) & (raw[:, 1] >= -0.5) & (raw[:, 1] < H - 0.5)
                        if ok.any():
                            r = raw[ok]
                            x0, y0 = r.min(axis=0)
                            x1, y1 = r.max(axis=0)
                            box = (float(x0), float(y0), float(x1 - x0 + 1), float(y1 - y0 + 1))
                    visible = box is not None and vis_px >= self.o.min_visible_px
                elif inside:
                    cu = xyz[0] / xyz[2] * cam.fx + cam.ccx
                    cv = xyz[1] / xyz[2] * cam.fy + cam.ccy
                    iu, iv = int(round(cu)) - u0, int(round(cv)) - v0
                    win = mask[max(iv - 1, 0):iv + 2, max(iu - 1, 0):iu + 2]
                    visible = bool(win.size and win.any())
            joints[name] = GroundTruthJoint(xyz=tuple(float(x) for x in xyz),
                                            uv=(float(uv[0]), float(uv[1])),
                                            visible=bool(visible and inside) if name not in BOXED else visible,
                                            box=box)
        return GroundTruthFrame(frame=i, person=True, joints=joints)

    def ground_truth(self, i: int) -> GroundTruthFrame:
        """The exact ground truth of frame ``i`` (see docs/synthetic-studio.md)."""
        if not 0 <= i < self.n:
            raise InputError(f"{self.info.spec}: frame {i} is outside 0..{self.n - 1}")
        gt = self._gt_cache.get(i)
        if gt is None:
            hit = self._layer_cache.get(i)
            if hit is None:
                main, other = self._skeletons(float(i))
                hit = (main, self._layer(self.views[0], 0, (main, other)))
            gt = self._ground_truth(i, *hit)
            self._gt_cache[i] = gt
            if len(self._gt_cache) > 64:
                self._gt_cache.pop(next(iter(self._gt_cache)))
        return gt

    def gestures(self) -> list[GestureLabel]:
        """The scripted gestures (non-empty for the ``gestures`` scenario)."""
        return list(self.plan.labels)

    def close(self) -> None:
        self._gt_cache.clear()
        self._layer_cache.clear()


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


def render_recording(scenario: str, out: str | Path, kind: str = "rgbd", frames: int | None = 300,
                     seed: int = 0, present: bool = False, overwrite: bool = False) -> Path:
    """Render a scenario into a recording folder (with ``groundtruth.jsonl`` and ``gestures.json``)."""
    from ..recording import RecordingWriter, ThreadedRecordingWriter

    src = SyntheticSource(scenario, kind=kind, frames=frames, seed=seed, present=present)
    out = Path(out)
    meta = {"synthetic": {"scenario": scenario, "seed": int(seed), "present": bool(present),
                          "kind": kind}}
    writer = ThreadedRecordingWriter(RecordingWriter(out, kind, src.calibration, FPS,
                                                     overwrite=overwrite, extra_meta=meta))
    ok = False
    try:
        for i in range(src.n):
            frame = src.render(i)
            writer.submit(frame, src.ground_truth(i))
        labels = src.gestures()
        if labels:
            writer.write_gestures(labels)
        ok = True
    finally:
        if ok:
            writer.close()
        else:
            writer.close_quietly()
    return out
