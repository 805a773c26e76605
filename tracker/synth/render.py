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
from .geometry import (ELLIPSOID, INF, Prim, cast_capsule, cast_capsules, cast_ellipsoid, clip_box,
                       sphere_bbox)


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


def _wrap(i: np.ndarray, n: int) -> np.ndarray:
    """``i mod n`` (non-negative), a bit mask when ``n`` is a power of two."""
    return i & (n - 1) if n & (n - 1) == 0 else i % n


def _lookup(tex: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """``tex[i mod n, j mod n]`` of a square 2-D texture (one flat gather)."""
    n = tex.shape[0]
    return tex.reshape(-1)[_wrap(i, n) * n + _wrap(j, n)]


def _pattern(look: Look, lx: np.ndarray, ly: np.ndarray, lz: np.ndarray) -> np.ndarray:
    """Cloth albedo (3,N) at points (``lx``, ``ly``, ``lz``) of the body's texture frame."""
    n = look.cloth_noise.shape[0]
    f32 = np.float32
    i = (ly * f32(n / 0.6)).astype(np.int32)
    j = ((lx + f32(0.4) * lz) * f32(n / 0.6)).astype(np.int32)
    folds = _lookup(look.cloth_noise, i, j)[None, :]
    if look.pattern == "stripes":
        band = ((ly * f32(1 / 0.035)).astype(np.int32) & 1) == 0
        other = look.shirt2
    elif look.pattern == "check":
        band = (((ly * f32(1 / 0.05)).astype(np.int32) + (lx * f32(1 / 0.05)).astype(np.int32)) & 1) == 0
        other = 0.5 * (look.shirt + look.shirt2)
    else:
        return look.shirt[:, None] * folds
    base = look.shirt[:, None] + (other - look.shirt)[:, None] * band[None, :].astype(f32)
    return base * folds


def _albedo(look: Look, material: str, py: np.ndarray, loc, q) -> np.ndarray:
    """Albedo (3,N) of one material: ``py`` the points' camera-frame y, ``loc`` their (x, y, z)
    in the body's texture frame, ``q`` the head ellipsoid's unit-sphere coordinates (face)."""
    n = look.cloth_noise.shape[0]
    f32 = np.float32
    if material == "face":
        tex = look.face
        h, w = tex.shape[:2]
        col = np.clip(((q[0] + 1) * f32(0.5 * (w - 1)) + f32(0.5)).astype(np.int32), 0, w - 1)
        row = np.clip(((q[1] + 1) * f32(0.5 * (h - 1)) + f32(0.5)).astype(np.int32), 0, h - 1)
        front = tex.reshape(-1, 3)[row * w + col].T
        wf = np.clip((f32(0.12) - q[2]) * f32(1 / 0.3), 0.0, 1.0)[None, :]
        hn = _lookup(look.cloth_noise, row * 3, col * 3)[None, :]
        back = look.hair[:, None] * (f32(0.7) + f32(0.6) * (hn - f32(1.0)) + f32(0.3))
        return wf * front + (1 - wf) * back
    if material == "skin":
        i = (loc[1] * f32(n / 0.25)).astype(np.int32)
        j = (loc[0] * f32(n / 0.25)).astype(np.int32)
        v = f32(1.0) + f32(0.35) * (_lookup(look.cloth_noise, i, j) - f32(1.0))
        return look.skin[:, None] * v[None, :]
    if material == "pants":
        i = (py * f32(n / 0.5)).astype(np.int32)
        return look.pants[:, None] * _lookup(look.cloth_noise, i, i)[None, :]
    if material == "hair":
        return np.repeat(look.hair[:, None], py.size, axis=1)
    return _pattern(look, *loc)


#: per sequence of (kind, owner, material): the table's structure, which frames share
_STRUCTURES: dict[tuple, tuple] = {}


def _structure(prims: list[Prim]) -> tuple:
    sig = tuple((p.kind, p.owner, p.material) for p in prims)
    st = _STRUCTURES.get(sig)
    if st is None:
        is_ell = np.array([p.kind == ELLIPSOID for p in prims], bool)
        keys = sorted({(p.owner, p.material) for p in prims})
        group = np.array([keys.index((p.owner, p.material)) for p in prims], np.int16)
        # shading order: by group, then by primitive (so each primitive's points form a run)
        perm = np.argsort(group, kind="stable")
        rank = np.empty(len(prims), np.int16)
        rank[perm] = np.arange(len(prims), dtype=np.int16)
        members = [[k for k, gg in enumerate(group) if gg == g] for g in range(len(keys))]
        for a in (is_ell, group, perm, rank):
            a.flags.writeable = False
        if len(_STRUCTURES) > 64:
            _STRUCTURES.clear()
        st = _STRUCTURES[sig] = (is_ell, keys, group, perm, rank, members)
    return st


class _PrimTable:
    """The primitives' parameters as (P,) arrays, for gathering them per pixel, and their
    shading groups (one person's material: one albedo call)."""

    def __init__(self, prims: list[Prim]) -> None:
        f32 = np.float32
        self.is_ell, self.keys, self.group, self.perm, self.rank, members = _structure(prims)
        ell = self.is_ell
        P = len(prims)
        A = np.array([p.c if e else p.a for p, e in zip(prims, ell)], np.float64).reshape(-1, 3)
        B = np.zeros((P, 3))
        M = np.empty((P, 3, 3))
        M[:] = np.eye(3)
        ie = np.flatnonzero(ell)
        ic = np.flatnonzero(~ell)
        if ic.size:
            B[ic] = np.array([prims[k].b for k in ic], np.float64) - A[ic]
        if ie.size:
            M[ie] = (np.array([prims[k].R for k in ie], np.float64)
                     / np.array([prims[k].radii for k in ie], np.float64)[:, None, :])
        self.A = A.T.astype(f32)  # (3, P): one row per coordinate; capsule end a / ellipsoid centre
        self.B = B.T.astype(f32)  # capsule axis b - a
        self.inv_bb = (1.0 / np.maximum(np.einsum("ij,ij->i", B, B), 1e-12)).astype(f32)
        self.M = M.transpose(1, 2, 0).astype(f32)  # (3, 3, P): ellipsoid R / radii (-> unit sphere)
        # one texture frame per group when its primitives share it (a person's do: the same arrays)
        self.frames = []
        for mem in members:
            f = prims[mem[0]]
            same = all(prims[k].tex_o is f.tex_o and prims[k].tex_R is f.tex_R for k in mem)
            if not same:
                fk = [None if prims[k].tex_o is None else np.asarray(prims[k].tex_o, np.float64).tobytes()
                      + np.asarray(prims[k].tex_R, np.float64).tobytes() for k in mem]
                same = all(x == fk[0] for x in fk)
            self.frames.append((f.tex_o, f.tex_R) if same else False)
        if not all(self.frames):
            eye = np.eye(3)
            TO = np.array([np.zeros(3) if p.tex_o is None else p.tex_o for p in prims]).reshape(-1, 3)
            TR = np.array([eye if p.tex_o is None else p.tex_R for p in prims]).reshape(-1, 3, 3)
            self.TO = TO.T.astype(f32)
            self.TR = TR.transpose(1, 2, 0).astype(f32)


def _rotate(v, M: np.ndarray, k: np.ndarray | None, transpose: bool = False):
    """Rows ``v`` (3 arrays of N) times per-point matrices ``M[:, :, k]`` (``v @ M``, or
    ``v @ M.T`` with ``transpose``); ``k=None``: ``M`` is already gathered per point."""
    out = []
    for j in range(3):
        m = [M[i, j] if not transpose else M[j, i] for i in range(3)]
        if k is not None:
            m = [c[k] for c in m]
        out.append(v[0] * m[0] + v[1] * m[1] + v[2] * m[2])
    return out


def _texture_coords(tab: _PrimTable, g: int, ps, k: np.ndarray):
    """Points ``ps`` (of primitives ``k``, all in group ``g``) in their texture frame."""
    frame = tab.frames[g]
    if frame is False:  # primitives with different frames: gathered per point
        return _rotate([ps[i] - tab.TO[i][k] for i in range(3)], tab.TR, k)
    o, R = frame
    if o is None:
        return ps
    d = [ps[i] - np.float32(o[i]) for i in range(3)]
    return [d[0] * np.float32(R[0, j]) + d[1] * np.float32(R[1, j]) + d[2] * np.float32(R[2, j])
            for j in range(3)]


def shade(tab: _PrimTable, looks: dict[int, Look], light: Lighting, pid: np.ndarray,
          px: np.ndarray, py: np.ndarray, pz: np.ndarray, ranks: np.ndarray | None = None) -> np.ndarray:
    """Linear colour (3,N) of the visible points (``px``, ``py``, ``pz``) (camera frame) of
    primitives ``pid``, which come sorted by ``tab.rank[pid]`` (by group, then primitive):
    normals per primitive run with constant parameters, the light in one pass over all points, albedo one call per person and material (a contiguous run). Coordinates are kept as separate rows: numpy is
    slow on the short last axis of (N,3) arrays."""
    f32 = np.float32
    N = px.size
    p = (px, py, pz)
    P = len(tab.perm)
    if ranks is None:
        ranks = tab.rank[pid]
    runs = np.searchsorted(ranks, np.arange(P + 1))  # rank r: points runs[r]:runs[r+1]
    gstart = np.searchsorted(tab.group[tab.perm], np.arange(len(tab.keys) + 1))
    bounds = runs[gstart]  # group g: points bounds[g]:bounds[g+1]
    nrm = [np.empty(N, f32) for _ in range(3)]
    q = [None, None, None]
    for r, k in enumerate(tab.perm):  # ellipsoids: one run each, constant matrices
        s, e = int(runs[r]), int(runs[r + 1])
        if s == e or not tab.is_ell[k]:
            continue
        M = tab.M[:, :, k].astype(np.float64)
        G = M @ M.T  # normal direction = (x - c) @ M @ M.T
        d = [p[i][s:e] - tab.A[i][k] for i in range(3)]
        for j in range(3):
            nrm[j][s:e] = d[0] * f32(G[0, j]) + d[1] * f32(G[1, j]) + d[2] * f32(G[2, j])
        if tab.keys[tab.group[k]][1] == "face":  # unit-sphere coordinates for the texture
            if q[0] is None:
                q = [np.zeros(N, f32) for _ in range(3)]
            for j in range(3):
                q[j][s:e] = d[0] * f32(M[0, j]) + d[1] * f32(M[1, j]) + d[2] * f32(M[2, j])
    for r, k in enumerate(tab.perm):  # capsules: one run each, constant axis
        s, e = int(runs[r]), int(runs[r + 1])
        if s == e or tab.is_ell[k]:
            continue
        rel = [p[i][s:e] - tab.A[i][k] for i in range(3)]
        ba = [tab.B[i][k] for i in range(3)]
        h = np.clip((rel[0] * ba[0] + rel[1] * ba[1] + rel[2] * ba[2]) * tab.inv_bb[k], 0.0, 1.0)
        for i in range(3):
            nrm[i][s:e] = rel[i] - h * ba[i]
    inv = 1.0 / np.maximum(np.sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]), f32(1e-9))
    nrm = [c * inv for c in nrm]
    alb = np.empty((3, N), f32)
    glossy = []
    for g, (owner, material) in enumerate(tab.keys):
        s, e = int(bounds[g]), int(bounds[g + 1])
        if s == e:
            continue
        ps = [c[s:e] for c in p]
        loc = _texture_coords(tab, g, ps, pid[s:e]) if material not in ("face", "pants", "hair") else None
        alb[:, s:e] = _albedo(looks[owner], material, ps[1], loc,
                              [c[s:e] for c in q] if material == "face" else None)
        if material in ("skin", "face"):
            glossy.append((s, e))
    lp = light.light_pos.astype(np.float64)
    up = light.up.astype(np.float64)
    l = [f32(lp[i]) - p[i] for i in range(3)]
    d2 = np.maximum(l[0] * l[0] + l[1] * l[1] + l[2] * l[2], f32(0.05))
    rs = 1.0 / np.sqrt(d2)
    ln = [c * rs for c in l]
    ndl = np.maximum(nrm[0] * ln[0] + nrm[1] * ln[1] + nrm[2] * ln[2], f32(0.0))
    nup = nrm[0] * f32(up[0]) + nrm[1] * f32(up[1]) + nrm[2] * f32(up[2])
    irr = f32(light.power) * ndl / d2 + f32(light.ambient) * (f32(0.75) + f32(0.25) * nup)
    out = alb * irr[None, :]
    for s, e in glossy:
        pg = [c[s:e] for c in p]
        rv = 1.0 / np.sqrt(pg[0] * pg[0] + pg[1] * pg[1] + pg[2] * pg[2])
        hv = [ln[i][s:e] - pg[i] * rv for i in range(3)]  # towards the light + towards the eye
        rh = 1.0 / np.maximum(np.sqrt(hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2]), f32(1e-6))
        c = np.maximum((nrm[0][s:e] * hv[0] + nrm[1][s:e] * hv[1] + nrm[2][s:e] * hv[2]) * rh, f32(0.0))
        c3 = c * c * c
        c3 *= c3
        c3 *= c3
        c3 *= c3  # c ** 24
        out[:, s:e] += (f32(light.specular * light.power) * c3 / d2[s:e])[None, :]
    return out


def ellipsoid_bbox(cam: VirtualCamera, p: Prim):
    """The exact canvas box of an ellipsoid's outline (from its dual quadric), clipped; ``None``
    when it is outside the canvas, ``False`` when the camera is not clear of it (use a sphere)."""
    # dual quadric T diag(1, 1, 1, -1) T^T with T = [[R diag(radii), c], [0, 1]], seen through
    # P = [K | 0]: C = -K (S S^T - c c^T) K^T, S = R diag(radii)
    S = np.asarray(p.R) * np.asarray(p.radii)[None, :]
    c = np.asarray(p.c, np.float64)
    K = np.array([[cam.fx, 0, cam.ccx], [0, cam.fy, cam.ccy], [0, 0, 1.0]])
    C = K @ (np.outer(c, c) - S @ S.T) @ K.T  # so that C[2, 2] > 0 in front of the camera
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


def prim_boxes(cam: VirtualCamera, prims: list[Prim]) -> list[tuple[int, int, int, int] | None]:
    """:func:`prim_bbox` of every primitive, vectorised: the ellipsoids' dual quadrics and the
    capsules' end spheres in one pass each (the rare cases near the camera one at a time)."""
    out: list = [None] * len(prims)
    slow: list[int] = []
    fx, fy, cx, cy, W, H = cam.fx, cam.fy, cam.ccx, cam.ccy, cam.cw, cam.ch
    ie = [k for k, p in enumerate(prims) if p.kind == ELLIPSOID]
    ic = [k for k, p in enumerate(prims) if p.kind != ELLIPSOID]
    boxes = []  # (primitive indices, u0, v0, u1, v1 arrays, valid)
    if ie:
        c = np.array([prims[k].c for k in ie], np.float64)
        S = np.array([prims[k].R for k in ie], np.float64) * np.array([prims[k].radii for k in ie],
                                                                    np.float64)[:, None, :]
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
        C = K @ (c[:, :, None] * c[:, None, :] - S @ S.transpose(0, 2, 1)) @ K.T
        c22 = C[:, 2, 2]
        du = C[:, 0, 2] ** 2 - C[:, 0, 0] * c22
        dv = C[:, 1, 2] ** 2 - C[:, 1, 1] * c22
        ok = (c22 > 1e-12) & (du >= 0) & (dv >= 0)
        slow += [k for k, g in zip(ie, ok) if not g]
        d = np.where(ok, c22, 1.0)
        su, sv = np.sqrt(np.where(ok, du, 0.0)), np.sqrt(np.where(ok, dv, 0.0))
        boxes.append((ie, np.floor((C[:, 0, 2] - su) / d) - 1, np.floor((C[:, 1, 2] - sv) / d) - 1,
                      np.ceil((C[:, 0, 2] + su) / d) + 2, np.ceil((C[:, 1, 2] + sv) / d) + 2, ok))
    if ic:
        E = np.array([(prims[k].a, prims[k].b) for k in ic], np.float64)  # (C, 2, 3)
        r = np.array([prims[k].r for k in ic], np.float64)[:, None]
        z = E[:, :, 2]
        zn, zf = z - r, z + r
        ok = (zn >= 0.05).all(axis=1)  # sphere_bbox's `near`: else the bounding sphere's box
        slow += [k for k, g in zip(ic, ok) if not g]
        zn = np.where(zn >= 0.05, zn, 1.0)
        x0, x1 = E[:, :, 0] - r, E[:, :, 0] + r
        y0, y1 = E[:, :, 1] - r, E[:, :, 1] + r
        # the same operations as sphere_bbox, on both ends, then their union
        u0 = np.floor(fx * x0 / np.where(x0 < 0, zn, zf) + cx) - 1
        u1 = np.ceil(fx * x1 / np.where(x1 > 0, zn, zf) + cx) + 2
        v0 = np.floor(fy * y0 / np.where(y0 < 0, zn, zf) + cy) - 1
        v1 = np.ceil(fy * y1 / np.where(y1 > 0, zn, zf) + cy) + 2
        boxes.append((ic, u0.min(axis=1), v0.min(axis=1), u1.max(axis=1), v1.max(axis=1), ok))
    for idx, u0, v0, u1, v1, ok in boxes:
        u0, v0 = np.maximum(u0, 0), np.maximum(v0, 0)
        u1, v1 = np.minimum(u1, W), np.minimum(v1, H)
        keep = ok & (u0 < u1) & (v0 < v1)
        for k, g, b in zip(idx, keep.tolist(), np.stack([u0, v0, u1, v1], 1).astype(int).tolist()):
            if g:
                out[k] = tuple(b)
    for k in slow:
        out[k] = prim_bbox(cam, prims[k])
    return out


def _cast_runs(prims: list[Prim], boxes: list, batch_px: int):
    """(first primitive, count, canvas box) to cast: one primitive, or a run of consecutive
    capsules of one person's part, each box at most ``batch_px`` pixels, cast together over
    their union box when that box is not much larger than theirs together."""
    k, P = 0, len(prims)
    while k < P:
        b = boxes[k]
        if b is None:
            k += 1
            continue
        e = k
        p = prims[k]
        if p.kind != ELLIPSOID and batch_px > 0:
            area = 0
            u0, v0, u1, v1 = b
            while (e < P and boxes[e] is not None and prims[e].kind != ELLIPSOID
                   and prims[e].part == p.part and prims[e].owner == p.owner):
                be = boxes[e]
                a = (be[2] - be[0]) * (be[3] - be[1])
                if a > batch_px:
                    break
                nu0, nv0, nu1, nv1 = min(u0, be[0]), min(v0, be[1]), max(u1, be[2]), max(v1, be[3])
                if e > k and (nu1 - nu0) * (nv1 - nv0) > 2 * (area + a):
                    break
                u0, v0, u1, v1 = nu0, nv0, nu1, nv1
                area += a
                e += 1
            if e - k > 1:
                yield k, e - k, (u0, v0, u1, v1)
                k = e
                continue
        yield k, 1, b
        k += 1


def _cast_one(cam, p: Prim, k: int, b, zbuf, pid, u0: int, v0: int) -> None:
    bu0, bv0, bu1, bv1 = b
    t = cast_capsule(cam.xn[bu0:bu1], cam.yn[bv0:bv1], p.a, p.b, p.r)
    sub_z = zbuf[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
    np.copyto(pid[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0], np.int16(k), where=t < sub_z)
    np.minimum(sub_z, t, out=sub_z)


def _cast_sil(cam, run: list[Prim], boxes: list, b) -> np.ndarray:
    """The union of ``run``'s hits over box ``b`` (inf elsewhere), for silhouettes."""
    u0, v0, u1, v1 = b
    t = np.full((v1 - v0, u1 - u0), INF, np.float32)
    for p, (bu0, bv0, bu1, bv1) in zip(run, boxes):
        sub = t[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        np.minimum(sub, cast_capsule(cam.xn[bu0:bu1], cam.yn[bv0:bv1], p.a, p.b, p.r), out=sub)
    return t


def _union_roi(box_lists) -> tuple[int, int, int, int] | None:
    valid = [b for boxes in box_lists for b in boxes if b is not None]
    if not valid:
        return None
    return (min(b[0] for b in valid), min(b[1] for b in valid), max(b[2] for b in valid),
            max(b[3] for b in valid))


def _cast_into(cam: VirtualCamera, prims: list[Prim], boxes: list, zbuf: np.ndarray, pid: np.ndarray,
               roi: tuple[int, int, int, int], first: int, sil: dict, silhouette_parts: tuple[str, ...],
               batch_px: int) -> None:
    """z-buffer ``prims`` into ``zbuf``/``pid`` (the canvas box ``roi``); primitive ``j`` of the
    list is id ``first + j``; silhouette pixels of ``silhouette_parts`` go to ``sil``."""
    u0, v0 = roi[0], roi[1]
    for k, n, b in _cast_runs(prims, boxes, batch_px):
        bu0, bv0, bu1, bv1 = b
        xn = cam.xn[bu0:bu1]
        yn = cam.yn[bv0:bv1]
        p = prims[k]
        sub_z = zbuf[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        sub_id = pid[bv0 - v0:bv1 - v0, bu0 - u0:bu1 - u0]
        t = None
        if n > 1:  # small capsules of one part (a hand's fingers) in one call
            run = prims[k:k + n]
            ts = cast_capsules(xn, yn, np.array([q.a for q in run]), np.array([q.b for q in run]),
                               np.array([q.r for q in run]))
            if ts is not None:
                t = ts.min(axis=0)
                # the first of equal depths, as one call after the other would keep it
                np.copyto(sub_id, (first + k + ts.argmin(axis=0)).astype(np.int16), where=t < sub_z)
                np.minimum(sub_z, t, out=sub_z)
            else:  # a ray along an axis: one at a time, in their own boxes
                for j in range(k, k + n):
                    _cast_one(cam, prims[j], first + j, boxes[j], zbuf, pid, u0, v0)
                t = _cast_sil(cam, run, [boxes[j] for j in range(k, k + n)], b)
        else:
            if p.kind == ELLIPSOID:
                t = cast_ellipsoid(xn, yn, p.c, p.R, p.radii)
            else:
                t = cast_capsule(xn, yn, p.a, p.b, p.r)
            np.copyto(sub_id, np.int16(first + k), where=t < sub_z)  # ties keep the earlier primitive
            np.minimum(sub_z, t, out=sub_z)
        if p.owner == 0 and p.part in silhouette_parts:
            fi = np.flatnonzero(t < INF)
            if fi.size:
                rr = fi // t.shape[1]
                s = sil.setdefault(p.part, ([], []))
                s[0].append(fi - rr * t.shape[1] + bu0)
                s[1].append(rr + bv0)


def _shade_into(cam: VirtualCamera, prims: list[Prim], looks: dict[int, Look], light: Lighting,
                zbuf: np.ndarray, pid: np.ndarray, color: np.ndarray, roi, fi: np.ndarray) -> None:
    """Shade the pixels ``fi`` (flat indices into the ``roi`` box) of ``color``."""
    if not fi.size:
        return
    u0, v0, u1, v1 = roi
    w = u1 - u0
    k = pid.reshape(-1)[fi].astype(np.intp)
    tab = _PrimTable(prims)
    rk = tab.rank[k]
    order = np.argsort(rk, kind="stable")
    fi, k = fi[order], k[order]
    rr = fi // w
    cc = fi - rr * w
    t = zbuf.reshape(-1)[fi]
    out = shade(tab, looks, light, k, cam.xn[u0 + cc] * t, cam.yn[v0 + rr] * t, t, rk[order])
    flat = color.reshape(-1, 3)
    for c in range(3):
        flat[fi, c] = out[c]


def _silhouettes(sil: dict) -> dict:
    return {k: (np.concatenate(v[0]), np.concatenate(v[1])) for k, v in sil.items()}


def _cast_and_shade(cam: VirtualCamera, prims: list[Prim], boxes, looks: dict[int, Look],
                    light: Lighting, roi, silhouette_parts: tuple[str, ...], batch_px: int):
    """Depth buffer, primitive ids, shaded colour and silhouettes of ``prims`` in a fresh canvas
    of the region ``roi``."""
    h, w = roi[3] - roi[1], roi[2] - roi[0]
    zbuf = np.full((h, w), INF, np.float32)
    pid = np.full((h, w), -1, np.int16)
    sil: dict[str, tuple[list, list]] = {}
    _cast_into(cam, prims, boxes, zbuf, pid, roi, 0, sil, silhouette_parts, batch_px)
    color = np.zeros((h, w, 3), np.float32)
    # flat indices: much faster than 2-D nonzero and gathers
    _shade_into(cam, prims, looks, light, zbuf, pid, color, roi, np.flatnonzero(pid >= 0))
    return zbuf, pid, color, sil


def render_people(cam: VirtualCamera, prims: list[Prim], looks: dict[int, Look], light: Lighting,
                  silhouette_parts: tuple[str, ...] = (), batch_px: int = 1600) -> PersonLayer:
    """Cast ``prims`` (camera frame) into ``cam``'s canvas; shade them under ``light``.
    Runs of a part's small capsules (boxes up to ``batch_px`` pixels) are cast in one call."""
    boxes = prim_boxes(cam, prims)
    roi = _union_roi([boxes])
    if roi is None:
        return PersonLayer(roi=None, prims=prims)
    zbuf, pid, color, sil = _cast_and_shade(cam, prims, boxes, looks, light, roi,
                                            silhouette_parts, batch_px)
    return PersonLayer(roi=roi, color=color, z=zbuf, pid=pid, prims=prims,
                       silhouettes=_silhouettes(sil))


def render_people_shared(cam: VirtualCamera, still: list[Prim], moving: list[list[Prim]],
                         looks: dict[int, Look], light: Lighting,
                         silhouette_parts: tuple[str, ...] = (), batch_px: int = 1600) -> list[PersonLayer]:
    """The layers of several instants (motion-blur sub-frames) whose primitives ``still`` are the
    same in all of them and ``moving[j]`` differ: the still ones are cast and shaded once, each
    instant adds its moving ones. Layer ``j`` has the primitives ``still + moving[j]`` and the same
    pixels as :func:`render_people` of that list (all layers share one region, the union)."""
    sb = prim_boxes(cam, still)
    mbs = [prim_boxes(cam, mv) for mv in moving]
    roi = _union_roi([sb] + mbs)
    if roi is None:
        return [PersonLayer(roi=None, prims=still + mv) for mv in moving]
    zbuf0, pid0, color0, sil0 = _cast_and_shade(cam, still, sb, looks, light, roi,
                                                silhouette_parts, batch_px)
    S = len(still)
    layers = []
    for mv, mb in zip(moving, mbs):
        prims = still + mv
        zbuf, pid, color = zbuf0.copy(), pid0.copy(), color0.copy()
        sil = {k: (list(v[0]), list(v[1])) for k, v in sil0.items()}
        _cast_into(cam, mv, mb, zbuf, pid, roi, S, sil, silhouette_parts, batch_px)
        _shade_into(cam, prims, looks, light, zbuf, pid, color, roi, np.flatnonzero(pid >= S))
        layers.append(PersonLayer(roi=roi, color=color, z=zbuf, pid=pid, prims=prims,
                                  silhouettes=_silhouettes(sil)))
    return layers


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
