"""Which pixels are hand: a randomized decision forest on depth differences, the Kinect body
tracker's method (Shotton et al., CVPR 2011), as a second opinion on the tracker's
candidates.

The geodesic search (`perception.hands.search`) finds hands as the ends of the body and
the parts held before it, and the rules or the ranker choose among them; on real Kinect
frames of people it never saw a foot, a knee or a hip is then often one of the two
hands. The forest looks at each pixel's surroundings instead (`perception.kernels.pixels`:
depth differences of probe pairs up to `radius_m` away, in metres at the pixel's range)
and gives the probability that the pixel lies within `HAND_RADIUS_M` of a hand's centre.
A candidate whose pixels score under `TrackerConfig.min_hand_pixel_p` on average is no
hand (`veto`). Where fewer than two hands are chosen, the densest places of hand pixels can
be hands too (`mode_hands`; off unless `TrackerConfig.pixel_mode_min_mass` > 0).

Trained by `perception.training.hand_pixels` on the body pixels of real recordings with
hand truth (a skeleton's hand joints) and of synthetic training operators (the renderer's
hand centres); scikit-learn's ExtraTreesClassifier fits it, and the fitted trees are kept
as flat arrays walked by the kernel (~4 us a pixel for 4 trees of depth 20, ~1 MB of nodes:
the walk waits on cache misses).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from perception.errors import PerceptionError
from perception.kernels import pixels as pk
from perception.models.base import StoredModel

if TYPE_CHECKING:
    from perception.hands.types import Hand, TrackerConfig
    from perception.sources.frame import Intrinsics

MODEL_FORMAT = 1
HAND_RADIUS_M = 0.08  # a training pixel this close to a true hand's centre is hand
MAX_PIXELS = 24  # pixels of a candidate scored, evenly spread over it (48: the same hands on
# subject 4, 0.4 ms more a frame)
MODE_NODE_STEP = 3  # the modes are looked for over every this many body nodes
MODE_RADIUS_M = 0.07  # a hand's pixels lie this close to its mode
HAND_PIXELS_M = 0.08  # and the pixels of a mode's hand this close to it


def random_offsets(n: int, radius_m: float, seed: int, unary_share: float = 0.25) -> np.ndarray:
    """(n, 4) probe-pair offsets [m], uniform in a disc of `radius_m`; the first
    `unary_share` of them compare one probe with the pixel itself (second offset zero).
    """
    rng = np.random.default_rng(seed)
    r = radius_m * np.sqrt(rng.uniform(0.0, 1.0, (n, 2)))
    a = rng.uniform(0.0, 2.0 * np.pi, (n, 2))
    out = np.stack([r[:, 0] * np.cos(a[:, 0]), r[:, 0] * np.sin(a[:, 0]),
                    r[:, 1] * np.cos(a[:, 1]), r[:, 1] * np.sin(a[:, 1])], axis=1)
    out[: int(unary_share * n), 2:] = 0.0
    return out


@dataclass
class HandPixelModel(StoredModel):
    """A forest giving each pixel's probability of being hand (see the module's docstring)."""

    KIND: ClassVar[str] = "hand_pixels"
    FORMAT: ClassVar[int] = MODEL_FORMAT

    n_trees: int = 4
    max_depth: int = 20
    min_samples_leaf: int = 10
    n_pairs: int = 400
    radius_m: float = 0.6
    seed: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        self.offsets_ = random_offsets(self.n_pairs, self.radius_m, self.seed)
        self.nodes_: np.ndarray | None = None
        self.roots_: np.ndarray | None = None

    def fit(self, X: np.ndarray, is_hand: np.ndarray) -> HandPixelModel:
        """Train on `pair_features` rows (n, n_pairs) of `offsets_` and whether each pixel is hand."""
        from sklearn.ensemble import ExtraTreesClassifier

        X = np.asarray(X, dtype=np.float32)
        y = np.asarray(is_hand, dtype=bool)
        if X.ndim != 2 or X.shape[1] != self.n_pairs or len(y) != len(X):
            raise PerceptionError(f"hand-pixel training needs (n, {self.n_pairs}) feature rows and one "
                                  f"label each: rows {X.shape}, labels {y.shape}")
        if min(int(y.sum()), int((~y).sum())) < 50:
            raise PerceptionError(f"hand-pixel training needs at least 50 pixels of each kind: "
                                  f"{int(y.sum())} hand, {int((~y).sum())} other")
        t0 = time.time()
        forest = ExtraTreesClassifier(n_estimators=self.n_trees, max_depth=self.max_depth,
                                      min_samples_leaf=self.min_samples_leaf, max_features=0.1,
                                      n_jobs=2, random_state=self.seed).fit(X, y)
        self.nodes_, self.roots_ = _flatten(forest)
        self._classifier = forest  # kept for comparison in tests; not saved
        self.meta.update(trained_on=len(y), hand_pixels=int(y.sum()), train_s=round(time.time() - t0, 1))
        return self

    def probability(self, depth: np.ndarray, fg: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                    z: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """Per pixel (rows, cols at range z [m]) of a depth image [m] with its foreground
        mask: the probability that it is hand.
        """
        if self.nodes_ is None:
            raise PerceptionError("the hand-pixel model is not trained; fit or load one")
        return pk.forest_probability(depth, fg, np.asarray(rows, np.int64), np.asarray(cols, np.int64),
                                     np.asarray(z, np.float64), self.offsets_, float(intrinsics.fx),
                                     float(intrinsics.fy), self.nodes_, self.roots_)

    def hand_probability(self, hand: Hand, depth: np.ndarray, fg: np.ndarray,
                         intrinsics: Intrinsics) -> float:
        """The mean probability over up to `MAX_PIXELS` of a candidate's pixels."""
        rr, cc = hand.pixels
        if len(rr) == 0:
            return 0.0
        j = np.linspace(0, len(rr) - 1, min(len(rr), MAX_PIXELS)).astype(np.int64)
        r, c = np.asarray(rr)[j], np.asarray(cc)[j]
        return float(np.mean(self.probability(depth, fg, r, c, depth[r, c], intrinsics)))

    # -- persistence (perception.models) -------------------------------------------------------
    def _is_fitted(self) -> bool:
        return self.nodes_ is not None

    def _classes(self) -> list[str]:
        return ["other", "hand"]

    def _to_arrays(self) -> dict[str, np.ndarray]:
        return {"offsets": self.offsets_, "nodes": self.nodes_, "roots": self.roots_}

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict[str, Any]) -> HandPixelModel:
        obj = cls(**header["params"], meta=header["meta"])
        offsets = np.asarray(arrays["offsets"], dtype=np.float64)
        nodes = np.ascontiguousarray(arrays["nodes"], dtype=np.float64)
        roots = np.asarray(arrays["roots"], dtype=np.int64)
        if offsets.shape != (obj.n_pairs, 4) or nodes.ndim != 2 or nodes.shape[1] != 5:
            raise ValueError(f"offsets {offsets.shape} and nodes {nodes.shape} do not fit "
                             f"{obj.n_pairs} pairs")
        split = nodes[:, 2] >= 0
        kids = nodes[split][:, 2:4]
        if (len(roots) == 0 or roots.min() < 0 or roots.max() >= len(nodes)
                or np.any(kids < 0) or np.any(kids >= len(nodes))
                or np.any(nodes[split, 0] < 0) or np.any(nodes[split, 0] >= obj.n_pairs)
                or np.any(kids <= np.nonzero(split)[0][:, None])):
            raise ValueError("the trees' node links are out of range")
        obj.offsets_, obj.nodes_, obj.roots_ = offsets, nodes, roots
        return obj


def _flatten(forest) -> tuple[np.ndarray, np.ndarray]:
    """A fitted forest's trees as one (m, 5) array [pair, threshold, left, right, P(hand)]
    with children indexed in it, and each tree's root.
    """
    blocks, roots, n = [], [], 0
    for est in forest.estimators_:
        t = est.tree_
        value = t.value[:, 0, :]
        p_hand = value[:, 1] / np.maximum(value.sum(axis=1), 1e-12)
        left = t.children_left.astype(np.float64)
        right = t.children_right.astype(np.float64)
        split = left >= 0
        left[split] += n
        right[split] += n
        blocks.append(np.stack([np.where(split, t.feature, -1).astype(np.float64), t.threshold,
                                left, right, p_hand], axis=1))
        roots.append(n)
        n += t.node_count
    return np.ascontiguousarray(np.vstack(blocks)), np.asarray(roots, dtype=np.int64)


def veto(model: HandPixelModel, candidates: list[Hand], depth: np.ndarray, fg: np.ndarray,
         intrinsics: Intrinsics, min_p: float, debug: list) -> list[Hand]:
    """The candidates the forest takes for hands: their pixels' mean probability at least
    `min_p` (each gets `pixel_p`; the others are noted in `debug`).
    """
    for h in candidates:
        h.pixel_p = model.hand_probability(h, depth, fg, intrinsics)
        if h.pixel_p < min_p:
            debug.append(("pixels_not_hand", round(h.pixel_p, 3), h.p_camera.copy()))
    return [h for h in candidates if h.pixel_p >= min_p]


def mode_hands(model: HandPixelModel, graph, image: tuple, chosen: list[Hand], head_p: np.ndarray,
               n: int, cfg: TrackerConfig) -> list[Hand]:
    """Up to `n` hands where the forest finds them and the geodesic search did not: the
    densest places of the body's hand pixels (`kernels.pixels.hand_modes`, 7 cm around,
    over every third body node above 0.4) with a mass of at least
    `cfg.pixel_mode_min_mass` and a node within 5 cm of at least `cfg.pixel_mode_min_peak`,
    more than 15 cm from every hand `chosen`. A hand before the chest at the body's depth
    is no end of the body and no part held before it; this finds it. `image`: (filtered
    depth, foreground mask, the pixels' rays, intrinsics).
    """
    from perception.hands.geodesic import sample_route

    depth, fg, rays, intrinsics = image
    min_mass, min_peak = cfg.pixel_mode_min_mass, cfg.pixel_mode_min_peak
    # every third node (the forest's walk is ~4 us a node, bound by cache misses), none
    # within 15 cm of a hand already chosen
    idx = np.arange(0, graph.n, MODE_NODE_STEP)
    pts = graph.points[idx]
    for h in chosen:
        keep = np.sum((pts - h.p_camera) ** 2, axis=1) > 0.15 ** 2
        idx, pts = idx[keep], pts[keep]
    if len(idx) == 0:
        return []
    rows, cols = graph.rows[idx], graph.cols[idx]
    p = model.probability(depth, fg, rows, cols, pts[:, 2], intrinsics)
    out: list[Hand] = []
    for x, y, z, mass in pk.hand_modes(pts, p, 0.4, MODE_RADIUS_M, 0.18, 3):
        if len(out) >= n:
            break
        c = np.array([x, y, z])
        d2 = np.sum((pts - c) ** 2, axis=1)
        close = d2 < 0.05 ** 2
        if mass < min_mass or not np.any(close) or p[close].max() < min_peak:
            continue
        if any(np.linalg.norm(c - h.p_camera) <= 0.15 for h in chosen + out):
            continue
        nodes = d2 < MODE_RADIUS_M ** 2
        sure = nodes & (p > 0.4)
        hand = _hand_around(c, rows[sure], cols[sure], graph.stride, depth, fg, rays, intrinsics)
        if hand is None:
            continue
        hand.pixel_p = float(np.mean(p[nodes]))
        hand.route = sample_route(np.vstack([head_p, hand.p_camera]), np.array([1, 0]))
        out.append(hand)
    return out


def _hand_around(c: np.ndarray, rows: np.ndarray, cols: np.ndarray, stride: int, depth: np.ndarray,
                 fg: np.ndarray, rays: np.ndarray, intrinsics: Intrinsics) -> Hand | None:
    """A hand made of the foreground pixels within `HAND_PIXELS_M` of `c`, in the grid cells
    around the mode's nodes: centroid, PCA axes (normal toward the camera), area.
    """
    from perception.hands.types import Hand

    if len(rows) == 0:
        return None
    h, w = depth.shape
    r0, r1 = max(int(rows.min()) - stride, 0), min(int(rows.max()) + stride + 1, h)
    c0, c1 = max(int(cols.min()) - stride, 0), min(int(cols.max()) + stride + 1, w)
    d = depth[r0:r1, c0:c1]
    pts = d[..., None] * rays[r0:r1, c0:c1]
    keep = fg[r0:r1, c0:c1] & (d > 0) & (np.sum((pts - c) ** 2, axis=-1) < HAND_PIXELS_M ** 2)
    if np.count_nonzero(keep) < 5:
        return None
    rr, cc = np.nonzero(keep)
    pts = pts[keep]
    centroid = pts.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((pts - centroid).T))
    x_axis, z_axis = vecs[:, 2], vecs[:, 0]
    if z_axis[2] > 0:  # the normal faces the camera
        z_axis = -z_axis
    R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    zs = pts[:, 2]
    area = float(np.sum(zs * zs) / (intrinsics.fx * intrinsics.fy))
    hand = Hand("", True, centroid.copy(), centroid.copy(), R, R.copy(), np.zeros((6, 3)),
                (rr + r0, cc + c0), area, min(max(area / 0.004, 0.2), 1.0), connected=False)
    hand.p_surface, hand.tip = centroid, c.copy()
    return hand
