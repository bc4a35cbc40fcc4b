"""The compiled geodesic kernels against scipy.sparse.csgraph and brute force."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from perception.hands.geodesic import build_graph, local_maxima, path_to


def _grid(seed: int, hg: int = 23, wg: int = 31, fill: float = 0.7):
    """Random points on a depth grid with steps in it, and a random mask."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(wg) * 0.02, np.arange(hg) * 0.02)
    z = 1.5 + 0.01 * rng.standard_normal((hg, wg)) + 0.3 * (rng.random((hg, wg)) < 0.05)
    pts = np.stack([x, y, z], axis=2)
    mask = rng.random((hg, wg)) < fill
    return pts, mask


def _brute_matrix(pts, mask, cut):
    """The 8-neighbour graph, pair by pair."""
    hg, wg = mask.shape
    ids = -np.ones((hg, wg), int)
    ids[mask] = np.arange(np.count_nonzero(mask))
    rows, cols, vals = [], [], []
    for r in range(hg):
        for c in range(wg):
            if not mask[r, c]:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr or dc) and 0 <= rr < hg and 0 <= cc < wg and mask[rr, cc]:
                        d = np.linalg.norm(pts[r, c] - pts[rr, cc])
                        if d < cut:
                            rows.append(ids[r, c])
                            cols.append(ids[rr, cc])
                            vals.append(d)
    n = int(mask.sum())
    return csr_matrix((vals, (rows, cols)), shape=(n, n))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_graph_holds_every_short_8_neighbour_edge_and_no_other(seed):
    pts, mask = _grid(seed)
    g = build_graph(pts, mask, stride=3, cut_m=0.1)
    ref = _brute_matrix(pts, mask, 0.1)
    assert g.n == ref.shape[0]
    assert abs(g.matrix - ref).max() < 1e-12
    assert (g.matrix != 0).sum() == (ref != 0).sum()
    r, c = np.nonzero(mask)
    assert np.array_equal(g.rows, r * 3) and np.array_equal(g.cols, c * 3)
    assert np.array_equal(g.node_of[r, c], np.arange(g.n))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_distances_match_scipy_dijkstra_with_and_without_a_limit(seed):
    pts, mask = _grid(seed)
    g = build_graph(pts, mask, stride=1)
    rng = np.random.default_rng(seed)
    src = rng.choice(g.n, 3, replace=False)
    for limit in (np.inf, 0.15):
        ours, pred, _ = g.distances(src, return_predecessors=True, limit=limit)
        ref = dijkstra(g.matrix, directed=True, indices=src, min_only=True, limit=limit)
        assert np.array_equal(np.isfinite(ours), np.isfinite(ref))
        fin = np.isfinite(ref)
        assert np.allclose(ours[fin], ref[fin], atol=1e-12)
        # every predecessor chain is a shortest path: d[v] = d[pred v] + w(pred v, v)
        m = g.matrix.todok()
        for v in np.nonzero(fin)[0]:
            if v in src:
                assert pred[v] < 0
                continue
            assert ours[v] == pytest.approx(ours[pred[v]] + m[pred[v], v], abs=1e-12)
        path = path_to(pred, int(np.argmax(np.where(fin, ours, -1))))
        assert path[-1] in src and len(set(path.tolist())) == len(path)
    rows = g.distance_rows(src, limit=0.2)
    ref_rows = dijkstra(g.matrix, directed=True, indices=src, limit=0.2)
    assert np.allclose(np.nan_to_num(rows, posinf=-1), np.nan_to_num(ref_rows, posinf=-1))


@pytest.mark.parametrize("seed", [0, 4])
def test_components_partition_the_nodes_as_scipy_does(seed):
    pts, mask = _grid(seed, fill=0.45)
    g = build_graph(pts, mask, stride=1)
    count, lab = g.components()
    ref_count, ref = connected_components(g.matrix, directed=False)
    assert count == ref_count > 3
    # the same partition: labels map one to one
    pairs = set(zip(lab.tolist(), ref.tolist()))
    assert len(pairs) == count
    sub = np.random.default_rng(seed).random(g.n) < 0.6
    count_s, lab_s = g.components(sub)
    idx = np.nonzero(sub)[0]
    ref_s_count, ref_s = connected_components(g.matrix[sub][:, sub], directed=False)
    assert count_s == ref_s_count
    assert np.all(lab_s[~sub] == -1)
    assert len(set(zip(lab_s[idx].tolist(), ref_s.tolist()))) == count_s


def test_extremities_are_the_thinned_local_maxima_of_the_distance():
    # an H-shaped body: the four ends are the extremities seen from the middle of the bar
    hg, wg = 40, 30
    mask = np.zeros((hg, wg), bool)
    mask[:, 2:6] = mask[:, 24:28] = True
    mask[18:22, 2:28] = True
    x, y = np.meshgrid(np.arange(wg) * 0.02, np.arange(hg) * 0.02)
    pts = np.stack([x, y, np.full_like(x, 1.5)], axis=2)
    g = build_graph(pts, mask, stride=1)
    d = g.distances(int(g.node_of[20, 15]))
    ext = local_maxima(g, d, min_dist_m=0.3, nms_m=0.2)
    ends = sorted((int(g.rows[e] // 20), int(g.cols[e] > 15)) for e in ext)
    assert ends == [(0, 0), (0, 1), (1, 0), (1, 1)]
    # brute force: every taken node is a local maximum, none within 0.2 m of a farther one
    m = g.matrix
    for e in ext:
        nb = m.indices[m.indptr[e]:m.indptr[e + 1]]
        assert d[e] >= d[nb].max()
    near = dijkstra(m, directed=True, indices=ext, limit=0.2)
    for i, e in enumerate(ext):
        assert not any(np.isfinite(near[i, f]) for f in ext if f != e)
    assert [d[e] for e in ext] == sorted((d[e] for e in ext), reverse=True)


def test_routes_are_sampled_evenly_by_arc_length_as_numpy_interpolates_them():
    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.standard_normal((30, 3)) * 0.03, axis=0)
    path = rng.permutation(30)[:17]
    from perception.hands.geodesic import sample_route

    got = sample_route(pts, path, 6)
    p = pts[path[::-1]]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    want = np.stack([np.interp(s[-1] * np.arange(1, 7) / 6, s, p[:, k]) for k in range(3)], 1)
    assert np.allclose(got, want, atol=1e-12)
    assert np.allclose(sample_route(pts, path[:1], 6), np.repeat(pts[path[:1]], 6, axis=0))


def test_the_3x3_eigen_solver_agrees_with_lapack():
    from perception.kernels.hand import eigh3

    rng = np.random.default_rng(0)
    for i in range(300):
        a = rng.standard_normal((3, 3))
        m = a @ a.T * 10.0 ** rng.uniform(-6, 1)
        if i % 50 == 0:
            m = np.diag([1.0, 1.0, 2.0]) * 1e-4  # repeated eigenvalues
        w, v = eigh3(m)
        w_ref = np.linalg.eigvalsh(m)
        assert np.allclose(w, w_ref, rtol=1e-9, atol=1e-14 * np.abs(w_ref).max())
        assert np.allclose(v.T @ v, np.eye(3), atol=1e-12)
        assert np.allclose(v @ np.diag(w) @ v.T, m, atol=1e-12 * np.abs(m).max())


def test_the_depth_cleaner_maps_non_finite_readings_as_numpy_does():
    from perception.kernels.image import finite_depth

    a = np.random.default_rng(1).random((40, 50)).astype(np.float32)
    a[3, 4], a[5, 6], a[7, 8] = np.nan, np.inf, -np.inf
    out = finite_depth(a)
    assert out.dtype == np.float32 and np.array_equal(out, np.nan_to_num(a, nan=0.0))


def test_masked_median_is_numpys_median_of_the_selection():
    from perception.kernels.image import masked_median

    rng = np.random.default_rng(2)
    for n in (1, 2, 7, 100, 1001):
        v = rng.normal(size=n)
        for _ in range(5):
            m = rng.random(n) < 0.5
            if m.any():
                assert masked_median(v, m) == np.median(v[m])
        assert np.isnan(masked_median(v, np.zeros(n, bool)))
    pts = rng.normal(size=(50, 3))  # a strided column, as the tracker passes it
    m = rng.random(50) < 0.3
    assert masked_median(pts[:, 2], m) == np.median(pts[m, 2])


def test_point_distance_kernels_agree_with_numpy():
    from perception.kernels.graph import nearest_sq_distance, within

    rng = np.random.default_rng(8)
    pts = rng.normal(size=(300, 3))
    p = rng.normal(size=3)
    d = np.linalg.norm(pts - p, axis=1)
    assert nearest_sq_distance(pts, p) == pytest.approx(d.min() ** 2, rel=1e-12)
    assert nearest_sq_distance(np.empty((0, 3)), p) == np.inf
    mask = rng.random(300) < 0.7
    outside = mask.copy()
    expected, expected_out = mask & (d < 1.1), mask & (d > 1.1)
    within(pts, p, 1.1, mask)
    np.testing.assert_array_equal(mask, expected)
    within(pts, p, 1.1, outside, False)  # the other side: those farther than the radius
    np.testing.assert_array_equal(outside, expected_out)


def test_label_extent_is_numpys_range_per_label():
    from perception.kernels.graph import label_extent

    rng = np.random.default_rng(9)
    labels = rng.integers(-1, 5, size=400)
    labels[labels == 3] = 4  # label 3 carried by no node
    v = rng.normal(size=400)
    got = label_extent(labels, 6, v)
    for c in range(6):
        sel = v[labels == c]
        assert got[c] == (np.ptp(sel) if len(sel) else -np.inf)


def test_scan_kernels_agree_with_numpy():
    from perception.kernels.graph import first_below, rises_within

    rng = np.random.default_rng(10)
    for _ in range(50):
        a, b = rng.random(60), rng.random(60)
        assert rises_within(a, b, 0.2, 0.7) == bool(np.any((a < 0.2) & (b > 0.7)))
        below = np.nonzero(a < 0.05)[0]
        assert first_below(a, 0.05) == (below[0] if len(below) else -1)
