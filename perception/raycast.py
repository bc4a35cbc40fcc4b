"""A vectorised ray caster of spheres, capsules and oriented boxes (camera frame).

Each primitive is intersected only with the pixels inside its projected
bounding box, so a frame costs about the screen area of the scene, not
pixels x primitives. Returns depth along the optical axis, the cosine of the
incidence angle (for a ToF amplitude image) and the index of the primitive
seen at each pixel (for ground-truth masks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.frame import Intrinsics


@dataclass(frozen=True)
class Sphere:
    """Centre c, radius r [m]."""

    c: np.ndarray
    r: float
    albedo: float = 1.0


@dataclass(frozen=True)
class Capsule:
    """Segment a-b with radius r [m]."""

    a: np.ndarray
    b: np.ndarray
    r: float
    albedo: float = 1.0


@dataclass(frozen=True)
class Box:
    """Centre c, rotation R (columns = box axes), half extents h [m]."""

    c: np.ndarray
    R: np.ndarray
    h: np.ndarray
    albedo: float = 1.0


@dataclass(frozen=True)
class Plane:
    """The half-space below a plane: points x with n . x <= offset (n unit) [m]."""

    n: np.ndarray
    offset: float
    albedo: float = 1.0


Primitive = Sphere | Capsule | Box | Plane


def _bound(p: Primitive) -> tuple[np.ndarray, float]:
    if isinstance(p, Sphere):
        return p.c, p.r
    if isinstance(p, Capsule):
        return (p.a + p.b) / 2, np.linalg.norm(p.b - p.a) / 2 + p.r
    return p.c, float(np.linalg.norm(p.h))


def _corners(p: Primitive) -> np.ndarray | None:
    """Points whose convex hull holds the primitive (for a tight screen box), or None."""
    if isinstance(p, Box):
        s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return p.c + (s * p.h) @ p.R.T
    if isinstance(p, Capsule):
        s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * p.r
        return np.vstack([p.a + s, p.b + s])
    return None


def _screen_rect(pts: np.ndarray, k: Intrinsics) -> tuple[int, int, int, int] | None:
    """Pixel rectangle of points all in front of the camera; None if off screen."""
    z = pts[:, 2]
    if np.any(z <= 0.05):
        return (0, k.width, 0, k.height) if np.any(z > 0.05) else None
    u = k.fx * pts[:, 0] / z + k.cx
    v = k.fy * pts[:, 1] / z + k.cy
    u0, u1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 2, k.width)
    v0, v1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 2, k.height)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, u1, v0, v1


def _screen_box(c: np.ndarray, r: float, k: Intrinsics) -> tuple[int, int, int, int] | None:
    """Pixel rectangle (u0, u1, v0, v1) that holds a sphere's image; None if invisible."""
    if c[2] + r <= 0.05:
        return None
    zmin = max(c[2] - r, 0.05)
    # conservative: the sphere's extent at its nearest depth
    us = np.array([(c[0] - r) / zmin, (c[0] + r) / zmin, (c[0] - r) / (c[2] + r), (c[0] + r) / (c[2] + r)])
    vs = np.array([(c[1] - r) / zmin, (c[1] + r) / zmin, (c[1] - r) / (c[2] + r), (c[1] + r) / (c[2] + r)])
    u0 = int(np.floor(k.fx * us.min() + k.cx)) - 1
    u1 = int(np.ceil(k.fx * us.max() + k.cx)) + 2
    v0 = int(np.floor(k.fy * vs.min() + k.cy)) - 1
    v1 = int(np.ceil(k.fy * vs.max() + k.cy)) + 2
    u0, v0 = max(u0, 0), max(v0, 0)
    u1, v1 = min(u1, k.width), min(v1, k.height)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, u1, v0, v1


def _hit_sphere(d: np.ndarray, p: Sphere) -> tuple[np.ndarray, np.ndarray]:
    dd = np.einsum("...i,...i", d, d)
    b = d @ p.c
    disc = b * b - dd * (p.c @ p.c - p.r * p.r)
    t = (b - np.sqrt(np.maximum(disc, 0))) / dd
    t[disc < 0] = np.inf
    n = d * np.where(np.isfinite(t), t, 0.0)[..., None] - p.c
    return t, n


def _hit_capsule(d: np.ndarray, p: Capsule) -> tuple[np.ndarray, np.ndarray]:
    # ray origin 0; capsule = segment a-b swept by radius r
    ba = p.b - p.a
    oa = -p.a
    baba = ba @ ba
    bard = d @ ba
    baoa = oa @ ba
    rdoa = d @ oa
    oaoa = oa @ oa
    dd = np.einsum("...i,...i", d, d)
    qa = baba * dd - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - p.r * p.r * baba
    h = qb * qb - qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cyl = (-qb - np.sqrt(np.maximum(h, 0))) / qa
    y = baoa + t_cyl * bard
    t = np.where((h >= 0) & (y > 0) & (y < baba), t_cyl, np.inf)
    # caps: the sphere at the end the body is hit beyond
    for end, sel in ((p.a, y <= 0), (p.b, y >= baba)):
        need = (h >= 0) & sel & ~np.isfinite(t)
        if np.any(need):
            dn = d[need]
            b = dn @ end
            disc = b * b - dd[need] * (end @ end - p.r * p.r)
            ts = (b - np.sqrt(np.maximum(disc, 0))) / dd[need]
            ts[disc < 0] = np.inf
            t[need] = ts
    hit = d * np.where(np.isfinite(t), t, 0)[..., None]
    s = np.clip(((hit - p.a) @ ba) / baba, 0, 1)
    n = hit - (p.a + s[..., None] * ba)
    return t, n


def _hit_box(d: np.ndarray, p: Box) -> tuple[np.ndarray, np.ndarray]:
    o = -p.c @ p.R  # ray origin and directions in box coordinates
    db = d @ p.R
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / db
        t1 = (-p.h - o) * inv
        t2 = (p.h - o) * inv
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    axis = np.argmax(tmin, axis=-1)
    tn = np.take_along_axis(tmin, axis[..., None], -1)[..., 0]
    tf = tmax.min(axis=-1)
    t = np.where((tn <= tf) & (tf > 0) & (tn > 0), tn, np.inf)
    sign = -np.sign(np.take_along_axis(db, axis[..., None], -1))[..., 0]
    n = p.R[:, axis].T.reshape(*axis.shape, 3) * sign[..., None] if axis.ndim else p.R[:, axis] * sign
    return t, n


def render(prims: list[Primitive], k: Intrinsics, rays: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray-cast camera-frame primitives.

    Returns:
        depth (h, w) float32 [m] along the optical axis (0 = nothing hit),
        cos_incidence (h, w) float32, index (h, w) int16 of the primitive (-1 = none).
    """
    rays = k.rays() if rays is None else rays
    depth = np.full((k.height, k.width), np.inf)
    cos_i = np.zeros((k.height, k.width))
    index = np.full((k.height, k.width), -1, dtype=np.int16)
    for i, p in enumerate(prims):
        if isinstance(p, Plane):
            box = (0, k.width, 0, k.height)
        else:
            pts = _corners(p)
            box = _screen_rect(pts, k) if pts is not None else _screen_box(*_bound(p), k)
        if box is None:
            continue
        u0, u1, v0, v1 = box
        d = rays[v0:v1, u0:u1]
        if isinstance(p, Plane):
            dn = d @ p.n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = p.offset / dn
            t = np.where((dn > 1e-9) & (t > 0) if p.offset > 0 else (dn < -1e-9) & (t > 0), t, np.inf)
            n = np.broadcast_to(-p.n * np.sign(p.offset or 1.0), d.shape)
        elif isinstance(p, Sphere):
            t, n = _hit_sphere(d, p)
        elif isinstance(p, Capsule):
            t, n = _hit_capsule(d, p)
        else:
            t, n = _hit_box(d, p)
        z = t  # rays have z = 1, so t is the depth along the axis
        zb = depth[v0:v1, u0:u1]
        closer = z < zb
        if not np.any(closer):
            continue
        zb[closer] = z[closer]
        nn = n[closer]
        dn = d[closer]
        cosv = -np.einsum("ij,ij->i", nn, dn) / (
            np.linalg.norm(nn, axis=1) * np.linalg.norm(dn, axis=1) + 1e-12)
        cos_i[v0:v1, u0:u1][closer] = np.clip(cosv, 0, 1) * p.albedo
        index[v0:v1, u0:u1][closer] = i
    depth[~np.isfinite(depth)] = 0
    return depth.astype(np.float32), cos_i.astype(np.float32), index
