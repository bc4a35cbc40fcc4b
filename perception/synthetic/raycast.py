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

from perception.sources.frame import Intrinsics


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


def _dot(x: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rays (x, y, 1) dotted with v: x, y broadcast (a row and a column of the screen box,
    or the same pixels' coordinates).
    """
    return x * v[0] + y * v[1] + v[2]


def _hit_sphere(x: np.ndarray, y: np.ndarray, dd: np.ndarray, c: np.ndarray, r: float
                ) -> np.ndarray:
    """Ray parameter t of the first hit of rays (x, y, 1) from the origin (inf: none)."""
    b = _dot(x, y, c)
    disc = b * b - dd * (c @ c - r * r)
    with np.errstate(invalid="ignore"):
        t = (b - np.sqrt(disc)) / dd
    t[~(disc >= 0)] = np.inf
    return t


def _hit_capsule(x: np.ndarray, y: np.ndarray, dd: np.ndarray, p: Capsule) -> np.ndarray:
    # ray origin 0; capsule = segment a-b swept by radius r. Only the rays that meet the
    # infinite cylinder (h >= 0) can meet the capsule: the rest of the box is skipped.
    ba = p.b - p.a
    oa = -p.a
    baba = ba @ ba
    bard = _dot(x, y, ba)
    baoa = oa @ ba
    qa = baba * dd - bard * bard
    qb = baba * _dot(x, y, oa) - baoa * bard
    qc = baba * (oa @ oa) - baoa * baoa - p.r * p.r * baba
    h = qb * qb - qa * qc
    t = np.full(h.shape, np.inf)
    near = h >= 0
    if not near.any():
        return t
    rows, cols = np.nonzero(near)
    xn, yn = x[0, cols], y[rows, 0]
    qa, qb, h, bard, ddn = qa[near], qb[near], h[near], bard[near], dd[near]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cyl = (-qb - np.sqrt(h)) / qa
    s = baoa + t_cyl * bard
    tn = np.where((s > 0) & (s < baba), t_cyl, np.inf)
    # caps: the sphere at the end the body is hit beyond
    for end, sel in ((p.a, s <= 0), (p.b, s >= baba)):
        if np.any(sel):
            tn[sel] = _hit_sphere(xn[sel], yn[sel], ddn[sel], end, p.r)
    t[near] = tn
    return t


def _hit_box(d: np.ndarray, p: Box) -> tuple[np.ndarray, np.ndarray]:
    """(t, normals) over the screen box: the outward normal of the face each ray enters."""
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
    n = np.moveaxis(p.R[:, axis], 0, -1) * sign[..., None]  # (..., 3): column `axis` of R
    return t, n


def _normals(p: Primitive, x: np.ndarray) -> np.ndarray:
    """Outward surface normals (not unit) at surface points x (n, 3) of `p`."""
    if isinstance(p, Sphere):
        return x - p.c
    if isinstance(p, Capsule):
        ba = p.b - p.a
        s = np.clip(((x - p.a) @ ba) / (ba @ ba), 0.0, 1.0)
        return x - (p.a + s[:, None] * ba)
    return np.broadcast_to(-p.n * np.sign(p.offset or 1.0), x.shape)


Layer = tuple[np.ndarray, np.ndarray, np.ndarray]  # depth (inf: none), cos_i, index; float64


def render_layer(prims: list[Primitive], k: Intrinsics, rays: np.ndarray | None = None,
                 base: Layer | None = None, first_index: int = 0) -> Layer:
    """Ray-cast camera-frame primitives over `base` (a copy is drawn on; default: empty).

    A scene's fixed part (floor, table) is cast once into a layer and every frame's
    moving primitives over it: the same image as casting all of them together, for the
    cost of the moving ones. Primitive i gets the index `first_index + i`.

    Returns:
        depth (h, w) float64 [m] along the optical axis (inf = nothing hit),
        cos_incidence (h, w) float64, index (h, w) int16 of the primitive (-1 = none).
    """
    rays = k.rays() if rays is None else rays
    if base is None:
        depth = np.full((k.height, k.width), np.inf)
        cos_i = np.zeros((k.height, k.width))
        index = np.full((k.height, k.width), -1, dtype=np.int16)
    else:
        depth, cos_i, index = (a.copy() for a in base)
    # rays are (x, y, 1): x depends on the column only, y on the row only
    xs, ys = rays[0, :, 0], rays[:, 0, 1]
    for i, p in enumerate(prims, first_index):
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
        elif isinstance(p, Box):
            t, n_box = _hit_box(d, p)
        else:
            x, y = xs[None, u0:u1], ys[v0:v1, None]
            dd = x * x + y * y + 1.0
            t = (_hit_sphere(x, y, dd, p.c, p.r) if isinstance(p, Sphere)
                 else _hit_capsule(x, y, dd, p))
        z = t  # rays have z = 1, so t is the depth along the axis
        zb = depth[v0:v1, u0:u1]
        closer = z < zb
        if not np.any(closer):
            continue
        zc = z[closer]
        zb[closer] = zc
        dn = d[closer]
        nn = n_box[closer] if isinstance(p, Box) else _normals(p, dn * zc[:, None])
        cosv = -np.einsum("ij,ij->i", nn, dn) / (
            np.linalg.norm(nn, axis=1) * np.linalg.norm(dn, axis=1) + 1e-12)
        cos_i[v0:v1, u0:u1][closer] = np.clip(cosv, 0, 1) * p.albedo
        index[v0:v1, u0:u1][closer] = i
    return depth, cos_i, index


def render(prims: list[Primitive], k: Intrinsics, rays: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray-cast camera-frame primitives.

    Returns:
        depth (h, w) float32 [m] along the optical axis (0 = nothing hit),
        cos_incidence (h, w) float32, index (h, w) int16 of the primitive (-1 = none).
    """
    return finish(render_layer(prims, k, rays))


def finish(layer: Layer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A layer as an image: depth float32 with 0 where nothing was hit, cos_i float32."""
    depth, cos_i, index = layer
    depth = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
    return depth, cos_i.astype(np.float32), index
