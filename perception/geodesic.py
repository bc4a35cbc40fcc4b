"""Geodesic distances over the body: an 8-neighbour graph of the subsampled foreground.

Nodes are foreground pixels on a grid of `stride` pixels; edges join
8-neighbours with their 3D distance as weight, and edges longer than `cut_m`
(a depth jump: the arm in front of the torso, the body against the wall) are
left out. Distances come from scipy.sparse.csgraph.dijkstra (undirected).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

# the 8 neighbours in row-major order: a node's neighbours then have increasing node
# indices, so the CSR rows come out sorted (scipy's canonical form) without a sort
_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass
class BodyGraph:
    """The graph of one frame's foreground."""

    rows: np.ndarray  # grid row of each node [px, full resolution]
    cols: np.ndarray  # grid column of each node
    points: np.ndarray  # (n, 3) camera-frame position of each node [m]
    matrix: csr_matrix  # (n, n) symmetric edge weights [m]
    node_of: np.ndarray  # (h_grid, w_grid) node index per grid cell (-1: none)
    stride: int

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.rows)

    def distances(self, sources, return_predecessors: bool = False, limit: float = np.inf):
        """Geodesic distances [m] from one or several source nodes (min over them);
        nodes beyond `limit` are left at inf (much faster for a local search).
        """
        return dijkstra(self.matrix, directed=True, indices=sources, min_only=True,
                        return_predecessors=return_predecessors, limit=limit)

    def components(self) -> tuple[int, np.ndarray]:
        """Connected components: count and label per node."""
        return connected_components(self.matrix, directed=True, connection="weak")


def build_graph(points_grid: np.ndarray, mask_grid: np.ndarray, stride: int,
                cut_m: float = 0.10) -> BodyGraph:
    """Graph over the grid cells where `mask_grid` is set.

    Args:
        points_grid: (hg, wg, 3) camera-frame points of the subsampled image.
        mask_grid: (hg, wg) foreground of the subsampled image.
        stride: pixels between grid cells (the rows and columns kept are full-resolution).
        cut_m: edges longer than this [m] are left out (depth jumps).
    """
    hg, wg = mask_grid.shape
    wp = wg + 2  # the grids below are padded by one cell, so every neighbour exists
    node_pad = np.full((hg + 2) * wp, -1, dtype=np.int32)
    r, c = np.nonzero(mask_grid)
    n = len(r)
    flat = (r + 1) * wp + (c + 1)
    node_pad[flat] = np.arange(n, dtype=np.int32)
    pts = points_grid[r, c]
    coords = np.zeros((3, (hg + 2) * wp))
    coords.reshape(3, hg + 2, wp)[:, 1:-1, 1:-1] = np.moveaxis(points_grid, 2, 0)
    # per node and direction: the neighbour and the 3-D edge length (absent or cut: dropped)
    nb_flat = flat[:, None] + np.array([dr * wp + dc for dr, dc in _OFFSETS])[None, :]
    nbr = node_pad[nb_flat]
    dx, dy, dz = (xk[nb_flat] - xk[flat][:, None] for xk in coords)
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    edge = (nbr >= 0) & (dist < cut_m)
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.count_nonzero(edge, axis=1), out=indptr[1:])
    # both directions of every edge are stored, so each Dijkstra runs directed (scipy would
    # otherwise symmetrise the matrix on every call: most of a local search's cost)
    m = csr_matrix((np.maximum(dist[edge], 1e-6), nbr[edge], indptr), shape=(n, n))  # 0: no edge
    m.has_sorted_indices = True
    node_of = node_pad.reshape(hg + 2, wp)[1:-1, 1:-1].astype(np.int64)
    return BodyGraph(r * stride, c * stride, pts, m, node_of, stride)


def path_to(predecessors: np.ndarray, node: int, limit: int = 100000) -> np.ndarray:
    """Nodes from `node` back to its source along a Dijkstra predecessor array."""
    out = [node]
    while predecessors[out[-1]] >= 0 and len(out) < limit:
        out.append(int(predecessors[out[-1]]))
    return np.array(out)


def sample_route(points: np.ndarray, path: np.ndarray, n: int = 6) -> np.ndarray:
    """`n` points evenly spaced by arc length along a path (source at 0, end at n), (n, 3)."""
    p = points[path[::-1]]  # source first
    if len(p) == 1:
        return np.repeat(p, n, axis=0)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    targets = s[-1] * np.arange(1, n + 1) / n
    return np.stack([np.interp(targets, s, p[:, k]) for k in range(3)], axis=1)


def local_maxima(graph: BodyGraph, d: np.ndarray, min_dist_m: float, nms_m: float = 0.2,
                 max_n: int = 7, max_candidates: int = 40) -> list[int]:
    """Extremities: nodes no neighbour of which is farther (by `d`), at least `min_dist_m`
    out, thinned so that none lies within `nms_m` (geodesic) of a farther one; farthest first.
    Two Dijkstra-free passes plus one multi-source call, whatever the number of branches.
    """
    m = graph.matrix
    finite = np.isfinite(d)
    dv = np.where(finite, d, -1.0)
    counts = np.diff(m.indptr)
    nbr = dv[m.indices]
    starts = m.indptr[:-1]
    nbr_max = np.full(graph.n, -1.0)
    has = counts > 0
    if np.any(has):
        nbr_max[has] = np.maximum.reduceat(nbr, starts[has])
    cand = np.nonzero(finite & (dv >= nbr_max) & (dv >= min_dist_m))[0]
    if len(cand) == 0:
        return []
    cand = cand[np.argsort(-dv[cand])][:max_candidates]
    near = np.atleast_2d(dijkstra(m, directed=True, indices=cand, limit=nms_m))
    taken: list[int] = []
    suppressed = np.zeros(graph.n, bool)
    for row, c in enumerate(cand):
        if suppressed[c]:
            continue
        taken.append(int(c))
        suppressed |= np.isfinite(near[row])
        if len(taken) >= max_n:
            break
    return taken


def bridge_components(graph: BodyGraph, root: int, max_gap_m: float = 0.25,
                      min_size: int = 8) -> BodyGraph:
    """Join the parts that depth jumps cut off the part holding `root` (seen from above:
    the head above the shoulders, an arm below them) by one edge each, across the
    smallest 3D gap, when it is below `max_gap_m`; parts under `min_size` nodes (flying
    pixels) stay apart. Parts are joined nearest first, so a chain of parts is followed.
    """
    from scipy.spatial import cKDTree

    n_c, comp = graph.components()
    if n_c < 2:
        return graph
    sizes = np.bincount(comp, minlength=n_c)
    order = np.argsort(comp, kind="stable")  # the nodes of part c: order[first[c]:first[c + 1]]
    first = np.concatenate([[0], np.cumsum(sizes)])
    joined = np.zeros(n_c, bool)
    pending = [c for c in range(n_c) if c != comp[root] and sizes[c] >= min_size]
    if not pending:
        return graph
    waiting = np.concatenate([order[first[c]:first[c + 1]] for c in pending])
    # per node of a waiting part: its nearest joined node so far and how far it is
    near_d = np.full(graph.n, np.inf)
    near_j = np.full(graph.n, -1, dtype=np.int64)

    def join(c: int) -> None:
        """Part c joins: the waiting nodes measure themselves against it (one k-d tree per
        part, once, instead of a tree of everything joined at every step).
        """
        nonlocal waiting
        joined[c] = True
        waiting = waiting[~joined[comp[waiting]]]
        if len(waiting) == 0:
            return
        nodes = order[first[c]:first[c + 1]]
        d, j = cKDTree(graph.points[nodes]).query(graph.points[waiting], k=1)
        closer = d < near_d[waiting]
        near_d[waiting[closer]] = d[closer]
        near_j[waiting[closer]] = nodes[j[closer]]

    join(int(comp[root]))
    src, dst, w = [], [], []
    while pending:
        gaps = [float(near_d[order[first[c]:first[c + 1]]].min()) for c in pending]
        i = int(np.argmin(gaps))
        gap, c = gaps[i], pending[i]
        if gap > max_gap_m:
            break
        nodes = order[first[c]:first[c + 1]]
        dist = near_d[nodes]
        # every node about as near as the nearest gets its edge: one edge would route all
        # paths through one point (the head joined at one shoulder only)
        near = np.nonzero(dist < gap + 0.03)[0]
        src += nodes[near].tolist()
        dst += near_j[nodes[near]].tolist()
        w += np.maximum(dist[near], 1e-6).tolist()
        pending.pop(i)
        join(c)
    if not src:
        return graph
    m = graph.matrix.tocoo()
    rows = np.concatenate([m.row, src, dst])
    cols = np.concatenate([m.col, dst, src])
    vals = np.concatenate([m.data, w, w])
    mat = csr_matrix((vals, (rows, cols)), shape=m.shape)
    mat.sort_indices()
    return BodyGraph(graph.rows, graph.cols, graph.points, mat, graph.node_of, graph.stride)
