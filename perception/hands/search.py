"""The front tracker's search for hands on one frame's body graph (steps 3-4 of
`perception.hands.tracker`): branch ends, parts held out before the body, and the choice of
at most one hand per limb.

`BodyView` holds what the search needs of the frame; `grow(tip, allowed, connected,
need_elongated, d_tip) -> (hand or None, why not)` is the tracker's hand grower
(`HandTracker._hand_from_tip`). `debug` collects why each candidate was kept or not.
Camera frame, metres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from perception.hands.choice import HAND_REACH_M, far_end, runs_along, same_limb, terminal
from perception.hands.geodesic import BodyGraph, path_to, sample_route
from perception.kernels import graph as gk
from perception.kernels import image as ik

if TYPE_CHECKING:
    from perception.hands.types import Hand, TrackerConfig

Grow = Callable[..., "tuple[Hand | None, str]"]
CUT_OFF_MIN_FROM_HEAD_M = 0.30  # parts cut off the body nearer the head are the head's
STUB_M = 0.10  # a branch end this near a cut-off arm is the stub it was cut from
# ends below half the height and this near the middle (fraction of the height) lie on
# the legs' band (the thighs reach 0.094): a leg's stump where the leg cut ends it, or
# a hand hanging against the thigh. The fixed rules take none of them (`choose`); a
# ranker weighs them. 0.10 for the rules found 2-4 more hanging hands in 1900 but let
# thigh ends through: the arm-gesture pipeline's right hand went wrong in 35 of 1472
# frames (7 at 0.11) and the particle filter's q2 p95 from 7.8 to 36.8 deg
LEG_HALF_WIDTH = 0.11


@dataclass
class BodyView:
    """One frame's body graph as the hand search sees it."""

    graph: BodyGraph
    stride: int
    h_nodes: np.ndarray  # each node's height above the floor (or along up, no floor known)
    lat: np.ndarray  # each node's coordinate along the operator's right
    body: np.ndarray  # nodes on the body's largest 2-D part
    lat_mid: float  # the torso's lateral middle
    top: float  # the head's top (height)
    cut_h: float | None  # the leg cut's height (None: no floor known)
    head_p: np.ndarray  # the head point
    d_head: np.ndarray  # geodesic distance of every node from the head (inf: cut off)
    pred: np.ndarray  # Dijkstra predecessors toward the head
    allowed: np.ndarray  # nodes a hand may be grown over (all)


def branch_hands(view: BodyView, extremities: list[int], d_tips: np.ndarray,
                 ext_row: dict[int, int], grow: Grow, debug: list
                 ) -> tuple[list[Hand], np.ndarray, list[Hand]]:
    """Hands at the ends of the body's branches, farthest from the head first: not a leg,
    not on the way to a hand already found (an elbow). Also the nodes on routes to arms
    the image border cuts (their parts are no hands either), and the hands grown at ends
    on the legs' band (`LEG_HALF_WIDTH`; `leg_band` set), kept apart: they take no part
    in the tests of the others.
    """
    g, d_head = view.graph, view.d_head
    candidates: list[Hand] = []
    on_band: list[Hand] = []
    limb = np.empty((0, 3))  # surface points along accepted hands' routes
    cut_arm = np.zeros(g.n, bool)
    for e in sorted(extremities, key=lambda n: -d_head[n]):
        if _below_leg_cut(view, e):
            debug.append(("leg", e))
            continue  # a leg, seen down to where the image or the cut ends it
        path = path_to(view.pred, e)
        if len(limb) and (gk.nearest_sq_distance(limb, g.points[e]) < 0.07 ** 2
                          or runs_along(limb, g.points[path], d_head[path], float(d_head[e]))):
            debug.append(("on_limb", e))
            continue  # on the way to a hand already found (an elbow)
        if _on_leg_band(view, e):
            hand, why = grow(e, view.allowed, True, True, d_tips[ext_row[e]])
            debug.append(("leg", e, float(d_head[e]), why))
            if hand is not None:
                _end_of_body(hand, view, path, d_tips[ext_row[e]], e)
                hand.leg_band = True
                on_band.append(hand)
            continue
        hand, why = grow(e, view.allowed, True, True, d_tips[ext_row[e]])
        if hand is not None:
            _end_of_body(hand, view, path, d_tips[ext_row[e]], e)
        debug.append(("hand" if hand is not None else "not_hand", e, float(d_head[e]), why))
        if hand is None and why == "cut by the image border":
            # an arm leaving the image: its hand is out of view, and the points along
            # it (the elbow of a raised arm) are not hands either
            limb = np.concatenate([limb, g.points[path]])
            cut_arm[path] = True
        if hand is not None:
            limb = np.concatenate([limb, g.points[path]])
            candidates.append(hand)
    return candidates, cut_arm, on_band


def _end_of_body(hand: Hand, view: BodyView, path: np.ndarray, d_tip: np.ndarray, e: int
                 ) -> None:
    """Set what a hand grown at branch end `e` carries of the body: its distance from the
    head, whether it ends the body, its node, and its route from the head (6 points).
    """
    hand.d_head = float(view.d_head[e])
    hand.terminal = terminal(d_tip, view.d_head, hand.d_head)
    hand.tip_node = e
    chain = np.vstack([view.graph.points[path], view.head_p])  # tip ... source, head
    hand.route = sample_route(chain, np.arange(len(chain)), 6)


def near_hands(view: BodyView, candidates: list[Hand], cut_arm: np.ndarray, grow: Grow,
               debug: list, image_shape: tuple[int, int], near_margin_m: float,
               up: np.ndarray, lateral_axis: np.ndarray, height: float) -> list[Hand]:
    """`candidates` with the parts well in front of the torso added (an arm reaching toward
    the camera, a hand before the chest: the geodesic route to them is cut or too short):
    connected regions nearer than the torso by `near_margin_m`, hand at the nearest point;
    also blobs cut off from the body entirely. `height`: the operator's (for `far_end`).
    """
    g, d_head, top, stride = view.graph, view.d_head, view.top, view.stride
    torso_sel = view.body & (np.abs(view.lat - view.lat_mid) < 0.12) \
        & (view.h_nodes < top - 0.30) & (view.h_nodes > top - 0.65)
    torso_depth = float(ik.masked_median(g.points[:, 2], torso_sel if np.any(torso_sel)
                                         else view.body))
    near_nodes = (g.points[:, 2] < torso_depth - near_margin_m) & view.allowed
    # and parts the depth jumps cut off the body at its own depth (an arm hanging behind
    # the other forearm), away from the head: looked at as ends of the body, not as parts
    # held out before it
    behind = ~np.isfinite(d_head) & view.allowed & ~near_nodes
    gk.within(g.points, view.head_p, CUT_OFF_MIN_FROM_HEAD_M, behind, False)
    near_nodes |= behind
    gk.within(g.points, view.head_p, 1.1, near_nodes)
    if not np.any(near_nodes):
        return candidates
    n_near, lab_near = g.components(near_nodes)
    for c in range(n_near):
        nodes = np.nonzero(lab_near == c)[0]
        if len(nodes) < 4:
            continue
        held_out = not np.all(behind[nodes])
        if np.any(cut_arm[nodes]):
            debug.append(("near_cut", len(nodes)))
            continue  # a raised arm whose hand the border cuts: no hand in view
        near_px = np.zeros(image_shape, np.uint8)
        near_px[g.rows[nodes], g.cols[nodes]] = 1
        near_px = cv2.dilate(near_px, np.ones((3 * stride + 1,) * 2, np.uint8)) > 0
        tip = int(nodes[np.argmin(g.points[nodes, 2])])
        if not np.any(np.isfinite(d_head[nodes])):
            tip = far_end(g.points[nodes], nodes, view.head_p, up, lateral_axis, height)
        if not held_out and _on_legs(view, tip):
            debug.append(("cut_off_leg", len(nodes)))
            continue  # a piece of thigh or knee the depth jumps cut off
        overlapping = [h for h in candidates if np.any(near_px[h.pixels])]
        if np.isfinite(d_head[tip]) and any(h.d_head >= d_head[tip] - 0.05 for h in overlapping):
            continue  # a branch runs on beyond this part: its end is the hand
        region = np.zeros(g.n, bool)
        region[nodes] = True
        d_tip = g.distances(tip, limit=HAND_REACH_M + 0.01)
        hand, why = grow(tip, region, False, not held_out, d_tip)  # a cut-off arm: elongated
        debug.append(("near_hand" if hand is not None else "near_not_hand", len(nodes), why))
        if hand is None:
            continue
        if not held_out:  # an arm cut off at the body's depth: an end of the body
            debug.append(("cut_off_hand", len(nodes), hand.p_camera.copy()))
            # the body's end where the cut fell (the arm's stub at the shoulder) is no hand
            pts = g.points[nodes]
            candidates = [h for h in candidates
                          if h.priority or gk.nearest_sq_distance(pts, h.tip) > STUB_M ** 2]
            hand.terminal = True  # ranked as the body's ends are
            hand.route = sample_route(np.vstack([view.head_p, hand.p_camera]), np.array([1, 0]))
            candidates.append(hand)
            continue
        # a part touching one found before it in the image is the same arm (a fist held
        # out and the strip of forearm behind it): the nearer to the camera stays
        touching = [h for h in overlapping if h.priority]
        if any(h.tip[2] <= hand.tip[2] for h in touching):
            continue
        # and branch candidates ending next to a part cut off before them are its stubs
        gone = {id(h) for h in touching}
        candidates = [h for h in candidates
                      if id(h) not in gone and (h.priority or (
                          np.linalg.norm(h.p_camera - hand.p_camera) > 0.10
                          and not np.any(near_px[h.pixels])))]
        hand.priority = 1
        if np.isfinite(d_head[tip]):
            hand.terminal = terminal(d_tip, d_head, float(d_head[tip]))
        hand.route = sample_route(np.vstack([view.head_p, hand.p_camera]), np.array([1, 0]))
        candidates.append(hand)
    return candidates


def _on_legs(view: BodyView, node: int) -> bool:
    """Whether a node is on the legs (no floor known: False): on their band, or below the cut."""
    return _on_leg_band(view, node) or _below_leg_cut(view, node)


def _on_leg_band(view: BodyView, node: int) -> bool:
    """Below half the height and within `LEG_HALF_WIDTH` of the middle (no floor: False)."""
    return bool(view.cut_h is not None and view.h_nodes[node] < 0.5 * view.top
                and abs(view.lat[node] - view.lat_mid) < LEG_HALF_WIDTH * view.top)


def _below_leg_cut(view: BodyView, node: int) -> bool:
    """Within 6 cm above the leg cut or below it (no floor: False)."""
    return bool(view.cut_h is not None and view.h_nodes[node] < view.cut_h + 0.06)


def choose(candidates: list[Hand], d_tips: np.ndarray, ext_row: dict[int, int],
           cfg: TrackerConfig, scores: list[float] | None = None) -> list[Hand]:
    """The candidates in order of how likely each is a hand, one per limb: by `scores`
    (a `candidate_model.CandidateModel`'s log-odds, highest first; none under
    `cfg.min_hand_log_odds`) when given, else by these rules, which take no candidate on
    the legs' band (`Hand.leg_band`).

    Ends of the body first (`hand_choice.terminal`), then all but the smallest (under
    20 cm^2: a far hand seen edge-on, or a stub), then blobs cut off before the body, then
    the hand-sized ones (a hand and the wrist with it are up to ~135 cm^2; most larger
    candidates are elbows, knees and forearms: 5 of 751 true hands against 106 of 310
    others over 150 cm^2 on the training operators), then by how far along the body they
    are (blobs before the body: nearest to the camera first, a fist held out before the
    strip of forearm behind it).
    """
    if scores is not None:
        ranked = [candidates[i] for i in np.argsort(-np.asarray(scores, dtype=float), kind="stable")
                  if scores[i] >= cfg.min_hand_log_odds]
    else:
        ranked = sorted((h for h in candidates if not h.leg_band),
                        key=lambda h: (not h.terminal, h.area_m2 < cfg.likely_hand_min_m2,
                                       -h.priority, h.area_m2 > cfg.likely_hand_max_m2,
                                       h.tip[2] if h.priority else 0.0))
    chosen: list[Hand] = []
    for h in ranked:
        if all(np.linalg.norm(h.p_camera - c.p_camera) > 0.10
               and not same_limb(h, c, d_tips, ext_row) for c in chosen):
            chosen.append(h)
    return chosen
