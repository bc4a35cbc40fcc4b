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

# right, down, down-right, down-left neighbours (each undirected edge once)
_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1))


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
        return len(self.rows)

    def distances(self, sources, return_predecessors: bool = False, limit: float = np.inf):
        """Geodesic distances [m] from one or several source nodes (min over them);
        nodes beyond `limit` are left at inf (much faster for a local search)."""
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
    """
    hg, wg = mask_grid.shape
    node_of = np.full((hg, wg), -1, dtype=np.int64)
    r, c = np.nonzero(mask_grid)
    n = len(r)
    node_of[r, c] = np.arange(n)
    pts = points_grid[r, c]
    src, dst, w = [], [], []
    for dr, dc in _OFFSETS:
        r2, c2 = r + dr, c + dc
        ok = (r2 < hg) & (c2 >= 0) & (c2 < wg)
        a = np.nonzero(ok)[0]
        b = node_of[r2[a], c2[a]]
        keep = b >= 0
        a, b = a[keep], b[keep]
        dist = np.linalg.norm(pts[a] - pts[b], axis=1)
        keep = dist < cut_m
        src.append(a[keep])
        dst.append(b[keep])
        w.append(np.maximum(dist[keep], 1e-6))  # 0 would mean "no edge" to csgraph
    src_a, dst_a, w_a = np.concatenate(src), np.concatenate(dst), np.concatenate(w)
    # both directions stored once here, so each Dijkstra runs directed (scipy would
    # otherwise symmetrise the matrix on every call: most of a local search's cost)
    m = csr_matrix((np.concatenate([w_a, w_a]), (np.concatenate([src_a, dst_a]),
                                                  np.concatenate([dst_a, src_a]))), shape=(n, n))
    m.sort_indices()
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
