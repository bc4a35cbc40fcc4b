"""Hand tracking from a top-view depth camera (the assembly seed).

Seen from above the operator is a head, two shoulders and two arms reaching
over the table; the legs hide under the torso. Per frame
(`TopViewTracker.update`):
1. foreground: nearer than the background model (table, floor) by
   `bg_margin_m`, inside the depth band; the largest connected part is the body;
2. head: the highest part of the body (world up), its centroid;
3. geodesic distance from the head over the 8-neighbour graph of the
   subsampled body, with a larger edge cut than in the front view, since the
   step from the head down to the shoulders is a real surface seen from above;
4. hands: the geodesic extremities farthest from the head that lie below the
   shoulders and not on the image border, each grown back to its wrist as in
   the front view (`HandTracker._hand_from_tip`); the surface seen from above
   is the back of the hand, so its centre lies `top_bias_m` further along the ray;
5. left/right: nearest to the previous hands, else by the operator's side;
6. the head->hand routes, 6 points each, world frame from the head: the
   seed's 36-number feature (`assembly_feature` puts it in the operator's frame).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from perception.body import HAND
from perception.hands.geodesic import bridge_components, build_graph, local_maxima, path_to, sample_route
from perception.hands.tracker import HAND_REACH_M, Hand, HandTracker, TrackerConfig, TrackResult
from perception.kernels import image as ik
from perception.sources.frame import DepthFrame


@dataclass
class TopViewConfig:
    """Settings of the top-view tracker; `base` holds the shared foreground settings."""

    base: TrackerConfig = None  # type: ignore[assignment]
    cut_m: float = 0.10  # edges longer than this are cut (flying pixels between hand and table)
    bridge_gap_m: float = 0.25  # parts cut off by a depth jump are joined across gaps this small
    min_part_cells: int = 8  # image parts apart from the body with this many grid cells are kept
    flying_m: float = 0.03  # a pixel this far from both its nearest and farthest neighbour flies
    head_depth_m: float = 0.10  # the head: body points within this of the highest one
    below_head_m: float = 0.20  # a hand lies at least this far below the top of the head
    min_branch_m: float = 0.35  # extremities nearer (geodesic) to the head are shoulders
    border_px: int = 3  # extremities this close to the image border are the cut-off body
    robot_radius_m: float = 0.12  # the arm's links (0.065 m) plus depth noise and gripper
    top_bias_m: float = 0.02  # back-of-hand surface to hand centre, along the view ray
    min_reach_m: float = 0.22  # a hand lies at least this far from the head, horizontally
    work_z_m: float | None = -0.10  # [m] world; body below this (legs under the table) is left out

    def __post_init__(self) -> None:
        if self.base is None:
            self.base = replace(TrackerConfig(), bg_margin_m=0.03, target_nodes=2000,
                                facing_world=(-1.0, 0.0, 0.0),
                                min_hand_px_area_m2=0.0006)


class TopViewTracker(HandTracker):
    """The assembly seed's tracker: head from depth, hands at the geodesic ends."""

    def __init__(self, config: TopViewConfig | None = None):
        self.top = config or TopViewConfig()
        super().__init__(self.top.base)
        self.robot_points: np.ndarray | None = None  # world points along the robot arm

    def set_robot(self, points_world: np.ndarray | None) -> None:
        """Where the robot arm is (RobotState.arm_points): its pixels are no body."""
        self.robot_points = None if points_world is None or len(points_world) < 2 \
            else np.asarray(points_world, float).reshape(-1, 3)

    def _robot_mask(self, frame: DepthFrame, pts_grid: np.ndarray) -> np.ndarray:
        """Grid cells within `robot_radius_m` of the arm's segments (camera-frame points)."""
        T_cw = np.linalg.inv(frame.T_world_camera)
        P = self.robot_points @ T_cw[:3, :3].T + T_cw[:3, 3]
        x = pts_grid.reshape(-1, 3)
        near = np.zeros(len(x), bool)
        r = self.top.robot_radius_m
        for a, b in zip(P[:-1], P[1:]):
            ab = b - a
            t = np.clip((x - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
            near |= np.einsum("ij,ij->i", x - a - t[:, None] * ab, x - a - t[:, None] * ab) < r * r
        return near.reshape(pts_grid.shape[:2])

    def update(self, frame: DepthFrame) -> TrackResult:
        """Track the hands in one top-view frame (`frame` must carry its world pose)."""
        cfg, top_cfg = self.config, self.top
        t0 = time.perf_counter()
        ms: dict[str, float] = {}
        raw = ik.finite_depth(np.ascontiguousarray(frame.depth, dtype=np.float32))
        depth_s, fg = self._foreground(frame, cv2.medianBlur(raw, 5), raw)
        # flying pixels: between a near and a far neighbour, on no surface (they would join
        # a hand to the table below it)
        k3 = np.ones((3, 3), np.uint8)
        lo = cv2.erode(np.where(depth_s > 0, depth_s, 99.0).astype(np.float32), k3)
        hi = cv2.dilate(depth_s, k3)
        fg &= ~((depth_s - lo > top_cfg.flying_m) & (hi - depth_s > top_cfg.flying_m))
        if top_cfg.work_z_m is not None:
            up_col, up_row = self._height_per_depth(frame)
            fg &= depth_s * (up_row[:, None] + up_col[None, :]) \
                > top_cfg.work_z_m - frame.T_world_camera[2, 3]
        ms["foreground"] = (time.perf_counter() - t0) * 1e3
        empty = TrackResult({s: Hand(s, False) for s in ("left", "right")}, None, 0, ms, False)
        n_fg = int(np.count_nonzero(fg))
        if n_fg < 50:
            return empty
        stride = max(1, int(np.sqrt(n_fg / cfg.target_nodes) + 0.5))
        grid_fg = fg[::stride, ::stride]
        grid_pts = self._rays[::stride, ::stride] * depth_s[::stride, ::stride, None]
        if self.robot_points is not None:
            grid_fg = grid_fg & ~self._robot_mask(frame, grid_pts)
        lab, areas = ik.components(grid_fg)
        if len(areas) < 2:
            return empty
        areas = areas[1:]
        if areas.max() < 30:
            return empty
        # the body, and the parts that depth steps cut off it in the image too (a hand seen
        # edge-on loses its wrist to the flying-pixel filter): the graph joins them across
        # their 3-D gaps (`bridge_components`) or leaves them unreachable from the head
        keep = np.r_[False, areas >= top_cfg.min_part_cells]
        keep[1 + int(np.argmax(areas))] = True
        body2d = keep[lab]
        t1 = time.perf_counter()
        graph = build_graph(grid_pts, body2d, stride, top_cfg.cut_m)
        ms["graph"] = (time.perf_counter() - t1) * 1e3
        if graph.n < 30:
            return empty
        T = frame.T_world_camera
        height = graph.points @ T[2, :3] + T[2, 3]  # world z of every node
        top = float(np.percentile(height, 99.5))
        head_nodes = np.nonzero(height > top - top_cfg.head_depth_m)[0]
        head_p = graph.points[head_nodes].mean(0)
        source = int(head_nodes[np.argmin(np.linalg.norm(graph.points[head_nodes] - head_p, axis=1))])
        # the steps from the head down to the shoulders, and from the shoulders down to
        # the arms, are cut like any depth jump (which also cuts off the flying pixels
        # between a hand and the table): join the cut-off parts across their gaps
        graph = bridge_components(graph, source, top_cfg.bridge_gap_m)
        t2 = time.perf_counter()
        d_head, pred, _ = graph.distances(source, return_predecessors=True)
        ms["dijkstra_head"] = (time.perf_counter() - t2) * 1e3
        t3 = time.perf_counter()
        ext = local_maxima(graph, d_head, top_cfg.min_branch_m, max_n=10)
        h, w = frame.depth.shape
        b = top_cfg.border_px
        up_c = T[2, :3]  # world up in the camera frame
        off = graph.points - head_p
        reach = np.linalg.norm(off - np.outer(off @ up_c, up_c), axis=1)  # horizontal [m]
        ext = [e for e in ext if height[e] < top - top_cfg.below_head_m
               and reach[e] >= top_cfg.min_reach_m
               and b <= graph.rows[e] < h - b and b <= graph.cols[e] < w - b]
        hand_len = HAND * (top - cfg.floor_z_m + 0.03)
        candidates: list[Hand] = []
        if ext:
            d_tips = graph.distance_rows(ext, limit=HAND_REACH_M + 0.01)
            allowed = np.ones(graph.n, bool)
            limbs: list[np.ndarray] = []  # the routes of the hands taken
            for row, e in enumerate(ext):  # farthest first
                if any(np.min(np.linalg.norm(lp - graph.points[e], axis=1)) < 0.08 for lp in limbs):
                    continue  # on the way to a hand already taken (its forearm, elbow)
                hand = self._hand_from_tip(frame, graph, e, raw, allowed, True, hand_len,
                                           need_elongated=False, d_tip=d_tips[row])
                if hand is None:
                    continue
                if any(np.linalg.norm(hand.p_camera - c.p_camera) < 0.08 for c in candidates):
                    continue
                hand.d_head = float(d_head[e])
                path = path_to(pred, e)
                limbs.append(graph.points[path])
                chain = np.vstack([graph.points[path], head_p])
                hand.route = sample_route(chain, np.arange(len(chain)), 6)
                p = hand.p_surface
                hand.p_camera = p + top_cfg.top_bias_m * p / np.linalg.norm(p)
                candidates.append(hand)
                if len(candidates) == 2:
                    break
        ms["hands"] = (time.perf_counter() - t3) * 1e3
        right_axis = self._lateral_axis(frame, frame.up_camera)
        hands = self._by_shoulder(candidates, head_p, right_axis)
        if hands is None:
            hands = self._associate(frame, candidates, head_p, right_axis)
        R = T[:3, :3]
        for hand in hands.values():
            if hand.detected:
                hand.p_world = frame.to_world(hand.p_camera)
                hand.R_world = R @ hand.R_camera
                hand.route = (hand.route - head_p) @ R.T
        ms["total"] = (time.perf_counter() - t0) * 1e3
        return TrackResult(hands, frame.to_world(head_p), int(np.count_nonzero(body2d)) * stride ** 2,
                           ms, True)

    def _by_shoulder(self, cands: list[Hand], head_p: np.ndarray, right_axis: np.ndarray
                     ) -> dict[str, Hand] | None:
        """Sides from the shoulder and elbow each route passes (its fourth point of six,
        lateral to the head): right even when the hands meet or cross, where the
        nearest-to-previous rule swaps them for good. None when a route is too near the
        midline to tell.
        """
        lat = [float((h.route[3] - head_p) @ right_axis) for h in cands]
        if not cands or any(abs(v) < 0.04 for v in lat):
            return None
        sides = ["right" if v > 0 else "left" for v in lat]
        if len(sides) == 2 and sides[0] == sides[1]:
            return None
        out = {s: Hand(s, False) for s in ("left", "right")}
        for h, side in zip(cands, sides):
            h.side = side
            out[side] = h
        self._prev = {h.side: h.p_camera for h in cands}
        return out


def assembly_feature(result: TrackResult, heading: float, previous: np.ndarray | None = None
                     ) -> np.ndarray:
    """The 36-number feature in the operator's frame (x forward, y left), / head height.

    `heading` is the operator's facing about world z [rad]. A hand not seen keeps
    its part of `previous` (hands joined or hidden for a frame), else copies the
    other hand's route; with no hand at all the feature is `previous` (or zeros).
    """
    c, s = np.cos(-heading), np.sin(-heading)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = np.zeros(36) if previous is None else previous.copy()
    if result.head_world is None:
        return out
    scale = 1.0 / max(result.head_world[2] - TrackerConfig.floor_z_m, 0.5)
    seen = {s_: result.hands[s_].route @ Rz.T * scale
            for s_ in ("left", "right") if result.hands[s_].detected}
    for i, side in enumerate(("left", "right")):
        other = "right" if side == "left" else "left"
        if side in seen:
            out[18 * i:18 * i + 18] = seen[side].ravel()
        elif previous is None and other in seen:
            out[18 * i:18 * i + 18] = seen[other].ravel()
    return out
