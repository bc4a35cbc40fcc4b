"""Compiled (numba) kernels of the geodesic chain: graph, Dijkstra, components, extremities.

The graph is CSR (indptr, indices, data) with both directions of every edge
stored, so a search runs directed and a component search needs no symmetrising.
The per-frame search is small (~2500 nodes, ~16000 edges) and scipy's graph
calls cost ~0.2 ms each before doing any work, about eight a frame; here one
call costs a few microseconds plus the work. `tests/test_geodesic.py` holds
these kernels against scipy.sparse.csgraph on random graphs and on body graphs.

Indices are int32 (scipy's CSR dtype, so a scipy matrix can share the arrays);
distances float64 [m]; a predecessor of -9999 means none (scipy's convention).
"""

from __future__ import annotations

import numpy as np
from numba import njit

NO_PRED = -9999  # scipy.sparse.csgraph's "no predecessor"

# the 8 neighbours in row-major order: a node's neighbours then have increasing node
# indices, so the CSR rows come out sorted (scipy's canonical form)
_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


@njit(cache=True, nogil=True)
def build_grid_graph(points, mask, cut_m, dr, dc):
    """Nodes where `mask` (hg, wg) is set, row-major; an edge to each 8-neighbour node
    whose 3D distance (from `points`, (hg, wg, 3) [m]) is below `cut_m`.

    Returns node_of (hg, wg) (-1: no node), grid rows, grid cols, node points (n, 3),
    indptr, indices, data.
    """
    hg, wg = mask.shape
    node_of = np.full((hg, wg), -1, np.int64)
    n = 0
    for r in range(hg):
        for c in range(wg):
            if mask[r, c]:
                node_of[r, c] = n
                n += 1
    rows = np.empty(n, np.int64)
    cols = np.empty(n, np.int64)
    pts = np.empty((n, 3))
    indptr = np.zeros(n + 1, np.int32)
    indices = np.empty(8 * n, np.int32)
    data = np.empty(8 * n, np.float64)
    k = 0
    i = 0
    for r in range(hg):
        for c in range(wg):
            if not mask[r, c]:
                continue
            rows[i] = r
            cols[i] = c
            x, y, z = points[r, c, 0], points[r, c, 1], points[r, c, 2]
            pts[i, 0], pts[i, 1], pts[i, 2] = x, y, z
            for o in range(8):
                rr = r + dr[o]
                cc = c + dc[o]
                if rr < 0 or rr >= hg or cc < 0 or cc >= wg:
                    continue
                j = node_of[rr, cc]
                if j < 0:
                    continue
                ex = points[rr, cc, 0] - x
                ey = points[rr, cc, 1] - y
                ez = points[rr, cc, 2] - z
                d = np.sqrt(ex * ex + ey * ey + ez * ez)
                if d < cut_m:
                    indices[k] = j
                    data[k] = max(d, 1e-6)  # 0 would read as "no edge" in a scipy matrix
                    k += 1
            i += 1
            indptr[i] = k
    return node_of, rows, cols, pts, indptr, indices[:k].copy(), data[:k].copy()


@njit(cache=True, nogil=True)
def dijkstra_into(indptr, indices, data, sources, limit, dist, pred):
    """Distances from the nearest of `sources` into `dist` (pre-filled with inf) and
    predecessors into `pred` (pre-filled with NO_PRED); nodes beyond `limit` stay inf.

    A binary heap of node ids keyed by `dist`, with each node's place in it (`pos`), so
    a shorter path moves the node up instead of adding an entry: the heap holds the
    frontier only.
    """
    n = len(indptr) - 1
    heap = np.empty(n, np.int64)
    pos = np.full(n, -1, np.int64)  # -1: not reached yet, -2: settled
    size = 0
    for s in sources:
        if pos[s] == -1:
            dist[s] = 0.0
            heap[size] = s
            pos[s] = size
            size += 1  # all keys 0: already a heap
    while size > 0:
        u = heap[0]
        pos[u] = -2
        size -= 1
        if size > 0:  # the last entry sifts down from the root
            last = heap[size]
            dl = dist[last]
            i = 0
            while True:
                a = 2 * i + 1
                if a >= size:
                    break
                b = a + 1
                m = b if b < size and dist[heap[b]] < dist[heap[a]] else a
                if dist[heap[m]] >= dl:
                    break
                heap[i] = heap[m]
                pos[heap[i]] = i
                i = m
            heap[i] = last
            pos[last] = i
        du = dist[u]
        for j in range(indptr[u], indptr[u + 1]):
            v = indices[j]
            if pos[v] == -2:
                continue
            nd = du + data[j]
            if nd < dist[v] and nd <= limit:
                dist[v] = nd
                pred[v] = u
                i = pos[v]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:  # sift up
                    p = (i - 1) >> 1
                    if dist[heap[p]] <= nd:
                        break
                    heap[i] = heap[p]
                    pos[heap[i]] = i
                    i = p
                heap[i] = v
                pos[v] = i


@njit(cache=True, nogil=True)
def dijkstra_rows(indptr, indices, data, sources, limit):
    """One row of distances per source (each its own search, bounded by `limit`)."""
    n = len(indptr) - 1
    out = np.full((len(sources), n), np.inf)
    pred = np.empty(n, np.int64)
    one = np.empty(1, np.int64)
    for i in range(len(sources)):
        one[0] = sources[i]
        dijkstra_into(indptr, indices, data, one, limit, out[i], pred)
    return out


@njit(cache=True, nogil=True)
def components(indptr, indices, mask):
    """Connected components of the nodes where `mask` is set (edges to other nodes are
    ignored): count, and a label per node (-1 off the mask), numbered in the order of
    each component's lowest node.
    """
    n = len(indptr) - 1
    label = np.full(n, -1, np.int64)
    stack = np.empty(n, np.int64)
    count = 0
    for s in range(n):
        if not mask[s] or label[s] >= 0:
            continue
        label[s] = count
        top = 0
        stack[0] = s
        top = 1
        while top > 0:
            top -= 1
            u = stack[top]
            for j in range(indptr[u], indptr[u + 1]):
                v = indices[j]
                if mask[v] and label[v] < 0:
                    label[v] = count
                    stack[top] = v
                    top += 1
        count += 1
    return count, label


@njit(cache=True, nogil=True)
def local_maxima(indptr, indices, data, d, min_dist_m, nms_m, max_n, max_candidates):
    """Nodes no neighbour of which is farther by `d`, at least `min_dist_m` out, farthest
    first, the `max_candidates` farthest of them thinned so that none lies within `nms_m`
    (geodesic) of a farther one taken; at most `max_n`.
    """
    n = len(d)
    cand = np.empty(n, np.int64)
    nc = 0
    for i in range(n):
        di = d[i]
        if not np.isfinite(di) or di < min_dist_m:
            continue
        best = -1.0
        for j in range(indptr[i], indptr[i + 1]):
            dv = d[indices[j]]
            if np.isfinite(dv) and dv > best:
                best = dv
        if di >= best:
            cand[nc] = i
            nc += 1
    keys = np.empty(nc)
    for i in range(nc):
        keys[i] = -d[cand[i]]
    order = np.argsort(keys)  # farthest first
    taken = np.empty(max_n, np.int64)
    nt = 0
    suppressed = np.zeros(n, np.bool_)
    dist = np.empty(n, np.float64)
    pred = np.empty(n, np.int64)
    one = np.empty(1, np.int64)
    for r in range(min(nc, max_candidates)):
        if nt >= max_n:
            break
        c = cand[order[r]]
        if suppressed[c]:
            continue
        taken[nt] = c
        nt += 1
        for v in range(n):
            dist[v] = np.inf
        one[0] = c
        dijkstra_into(indptr, indices, data, one, nms_m, dist, pred)
        for v in range(n):
            if dist[v] < np.inf:
                suppressed[v] = True
    return taken[:nt]


@njit(cache=True, nogil=True)
def path_to(pred, node, limit):
    """Nodes from `node` back to its source along a predecessor array."""
    out = np.empty(min(limit, len(pred) + 1), np.int64)
    out[0] = node
    k = 1
    while k < len(out) and pred[out[k - 1]] >= 0:
        out[k] = pred[out[k - 1]]
        k += 1
    return out[:k]


@njit(cache=True, nogil=True)
def sample_polyline(points, path, n):
    """`n` points evenly spaced by arc length along points[path[::-1]] (the path runs from
    its end back to its source; the samples from the source: at 1/n, 2/n, ..., 1 of the
    length), (n, 3).
    """
    m = len(path)
    out = np.empty((n, 3))
    s = np.zeros(m)
    for i in range(1, m):
        a, b = path[m - i], path[m - 1 - i]
        e0 = points[b, 0] - points[a, 0]
        e1 = points[b, 1] - points[a, 1]
        e2 = points[b, 2] - points[a, 2]
        s[i] = s[i - 1] + np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    j = 0
    for k in range(n):
        if m == 1:
            for e in range(3):
                out[k, e] = points[path[0], e]
            continue
        t = s[m - 1] * (k + 1) / n
        while j < m - 2 and s[j + 1] < t:
            j += 1
        seg = s[j + 1] - s[j]
        f = (t - s[j]) / seg if seg > 0 else 1.0
        f = min(max(f, 0.0), 1.0)
        a, b = path[m - 1 - j], path[m - 2 - j]
        for e in range(3):
            out[k, e] = points[a, e] + f * (points[b, e] - points[a, e])
    return out


@njit(cache=True, nogil=True)
def nearest_sq_distance(points, p):
    """The smallest squared distance from p (3,) to the rows of points (n, 3) (inf if none)."""
    best = np.inf
    for i in range(points.shape[0]):
        dx, dy, dz = points[i, 0] - p[0], points[i, 1] - p[1], points[i, 2] - p[2]
        best = min(best, dx * dx + dy * dy + dz * dz)
    return best


@njit(cache=True, nogil=True)
def within(points, p, radius, mask, inside=True):
    """Clear the mask of the rows of points (n, 3) at radius or farther from p (3,);
    `inside` False: of those nearer than radius instead (keep the ones farther).
    """
    r2 = radius * radius
    for i in range(points.shape[0]):
        if mask[i]:
            dx, dy, dz = points[i, 0] - p[0], points[i, 1] - p[1], points[i, 2] - p[2]
            d2 = dx * dx + dy * dy + dz * dz
            mask[i] = d2 < r2 if inside else d2 > r2


@njit(cache=True, nogil=True)
def label_extent(labels, n, v):
    """Per label 0..n-1, max - min of `v` over the nodes carrying it (labels < 0 skipped;
    -inf for a label no node carries).
    """
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    for i in range(len(labels)):
        c = labels[i]
        if c >= 0:
            lo[c] = min(lo[c], v[i])
            hi[c] = max(hi[c], v[i])
    return hi - lo


@njit(cache=True, nogil=True)
def rises_within(d_from, d_head, radius, level):
    """Whether any node nearer than `radius` in `d_from` lies beyond `level` in `d_head`."""
    for i in range(len(d_from)):
        if d_from[i] < radius and d_head[i] > level:
            return True
    return False


@njit(cache=True, nogil=True)
def first_below(v, level):
    """The first index where `v` < `level`, or -1."""
    for i in range(len(v)):
        if v[i] < level:
            return i
    return -1
