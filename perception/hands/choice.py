"""How the front tracker tells the head and the hands among the body's candidates.

Geodesic extremities include elbows, a hand found twice (its fingers and its palm),
stubs and, seen from the front, a hand raised above the head that is the body's top.
These tests on the body graph (`perception.hands.geodesic.BodyGraph`) and the distances the
tracker already has decide which are the head and the two hands. Distances [m].
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.body import HEAD_TO_SHOULDER_DOWN, HEAD_TO_SHOULDER_SIDE
from perception.kernels import graph as gk
from perception.kernels import image as ik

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
    """Whether two branch ends (`perception.hands.tracker.Hand`, by `tip_node`) lie on one
    limb: within a hand's reach of each other along the body (an elbow and its hand, a
    hand found twice), where two hands are joined only through the shoulders.
    """
    if a.tip_node not in row or b.tip_node not in row:
        return False
    return bool(d_tips[row[b.tip_node], a.tip_node] < HAND_REACH_M)


def head_part(graph, band_n: np.ndarray, body: np.ndarray, body2d: np.ndarray, lat: np.ndarray,
              lat_mid: float, h_nodes: np.ndarray, mid_rows_n: np.ndarray, stride: int,
              fx: float, column_m: float, column_min_m: float) -> np.ndarray:
    """The nodes of the head band (`band_n`: near the body's lateral middle) that are head.

    A hand raised above the head is the body's top too, but the graph reaches it only
    through the shoulder: the head is on the part of a narrow central column (head, neck,
    torso; +-`column_m`) that holds most of the torso (`mid_rows_n`: nodes in the middle
    third of the body's rows), or on a part as tall as `column_min_m` and as wide as a
    head and neck (a forearm across the chest cuts the column in two; a hand above the
    head is a narrow piece of it). A forearm or fist raised beside the head lies in the
    band too and rises above the head: of that, the head is the part a 12 cm disc fits in
    (`wide_parts`). `body2d` is the grid's body mask, `body` its value per node.
    """
    head_band = band_n
    column = body & (np.abs(lat - lat_mid) < column_m)
    n_col, comp_col = graph.components(column)
    torso_col = column & mid_rows_n
    if n_col and np.any(torso_col):
        keep_c = head_like(comp_col, n_col, h_nodes, lat, column_min_m, 1.7 * column_m)
        keep_c[int(np.bincount(comp_col[torso_col]).argmax())] = True
        if np.any(band_n & keep_c[comp_col]):
            head_band = band_n & keep_c[comp_col]
    gr, gc = graph.rows // stride, graph.cols // stride
    core = head_band & wide_parts(body2d, graph.points, band_n, stride, fx)[gr, gc]
    return core if np.any(core) else head_band


def head_node(points: np.ndarray, head_band: np.ndarray, band_n: np.ndarray,
              h_nodes: np.ndarray, top: float) -> int | None:
    """The head point: 8 cm below the head's `top` [m], the node nearest the middle of the
    head's slice there (any node of the slice put it up to 8 cm to a side); else any band
    node in the 12 cm below the top; None without one. The arm tracker's body offsets are
    measured from where this puts it.
    """
    cand = np.nonzero(head_band & (np.abs(h_nodes - (top - 0.08)) < 0.02))[0]
    if len(cand) == 0:
        cand = np.nonzero(band_n & (h_nodes > top - 0.12) & (h_nodes <= top))[0]
    if len(cand) == 0:
        return None
    slice_p = points[cand]
    return int(cand[np.argmin(np.sum((slice_p - slice_p.mean(axis=0)) ** 2, axis=1))])


def wide_parts(body2d: np.ndarray, points: np.ndarray, band_n: np.ndarray, stride: int,
               fx: float, radius_m: float = 0.06) -> np.ndarray:
    """The grid cells of the body that a disc of `radius_m` fits in around them.

    A head is 19-24 cm across; a fist 8-9 cm thick, a palm 8-10 cm, a forearm at most
    10 cm: a 12 cm disc keeps the head and drops the limbs beside it (a 2-D opening of
    the body mask). The disc's size in cells is taken at the band's median depth.
    """
    z = float(ik.masked_median(points[:, 2], band_n))
    k = int(round(radius_m * fx / (stride * max(z, 0.3))))
    if k < 1:
        return body2d
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    return cv2.morphologyEx(body2d.view(np.uint8), cv2.MORPH_OPEN, disc) > 0


def far_end(pts: np.ndarray, nodes: np.ndarray, head_p: np.ndarray, up: np.ndarray,
            right: np.ndarray, height: float) -> int:
    """The hand of a part cut off from the body: of `nodes` (points `pts`, camera frame),
    the one farthest from both shoulders, 0.12 `height` below the head point and 0.13 to
    each side. A forearm raised before an upper arm that points at the camera is cut off
    by the depth jump along the upper arm; its nearest point is then the elbow, not the
    hand.
    """
    base = head_p - HEAD_TO_SHOULDER_DOWN * height * up
    off = HEAD_TO_SHOULDER_SIDE * height * right
    d = np.minimum(np.sum((pts - (base + off)) ** 2, axis=1),
                   np.sum((pts - (base - off)) ** 2, axis=1))
    return int(nodes[np.argmax(d)])
