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

    Returns node_of (hg, wg) (-1: no node), grid rows, grid cols, indptr, indices, data.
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
    return node_of, rows, cols, indptr, indices[:k].copy(), data[:k].copy()


@njit(cache=True, nogil=True)
def _heap_push(keys, vals, size, key, val):
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return size + 1


@njit(cache=True, nogil=True)
def _heap_pop(keys, vals, size):
    key, val = keys[0], vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= size:
            break
        b = a + 1
        m = b if b < size and keys[b] < keys[a] else a
        if keys[i] <= keys[m]:
            break
        keys[m], keys[i] = keys[i], keys[m]
        vals[m], vals[i] = vals[i], vals[m]
        i = m
    return key, val, size


@njit(cache=True, nogil=True)
def dijkstra_into(indptr, indices, data, sources, limit, dist, pred):
    """Distances from the nearest of `sources` into `dist` (pre-filled with inf) and
    predecessors into `pred` (pre-filled with NO_PRED); nodes beyond `limit` stay inf.
    """
    cap = len(indices) + len(sources) + 1
    keys = np.empty(cap, np.float64)
    vals = np.empty(cap, np.int64)
    size = 0
    for s in sources:
        if dist[s] > 0.0:
            dist[s] = 0.0
            size = _heap_push(keys, vals, size, 0.0, s)
    while size > 0:
        d, u, size = _heap_pop(keys, vals, size)
        if d > dist[u]:
            continue  # a stale entry: u was reached shorter since
        for j in range(indptr[u], indptr[u + 1]):
            v = indices[j]
            nd = d + data[j]
            if nd < dist[v] and nd <= limit:
                dist[v] = nd
                pred[v] = u
                size = _heap_push(keys, vals, size, nd, v)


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
