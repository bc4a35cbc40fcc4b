"""Compiled (numba) kernel of the hand at a branch end: its pixels up to the wrist, centroid,
area and axes (`HandTracker._hand_from_tip` is the Python face of it, and the docs of
each step are there).

Called ~8 times a frame, once per extremity; in numpy it was ~60 small array operations
a call (~0.7 ms), here one call. The outcome is a status code (`WHY`), so the caller
can say why a branch end is not a hand.
"""

from __future__ import annotations

import numpy as np
from numba import njit

HAND = 0
WHY = {
    1: "too few nodes",
    2: "too few nodes near the branch line",
    3: "not elongated",
    4: "too few pixels",
    5: "cut by the image border",
    6: "area",
}


@njit(cache=True, nogil=True)
def eigh3(a):
    """Eigenvalues (ascending) and unit eigenvectors (columns) of a symmetric 3x3 matrix,
    by cyclic Jacobi rotations (what np.linalg.eigh gives, up to the vectors' signs;
    written out because numba's LAPACK binding takes seconds more to compile).
    """
    A = a.copy()
    V = np.eye(3)
    scale = abs(A[0, 0]) + abs(A[1, 1]) + abs(A[2, 2]) + 1e-300
    for sweep in range(90):  # 30 sweeps of the three (p, q) pairs
        if sweep % 3 == 0:
            off = A[0, 1] * A[0, 1] + A[0, 2] * A[0, 2] + A[1, 2] * A[1, 2]
            if off <= 1e-36 * scale * scale:
                break
        p = 0 if sweep % 3 < 2 else 1
        q = 1 if sweep % 3 == 0 else 2
        if A[p, q] == 0.0:
            continue
        theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
        t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
        if theta < 0:
            t = -t
        c = 1.0 / np.sqrt(t * t + 1.0)
        s = t * c
        for k in range(3):  # A J, then J^T (A J); V J
            akp = A[k, p]
            akq = A[k, q]
            A[k, p] = c * akp - s * akq
            A[k, q] = s * akp + c * akq
        for k in range(3):
            apk = A[p, k]
            aqk = A[q, k]
            A[p, k] = c * apk - s * aqk
            A[q, k] = s * apk + c * aqk
        for k in range(3):
            vkp = V[k, p]
            vkq = V[k, q]
            V[k, p] = c * vkp - s * vkq
            V[k, q] = s * vkp + c * vkq
    order = np.zeros(3, np.int64)  # ascending eigenvalues (a 3-element insertion sort)
    for j in range(3):
        order[j] = j
    for j in range(1, 3):
        i = j
        while i > 0 and A[order[i], order[i]] < A[order[i - 1], order[i - 1]]:
            tmp = order[i]
            order[i] = order[i - 1]
            order[i - 1] = tmp
            i -= 1
    vecs = np.empty((3, 3))
    vals = np.empty(3)
    for j in range(3):
        vals[j] = A[order[j], order[j]]
        for k in range(3):
            vecs[k, j] = V[k, order[j]]
    return vals, vecs


@njit(cache=True, nogil=True)
def _moments(p, w, sel):
    """Weighted mean (3,) and covariance (3, 3) of the rows of p where sel."""
    mean = np.zeros(3)
    tot = 0.0
    for i in range(p.shape[0]):
        if sel[i]:
            tot += w[i]
            for j in range(3):
                mean[j] += w[i] * p[i, j]
    for j in range(3):
        mean[j] /= tot
    cov = np.zeros((3, 3))
    for i in range(p.shape[0]):
        if sel[i]:
            for j in range(3):
                dj = p[i, j] - mean[j]
                for k in range(j, 3):
                    cov[j, k] += w[i] * dj * (p[i, k] - mean[k])
    for j in range(3):
        for k in range(j, 3):
            cov[j, k] /= tot
            cov[k, j] = cov[j, k]
    return mean, cov


@njit(cache=True, nogil=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _elongated_across_ray(mean, cov):
    """Whether a branch is elongated seen across the view ray: its covariance with the
    ray's direction (through the nodes' mean) projected out. Depth noise of tens of mm
    at 2 m widens a limb in 3-D (and shortens the stretch of it within the geodesic
    reach, whose paths it makes zigzag); across the ray it does neither.
    """
    v = mean / np.sqrt(_dot(mean, mean))
    P = np.eye(3)
    for i in range(3):
        for j in range(3):
            P[i, j] -= v[i] * v[j]
    ev, _ = eigh3(P @ cov @ P)
    return ev[2] >= 1.56 * ev[1]


@njit(cache=True, nogil=True)
def _width_profile(along, area_px, k, lo_a, bins, hist):
    """Fill `hist` with the area per 1-cm bin along the axis from `lo_a` (the last bin
    takes the rest) and `bins` with each point's bin; a point before `lo_a` gets bin
    len(hist), which no wrist selects.
    """
    nb = len(hist)
    hist[:] = 0.0
    for i in range(k):
        if along[i] < lo_a:
            bins[i] = nb
            continue
        b = min(int((along[i] - lo_a) / 0.01), nb - 1)
        bins[i] = b
        hist[b] += area_px[i]


@njit(cache=True, nogil=True)
def _after_leading_gap(hist):
    """The bin after the last run of 2 empty bins of the width profile `hist` (area per
    1-cm bin from the tip) that starts before a third of its area (0: none).
    """
    tot = 0.0
    for i in range(len(hist)):
        tot += hist[i]
    start = 0
    acc = 0.0
    for i in range(len(hist) - 1):
        if acc > tot / 3.0:
            break
        if hist[i] == 0.0 and hist[i + 1] == 0.0:
            start = i + 2
        acc += hist[i]
    return start


@njit(cache=True, nogil=True)
def hand_from_tip(points, rows, cols, stride, d_tip, allowed, tip, raw, smooth, rays, fx, fy,
                  reach, nb, lo, hi, wrist_default, need_elongated, across_ray, noise_sigma_1m,
                  min_area, max_area, border_fraction):
    """The hand grown from node `tip` (see `HandTracker._hand_from_tip`).

    Returns (status, value, centroid (3,), R (3, 3), axis (3,), area, pixel rows, pixel
    cols); status HAND (0) or a key of `WHY`, value the elongation (status 3) or the
    area (status 6).
    """
    empty = np.zeros(0, np.int64)
    z3 = np.zeros(3)
    no_r = np.zeros((3, 3))  # the rotation returned with a refusal (unused)
    n = len(d_tip)
    near = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if allowed[i] and d_tip[i] < reach:
            near[m] = i
            m += 1
    if m < 3:
        return 1, 0.0, z3, no_r, z3, 0.0, empty, empty
    tip_p = points[tip].copy()
    # only nodes near the branch's line: the mean direction to the far half of them
    n_far = 0
    ax0 = np.zeros(3)
    for a in range(m):
        if d_tip[near[a]] > 0.5 * reach:
            n_far += 1
    for a in range(m):
        if n_far < 2 or d_tip[near[a]] > 0.5 * reach:
            for j in range(3):
                ax0[j] += points[near[a], j] - tip_p[j]
    na = np.sqrt(_dot(ax0, ax0))
    if na > 1e-6 * (n_far if n_far >= 2 else m):
        for j in range(3):
            ax0[j] /= na
        k = 0
        for a in range(m):
            node = near[a]
            rx = points[node, 0] - tip_p[0]
            ry = points[node, 1] - tip_p[1]
            rz = points[node, 2] - tip_p[2]
            t = rx * ax0[0] + ry * ax0[1] + rz * ax0[2]
            rx -= t * ax0[0]
            ry -= t * ax0[1]
            rz -= t * ax0[2]
            if rx * rx + ry * ry + rz * rz < 0.13 * 0.13:
                near[k] = node
                k += 1
        m = k
    if m < 3:
        return 2, 0.0, z3, no_r, z3, 0.0, empty, empty
    pn = np.empty((m, 3))
    for a in range(m):
        for j in range(3):
            pn[a, j] = points[near[a], j]
    mean0, cov0 = _moments(pn, np.ones(m), np.ones(m, np.bool_))
    ev0, _ = eigh3(cov0)
    # sqrt ratio 1.25; torso corners 1.03-1.3
    if need_elongated and ev0[2] < 1.56 * ev0[1] and not (
            across_ray and _elongated_across_ray(mean0, cov0)):
        return 3, np.sqrt(ev0[2] / max(ev0[1], 1e-12)), z3, no_r, z3, 0.0, empty, empty
    # the full-resolution pixels of these grid cells with a depth near their cell's
    h, w = raw.shape
    cap = m * stride * stride
    rr = np.empty(cap, np.int64)
    cc = np.empty(cap, np.int64)
    dd = np.empty(cap)
    area_px = np.empty(cap)
    p = np.empty((cap, 3))
    ps = np.empty((cap, 3))  # the same pixels at the filtered depth (axis, width profile)
    k = 0
    for a in range(m):
        node = near[a]
        zref = points[node, 2]
        tol = 0.04 + 3.0 * noise_sigma_1m * zref * zref
        for i in range(stride):
            r = rows[node] + i
            for j in range(stride):
                c = cols[node] + j
                if r >= h or c >= w:
                    continue
                z = raw[r, c]
                if np.isfinite(z) and z > 0 and abs(z - zref) < tol:
                    rr[k] = r
                    cc[k] = c
                    dd[k] = d_tip[node]
                    area_px[k] = (z / fx) * (z / fy)
                    zs = smooth[r, c]
                    if not (np.isfinite(zs) and abs(zs - zref) < tol):
                        zs = z  # the filter's value of a rim pixel can be the background's
                    for e in range(3):
                        p[k, e] = rays[r, c, e] * z
                        ps[k, e] = rays[r, c, e] * zs
                    k += 1
    if k < 5:
        return 4, 0.0, z3, no_r, z3, 0.0, empty, empty
    # the branch axis: principal direction of hand + forearm, pointing to the forearm
    mean, cov = _moments(ps[:k], area_px[:k], np.ones(k, np.bool_))
    _, vecs = eigh3(cov)
    axis = np.empty(3)
    for j in range(3):
        axis[j] = vecs[j, 2]
    far = np.empty(k, np.bool_)
    n_far = 0
    for i in range(k):
        far[i] = dd[i] > 0.6 * reach
        n_far += far[i]
    ref = mean
    if n_far >= 3:
        ref, _ = _moments(ps[:k], np.ones(k), far)
    if (ref[0] - tip_p[0]) * axis[0] + (ref[1] - tip_p[1]) * axis[1] \
            + (ref[2] - tip_p[2]) * axis[2] < 0:
        for j in range(3):
            axis[j] = -axis[j]
    along = np.empty(k)
    lo_a = np.inf
    for i in range(k):
        along[i] = ((ps[i, 0] - tip_p[0]) * axis[0] + (ps[i, 1] - tip_p[1]) * axis[1]
                    + (ps[i, 2] - tip_p[2]) * axis[2])
        lo_a = min(lo_a, along[i])
    # width profile: metric area per cm along the axis, from the most distal point; the
    # wrist is where the sections stay clearly narrower (< 70 %) than the widest before
    # a speck of flying pixels before the fingers (the graph bridges gaps up to its cut
    # length) is no part of the hand: the profile starts after the last gap of 2 cm or
    # more before the first third of the area
    bins = np.empty(k, np.int64)
    hist = np.zeros(nb)
    _width_profile(along, area_px, k, lo_a, bins, hist)
    start = _after_leading_gap(hist)
    if start > 0:
        _width_profile(along, area_px, k, lo_a + 0.01 * start, bins, hist)
    prof = np.empty(nb)
    run_max = np.empty(nb)
    best = -np.inf
    for i in range(nb):
        s = hist[i]
        if i > 0:
            s += hist[i - 1]
        if i < nb - 1:
            s += hist[i + 1]
        prof[i] = s / 3.0
        best = max(best, prof[i])
        run_max[i] = best
    # the start of the last run of narrow sections (an earlier short dip is a gap between
    # fingers)
    wrist = wrist_default
    last = -10
    for i in range(lo, hi):
        if prof[i] < 0.7 * run_max[i - 1]:
            if i != last + 1:
                wrist = i
            last = i
    n_sel = 0
    n_edge = 0
    area = 0.0
    for i in range(k):
        if bins[i] <= wrist:
            rr[n_sel], cc[n_sel], area_px[n_sel] = rr[i], cc[i], area_px[i]
            for e in range(3):
                p[n_sel, e] = p[i, e]
            area += area_px[i]
            if rr[i] <= 2 or cc[i] <= 2 or rr[i] >= h - 3 or cc[i] >= w - 3:
                n_edge += 1
            n_sel += 1
    if n_edge > max(2.0, border_fraction * n_sel):
        return 5, 0.0, z3, no_r, z3, 0.0, empty, empty
    if not (min_area <= area <= max_area):
        return 6, area, z3, no_r, z3, area, empty, empty
    centroid, cov = _moments(p[:n_sel], area_px[:n_sel], np.ones(n_sel, np.bool_))
    _, evecs = eigh3(cov)
    sign = -1.0 if _dot(evecs[:, 0], centroid) > 0 else 1.0  # the visible side faces the camera
    R = np.empty((3, 3))  # columns x (wrist -> fingers, in the hand's plane), y, z (normal)
    for j in range(3):
        R[j, 2] = sign * evecs[j, 0]
    an = _dot(axis, R[:, 2])
    for j in range(3):
        R[j, 0] = -axis[j] + an * R[j, 2]
    if np.sqrt(_dot(R[:, 0], R[:, 0])) < 1e-6:
        en = _dot(evecs[:, 2], R[:, 2])
        for j in range(3):
            R[j, 0] = evecs[j, 2] - en * R[j, 2]
    nx = np.sqrt(_dot(R[:, 0], R[:, 0]))
    for j in range(3):
        R[j, 0] /= nx
    R[0, 1] = R[1, 2] * R[2, 0] - R[2, 2] * R[1, 0]
    R[1, 1] = R[2, 2] * R[0, 0] - R[0, 2] * R[2, 0]
    R[2, 1] = R[0, 2] * R[1, 0] - R[1, 2] * R[0, 0]
    return HAND, 0.0, centroid, R, axis, area, rr[:n_sel].copy(), cc[:n_sel].copy()
