"""Gradient-boosted regression trees as flat arrays, evaluated by a compiled kernel.

scikit-learn's `HistGradientBoostingRegressor.predict` costs ~2 ms a call whatever
the number of rows (thread set-up, validation); the centre model needs three per
hand and frame. `flatten` copies a fitted regressor's trees into one array (the
saved form, which also makes a saved model independent of scikit-learn's private
classes); `pack` lays them out for the walk, and `forest_predict` walks them.

The walk is bound by memory, not arithmetic: between two frames the trees (~0.9 MB
for the centre model) leave the cache, and each node visited is a load that waits
on the one before it. Packed, a node is 16 bytes (a quarter of a cache line) and
a split's left child follows it, and eight trees are walked side by side, so that
eight independent loads are in flight. Centre model, 450 trees, after 64 MB of other
work: 215 -> 131 us a call, 31 -> 19 us while cached; the same sums.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def flatten(regressors) -> dict[str, np.ndarray]:
    """The trees of fitted `HistGradientBoostingRegressor`s (one per output) as arrays:
    `nodes` (n, 4) float64, one row per node, [threshold, code, left, right] for a split
    (code = feature + 1 when a NaN goes left, -(feature + 1) when it goes right) and
    [value, 0, -1, -1] for a leaf: one cache line per node visited (the trees, ~1 MB, do
    not stay in the cache between frames, and five separate arrays cost five lines a
    visit: 0.1 ms a hand); `roots` and `outputs` per tree; `baseline` per output. No
    categorical features.
    """
    rows, roots, outs, base = [], [], [], []
    n = 0
    for o, reg in enumerate(regressors):
        if getattr(reg, "is_categorical_", None) is not None and np.any(reg.is_categorical_):
            raise ValueError("categorical features are not supported")
        base.append(float(np.ravel(reg._baseline_prediction)[0]))
        for iteration in reg._predictors:
            for tree in iteration:
                nodes = tree.nodes
                leaf = nodes["is_leaf"].astype(bool)
                code = (nodes["feature_idx"].astype(np.float64) + 1.0) * np.where(
                    nodes["missing_go_to_left"].astype(bool), 1.0, -1.0)
                r = np.empty((len(nodes), 4))
                r[:, 0] = np.where(leaf, nodes["value"], nodes["num_threshold"])
                r[:, 1] = np.where(leaf, 0.0, code)
                r[:, 2] = np.where(leaf, -1.0, nodes["left"].astype(np.float64) + n)
                r[:, 3] = np.where(leaf, -1.0, nodes["right"].astype(np.float64) + n)
                rows.append(r)
                roots.append(n)
                outs.append(o)
                n += len(nodes)
    return {"nodes": np.ascontiguousarray(np.vstack(rows)), "roots": np.array(roots, np.int64),
            "outputs": np.array(outs, np.int64), "baseline": np.array(base, np.float64)}


NODE = np.dtype([("value", "<f8"), ("code", "<i4"), ("right", "<i4")])  # 16 bytes


def pack(flat: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`flatten`'s trees laid out for `forest_predict`: each tree's nodes in depth-first
    order (a split's left child right after it) as one `NODE` record each: the threshold
    (a leaf: its value), the code (0 for a leaf) and the right child's index.
    """
    nodes = flat["nodes"]
    out = np.zeros(len(nodes), NODE)
    roots = np.empty(len(flat["roots"]), np.int64)
    n = 0
    for t, root in enumerate(flat["roots"]):
        roots[t] = n
        stack = [(int(root), -1)]  # (old index, new index of the parent whose right it is)
        while stack:
            i, parent = stack.pop()
            if parent >= 0:
                out["right"][parent] = n
            me = n
            n += 1
            out["value"][me] = nodes[i, 0]
            if nodes[i, 2] >= 0:
                out["code"][me] = int(nodes[i, 1])
                stack.append((int(nodes[i, 3]), me))  # right after the whole left subtree
                stack.append((int(nodes[i, 2]), -1))
    return {"nodes": out, "roots": roots, "outputs": np.ascontiguousarray(flat["outputs"]),
            "baseline": np.ascontiguousarray(flat["baseline"])}


def predict(trees: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """Every output for one feature row x (float64); `trees` packed (`pack`), or as
    `flatten` gives them (packed on every call: for tests and one-off use).
    """
    if trees["nodes"].dtype != NODE:
        trees = pack(trees)
    return forest_predict(np.ascontiguousarray(x, dtype=np.float64), trees["nodes"],
                          trees["roots"], trees["outputs"], trees["baseline"])


WIDTH = 8  # trees walked side by side


@njit(cache=True, nogil=True)
def forest_predict(x, nodes, roots, outputs, baseline):
    """baseline[o] + the sum of output o's trees' leaf values, for one row x (a split sends
    x to the left when x[feature] <= threshold, a NaN by the sign of its code), summed
    in the trees' order. `pack`ed nodes; `WIDTH` trees at a time, one level per step.
    """
    out = baseline.copy()
    at = np.empty(WIDTH, np.int64)
    for t0 in range(0, len(roots), WIDTH):
        m = min(WIDTH, len(roots) - t0)
        for k in range(m):
            at[k] = roots[t0 + k]
        moving = True
        while moving:
            moving = False
            for k in range(m):
                i = at[k]
                code = nodes[i].code
                if code != 0:
                    v = x[abs(code) - 1]
                    if np.isnan(v):
                        left = code > 0
                    else:
                        left = v <= nodes[i].value
                    at[k] = i + 1 if left else nodes[i].right
                    moving = True
        for k in range(m):
            out[outputs[t0 + k]] += nodes[at[k]].value
    return out
