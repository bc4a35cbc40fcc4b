"""Hand tracking from one depth frame: foreground, head, geodesic extremities, hands.

Per frame (`HandTracker.update`):
1. foreground: valid pixels inside the depth band, above the floor, nearer
   than the background model by `bg_margin_m` when one is set; the largest
   connected part is the body, smaller near parts are kept as possible hands
   (a hand in front of the torso is cut off by the depth jump);
2. head: the highest body point (world up) near the body's lateral middle;
3. geodesic extremities: local maxima of the distance from the head, at least
   `min_branch_m` out, thinned by geodesic non-maximum suppression; one on the
   legs or on the way to a hand already found (an elbow) is not a hand;
4. each hand: the pixels up to its wrist (the narrowest section of the
   branch within ~one hand length of the tip), its 3D centroid pushed back
   along the view ray for the surface bias, PCA orientation with the forearm
   direction from the geodesic route, and the head->hand route sampled at 6
   points;
5. left/right: nearest to the previous hands, else by the operator's side.

With a hand-pixel forest (`perception.hands.pixels`), the candidates whose pixels it does
not take for hand are dropped before the choice (feet, knees and hips on real frames), and,
when `TrackerConfig.pixel_mode_min_mass` is set, its own densest hand places fill in where
fewer than two hands were chosen.

Steps 1-2 are `HandTracker._body_view`; the search for hands among the body's
branch ends and the parts held out before it, and the choice of one per limb,
are `perception.hands.search`; the tests that tell head, hands and elbows apart
are `perception.hands.choice`.
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from bridge.geometry import quat_xyzw_from_matrix
from bridge.messages import SIDES
from perception.body import HAND
from perception.hands import pixels as px
from perception.hands.candidates import CandidateModel
from perception.hands.candidates import features as candidate_features
from perception.hands.choice import HAND_REACH_M, head_node, head_part
from perception.hands.geodesic import BodyGraph, build_graph, local_maxima
from perception.hands.pixels import HandPixelModel
from perception.hands.search import BodyView, branch_hands, choose, near_hands
from perception.hands.sides import assign_sides
from perception.hands.types import Hand, TrackerConfig, TrackResult
from perception.kernels import hand as hk
from perception.kernels import image as ik
from perception.sources.frame import DepthFrame


class HandTracker:
    """Stateful tracker (remembers the previous hands for left/right association)."""

    def __init__(self, config: TrackerConfig | None = None, ranker: CandidateModel | None = None,
                 pixels: HandPixelModel | None = None):
        ik.one_cv_thread()  # see there: OpenCV's thread pool is slower on these images
        self.config = config or TrackerConfig()
        self.ranker = ranker  # scores the hand candidates; None: `hand_search.choose`'s rules
        self.pixels = pixels  # the hand-pixel forest that vetoes candidates; None: no veto
        self.background: np.ndarray | None = None
        self._prev: dict[str, np.ndarray] = {}
        self._rays_key = None
        self._rays = None
        self._no_image_f32 = np.zeros((1, 1), np.float32)  # the kernel's unused background
        self._lat_key = None
        self._lat = None
        self._candidates: tuple = ([], None, None, 0.0)
        self.noise_1m = 0.0  # the last frame's measured depth noise at 1 m [m]
        self.last_body = None  # the last frame's (body graph, filtered depth, foreground mask)

    def candidate_rows(self) -> list[tuple[Hand, np.ndarray]]:
        """The last frame's hand candidates (before the choice, camera frame) with their
        `candidate_model.features` rows: what a `CandidateModel` is trained on.
        """
        cands, head, up, top = self._candidates
        return [(h, candidate_features(h, head, up, top)) for h in cands]

    def set_background(self, frames: list[np.ndarray]) -> None:
        """Learn the static scene from depth images without the operator: the per-pixel
        median of the median-filtered frames (filtered like every live frame), and a
        margin per pixel of `bg_margin_m` plus 3 sigma of the depth noise at its range.
        """
        stack = np.stack([cv2.medianBlur(np.nan_to_num(f, nan=0.0).astype(np.float32), 5)
                          for f in frames])
        stack = np.where(stack > 0, stack, np.nan)
        with np.errstate(all="ignore"):
            bg = np.nanmedian(stack, axis=0)
        self.background = np.where(np.isfinite(bg), bg, 0).astype(np.float32)
        cfg = self.config
        self._bg_limit = (self.background - cfg.bg_margin_m
                          - 3.0 * cfg.noise_sigma_1m * self.background ** 2).astype(np.float32)

    def reset(self) -> None:
        """Forget the previous hands (a new sequence)."""
        self._prev = {}

    # -- stages ------------------------------------------------------------------------------
    def _ensure_rays(self, frame: DepthFrame) -> None:
        k = frame.intrinsics
        key = (k.fx, k.fy, k.cx, k.cy, k.width, k.height)
        if key != self._rays_key:
            self._rays, self._rays_key = k.rays(), key

    @staticmethod
    def _height_per_depth(frame: DepthFrame) -> tuple[np.ndarray, np.ndarray]:
        """World z per unit depth along each pixel's ray, split as up_col[c] + up_row[r]
        (ray = (u, v, 1), so z = t . (depth * ray, 1) with t the pose's world-z row); the
        camera's own height t[3] is left out. No per-pixel image is made.
        """
        k = frame.intrinsics
        t = frame.T_world_camera[2]
        up_col = (np.arange(k.width) - k.cx) / k.fx * t[0]
        up_row = (np.arange(k.height) - k.cy) / k.fy * t[1] + t[2]
        return up_col, up_row

    def _foreground(self, frame: DepthFrame, median: np.ndarray, raw: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """The filtered depth (median, raw where the median has no reading) and the
        foreground: inside the depth band, above the floor (frames with a world pose),
        nearer than the background model where one is set.
        """
        cfg = self.config
        self._ensure_rays(frame)
        use_floor = frame.frame_id != "camera"
        up_col, up_row = self._height_per_depth(frame)
        use_bg = self.background is not None and self.background.shape == raw.shape
        bg, lim = (self.background, self._bg_limit) if use_bg else (self._no_image_f32,) * 2
        floor_min = cfg.floor_z_m + cfg.floor_margin_m - float(frame.T_world_camera[2, 3])
        return ik.foreground(median, raw, cfg.near_m, cfg.far_m, up_col, up_row, floor_min,
                             use_floor, bg, lim, use_bg)

    def update(self, frame: DepthFrame) -> TrackResult:
        """Track the hands in one frame."""
        cfg = self.config
        t0 = time.perf_counter()
        ms: dict[str, float] = {}
        self._candidates = ([], None, None, 0.0)
        # a 5x5 median against range noise and flying pixels: noisy depth makes geodesic
        # paths zigzag (3x too long at 2.5 m with ToF noise)
        raw = ik.finite_depth(np.ascontiguousarray(frame.depth, dtype=np.float32))
        median = cv2.medianBlur(raw, 5)
        depth_s, fg = self._foreground(frame, median, raw)
        t1 = time.perf_counter()
        ms["foreground"] = (t1 - t0) * 1e3
        up = frame.up_camera
        lateral_axis = self._lateral_axis(frame, up)
        view = self._body_view(frame, depth_s, fg, up, lateral_axis, ms, t1)
        self.last_body = None if view is None else (view.graph, depth_s, fg)
        if view is None:
            return _empty(ms)
        t3 = time.perf_counter()
        # extremities: local maxima of the distance from the head (no neighbour farther),
        # at least `min_branch_m` out, thinned so that none lies within 0.2 m (geodesic)
        # of a farther one. Two Dijkstra calls in all, whatever the number of branches.
        graph = view.graph
        self.noise_1m = self._noise_1m(graph, raw, median)
        extremities = local_maxima(graph, view.d_head, cfg.min_branch_m, max_n=cfg.max_extremities)
        t4 = time.perf_counter()
        ms["extremities"] = (t4 - t3) * 1e3
        with_floor = frame.frame_id != "camera"
        hand_len = HAND * (view.top + 0.03) if with_floor else 0.19

        def grow(tip, allowed, connected, need_elongated, d_tip):
            hand = self._hand_from_tip(frame, graph, tip, raw, allowed, connected, hand_len,
                                       need_elongated, d_tip, depth_s)
            return hand, self._why

        self.debug = []  # why each candidate was kept or not (diagnostics)
        # distances from every extremity, each search bounded to a hand's reach
        d_tips = (graph.distance_rows(extremities, limit=HAND_REACH_M + 0.01) if extremities
                  else np.empty((0, graph.n)))
        ext_row = {e: i for i, e in enumerate(extremities)}
        candidates, cut_arm, on_leg_band = branch_hands(view, extremities, d_tips, ext_row,
                                                        grow, self.debug)
        candidates = near_hands(view, candidates, cut_arm, grow, self.debug, frame.depth.shape,
                                cfg.near_margin_m, up, lateral_axis,
                                view.top if with_floor else 1.75)
        candidates += on_leg_band  # weighed by a ranker; the rules take none of them
        if self.pixels is not None and candidates:
            candidates = px.veto(self.pixels, candidates, depth_s, fg, frame.intrinsics,
                                 cfg.min_hand_pixel_p, self.debug)
        t5 = time.perf_counter()
        ms["hands"] = (t5 - t4) * 1e3
        self._candidates = (candidates, view.head_p, up, view.top)
        scores = None
        if self.ranker is not None and candidates:
            scores = [self.ranker.score(candidate_features(h, view.head_p, up, view.top))
                      for h in candidates]
        chosen = choose(candidates, d_tips, ext_row, cfg, scores)[:2]
        if self.pixels is not None and len(chosen) < 2 and cfg.pixel_mode_min_mass > 0:
            chosen += px.mode_hands(self.pixels, graph, (depth_s, fg, self._rays, frame.intrinsics),
                                    chosen, view.head_p, 2 - len(chosen), cfg)
        hands = self._associate(frame, chosen, view.head_p, lateral_axis)
        for hand in hands.values():
            if hand.detected:
                hand.p_world = frame.to_world(hand.p_camera)
                hand.R_world = (frame.T_world_camera[:3, :3] @ hand.R_camera
                                if with_floor else hand.R_camera)
                hand.route = (hand.route - view.head_p) @ (frame.T_world_camera[:3, :3].T
                                                           if with_floor else np.eye(3))
        ms["associate"] = (time.perf_counter() - t5) * 1e3
        ms["total"] = (time.perf_counter() - t0) * 1e3
        head_w = frame.to_world(view.head_p)
        return TrackResult(hands, head_w, int(np.count_nonzero(view.body)) * view.stride ** 2,
                           ms, True)

    def _body_view(self, frame: DepthFrame, depth_s: np.ndarray, fg: np.ndarray, up: np.ndarray,
                   lateral_axis: np.ndarray, ms: dict[str, float], t1: float) -> BodyView | None:
        """Steps 1-2 past the foreground: the body graph, the head and the geodesic distances
        from it (None: no person, or too little of one). Adds the stages' ms.
        """
        cfg = self.config
        n_fg = int(np.count_nonzero(fg))
        if n_fg < 50:
            return None
        stride = max(1, int(np.ceil(np.sqrt(n_fg / cfg.target_nodes))))
        # per grid cell: its point, its height above the floor (up to the camera's, for a
        # frame without a world pose) and its coordinate along the operator's right
        h_off = frame.T_world_camera[2, 3] - cfg.floor_z_m if frame.frame_id != "camera" else 0.0
        grid_pts, height, lat_grid, grid_fg = ik.grid_geometry(
            depth_s, fg, self._rays, stride, np.ascontiguousarray(up, dtype=np.float64),
            float(h_off), lateral_axis)
        # the body: the largest 2-D connected part of the foreground; head: its highest
        # point near its lateral middle
        lab, areas = ik.components(grid_fg)
        if len(areas) < 2:
            return None
        body2d = lab == 1 + int(np.argmax(areas[1:]))
        if np.count_nonzero(body2d) < 30:
            return None
        rows_b = np.nonzero(body2d.any(axis=1))[0]
        r0, r1 = rows_b[0], rows_b[-1]
        mid_rows = body2d.copy()  # the middle third of the body's image rows: the torso
        mid_rows[: r0 + (r1 - r0) // 3] = False
        mid_rows[r1 - (r1 - r0) // 3 + 1:] = False
        lat_mid = float(ik.masked_median(lat_grid.ravel(), (mid_rows if np.any(mid_rows)
                                                              else body2d).ravel()))
        band = body2d & (np.abs(lat_grid - lat_mid) < cfg.head_band_m)
        if not np.any(band):
            band = body2d
        top = float(np.max(height[band]))
        # the leg cut (only when the floor height is known): below the knees, and below the
        # crotch within the hips' lateral band, the body is legs, not arms
        cut_h = None
        use = grid_fg.copy()
        if frame.frame_id != "camera" and top > 1.0:
            cut_h = cfg.leg_cut_fraction * top
            legs = (height < 0.47 * top) & (np.abs(lat_grid - lat_mid) < 0.09 * top)
            use &= (height > cut_h) & ~legs
        graph = build_graph(grid_pts, use, stride, cfg.cut_m)
        t2 = time.perf_counter()
        ms["graph"] = (t2 - t1) * 1e3
        if graph.n < 30:
            return None
        gr, gc = graph.rows // stride, graph.cols // stride
        h_nodes, lat, body = height[gr, gc], lat_grid[gr, gc], body2d[gr, gc]
        band_n = body & (np.abs(lat - lat_mid) < cfg.head_band_m)
        if not np.any(band_n):
            band_n = body
        # the head: the top of the body near its lateral middle, on a part of the graph big
        # enough not to be a speck of flying pixels. Seen from above, the depth jump at the
        # neck cuts it off the body graph: Dijkstra then starts from the body node nearest
        # to it, the gap counted as a straight segment.
        _, comp = graph.components()
        sizes = np.bincount(comp)
        main_c = int(np.bincount(comp[body]).argmax()) if np.any(body) else 0
        band_n &= sizes[comp] >= 15
        if not np.any(band_n):
            return None
        # the head's part of the band (not a hand raised above or beside the head), its top,
        # and the head point 8 cm below it (`hand_choice.head_part`, `head_node`)
        head_band = head_part(graph, band_n, body, body2d, lat, lat_mid, h_nodes, mid_rows[gr, gc],
                              stride, frame.intrinsics.fx, cfg.column_m, cfg.column_min_m)
        top = min(top, float(h_nodes[head_band].max()))
        head = head_node(graph.points, head_band, band_n, h_nodes, top)
        if head is None:
            return None
        head_p = graph.points[head]
        source, offset = head, 0.0
        if comp[head] != main_c:
            main_nodes = np.nonzero(comp == main_c)[0]
            j = int(np.argmin(np.linalg.norm(graph.points[main_nodes] - head_p, axis=1)))
            source = int(main_nodes[j])
            offset = float(np.linalg.norm(graph.points[source] - head_p))
        d_head, pred, _ = graph.distances(source, return_predecessors=True)
        ms["dijkstra_head"] = (time.perf_counter() - t2) * 1e3
        return BodyView(graph, stride, h_nodes, lat, body, lat_mid, top, cut_h, head_p,
                        d_head + offset, pred, np.ones(graph.n, bool))

    @staticmethod
    def _noise_1m(graph: BodyGraph, raw: np.ndarray, median: np.ndarray) -> float:
        """The frame's depth noise scaled to 1 m [m]: 1.4826 x the median of
        |raw - median-filtered| / depth^2 over the body's nodes (the noise grows with the
        square of the range). It recovers a ToF model's 2, 5 and 10 mm within 0.1-1.2 mm at
        every resolution on 8 synthetic frames each, and gives under 0.3 mm without noise.
        """
        return ik.noise_at_1m(raw, median, graph.rows, graph.cols)

    def _lateral_axis(self, frame: DepthFrame, up: np.ndarray) -> np.ndarray:
        """The operator's right, camera frame (horizontal); kept while pose and facing hold."""
        cfg = self.config
        key = (frame.frame_id, frame.T_world_camera.tobytes(), up.tobytes(), cfg.facing_world)
        if key != self._lat_key:
            self._lat_key, self._lat = key, self._compute_lateral_axis(frame, up)
        return self._lat

    def _compute_lateral_axis(self, frame: DepthFrame, up: np.ndarray) -> np.ndarray:
        # plain floats: numpy's norm and cross on 3-vectors cost ~10 us each
        cfg = self.config
        ux, uy, uz = up.tolist()
        if cfg.facing_world is not None and frame.frame_id != "camera":
            fx, fy, fz = (frame.T_world_camera[:3, :3].T
                          @ np.asarray(cfg.facing_world, dtype=float)).tolist()
        else:
            fx, fy, fz = 0.0, 0.0, -1.0  # toward the camera
        along = fx * ux + fy * uy + fz * uz
        fx, fy, fz = fx - along * ux, fy - along * uy, fz - along * uz
        if math.sqrt(fx * fx + fy * fy + fz * fz) < 1e-6:
            fx, fy, fz = uy * ux, -1.0 + uy * uy, uy * uz  # -y, made horizontal
        n = math.sqrt(fx * fx + fy * fy + fz * fz)
        fx, fy, fz = fx / n, fy / n, fz / n
        rx, ry, rz = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux  # facing x up
        n = math.sqrt(rx * rx + ry * ry + rz * rz)
        return np.array([rx / n, ry / n, rz / n])

    def _hand_from_tip(self, frame: DepthFrame, graph: BodyGraph, tip: int, raw: np.ndarray,
                       allowed: np.ndarray, connected: bool, hand_len: float = 0.19,
                       need_elongated: bool = True, d_tip: np.ndarray | None = None,
                       smooth: np.ndarray | None = None) -> Hand | None:
        """The hand at the end of a branch: pixels from the tip up to the wrist.

        The nodes within `HAND_REACH_M` (geodesic) of the tip and near the branch's line
        (not torso parts within reach); a hand ends an elongated limb (a torso corner is
        a flat patch); their full-resolution pixels at their cells' depth; the branch
        axis (principal direction of hand + forearm, toward the forearm); the wrist where
        the width profile along the axis stays below 70 % of the widest before (a fist's
        wrist is ~0.45 hand lengths behind its front, an open hand's one length; none
        found, edge-on: one hand length); refused when cut by the image border or of no
        hand's area. Centroid, and axes by PCA with the normal toward the camera. The
        work is `perception.kernels.hand.hand_from_tip`; `self._why` says why not.

        `smooth` (the filtered frame; default `raw`) places the pixels for the axis and the
        width profile: the raw range noise (53 mm at 2.3 m with 10 mm at 1 m) smears a far
        hand's points along the ray, and its profile with them, and the wrist was found
        in the fingers or behind the fist. Membership, centroid and normal stay on the
        raw depth: the 5x5 median moves a near hand's rim (its centroid p95 at 1.3-1.7 m
        rose from 12 to 18 mm on it).
        """
        cfg = self.config
        reach = HAND_REACH_M
        if d_tip is None:
            d_tip = graph.distances(tip, limit=reach + 0.01)
        k = frame.intrinsics
        nb = int(reach / 0.01)
        lo, hi = int(0.3 * hand_len / 0.01), min(int(1.15 * hand_len / 0.01) + 1, nb)
        status, value, centroid, R, axis, area, rr, cc = hk.hand_from_tip(
            graph.points, graph.rows, graph.cols, graph.stride, np.ascontiguousarray(d_tip),
            np.ascontiguousarray(allowed, dtype=np.bool_), int(tip),
            np.ascontiguousarray(raw, dtype=np.float32),
            np.ascontiguousarray(raw if smooth is None else smooth, dtype=np.float32),
            self._rays, float(k.fx), float(k.fy),
            reach, nb, lo, hi, int(round(hand_len / 0.01)), bool(need_elongated),
            bool(self.noise_1m * graph.points[tip, 2] ** 2 > cfg.across_ray_noise_m),
            cfg.noise_sigma_1m, cfg.min_hand_px_area_m2, cfg.max_hand_px_area_m2,
            cfg.border_max_fraction)
        if status != hk.HAND:
            self._why = hk.WHY[status]
            if status == 3:
                self._why += f" ({value:.2f})"
            elif status == 6:
                self._why += f" {value * 1e4:.0f} cm2"
            return None
        self._why = ""
        conf = min(max(float(area) / 0.004, 0.2), 1.0)
        hand = Hand("", True, centroid.copy(), centroid.copy(), R, R.copy(), np.zeros((6, 3)),
                    (rr, cc), float(area), conf, connected=connected)
        hand.p_surface, hand.tip, hand.forearm_axis = centroid, graph.points[tip].copy(), axis
        return hand

    def _associate(self, frame: DepthFrame, cands: list[Hand], head_p: np.ndarray,
                   right_axis: np.ndarray) -> dict[str, Hand]:
        out, self._prev = assign_sides(cands, self._prev, head_p, right_axis, self.config.assoc_max_m)
        return out

    @staticmethod
    def quat_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
        """A rotation matrix as a unit quaternion (x, y, z, w)."""
        return quat_xyzw_from_matrix(R)


def _empty(ms: dict[str, float]) -> TrackResult:
    """The result of a frame that holds no person (or too little of one)."""
    return TrackResult({s: Hand(s, False) for s in SIDES}, None, 0, ms, False)
