"""Geodesic distances over the body: an 8-neighbour graph of the subsampled foreground.

Nodes are foreground pixels on a grid of `stride` pixels; edges join
8-neighbours with their 3D distance as weight, and edges longer than `cut_m`
(a depth jump: the arm in front of the torso, the body against the wall) are
left out. The searches (Dijkstra, components, extremities) are the compiled
kernels of `perception.kernels.graph`; `BodyGraph.matrix` gives the same graph
to scipy where a step wants it (joining parts across gaps).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix

from perception.kernels import graph as gk


@dataclass
class BodyGraph:
    """The graph of one frame's foreground (CSR, both directions of every edge stored)."""

    rows: np.ndarray  # grid row of each node [px, full resolution]
    cols: np.ndarray  # grid column of each node
    points: np.ndarray  # (n, 3) camera-frame position of each node [m]
    indptr: np.ndarray  # (n + 1,) int32 CSR row starts
    indices: np.ndarray  # int32 neighbour of each edge
    data: np.ndarray  # float64 length of each edge [m]
    node_of: np.ndarray  # (h_grid, w_grid) node index per grid cell (-1: none)
    stride: int
    _matrix: csr_matrix | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.rows)

    @property
    def matrix(self) -> csr_matrix:
        """The edge weights as a scipy matrix (shares the arrays; made on first use)."""
        if self._matrix is None:
            m = csr_matrix((self.data, self.indices, self.indptr), shape=(self.n, self.n))
            m.has_sorted_indices = True
            self._matrix = m
        return self._matrix

    def with_matrix(self, m: csr_matrix) -> BodyGraph:
        """The same nodes with the edges of `m` (symmetric, as built here)."""
        m = m.tocsr()
        m.sort_indices()
        return BodyGraph(self.rows, self.cols, self.points, m.indptr.astype(np.int32),
                         m.indices.astype(np.int32), m.data.astype(np.float64),
                         self.node_of, self.stride)

    def distances(self, sources, return_predecessors: bool = False, limit: float = np.inf):
        """Geodesic distances [m] from one or several source nodes (min over them);
        nodes beyond `limit` are left at inf (much faster for a local search). With
        `return_predecessors`: (distances, predecessors, sources) as scipy's dijkstra
        with min_only gives them.
        """
        src = np.atleast_1d(np.asarray(sources, dtype=np.int64))
        dist = np.full(self.n, np.inf)
        pred = np.full(self.n, gk.NO_PRED, dtype=np.int64)
        gk.dijkstra_into(self.indptr, self.indices, self.data, src, float(limit), dist, pred)
        if return_predecessors:
            return dist, pred, src
        return dist

    def distance_rows(self, sources, limit: float = np.inf) -> np.ndarray:
        """(len(sources), n): one bounded search per source."""
        src = np.asarray(sources, dtype=np.int64).reshape(-1)
        return gk.dijkstra_rows(self.indptr, self.indices, self.data, src, float(limit))

    def components(self, mask: np.ndarray | None = None) -> tuple[int, np.ndarray]:
        """Connected components (of the nodes in `mask` only, when given): count and a
        label per node (-1: off the mask).
        """
        if mask is None:
            mask = np.ones(self.n, bool)
        return gk.components(self.indptr, self.indices, mask)


def build_graph(points_grid: np.ndarray, mask_grid: np.ndarray, stride: int,
                cut_m: float = 0.10) -> BodyGraph:
    """Graph over the grid cells where `mask_grid` is set.

    Args:
        points_grid: (hg, wg, 3) camera-frame points of the subsampled image.
        mask_grid: (hg, wg) foreground of the subsampled image.
        stride: pixels between grid cells (the rows and columns kept are full-resolution).
        cut_m: edges longer than this [m] are left out (depth jumps).
    """
    pts = np.ascontiguousarray(points_grid, dtype=np.float64)
    node_of, r, c, nodes, indptr, indices, data = gk.build_grid_graph(
        pts, np.ascontiguousarray(mask_grid, dtype=np.bool_), float(cut_m), gk._DR, gk._DC)
    return BodyGraph(r * stride, c * stride, nodes, indptr, indices, data, node_of, stride)


def path_to(predecessors: np.ndarray, node: int, limit: int = 100000) -> np.ndarray:
    """Nodes from `node` back to its source along a Dijkstra predecessor array."""
    return gk.path_to(np.asarray(predecessors, dtype=np.int64), int(node), int(limit))


def sample_route(points: np.ndarray, path: np.ndarray, n: int = 6) -> np.ndarray:
    """`n` points evenly spaced by arc length along a path (source at 0, end at n), (n, 3)."""
    return gk.sample_polyline(np.ascontiguousarray(points, dtype=np.float64),
                              np.asarray(path, dtype=np.int64), int(n))


def local_maxima(graph: BodyGraph, d: np.ndarray, min_dist_m: float, nms_m: float = 0.2,
                 max_n: int = 7, max_candidates: int = 40) -> list[int]:
    """Extremities: nodes no neighbour of which is farther (by `d`), at least `min_dist_m`
    out, thinned so that none lies within `nms_m` (geodesic) of a farther one; farthest first.
    """
    taken = gk.local_maxima(graph.indptr, graph.indices, graph.data,
                            np.asarray(d, dtype=np.float64), float(min_dist_m), float(nms_m),
                            int(max_n), int(max_candidates))
    return [int(v) for v in taken]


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
    return graph.with_matrix(csr_matrix((vals, (rows, cols)), shape=m.shape))
