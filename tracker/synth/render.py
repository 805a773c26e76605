"""Ray-cast people into a camera's ideal canvas with a z-buffer, shade and texture them.

Only the pixels inside each primitive's projected bounding box are cast, so a frame costs the
person's screen area rather than the whole image. The result is a :class:`PersonLayer`: the
region of interest, its linear colour, depth (``inf`` off the person), the index of the winning
primitive, and per-part silhouettes (for ground-truth boxes and visibility).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .appearance import Look
from .camera import VirtualCamera
from .geometry import (ELLIPSOID, INF, Prim, capsule_normals, cast_capsule,
                       cast_ellipsoid, clip_box, ellipsoid_local, ellipsoid_normals, sphere_bbox)


@dataclass(frozen=True)
class Lighting:
    """The light on the people, in this camera's frame."""

    light_pos: np.ndarray
    power: float
    ambient: float
    up: np.ndarray  # unit vector pointing up (against gravity)
    specular: float = 0.06


@dataclass
class PersonLayer:
    roi: tuple[int, int, int, int] | None  # u0, v0, u1, v1 in canvas pixels (exclusive ends)
    color: np.ndarray | None = None  # (h,w,3) linear
    z: np.ndarray | None = None  # (h,w) float32, inf where no person
    pid: np.ndarray | None = None  # (h,w) int16 primitive index, -1 = none
    prims: list[Prim] = field(default_factory=list)
    silhouettes: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # canvas u, v

    def part_mask(self, parts: set[str], owner: int = 0) -> np.ndarray:
        lut = np.zeros(len(self.prims) + 1, bool)
        for k, p in enumerate(self.prims):
            if p.part in parts and p.owner == owner:
                lut[k] = True
        return lut[self.pid]  # pid -1 indexes the last (False) entry


def _pattern(look: Look, prim: Prim, pts: np.ndarray) -> np.ndarray:
    """Cloth albedo (N,3) at camera-frame points, in the body's texture frame."""
    if prim.tex_o is not None:
        loc = (pts - prim.tex_o) @ prim.tex_R
    else:
        loc = pts
    n = look.cloth_noise.shape[0]
    i = (loc[:, 1] * (n / 0.6)).astype(np.int32) % n
    j = ((loc[:, 0] + 0.4 * loc[:, 2]) * (n / 0.6)).astype(np.int32) % n
    folds = look.cloth_noise[i, j]
    if look.pattern == "plain":
        return look.shirt[None, :] * folds[:, None]
    base = np.broadcast_to(look.shirt, pts.shape).copy()
    if look.pattern == "stripes":
        band = ((loc[:, 1] / 0.035).astype(np.int32) % 2) == 0
        base[band] = look.shirt2
    elif look.pattern == "check":
        band = (((loc[:, 1] / 0.05).astype(np.int32) + (loc[:, 0] / 0.05).astype(np.int32)) % 2) == 0
        base[band] = 0.5 * (look.shirt + look.shirt2)
    return base * folds[:, None]


def _albedo(look: Look, prim: Prim, pts: np.ndarray, q: np.ndarray | None) -> np.ndarray:
    m = prim.material
    if m == "face":
        tex = look.face
        h, w = tex.shape[:2]
        col = np.clip(((q[:, 0] + 1) * 0.5 * (w - 1) + 0.5).astype(np.int32), 0, w - 1)
        row = np.clip(((q[:, 1] + 1) * 0.5 * (h - 1) + 0.5).astype(np.int32), 0, h - 1)
        front = tex[row, col]
        wf = np.clip((0.12 - q[:, 2]) / 0.3, 0.0, 1.0)[:, None]
        n = look.cloth_noise.shape[0]
        hn = look.cloth_noise[(row * 3) % n, (col * 3) % n][:, None]
        back = look.hair[None, :] * (0.7 + 0.6 * (hn - 1.0) + 0.3)
        return (wf * front + (1 - wf) * back).astype(np.float32)
    if m == "skin":
        n = look.cloth_noise.shape[0]
        loc = pts if prim.tex_o is None else (pts - prim.tex_o) @ prim.tex_R
        i = (loc[:, 1] * (n / 0.25)).astype(np.int32) % n
        j = (loc[:, 0] * (n / 0.25)).astype(np.int32) % n
        v = 1.0 + 0.35 * (look.cloth_noise[i, j] - 1.0)
        return (look.skin[None, :] * v[:, None]).astype(np.float32)
    if m == "pants":
        n = look.cloth_noise.shape[0]
        i = (pts[:, 1] * (n / 0.5)).astype(np.int32) % n
        return (look.pants[None, :] * look.cloth_noise[i, i][:, None]).astype(np.float32)
    if m == "hair":
        return np.broadcast_to(look.hair, pts.shape).astype(np.float32)
    return _pattern(look, prim, pts).astype(np.float32)


def ellipsoid_bbox(cam: VirtualCamera, p: Prim):
    """The exact canvas box of an ellipsoid's outline (from its dual quadric), clipped; ``None``
    when it is outside the canvas, ``False`` when the camera is not clear of it (use a sphere)."""
    T = np.eye(4)
    T[:3, :3] = p.R * np.asarray(p.radii)[None, :]
    T[:3, 3] = p.c
    Qd = T @ np.diag([1.0, 1.0, 1.0, -1.0]) @ T.T
    P = np.array([[cam.fx, 0, cam.ccx, 0], [0, cam.fy, cam.ccy, 0], [0, 0, 1, 0]])
    C = -(P @ Qd @ P.T)  # so that C[2, 2] > 0 for an ellipsoid in front of the camera
    if C[2, 2] <= 1e-12:
        return False
    du = C[0, 2] ** 2 - C[0, 0] * C[2, 2]
    dv = C[1, 2] ** 2 - C[1, 1] * C[2, 2]
    if du < 0 or dv < 0:
        return False
    u0 = (C[0, 2] - math.sqrt(du)) / C[2, 2]
    u1 = (C[0, 2] + math.sqrt(du)) / C[2, 2]
    v0 = (C[1, 2] - math.sqrt(dv)) / C[2, 2]
    v1 = (C[1, 2] + math.sqrt(dv)) / C[2, 2]
    return clip_box((int(math.floor(u0)) - 1, int(math.floor(v0)) - 1, int(math.ceil(u1)) + 2,
                     int(math.ceil(v1)) + 2), cam.cw, cam.ch)


def prim_bbox(cam: VirtualCamera, p: Prim) -> tuple[int, int, int, int] | None:
    """Conservative canvas box of a primitive (a capsule: the union of its end spheres' boxes)."""
    args = (cam.fx, cam.fy, cam.ccx, cam.ccy, cam.cw, cam.ch)
    if p.kind == ELLIPSOID:
        exact = ellipsoid_bbox(cam, p)
        return exact if exact is not False else sphere_bbox(p.c, float(np.max(p.radii)), *args)
    ba = sphere_bbox(p.a, p.r, *args, clip=False)
    bb = sphere_bbox(p.b, p.r, *args, clip=False)
    if ba is None or bb is None:  # an end behind the camera: fall back to the bounding sphere
        c, r = p.bounding_sphere()
        return sphere_bbox(c, r, *args)
    return clip_box((min(ba[0], bb[0]), min(ba[1], bb[1]), max(ba[2], bb[2]), max(ba[3], bb[3])),
                    cam.cw, cam.ch)


def render_people(cam: VirtualCamera, prims: list[Prim], looks: dict[int, Look], light: Lighting,
                  silhouette_parts: tuple[str, ...] = ()) -> PersonLayer:
    """Cast ``prims`` (camera frame) into ``cam``'s canvas; shade them under ``light``."""
    boxes = [prim_bbox(cam, p) for p in prims]
    valid = [b for b in boxes if b is not None]
    if not valid:
        return PersonLayer(roi=None, prims=prims)
    u0 = min(b[0] for b in valid)
    v0 = min(b[1] for b in valid)
    u1 = max(b[2] for b in valid)
    v1 = max(b[3] for b in valid)
    h, w = v1 - v0, u1 - u0
    zbuf = np.full((h, w), INF, np.float32)
    pid = np.full((h, w), -1, np.int16)
    tcache: dict[int, np.ndarray] = {}
    sil: dict[str, tuple[list, list]] = {}
    for k, (p, b) in enumerate(zip(prims, boxes)):
        if b is None:
            continue
        bu0, bv0, bu1, bv1 = b
        xn = cam.xn[bu0:bu1]
        yn = cam.yn[bv0:bv1]
        if p.kind == ELLIPSOID:
            t = cast_ellipsoid(xn, yn, p.c, p.R, p.radii)
        else:
            t = cast_capsule(xn, yn, p.a, p.b, p.r)
        tcache[k] = t
        sub_z = zbuf[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        sub_id = pid[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        better = t < sub_z
        sub_z[better] = t[better]
        sub_id[better] = k
        if p.owner == 0 and p.part in silhouette_parts:
            rr, cc = np.nonzero(np.isfinite(t))
            if rr.size:
                s = sil.setdefault(p.part, ([], []))
                s[0].append(cc + bu0)
                s[1].append(rr + bv0)
    color = np.zeros((h, w, 3), np.float32)
    up = light.up.astype(np.float32)
    lp = light.light_pos.astype(np.float32)
    for k, p in enumerate(prims):
        if k not in tcache:
            continue
        bu0, bv0, bu1, bv1 = boxes[k]
        sub_id = pid[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        sel = sub_id == k
        if not sel.any():
            continue
        rr, cc = np.nonzero(sel)
        t = tcache[k][rr, cc]
        xn = cam.xn[bu0:bu1][cc]
        yn = cam.yn[bv0:bv1][rr]
        pts = np.stack([xn * t, yn * t, t], axis=1)
        q = None
        if p.kind == ELLIPSOID:
            q = ellipsoid_local(xn, yn, t, p.c, p.R, p.radii)
            nrm = ellipsoid_normals(q, p.R, p.radii)
        else:
            nrm = capsule_normals(pts, p.a, p.b)
        alb = _albedo(looks[p.owner], p, pts, q)
        l = lp[None, :] - pts
        d2 = np.maximum(np.einsum("ij,ij->i", l, l), 0.05)
        ln = l / np.sqrt(d2)[:, None]
        ndl = np.maximum(np.einsum("ij,ij->i", nrm, ln), 0.0)
        irr = light.power * ndl / d2 + light.ambient * (0.75 + 0.25 * (nrm @ up))
        out = alb * irr[:, None]
        if p.material in ("skin", "face"):
            v = -pts / np.linalg.norm(pts, axis=1, keepdims=True)
            hv = ln + v
            hv /= np.maximum(np.linalg.norm(hv, axis=1, keepdims=True), 1e-6)
            spec = light.specular * np.maximum(np.einsum("ij,ij->i", nrm, hv), 0.0) ** 24
            out = out + (spec * light.power / d2)[:, None]
        color[bv0 - v0 + rr, bu0 - u0 + cc] = out
    silhouettes = {k: (np.concatenate(v[0]), np.concatenate(v[1])) for k, v in sil.items()}
    return PersonLayer(roi=(u0, v0, u1, v1), color=color, z=zbuf, pid=pid, prims=prims,
                       silhouettes=silhouettes)


def composite(bg_color: np.ndarray, bg_z: np.ndarray, layer: PersonLayer,
              out_color: np.ndarray, out_z: np.ndarray | None) -> None:
    """Paint ``layer`` over the background copies ``out_color``/``out_z`` (in place)."""
    if layer.roi is None:
        return
    u0, v0, u1, v1 = layer.roi
    zb = bg_z[v0:v1, u0:u1]
    m = layer.z < zb
    np.copyto(out_color[v0:v1, u0:u1], layer.color, where=m[..., None])
    if out_z is not None:
        np.copyto(out_z[v0:v1, u0:u1], layer.z, where=m)
