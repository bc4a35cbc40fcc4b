"""The arm-gesture seed's particle-filter arm tracker: 4 angles per arm, scored on the depth image.

Each particle is one arm pose q = (q1 flexion, q2 abduction, q3 rotation, q4
elbow) of the body model (`perception.synthetic.human.arm_dh`), hung from the shoulder
that `arm_from_depth.shoulder_from_head` places below the tracked head
(`shoulder_back_h` deeper), with the segment lengths of an operator of the
height the head is seen at times the particle's own arm scale (arms and
shoulders vary by +-6-10 % around the model's; the scale walks slowly and is
resampled with the pose, so the filter learns the operator's). A
frame's likelihood of a particle has two parts, as in the seed:

- the hand: its forward-kinematics hand centre near the tracked hand centre
  (Gaussian, `hand_sigma_m`), when the tracker found the hand;
- the arm inside the foreground: points along the upper arm and the forearm,
  projected into the depth image, must land on a surface at the depth the
  arm's front would have. A point whose pixel is farther (background, floor,
  no reading) is in free space: the arm cannot be there. A nearer pixel means
  something occludes it: allowed, at a small fixed cost.

The seed projects into a 2-D silhouette; with a depth camera the same test
is done in depth, which also tells an elbow hanging in front of the torso
from one held out to the side. Body orientation: with `orientation` (a
`perception.gestures.body_orientation.BodyOrientationHMM`, the seed's quantised HMM
over the heading, observed from the chest's breadth in the depth image) the
arm hangs from the body as it is turned, frame by frame; without, from a
body facing `facing_world`. Prediction is a random walk per frame; the
proposal mixes in poses from the analytic two-link solution at several
swivel angles (importance sampling from the observation), so the filter
recovers after a loss in one frame. Resampling is systematic when the
effective sample size drops below half. Vectorised: one frame of 256
particles and 7 points each costs well under a millisecond.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.body import FOREARM  # of the height H
from perception.gestures.arm_angles import arm_angles_batch
from perception.gestures.arm_from_depth import (
    FOREARM_TO_HAND_CENTRE,
    UPPER_ARM,
    body_frame,
    shoulder_from_head,
)
from perception.gestures.body_orientation import BodyOrientationHMM
from perception.sources.frame import DepthFrame

Q_MIN = np.array([-0.6, -0.6, -1.6, 0.0])  # [rad] the body model's range (q2, q3 as for the left arm)
Q_MAX = np.array([2.8, 1.7, 1.6, 2.5])


@dataclass
class ArmTrackerConfig:
    """Settings of the particle-filter arm tracker (angles in rad, lengths in m)."""
    n_particles: int = 256
    step_rad: tuple[float, float, float, float] = (0.07, 0.07, 0.12, 0.09)  # random walk per frame
    hand_sigma_m: float = 0.04
    hand_outlier: float = 3.0  # [sigmas] a hand farther off than this is an outlier detection
    rotation_prior_rad: float = 0.8
    depth_sigma_m: float = 0.03
    free_space_cap_m: float = 0.15  # a point in free space costs at most this much residual
    occluded_cost: float = 1.0  # a point behind something nearer
    arm_radius_m: float = 0.04  # the arm's front surface lies this much nearer than its axis
    # the arm hangs from this much (of the height H) behind the body model's shoulder: the
    # depth test costs an arm before the surface far more than one behind it, and a
    # shoulder placed on the body model drew the hanging arm's flexion back (q1 p50 7.4
    # deg on operators 3-8; 3.2 with 0.021, 7.4 again with 0.036)
    shoulder_back_h: float = 0.021
    # each particle also carries the operator's arm length over the body model's (arms vary
    # by +-6 %, shoulders by +-10 %): a straight arm's hand 3-4 cm nearer than the model's
    # reach otherwise bends the elbow 40-50 deg. Drawn in this range, a small walk per frame.
    arm_scale_range: tuple[float, float] = (0.9, 1.08)
    arm_scale_step: float = 0.003
    swivels: int = 12  # analytic proposals per frame
    proposal_fraction: float = 0.15
    seed: int = 0


@dataclass
class ArmEstimate:
    """One arm's tracked state (world frame)."""
    q: np.ndarray  # (4,) [rad]
    shoulder: np.ndarray  # world [m]
    elbow: np.ndarray
    hand: np.ndarray
    ess: float  # effective sample size after the update, of n_particles
    height: float  # [m] the operator's height the head was seen at

    @property
    def reach(self) -> float:
        """[m] shoulder to hand centre with the arm straight."""
        return (UPPER_ARM + FOREARM_TO_HAND_CENTRE) * self.height


def _batch_rot(q: np.ndarray) -> np.ndarray:
    """(n, 3, 3): Ry(-q1) Rx(q2) Rz(q3) for each row of q, as `human.arm_dh`."""
    c1, s1 = np.cos(-q[:, 0]), np.sin(-q[:, 0])
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    c3, s3 = np.cos(q[:, 2]), np.sin(q[:, 2])
    n = len(q)
    Ry = np.zeros((n, 3, 3))
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 1, 1], Ry[:, 2, 0], Ry[:, 2, 2] = c1, s1, 1, -s1, c1
    Rx = np.zeros((n, 3, 3))
    Rx[:, 0, 0], Rx[:, 1, 1], Rx[:, 1, 2], Rx[:, 2, 1], Rx[:, 2, 2] = 1, c2, -s2, s2, c2
    Rz = np.zeros((n, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c3, -s3, s3, c3, 1
    return Ry @ Rx @ Rz


def arm_points(q: np.ndarray, shoulder: np.ndarray, R_body: np.ndarray, H,
               side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(elbow, wrist, hand centre), each (n, 3) world, of n poses (q in the model's convention);
    `H` [m] the height the segment lengths scale with, one or (n, 1), one per pose.
    """
    sy = 1.0 if side == "left" else -1.0
    qm = q * np.array([1.0, sy, sy, 1.0])
    R = _batch_rot(qm)
    up_dir = -R[:, :, 2]  # R @ (0, 0, -1)
    fore_dir = np.sin(qm[:, 3:4]) * R[:, :, 0] - np.cos(qm[:, 3:4]) * R[:, :, 2]
    elbow_s = UPPER_ARM * H * up_dir  # arm_dh's frame is the torso frame
    wrist_s = elbow_s + FOREARM * H * fore_dir
    hand_s = elbow_s + FOREARM_TO_HAND_CENTRE * H * fore_dir
    return (shoulder + elbow_s @ R_body.T, shoulder + wrist_s @ R_body.T, shoulder + hand_s @ R_body.T)


class ArmParticleFilter:
    """One arm's particle filter; `update` once per frame."""

    def __init__(self, side: str, config: ArmTrackerConfig | None = None,
                 facing_world: np.ndarray = np.array([-1.0, 0.0, 0.0]), floor_z: float = -0.75,
                 orientation: BodyOrientationHMM | None = None):
        self.side, self.config = side, config or ArmTrackerConfig()
        self.R_body = body_frame(np.asarray(facing_world, float))
        self.orientation = orientation
        self.floor_z = floor_z
        self.rng = np.random.default_rng(self.config.seed)
        self.reset()

    def reset(self) -> None:
        """Forget the particles: the next frame starts a new track."""
        self.particles: np.ndarray | None = None
        self.weights: np.ndarray | None = None
        self.scales: np.ndarray | None = None  # (n,) each particle's arm length / the model's

    # -- proposals ---------------------------------------------------------------------------
    def _analytic(self, shoulder: np.ndarray, hand: np.ndarray, H: float) -> np.ndarray:
        """Poses joining shoulder and hand at `swivels` elbow positions around their axis."""
        a, b = UPPER_ARM * H, FOREARM_TO_HAND_CENTRE * H
        d_vec = hand - shoulder
        d = float(np.linalg.norm(d_vec))
        if d < 1e-6:
            return np.zeros((0, 4))
        u = d_vec / d
        d = float(np.clip(d, abs(a - b) + 1e-3, a + b - 1e-4))
        x = (d * d + a * a - b * b) / (2 * d)
        r = np.sqrt(max(a * a - x * x, 0.0))
        ref = np.array([0.0, 0.0, -1.0]) - u[2] * u
        if np.linalg.norm(ref) < 1e-6:
            ref = np.cross(u, [0.0, 1.0, 0.0])
        e1 = ref / np.linalg.norm(ref)
        e2 = np.cross(u, e1)
        phi = np.linspace(-np.pi, np.pi, self.config.swivels, endpoint=False)[:, None]
        elbow = shoulder + x * u + r * (np.cos(phi) * e1 + np.sin(phi) * e2)
        wrist = elbow + (hand - elbow) * (FOREARM / FOREARM_TO_HAND_CENTRE)
        n = len(elbow)
        q = arm_angles_batch(np.broadcast_to(shoulder, (n, 3)), elbow, wrist,
                             np.broadcast_to(self.R_body, (n, 3, 3)), self.side)
        return np.clip(q, Q_MIN, Q_MAX)

    # -- likelihood --------------------------------------------------------------------------
    def _log_likelihood(self, q: np.ndarray, frame: DepthFrame, shoulder: np.ndarray, H: float,
                        hand_obs: np.ndarray | None) -> np.ndarray:
        c = self.config
        elbow, wrist, hand = arm_points(q, shoulder, self.R_body, H * self.scales[:, None],
                                        self.side)
        ll = np.zeros(len(q))
        if hand_obs is not None:  # heavy-tailed: a wrong hand detection costs at most hand_outlier
            d2 = np.sum((hand - hand_obs) ** 2, axis=1) / c.hand_sigma_m ** 2
            ll += np.logaddexp(-0.5 * d2, -0.5 * c.hand_outlier ** 2)
        ll -= 0.5 * (q[:, 2] / c.rotation_prior_rad) ** 2  # humeral rotation: near neutral is likelier
        fr = np.array([0.4, 0.7, 1.0])
        pts = np.concatenate([shoulder + fr[:, None, None] * (elbow - shoulder)[None],
                              elbow[None] + fr[:, None, None] * (wrist - elbow)[None],
                              hand[None]], axis=0)  # (7, n, 3)
        T = frame.T_world_camera
        pc = (pts - T[:3, 3]) @ T[:3, :3]  # world -> camera
        z = pc[..., 2]
        k = frame.intrinsics
        zs = np.maximum(z, 0.05)
        u = np.rint(k.fx * pc[..., 0] / zs + k.cx).astype(int)
        v = np.rint(k.fy * pc[..., 1] / zs + k.cy).astype(int)
        inside = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height) & (z > 0.05)
        obs = frame.depth[np.clip(v, 0, k.height - 1), np.clip(u, 0, k.width - 1)].astype(float)
        obs = np.where(np.isfinite(obs) & (obs > 0), obs, np.inf)  # no reading: free space
        r = obs - (z - c.arm_radius_m)  # > 0: the observed surface is behind the arm's front
        free = np.minimum(np.maximum(r, 0.0), c.free_space_cap_m) / c.depth_sigma_m
        near = np.minimum(-r, 0.0)  # r < 0
        cost = np.where(r >= -0.06, np.where(r > 0, free ** 2, (near / c.depth_sigma_m) ** 2),
                        c.occluded_cost)
        cost = np.where(inside, cost, c.occluded_cost)
        ll -= 0.5 * cost.sum(axis=0)
        return ll

    # -- one frame ---------------------------------------------------------------------------
    def update(self, frame: DepthFrame, head_world: np.ndarray | None,
               hand_world: np.ndarray | None) -> ArmEstimate | None:
        """One frame: the tracked head (None: nothing to hang the arm on) and hand (None: lost)."""
        if head_world is None:
            self.reset()
            if self.orientation is not None:
                self.orientation.reset()
            return None
        c = self.config
        if self.orientation is not None:
            self.R_body = body_frame(self.orientation.update(frame, head_world))
        shoulder, H = shoulder_from_head(np.asarray(head_world, float), self.floor_z, self.R_body,
                                         self.side)
        shoulder = shoulder - c.shoulder_back_h * H * self.R_body[:, 0]
        hand_obs = None if hand_world is None else np.asarray(hand_world, float)
        n = c.n_particles
        lo, hi = c.arm_scale_range
        if self.particles is None:
            self.particles = self.rng.uniform(Q_MIN, Q_MAX, (n, 4))
            self.weights = np.full(n, 1.0 / n)
            self.scales = self.rng.uniform(lo, hi, n)
        else:
            self.particles = self.particles + self.rng.standard_normal((n, 4)) * np.array(c.step_rad)
            self.scales = np.clip(self.scales + self.rng.standard_normal(n) * c.arm_scale_step,
                                  lo, hi)
        if hand_obs is not None:
            prop = self._analytic(shoulder, hand_obs, H * float(self.weights @ self.scales))
            m = min(int(c.proposal_fraction * n), len(prop) * 3)
            if m:
                idx = self.rng.choice(n, m, replace=False)
                self.particles[idx] = prop[self.rng.integers(0, len(prop), m)] + \
                    self.rng.standard_normal((m, 4)) * 0.5 * np.array(c.step_rad)
        self.particles = np.clip(self.particles, Q_MIN, Q_MAX)
        ll = self._log_likelihood(self.particles, frame, shoulder, H, hand_obs)
        w = np.log(np.maximum(self.weights, 1e-300)) + ll
        w = np.exp(w - w.max())
        w /= w.sum()
        ess = 1.0 / float(np.sum(w * w))
        q = w @ self.particles
        H_arm = H * float(w @ self.scales)  # the height the arm's lengths are seen at
        self.weights = w
        if ess < n / 2:
            pos = (self.rng.random() + np.arange(n)) / n
            keep = np.minimum(np.searchsorted(np.cumsum(w), pos), n - 1)
            self.particles, self.scales = self.particles[keep], self.scales[keep]
            self.weights = np.full(n, 1.0 / n)
        elbow, _, hand = arm_points(q[None], shoulder, self.R_body, H_arm, self.side)
        return ArmEstimate(q, shoulder, elbow[0], hand[0], ess, H_arm)
