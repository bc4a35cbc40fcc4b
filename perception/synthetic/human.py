"""The synthetic operator: a 9-DoF body (torso yaw + two 4-DoF arms) made of primitives.

Body frame: origin on the floor between the feet, x forward (where the
operator faces), y to the operator's left, z up [m]. Segment lengths follow
height H with the Drillis-Contini ratios (upper arm 0.186 H, forearm 0.146 H,
hand 0.108 H, shoulder width 0.259 H, shoulder height 0.818 H, hip height
0.530 H); each operator scales them by a few per cent and has its own
shoulder width and girth.

The arm has the 4 joints of the arm-gesture seed (3 at the shoulder, 1 at the
elbow), written as Denavit-Hartenberg rows in `arm_dh` (see `ARM_DH_DOC`):
q1 flexion (raise forward), q2 abduction (raise sideways), q3 humeral
rotation, q4 elbow flexion; all zero = arm hanging, palm facing the thigh.
The hand has no wrist joint: it continues the forearm, turned about it by
`pronation` (0: palm faces the body's midline).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bridge.geometry import rot_x, rot_y, rot_z
from perception import body
from perception.synthetic.raycast import Box, Capsule, Primitive, Sphere

ARM_DH_DOC = """
| joint | theta      | d  | a  | alpha |
| ----- | ---------- | -- | -- | ----- |
| 1 flexion      | q1 + 90 deg | 0  | 0  | 90 deg  |
| 2 abduction    | q2 + 90 deg | 0  | 0  | 90 deg  |
| 3 rotation     | q3          | -L_upper | 0 | -90 deg |
| 4 elbow        | q4          | 0  | L_fore | 0 |
"""


@dataclass(frozen=True)
class Anthropometry:
    """One operator's body sizes [m]."""

    height: float = 1.75
    arm_scale: float = 1.0  # limb lengths relative to the Drillis-Contini ratios
    shoulder_scale: float = 1.0
    girth: float = 1.0  # radii of torso and limbs

    @classmethod
    def random(cls, rng: np.random.Generator, lo: float = 1.55, hi: float = 1.95) -> Anthropometry:
        """An operator drawn from the range the issue asks for."""
        return cls(float(rng.uniform(lo, hi)), float(rng.uniform(0.94, 1.06)),
                   float(rng.uniform(0.9, 1.1)), float(rng.uniform(0.85, 1.2)))

    @property
    def upper_arm(self) -> float:
        """Upper arm length [m]."""
        return body.UPPER_ARM * self.height * self.arm_scale

    @property
    def forearm(self) -> float:
        """Forearm length [m]."""
        return body.FOREARM * self.height * self.arm_scale

    @property
    def hand_length(self) -> float:
        """Hand length [m]."""
        return body.HAND * self.height * self.arm_scale

    @property
    def shoulder_half_width(self) -> float:
        """Half the shoulder width [m]."""
        return body.SHOULDER_HALF_WIDTH * self.height * self.shoulder_scale


@dataclass
class ArmPose:
    """The 4 arm angles [rad] and the hand's state."""

    q: np.ndarray = field(default_factory=lambda: np.zeros(4))
    pronation: float = 0.0  # [rad] hand turned about the forearm
    posture: str = "palm"  # "palm" (open, fingers spread) or "fist"


@dataclass
class BodyPose:
    """Where the operator stands and how the 9 DoF are set."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # body origin, world [m]
    heading: float = 0.0  # [rad] body x axis about world z
    torso_yaw: float = 0.0  # [rad] upper body about z, relative to the hips
    left: ArmPose = field(default_factory=ArmPose)
    right: ArmPose = field(default_factory=ArmPose)


@dataclass(frozen=True)
class HandTruth:
    """Ground truth of one hand, world frame."""

    side: str
    centre: np.ndarray  # volumetric centre of the hand [m]
    rotation: np.ndarray  # columns: x along the hand (wrist -> fingers), y, z palm normal
    posture: str
    wrist: np.ndarray
    elbow: np.ndarray
    shoulder: np.ndarray
    tip: np.ndarray  # fingertip (palm) or knuckles (fist)


def arm_dh(q: np.ndarray, upper: float, fore: float) -> np.ndarray:
    """Elbow and wrist positions in the shoulder frame (x fwd, y out, z up) for angles q.

    The rotation sequence equals the DH rows in ARM_DH_DOC (for the left arm;
    the right arm mirrors y).
    """
    R = rot_y(-q[0]) @ rot_x(q[1]) @ rot_z(q[2])
    down = np.array([0.0, 0.0, -1.0])
    elbow = R @ (upper * down)
    fore_dir = R @ rot_y(-q[3]) @ down
    return np.array([elbow, elbow + fore * fore_dir])


class Operator:
    """An operator's body: pose in, primitives (world frame) and hand truths out."""

    def __init__(self, body: Anthropometry | None = None):
        self.body = body or Anthropometry()

    def _joints(self, pose: BodyPose):
        b, H = self.body, self.body.height
        Rw = rot_z(pose.heading)
        Rt = Rw @ rot_z(pose.torso_yaw)
        o = np.asarray(pose.position, dtype=float)
        sh_z = body.SHOULDER_HEIGHT * H
        out = {}
        for side, arm, sy in (("left", pose.left, 1.0), ("right", pose.right, -1.0)):
            shoulder = o + Rt @ np.array([0.0, sy * b.shoulder_half_width, sh_z])
            q = np.array(arm.q, dtype=float)
            q_m = q * np.array([1.0, sy, sy, 1.0])  # mirror abduction and rotation
            elbow_s, wrist_s = arm_dh(q_m, b.upper_arm, b.forearm)
            out[side] = (shoulder, shoulder + Rt @ elbow_s, shoulder + Rt @ wrist_s, Rt, sy, arm)
        return out, Rw, Rt, o

    def primitives(self, pose: BodyPose) -> tuple[list[Primitive], dict[str, HandTruth], list[str]]:
        """World-frame primitives of the whole body, the two hand truths, and a part label each."""
        b, H, g = self.body, self.body.height, self.body.girth
        joints, Rw, Rt, o = self._joints(pose)
        prims: list[Primitive] = []
        labels: list[str] = []

        def add(p: Primitive, label: str) -> None:
            prims.append(p)
            labels.append(label)

        W = lambda v: o + Rw @ np.asarray(v)  # noqa: E731 - hips frame
        T = lambda v: o + Rt @ np.asarray(v)  # noqa: E731 - torso frame
        hip_z, sh_z = body.HIP_HEIGHT * H, body.SHOULDER_HEIGHT * H
        hw = 0.095 * H
        # legs and pelvis (hips frame)
        for sy in (1, -1):
            hip = W([0, sy * hw * 0.55, hip_z])
            knee = W([0.01 * H, sy * hw * 0.5, 0.285 * H])
            ankle = W([0, sy * hw * 0.5, 0.045 * H])
            add(Capsule(hip, knee, 0.05 * H * g), "leg")
            add(Capsule(knee, ankle, 0.034 * H * g), "leg")
            add(Capsule(ankle, W([0.12 * H * 0.5, sy * hw * 0.5, 0.02 * H]), 0.025 * H), "leg")
        add(Capsule(W([0, -hw * 0.6, hip_z + 0.02 * H]), W([0, hw * 0.6, hip_z + 0.02 * H]),
                    0.06 * H * g), "torso")
        # torso: two vertical capsules and a shoulder bar (torso frame)
        r_t = 0.055 * H * g
        for sy in (1, -1):
            add(Capsule(T([0, sy * 0.045 * H, hip_z + 0.06 * H]), T([0, sy * 0.05 * H, sh_z - 0.05 * H]),
                        r_t), "torso")
        add(Capsule(T([0, -b.shoulder_half_width * 0.8, sh_z - 0.03 * H]),
                    T([0, b.shoulder_half_width * 0.8, sh_z - 0.03 * H]), 0.045 * H * g), "torso")
        add(Capsule(T([0, 0, sh_z - 0.02 * H]), T([0, 0, 0.89 * H]), 0.028 * H), "neck")
        add(Sphere(T([0.005 * H, 0, 0.935 * H]), 0.062 * H), "head")
        truths = {}
        for side, (shoulder, elbow, wrist, _Rt, sy, arm) in joints.items():
            add(Capsule(shoulder, elbow, 0.027 * H * g), f"arm_{side}")
            mid = elbow + 0.45 * (wrist - elbow)  # the forearm tapers toward the wrist
            add(Capsule(elbow, mid, 0.022 * H * g), f"arm_{side}")
            add(Capsule(mid, wrist, 0.016 * H * g), f"arm_{side}")
            hand_prims, truth = self._hand(side, shoulder, elbow, wrist, Rt, sy, arm)
            for p in hand_prims:
                add(p, f"hand_{side}")
            truths[side] = truth
        return prims, truths, labels

    def _hand(self, side, shoulder, elbow, wrist, Rt, sy, arm: ArmPose):
        L = self.body.hand_length
        x = wrist - elbow
        x /= np.linalg.norm(x)
        # palm normal at pronation 0: toward the body's midline (torso -y for the left arm)
        mid = Rt @ np.array([0.0, -sy, 0.0])
        z0 = mid - (mid @ x) * x
        if np.linalg.norm(z0) < 1e-6:  # forearm along the midline direction
            z0 = Rt @ np.array([1.0, 0, 0]) - (Rt @ np.array([1.0, 0, 0]) @ x) * x
        z0 /= np.linalg.norm(z0)
        y0 = np.cross(z0, x)
        c, s = np.cos(arm.pronation), np.sin(arm.pronation)
        z = c * z0 + s * y0
        y = np.cross(z, x)
        R = np.column_stack([x, y, z])
        palm_len, palm_w, palm_t = 0.45 * L, 0.5 * L, 0.14 * L
        prims: list[Primitive] = []
        if arm.posture == "fist":
            r = 0.22 * L
            centre = wrist + x * 0.9 * r  # the fist sits on the wrist
            prims.append(Capsule(centre - y * 0.14 * L, centre + y * 0.14 * L, r))
            tip = centre + x * r
        else:
            pc = wrist + x * palm_len / 2
            prims.append(Box(pc, R, np.array([palm_len / 2, palm_w / 2, palm_t / 2])))
            f_len, f_r = 0.5 * L, 0.045 * L
            for k, spread in enumerate((-0.33, -0.11, 0.11, 0.33)):
                base = pc + x * palm_len / 2 + y * (palm_w * (k - 1.5) / 4)
                direction = np.cos(spread) * x + np.sin(spread) * y
                length = f_len * (0.85 if k in (0, 3) else 1.0)
                prims.append(Capsule(base, base + direction * length, f_r))
            thumb_base = wrist + x * 0.12 * L + sy * y * palm_w * 0.3
            tdir = np.cos(0.9) * x + sy * np.sin(0.9) * y
            prims.append(Capsule(thumb_base, thumb_base + tdir * 0.35 * L, 0.05 * L))
            tip = pc + x * (palm_len / 2 + f_len)
            centre = _volume_centroid(prims)
        truth = HandTruth(side, centre, R, arm.posture, wrist, elbow, shoulder, tip)
        return prims, truth


def _volume_centroid(prims: list[Primitive]) -> np.ndarray:
    total, acc = 0.0, np.zeros(3)
    for p in prims:
        if isinstance(p, Box):
            v, c = 8 * np.prod(p.h), p.c
        elif isinstance(p, Capsule):
            L = np.linalg.norm(p.b - p.a)
            v, c = np.pi * p.r ** 2 * L + 4 / 3 * np.pi * p.r ** 3, (p.a + p.b) / 2
        else:
            v, c = 4 / 3 * np.pi * p.r ** 3, p.c
        total += v
        acc += v * c
    return acc / total
