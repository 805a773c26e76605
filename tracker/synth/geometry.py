"""Analytic ray casting of the studio's primitives, vectorised over pixels with numpy.

Rays leave a pinhole at the origin ``o`` (the camera centre in the primitive's frame) along
``d = (xn, yn, 1)`` where ``(xn, yn)`` are normalised image coordinates, so a hit's ray parameter
``t`` is directly its depth ``z`` in the camera frame when ``o = 0``. Every caster takes the grid as
two 1-D arrays (``xn`` per column, ``yn`` per row) and returns an (rows, cols) float32 array of
``t`` with ``inf`` where the ray misses.

Primitives: ellipsoids (centre, rotation, radii), capsules (segment and radius), axis-aligned
boxes (room furniture) and planes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

INF = np.float32(np.inf)


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def unit(v: np.ndarray) -> np.ndarray:
    n = math.sqrt(float(v @ v))
    return v / n if n > 0 else v


# --------------------------------------------------------------------------- primitives
ELLIPSOID, CAPSULE = 0, 1


@dataclass
class Prim:
    """One body primitive in a camera frame.

    ``kind`` is :data:`ELLIPSOID` (``c``, ``R`` columns = local axes, ``radii``) or
    :data:`CAPSULE` (segment ``a``-``b``, radius ``r``). ``material`` names the appearance,
    ``part`` the body part it belongs to (for visibility and boxes).
    """

    kind: int
    material: str
    part: str
    c: np.ndarray | None = None
    R: np.ndarray | None = None
    radii: np.ndarray | None = None
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    r: float = 0.0
    tex_o: np.ndarray | None = None  # origin and axes of the cloth texture's frame (the body's)
    tex_R: np.ndarray | None = None
    owner: int = 0  # which person (0 = the tracked one)

    def transformed(self, R: np.ndarray, T: np.ndarray) -> "Prim":
        """The primitive in another frame: ``x' = R @ x + T``."""
        to = None if self.tex_o is None else R @ self.tex_o + T
        tR = None if self.tex_R is None else R @ self.tex_R
        if self.kind == ELLIPSOID:
            return Prim(ELLIPSOID, self.material, self.part, c=R @ self.c + T, R=R @ self.R,
                        radii=self.radii, tex_o=to, tex_R=tR, owner=self.owner)
        return Prim(CAPSULE, self.material, self.part, a=R @ self.a + T, b=R @ self.b + T, r=self.r,
                    tex_o=to, tex_R=tR, owner=self.owner)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        if self.kind == ELLIPSOID:
            return self.c, float(np.max(self.radii))
        mid = 0.5 * (self.a + self.b)
        d = self.b - self.a
        return mid, 0.5 * math.sqrt(float(d @ d)) + self.r


def transform_prims(prims: list[Prim], R: np.ndarray, T: np.ndarray) -> list[Prim]:
    """``[p.transformed(R, T) for p in prims]`` (the same numbers) with one batched product for
    all points and axes; primitives that shared a texture frame's arrays share the new ones."""
    R = np.asarray(R, np.float64)
    T = np.asarray(T, np.float64)
    pts: list = []
    rots: list = []
    slot: dict[int, int] = {}  # id of a shared tex_o / tex_R array -> its row

    def add(store: list, a) -> int:
        key = id(a)
        if key not in slot:
            slot[key] = len(store)
            store.append(a)
        return slot[key]

    rows = []
    for p in prims:
        if p.kind == ELLIPSOID:
            geo = (len(pts), len(rots))
            pts.append(p.c)
            rots.append(p.R)
        else:
            geo = (len(pts), None)
            pts.append(p.a)
            pts.append(p.b)
        to = None if p.tex_o is None else add(pts, p.tex_o)
        tR = None if p.tex_R is None else add(rots, p.tex_R)
        rows.append((geo, to, tR))
    # R @ x one point at a time (a batched matrix-vector product gives the same bits)
    X = (R @ np.array(pts, np.float64)[:, :, None])[:, :, 0] + T if pts else None
    Q = R @ np.array(rots, np.float64) if rots else None
    out = []
    for p, ((i, j), to, tR) in zip(prims, rows):
        o = None if to is None else X[to]
        oR = None if tR is None else Q[tR]
        if p.kind == ELLIPSOID:
            out.append(Prim(ELLIPSOID, p.material, p.part, c=X[i], R=Q[j], radii=p.radii,
                            tex_o=o, tex_R=oR, owner=p.owner))
        else:
            out.append(Prim(CAPSULE, p.material, p.part, a=X[i], b=X[i + 1], r=p.r,
                            tex_o=o, tex_R=oR, owner=p.owner))
    return out


def sphere_bbox(c: np.ndarray, r: float, fx: float, fy: float, cx: float, cy: float,
                width: int, height: int, near: float = 0.05,
                clip: bool = True) -> tuple[int, int, int, int] | None:
    """Conservative pixel box ``(u0, v0, u1, v1)`` (exclusive ends) of a sphere, clipped."""
    z = float(c[2])
    if z - r < near:
        if z + r < near:
            return None
        return 0, 0, width, height
    zn, zf = z - r, z + r
    x0, x1 = float(c[0]) - r, float(c[0]) + r
    y0, y1 = float(c[1]) - r, float(c[1]) + r
    # the extremes of fx * x / z over the box's corners (z > 0): a negative x is most negative
    # at the nearest z, a positive one largest there
    u0 = int(math.floor(fx * x0 / (zn if x0 < 0 else zf) + cx)) - 1
    u1 = int(math.ceil(fx * x1 / (zn if x1 > 0 else zf) + cx)) + 2
    v0 = int(math.floor(fy * y0 / (zn if y0 < 0 else zf) + cy)) - 1
    v1 = int(math.ceil(fy * y1 / (zn if y1 > 0 else zf) + cy)) + 2
    if not clip:
        return u0, v0, u1, v1
    return clip_box((u0, v0, u1, v1), width, height)


def clip_box(b: tuple[int, int, int, int], width: int, height: int) -> tuple[int, int, int, int] | None:
    u0, v0 = max(b[0], 0), max(b[1], 0)
    u1, v1 = min(b[2], width), min(b[3], height)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, v0, u1, v1


# --------------------------------------------------------------------------- casters
def _solve(a, b, c, ahead: bool = False):
    """Smallest positive root of ``a t^2 + 2 b t + c = 0`` (inf if none); float32 in, out.
    ``ahead``: the surface lies wholly in front of the ray's origin, so a real root's nearer
    value is the hit (no ray starts inside or meets it behind)."""
    h = b * b
    h -= a * c
    ok = h >= 0
    np.maximum(h, 0, out=h)
    np.sqrt(h, out=h)
    t = -b
    t -= h
    t /= a  # the nearer root
    if not ahead:
        inside = ok & (t <= 1e-4)
        if inside.any():  # the ray starts inside: the farther root
            t[inside] = ((h - b) / a)[inside]
        ok &= t > 1e-4
    return np.where(ok, t, INF)


def cast_ellipsoid(xn: np.ndarray, yn: np.ndarray, c: np.ndarray, R: np.ndarray,
                   radii: np.ndarray, o: np.ndarray | None = None) -> np.ndarray:
    """The ray ``d = (x, y, 1)`` in the ellipsoid's unit-sphere frame is ``M d``, so ``|M d|^2``
    is a quadratic form in (x, y) and ``(M d) . (M o')`` is linear: both are built from a row
    term, a column term and one cross term, which keeps the full-size array work small."""
    M = R.T / np.asarray(radii, dtype=np.float64)[:, None]  # local unit-sphere coords
    oo = -np.asarray(c, dtype=np.float64) if o is None else np.asarray(o, dtype=np.float64) - c
    op = M @ oo
    A = M.T @ M
    g = M.T @ op
    X = np.asarray(xn, np.float32)[None, :]
    Y = np.asarray(yn, np.float32)[:, None]
    f32 = np.float32
    a = (f32(A[0, 0]) * X + f32(2 * A[0, 2])) * X + f32(A[2, 2])  # row term
    a = a + (f32(A[1, 1]) * Y + f32(2 * A[1, 2])) * Y  # + column term (full size from here)
    a += (f32(2 * A[0, 1]) * X) * Y
    b = (f32(g[0]) * X + f32(g[2])) + f32(g[1]) * Y
    # from the camera (o = 0), an ellipsoid whose nearest possible depth is well ahead
    ahead = o is None and float(c[2]) - float(np.max(radii)) > 0.01
    return _solve(a, b, f32(op @ op - 1.0), ahead)


def _near_root(a: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``(-b - sqrt(max(h, 0))) / a``, the nearer root of ``a t^2 + 2 b t + c`` with ``h`` its
    discriminant (``h`` is overwritten)."""
    np.maximum(h, 0, out=h)
    np.sqrt(h, out=h)
    t = -b
    t -= h
    t /= a
    return t


def _cylinder_entry(a: np.ndarray, b: np.ndarray, h: np.ndarray, bard: np.ndarray, baoa,
                    baba):
    """The infinite cylinder's entry from the quadratic's terms (``h`` is overwritten): ``t``
    along each ray, ``y`` its position along the axis (times ``baba``), ``on_cyl`` where the
    entry lies between the ends, ``miss`` where the ray misses the cylinder (so the capsule)."""
    miss = h < 0
    t = _near_root(a, b, h)
    y = t * bard
    y += baoa
    on_cyl = y > 0
    on_cyl &= y < baba  # the cylinder's entry lies between the ends ...
    on_cyl &= ~miss  # (where the ray misses the cylinder, y means nothing)
    return t, y, on_cyl, miss


def _cap_entries(need: np.ndarray, rdoa: np.ndarray, bard: np.ndarray, dn: np.ndarray,
                 y: np.ndarray, cap_a, cap_b) -> np.ndarray:
    """Where the rays ``need`` (flat indices) enter a capsule through an end cap: end a where
    the cylinder's entry ``y`` lies before a, else end b (``cap_a``/``cap_b``: that sphere's
    ``|o - p|^2 - r^2``, one value or one per ray); inf where they miss it or it is behind."""
    rd = rdoa.reshape(-1)[need]
    near_a = y.reshape(-1)[need] <= 0
    bb = np.where(near_a, rd, rd - bard.reshape(-1)[need])
    hs = bb * bb
    hs -= dn * np.where(near_a, cap_a, cap_b)
    bad = hs < 0
    ts = _near_root(dn, bb, hs)
    bad |= ts <= np.float32(1e-4)
    ts[bad] = INF
    return ts


def cast_capsule(xn: np.ndarray, yn: np.ndarray, pa: np.ndarray, pb: np.ndarray, r: float,
                 o: np.ndarray | None = None) -> np.ndarray:
    """Ray-capsule hits: the infinite cylinder first; where its entry lies beyond an end, the
    ray enters through that end's cap (the capsule lies inside the cylinder, so a ray that
    misses the cylinder misses it). A ray along the axis (no cylinder entry) enters through the
    nearer end's cap. One cap test per pixel, with the same rows-plus-columns terms as above."""
    pa = np.asarray(pa, dtype=np.float64)
    ba = np.asarray(pb, dtype=np.float64) - pa
    oa = -pa if o is None else np.asarray(o, dtype=np.float64) - pa
    ob = oa - ba
    baba = float(ba @ ba)
    baoa = float(ba @ oa)
    f32 = np.float32
    X = np.asarray(xn, np.float32)[None, :]
    Y = np.asarray(yn, np.float32)[:, None]
    dd = (X * X + f32(1.0)) + Y * Y
    bard = (f32(ba[0]) * X + f32(ba[2])) + f32(ba[1]) * Y
    rdoa = (f32(oa[0]) * X + f32(oa[2])) + f32(oa[1]) * Y
    a = f32(baba) * dd
    a -= bard * bard
    b = f32(baba) * rdoa
    b -= f32(baoa) * bard
    h = b * b
    h -= a * f32(baba * float(oa @ oa) - baoa * baoa - r * r * baba)
    cap_a, cap_b = f32(oa @ oa - r * r), f32(ob @ ob - r * r)
    if a.min() > f32(1e-7 * baba):  # the common case: no ray (numerically) along the axis
        t, y, on_cyl, miss = _cylinder_entry(a, b, h, bard, f32(baoa), f32(baba))
        if o is None and min(float(pa[2]), float(pb[2])) - r > 0.01:
            out = np.where(on_cyl, t, INF)  # wholly ahead of the camera: every entry is in front
        else:
            out = np.where(on_cyl & (t > f32(1e-4)), t, INF)
        miss |= on_cyl
        need = np.flatnonzero(~miss)  # rays that enter through a cap: usually a few
        if need.size:
            out.reshape(-1)[need] = _cap_entries(need, rdoa, bard, dd.reshape(-1)[need], y,
                                                 cap_a, cap_b)
        return out
    cyl = a > f32(1e-7 * baba)  # not (numerically) parallel to the axis
    aa = np.where(cyl, a, f32(1.0))
    np.maximum(h, 0, out=a)
    np.sqrt(a, out=a)
    t = -b
    t -= a
    t /= aa
    y = t * bard
    y += f32(baoa)
    hit = cyl & (h >= 0) & (y > 0) & (y < f32(baba)) & (t > f32(1e-4))
    # the cap: end a where the cylinder's entry lies before a (or, along the axis, where the
    # axis points away from the camera), else end b
    near_a = np.where(cyl, y <= 0, bard > 0)
    bb = np.where(near_a, rdoa, rdoa - bard)
    cc = np.where(near_a, f32(oa @ oa - r * r), f32(ob @ ob - r * r))
    hs = bb * bb
    hs -= dd * cc
    ok = ~hit & (hs >= 0) & ((h >= 0) | ~cyl)
    np.maximum(hs, 0, out=hs)
    np.sqrt(hs, out=hs)
    ts = -bb
    ts -= hs
    ts /= dd
    ok &= ts > f32(1e-4)
    out = np.where(hit, t, INF)
    np.copyto(out, ts, where=ok)
    return out


def cast_capsules(xn: np.ndarray, yn: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                  r: np.ndarray) -> np.ndarray | None:
    """:func:`cast_capsule` for P capsules (``pa``, ``pb``: (P,3), ``r``: (P,)) over one grid at
    once: a (P, rows, cols) array with the same numbers, for a hand's small finger capsules whose
    separate calls would cost more in overhead than in arithmetic. ``None`` when a ray runs
    (numerically) along an axis: then cast them one at a time."""
    pa = np.asarray(pa, dtype=np.float64)
    ba = np.asarray(pb, dtype=np.float64) - pa
    oa = -pa
    ob = oa - ba
    # the scalars one capsule at a time, as cast_capsule computes them
    baba = np.array([float(v @ v) for v in ba])
    baoa = np.array([float(v @ w) for v, w in zip(ba, oa)])
    oaoa = np.array([float(v @ v) for v in oa])
    r = np.asarray(r, dtype=np.float64)
    f32 = np.float32

    def col(v):  # per-capsule float32 constants, broadcast over the grid
        return np.asarray(v, np.float32)[:, None, None]

    X = np.asarray(xn, np.float32)[None, None, :]
    Y = np.asarray(yn, np.float32)[None, :, None]
    dd = (X * X + f32(1.0)) + Y * Y
    bard = (col(ba[:, 0]) * X + col(ba[:, 2])) + col(ba[:, 1]) * Y
    rdoa = (col(oa[:, 0]) * X + col(oa[:, 2])) + col(oa[:, 1]) * Y
    fbaba = col(baba)
    a = fbaba * dd
    a -= bard * bard
    if not (a.reshape(len(r), -1).min(axis=1) > (1e-7 * baba).astype(np.float32)).all():
        return None
    b = fbaba * rdoa
    b -= col(baoa) * bard
    h = b * b
    # one float64 product per capsule, then float32, as cast_capsule's scalars
    h -= a * col([float(baba[k] * oaoa[k] - baoa[k] * baoa[k] - r[k] * r[k] * baba[k])
                  for k in range(len(r))])
    cap_a = np.array([oaoa[k] - r[k] * r[k] for k in range(len(r))], np.float32)
    cap_b = np.array([float(ob[k] @ ob[k]) - r[k] * r[k] for k in range(len(r))], np.float32)
    t, y, on_cyl, miss = _cylinder_entry(a, b, h, bard, col(baoa), fbaba)
    out = np.where(on_cyl & (t > f32(1e-4)), t, INF)
    miss |= on_cyl
    need = np.flatnonzero(~miss)
    if need.size:
        kk = need // dd.size  # the capsule of each ray (dd.size rays per capsule)
        dn = np.broadcast_to(dd, out.shape).reshape(-1)[need]
        out.reshape(-1)[need] = _cap_entries(need, rdoa, bard, dn, y, cap_a[kk], cap_b[kk])
    return out


def cast_box(dx: np.ndarray, dy: np.ndarray, dz: np.ndarray, o: np.ndarray,
             lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slab test of an axis-aligned box for rays ``o + t (dx, dy, dz)`` (full arrays).

    Returns ``t`` (inf on a miss) and the index 0..5 of the face hit (axis*2 + (1 if max side)).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        tn = np.full(dx.shape, -np.inf, dtype=np.float32)
        tf = np.full(dx.shape, np.inf, dtype=np.float32)
        face = np.zeros(dx.shape, dtype=np.int8)
        for ax, d in enumerate((dx, dy, dz)):
            inv = np.float32(1.0) / d
            t1 = (np.float32(lo[ax] - o[ax])) * inv
            t2 = (np.float32(hi[ax] - o[ax])) * inv
            tmin = np.minimum(t1, t2)
            tmax = np.maximum(t1, t2)
            better = tmin > tn
            face = np.where(better, np.int8(ax * 2) + (t2 < t1).astype(np.int8), face)
            tn = np.where(better, tmin, tn)
            tf = np.minimum(tf, tmax)
        hit = (tn <= tf) & (tn > 1e-4)
    return np.where(hit, tn, INF).astype(np.float32), face


def box_normal(face: np.ndarray) -> np.ndarray:
    """Outward normals (N,3) for face indices from :func:`cast_box`."""
    n = np.zeros(face.shape + (3,), dtype=np.float32)
    ax = face // 2
    sign = np.where(face % 2 == 1, 1.0, -1.0).astype(np.float32)
    for a in range(3):
        n[..., a] = np.where(ax == a, sign, 0)
    return n


# --------------------------------------------------------------------------- shadow rays
def segments_hit_ellipsoid(o: np.ndarray, D: np.ndarray, c: np.ndarray, R: np.ndarray,
                           radii: np.ndarray) -> np.ndarray:
    """Do the segments ``o + s D`` (s in [0, 1], D: (N,3)) cross the ellipsoid?"""
    M = (R.T / np.asarray(radii)[:, None]).astype(np.float32)
    op = M @ (np.asarray(o, np.float32) - c.astype(np.float32))
    dp = D @ M.T
    a = np.einsum("ij,ij->i", dp, dp)
    b = dp @ op
    cc = np.float32(op @ op - 1.0)
    h = b * b - a * cc
    sq = np.sqrt(np.maximum(h, 0))
    return (h > 0) & ((-b - sq) < a) & ((-b + sq) > 0)


def segments_hit_capsule(o: np.ndarray, D: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                         r: float) -> np.ndarray:
    """Do the segments ``o + s D`` come within ``r`` of the segment ``pa``-``pb``?"""
    o = np.asarray(o, np.float32)
    e = (pb - pa).astype(np.float32)
    w0 = o - pa.astype(np.float32)
    a = np.einsum("ij,ij->i", D, D)
    b = D @ e
    c = np.float32(e @ e)
    d = D @ w0
    ee = np.float32(e @ w0)
    den = np.maximum(a * c - b * b, 1e-9)
    s = np.clip((b * ee - c * d) / den, 0, 1)
    t = np.clip((b * s + ee) / max(c, 1e-9), 0, 1)
    s = np.clip((b * t - d) / np.maximum(a, 1e-9), 0, 1)
    diff = w0[None, :] + D * s[:, None] - e[None, :] * t[:, None]
    return np.einsum("ij,ij->i", diff, diff) < np.float32(r * r)



def segments_hit_prims(o: np.ndarray, D: np.ndarray, k: np.ndarray, prims: list[Prim],
                       is_ell: np.ndarray) -> np.ndarray:
    """Does segment ``o + s D[n]`` (s in [0, 1]) cross primitive ``prims[k[n]]``? One pass over
    all (segment, primitive) pairs: :func:`segments_hit_ellipsoid` and
    :func:`segments_hit_capsule` with each pair's parameters gathered."""
    f32 = np.float32
    o = np.asarray(o, f32)
    out = np.zeros(len(k), bool)
    ke = is_ell[k]
    ie, ic = np.flatnonzero(ke), np.flatnonzero(~ke)
    if ie.size:
        P = len(prims)
        M = np.zeros((P, 3, 3), f32)
        OP = np.zeros((P, 3), f32)
        for j, p in enumerate(prims):
            if is_ell[j]:
                M[j] = (p.R.T / np.asarray(p.radii)[:, None]).astype(f32)
                OP[j] = M[j] @ (o - p.c.astype(f32))
        kj = k[ie]
        Dn = D[ie]
        dp = [Dn[:, 0] * M[kj, i, 0] + Dn[:, 1] * M[kj, i, 1] + Dn[:, 2] * M[kj, i, 2] for i in range(3)]
        op = OP[kj]
        a = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]
        b = dp[0] * op[:, 0] + dp[1] * op[:, 1] + dp[2] * op[:, 2]
        cc = np.einsum("ij,ij->i", op, op) - f32(1.0)
        h = b * b - a * cc
        sq = np.sqrt(np.maximum(h, 0))
        out[ie] = (h > 0) & ((-b - sq) < a) & ((-b + sq) > 0)
    if ic.size:
        P = len(prims)
        PA = np.zeros((P, 3), f32)
        E = np.zeros((P, 3), f32)
        RR = np.zeros(P, f32)
        for j, p in enumerate(prims):
            if not is_ell[j]:
                PA[j] = p.a
                E[j] = (p.b - p.a).astype(f32)
                RR[j] = p.r * p.r
        kj = k[ic]
        Dn = D[ic]
        e = E[kj]
        w0 = o[None, :] - PA[kj]
        a = np.einsum("ij,ij->i", Dn, Dn)
        b = np.einsum("ij,ij->i", Dn, e)
        c = np.einsum("ij,ij->i", e, e)
        d = np.einsum("ij,ij->i", Dn, w0)
        ee = np.einsum("ij,ij->i", e, w0)
        den = np.maximum(a * c - b * b, f32(1e-9))
        s = np.clip((b * ee - c * d) / den, 0, 1)
        t = np.clip((b * s + ee) / np.maximum(c, f32(1e-9)), 0, 1)
        s = np.clip((b * t - d) / np.maximum(a, f32(1e-9)), 0, 1)
        diff = w0 + Dn * s[:, None] - e * t[:, None]
        out[ic] = np.einsum("ij,ij->i", diff, diff) < RR[kj]
    return out
