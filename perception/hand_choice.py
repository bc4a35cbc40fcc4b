"""How the front tracker tells the head and the hands among the body's candidates.

Geodesic extremities include elbows, a hand found twice (its fingers and its palm),
stubs and, seen from the front, a hand raised above the head that is the body's top.
These tests on the body graph (`perception.geodesic.BodyGraph`) and the distances the
tracker already has decide which are the head and the two hands. Distances [m].
"""

from __future__ import annotations

import numpy as np

from perception import graph_kernels as gk

HAND_REACH_M = 0.28  # [m] searched along a branch from its tip: the hand and some forearm
TERMINAL_M, TERMINAL_RISE_M = 0.25, 0.10  # [m] see `terminal`


def head_like(comp: np.ndarray, n: int, h: np.ndarray, lat: np.ndarray, min_h: float,
              min_w: float) -> np.ndarray:
    """Per component (and a last False for label -1): at least `min_h` tall and `min_w`
    wide [m].
    """
    out = np.zeros(n + 1, bool)
    out[:n] = (gk.label_extent(comp, n, h) >= min_h) & (gk.label_extent(comp, n, lat) >= min_w)
    return out


def runs_along(limb: np.ndarray, path_pts: np.ndarray, path_d: np.ndarray, d_tip: float
               ) -> bool:
    """Whether a branch's route, 15 cm back from its tip, runs within 5 cm of a route
    already taken (an elbow's outer corner lies beyond 7 cm of its hand's route, which
    hugs the inner side, but its way back along the upper arm does not).
    """
    j = gk.first_below(path_d, d_tip - 0.15)
    return j >= 0 and gk.nearest_sq_distance(limb, path_pts[j]) < 0.05 ** 2


def terminal(d_tip: np.ndarray, d_head: np.ndarray, d_tip_head: float) -> bool:
    """Whether a candidate ends the body: no node within `TERMINAL_M` of its tip lies
    farther from the head by `TERMINAL_RISE_M` (an elbow's corner, a knuckle of a hand
    found twice and a forearm's end before a hand cut off do not).
    """
    return not gk.rises_within(d_tip, d_head, TERMINAL_M, d_tip_head + TERMINAL_RISE_M)


def same_limb(a, b, d_tips: np.ndarray, row: dict[int, int]) -> bool:
    """Whether two branch ends (`perception.tracker.Hand`, by `tip_node`) lie on one
    limb: within a hand's reach of each other along the body (an elbow and its hand, a
    hand found twice), where two hands are joined only through the shoulders.
    """
    if a.tip_node not in row or b.tip_node not in row:
        return False
    return bool(d_tips[row[b.tip_node], a.tip_node] < HAND_REACH_M)
