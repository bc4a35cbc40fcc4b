"""Gradient-boosted regression trees as flat arrays, evaluated by a compiled kernel.

scikit-learn's `HistGradientBoostingRegressor.predict` costs ~2 ms a call whatever
the number of rows (thread set-up, validation); the centre model needs three per
hand and frame. `flatten` copies a fitted regressor's trees into one array
(which also makes the saved model independent of scikit-learn's private
classes); `forest_predict` walks them: 450 trees of 31 leaves in ~10-30 us.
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


def predict(flat: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """Every output for one feature row x (float64)."""
    return forest_predict(np.ascontiguousarray(x, dtype=np.float64), flat["nodes"], flat["roots"],
                          flat["outputs"], flat["baseline"])


@njit(cache=True, nogil=True)
def forest_predict(x, nodes, roots, outputs, baseline):
    """baseline[o] + the sum of output o's trees' leaf values, for one row x (a split sends
    x to the left when x[feature] <= threshold, a NaN by the sign of its code).
    """
    out = baseline.copy()
    for t in range(len(roots)):
        i = roots[t]
        while nodes[i, 2] >= 0.0:
            code = nodes[i, 1]
            v = x[int(abs(code)) - 1]
            if np.isnan(v):
                i = int(nodes[i, 2]) if code > 0.0 else int(nodes[i, 3])
            elif v <= nodes[i, 0]:
                i = int(nodes[i, 2])
            else:
                i = int(nodes[i, 3])
        out[outputs[t]] += nodes[i, 0]
    return out
