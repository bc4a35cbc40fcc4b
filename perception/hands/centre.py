"""Where a hand's centre lies behind the surface the camera sees: a learned correction.

The tracker measures the centroid of the hand's visible surface. The hand's centre
lies behind it, by how much depends on how the hand is seen: a palm facing the
camera ~14 mm along the view ray, a palm seen edge-on ~3-4 cm, and sideways too
when the wrist cut falls short or fingers are lost. The constant rule
(`tracker.apply_surface_bias`: palm 14 mm, fist 0.65 of the blob's radius) leaves
palms at 1.5 m with a p95 error of ~30 mm; no single cue (the PCA normal, the
visible area, the silhouette's aspect) predicts the offset needed.

`CentreModel` learns it: gradient-boosted trees (scikit-learn's
HistGradientBoostingRegressor, one per axis) from the posture classifier's shape
features of the hand's depth crop (`posture.pixel_features`) and the hand's
geometry (`geometry`) to the offset, in the hand's view frame (`view_frame`:
the view ray, the forearm direction across it, and their cross product),
trained on tracked synthetic hands against the renderer's true centres. The
trees are evaluated by `tree_kernels` (~20 us a hand instead of sklearn's ~2 ms
a call).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from perception.errors import PerceptionError
from perception.kernels import trees as tree_kernels
from perception.models.trees import FlatTreesModel
from perception.posture.features import FEATURE_FORMAT as POSTURE_FORMAT

if TYPE_CHECKING:
    from perception.hands.types import Hand

MODEL_FORMAT = 2  # 2: stored as arrays + JSON (perception.models)
N_GEOMETRY = 10


def view_frame(hand: Hand) -> np.ndarray:
    """Rows: the view ray through the surface centroid, the forearm direction made
    perpendicular to it, and ray x forearm (camera frame, unit vectors).
    """
    # plain floats: numpy's norm and cross on 3-vectors cost ~10-20 us each, and this runs
    # for every hand and every scored candidate of every frame
    s = hand.p_surface if hand.p_surface is not None else hand.p_camera
    fa = hand.forearm_axis if hand.forearm_axis is not None else hand.R_camera[:, 0]
    sx, sy, sz = float(s[0]), float(s[1]), float(s[2])
    n = math.sqrt(sx * sx + sy * sy + sz * sz)
    rx, ry, rz = sx / n, sy / n, sz / n
    fx, fy, fz = float(fa[0]), float(fa[1]), float(fa[2])
    along = fx * rx + fy * ry + fz * rz
    ax, ay, az = fx - along * rx, fy - along * ry, fz - along * rz
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n < 1e-6:  # the forearm along the ray: any perpendicular (ray x the camera's x)
        ax, ay, az = 0.0, rz, -ry
        n = math.sqrt(ay * ay + az * az)
    ax, ay, az = ax / n, ay / n, az / n
    return np.array([[rx, ry, rz], [ax, ay, az],
                     [ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax]])


def geometry(hand: Hand, frame: np.ndarray | None = None) -> np.ndarray:
    """The hand's geometric numbers: visible area [m^2], range [m], pixel count, |cos| of
    the PCA normal and of the PCA long axis with the ray, the forearm direction along the
    ray, the tip relative to the surface centroid in the view frame [m], and the radius
    of a disc of the visible area [m].
    """
    f = view_frame(hand) if frame is None else frame
    s = hand.p_surface if hand.p_surface is not None else hand.p_camera
    fa = hand.forearm_axis if hand.forearm_axis is not None else hand.R_camera[:, 0]
    tip = f @ ((hand.tip if hand.tip is not None else s) - s)
    R, ray = hand.R_camera, f[0]
    rx, ry, rz = float(ray[0]), float(ray[1]), float(ray[2])
    sx, sy, sz = float(s[0]), float(s[1]), float(s[2])
    return np.array([hand.area_m2, math.sqrt(sx * sx + sy * sy + sz * sz),
                     float(len(hand.pixels[0])),
                     abs(float(R[0, 2]) * rx + float(R[1, 2]) * ry + float(R[2, 2]) * rz),
                     abs(float(R[0, 0]) * rx + float(R[1, 0]) * ry + float(R[2, 0]) * rz),
                     float(fa[0]) * rx + float(fa[1]) * ry + float(fa[2]) * rz,
                     tip[0], tip[1], tip[2], math.sqrt(hand.area_m2 / math.pi)])


@dataclass
class CentreModel(FlatTreesModel):
    """Offset from a hand's surface centroid to its centre. `fit`, then `place` per hand."""

    KIND: ClassVar[str] = "centre"
    FORMAT: ClassVar[int] = MODEL_FORMAT

    max_iter: int = 150  # per axis; 300 at 0.05 gave the same errors (held-out, 5123 hands)
    learning_rate: float = 0.1
    l2_regularization: float = 1.0
    seed: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def fit(self, shape_features: np.ndarray, hands: list[Hand], centres: np.ndarray,
            ) -> CentreModel:
        """Train on tracked hands (`p_surface` set), their crops' `shape_features` (n, f)
        and their true centres (n, 3) in the camera frame [m].
        """
        from sklearn.ensemble import HistGradientBoostingRegressor

        centres = np.asarray(centres, dtype=float)
        if len(hands) != len(shape_features) or centres.shape != (len(hands), 3):
            raise PerceptionError(f"centre training needs one feature row and one (x, y, z) "
                                  f"centre per hand: {len(hands)} hands, "
                                  f"{len(shape_features)} rows, centres {centres.shape}")
        if len(hands) < 20:
            raise PerceptionError(f"centre training needs at least 20 hands, got {len(hands)}")
        t0 = time.time()
        X, Y = [], []
        for x, h, c in zip(shape_features, hands, centres):
            f = view_frame(h)
            X.append(np.concatenate([x, geometry(h, f)]))
            Y.append(f @ (c - h.p_surface))
        X, Y = np.array(X), np.array(Y)
        regs = [HistGradientBoostingRegressor(
            max_iter=self.max_iter, learning_rate=self.learning_rate,
            l2_regularization=self.l2_regularization, early_stopping=False,
            random_state=self.seed).fit(X, Y[:, k]) for k in range(3)]
        self._flat = tree_kernels.flatten(regs)
        self._regressors = regs  # kept for comparison in tests; not saved
        self.meta.update(trained_on=len(hands), n_features=X.shape[1],
                         train_s=round(time.time() - t0, 2))
        return self

    def offset(self, x: np.ndarray, hand: Hand) -> tuple[np.ndarray, np.ndarray]:
        """(offset in the view frame, the view frame) of one hand from its shape features."""
        if self._flat is None:
            raise PerceptionError("the centre model is not trained; fit or load one")
        f = view_frame(hand)
        row = np.concatenate([x, geometry(hand, f)])
        if len(row) != self.meta.get("n_features", len(row)):
            raise PerceptionError(f"the centre model wants {self.meta['n_features']} features, "
                                  f"got {len(row)}")
        return tree_kernels.predict(self._packed, row), f

    def place(self, hand: Hand, x: np.ndarray) -> None:
        """Set `hand.p_camera` to its surface centroid plus the learnt offset."""
        if not hand.detected or hand.p_surface is None:
            return
        d, f = self.offset(x, hand)
        hand.p_camera = hand.p_surface + f.T @ d

    @classmethod
    def _requires(cls) -> dict[str, int]:
        """The posture features' format it reads."""
        return {"posture_format": POSTURE_FORMAT}


def apply_surface_bias(hand: Hand, posture: str, palm_bias_m: float = 0.014) -> None:
    """Push the surface centroid back along the view ray to the hand's volume centre.

    An open hand: `palm_bias_m` (half its thickness plus the fingers' share);
    a fist or an unknown blob: 0.65 of the blob's radius (the visible cap of a
    ball has its centroid 2/3 r in front of the centre). Both measured on
    synthetic hands (needed offset p50: palm 12-16 mm, fist 0.62-0.69 r).
    """
    if not hand.detected:
        return
    p = hand.p_surface if hand.p_surface is not None else hand.p_camera
    if posture == "palm":
        bias = palm_bias_m
    else:
        bias = 0.65 * np.sqrt(hand.area_m2 / np.pi)
    hand.p_camera = p + bias * p / np.linalg.norm(p)
