"""The arm model: URDF → Pinocchio, limits, named frames, forward kinematics.

The full model has 9 configuration variables (7 arm joints + 2 fingers); the
IK works on the 7-joint reduced model with the fingers locked, which has the
same frames (`tcp`, `tool0`, every link).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from robot.errors import FrameNotFound

ARM_JOINTS = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_left_joint", "finger_right_joint")
TCP_FRAME = "tcp"


def default_urdf() -> Path:
    """Path of the packaged iiwa14 URDF."""
    return Path(str(resources.files("urdf") / "iiwa14.urdf"))


@dataclass(frozen=True)
class Limits:
    """Joint limits of the 7 arm joints, from the URDF."""

    q_min: np.ndarray  # [rad]
    q_max: np.ndarray  # [rad]
    v_max: np.ndarray  # [rad/s]
    effort: np.ndarray  # [N m]

    @cached_property
    def q_mid(self) -> np.ndarray:
        """The middle of each joint's range [rad] (computed once: read every control tick)."""
        return (self.q_min + self.q_max) / 2


class ArmModel:
    """Pinocchio model of the arm, with the fingers locked for IK.

    Args:
        urdf: path of the URDF; the packaged iiwa14 by default.
        tcp_frame: the frame that IK targets.
    """

    def __init__(self, urdf: Path | str | None = None, tcp_frame: str = TCP_FRAME):
        self.urdf_path = Path(urdf) if urdf is not None else default_urdf()
        self.full = pin.buildModelFromUrdf(str(self.urdf_path))
        locked = [self.full.getJointId(n) for n in FINGER_JOINTS if self.full.existJointName(n)]
        self.model = pin.buildReducedModel(self.full, locked, pin.neutral(self.full))
        self.data = self.model.createData()
        if self.model.nq != len(ARM_JOINTS):
            raise ValueError(f"expected a 7-joint arm, the URDF has {self.model.nq} arm joints")
        self.tcp_id = self.frame_id(tcp_frame)
        self.limits = Limits(
            q_min=self.model.lowerPositionLimit.copy(),
            q_max=self.model.upperPositionLimit.copy(),
            v_max=self.model.velocityLimit.copy(),
            effort=self.model.effortLimit.copy(),
        )
        self.finger_travel = float(self.full.upperPositionLimit[-1])  # [m] per finger

    @property
    def nq(self) -> int:
        """Number of arm joints (7)."""
        return self.model.nq

    @cached_property
    def frame_names(self) -> list[str]:
        """Names of every frame of the reduced model."""
        return [f.name for f in self.model.frames]

    def frame_id(self, name: str) -> int:
        """Index of frame `name`; raises FrameNotFound listing the valid names."""
        if not self.model.existFrame(name):
            raise FrameNotFound(name, self.frame_names)
        return self.model.getFrameId(name)

    def q_home(self) -> np.ndarray:
        """A comfortable elbow-up configuration with the TCP pointing down [rad]."""
        return np.radians([0.0, 35.0, 0.0, -80.0, 0.0, 65.0, 0.0])

    def fk(self, q: np.ndarray, frame: int | None = None) -> pin.SE3:
        """Pose of `frame` (the TCP by default) in the world (= base) frame."""
        fid = self.tcp_id if frame is None else frame
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def random_q(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """A uniform random configuration inside the limits shrunk by `margin` [rad]."""
        return rng.uniform(self.limits.q_min + margin, self.limits.q_max - margin)

    def clip(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """`q` clipped into the limits shrunk by `margin` [rad]."""
        # minimum/maximum: np.clip costs several times more on a 7-vector (control tick)
        lim = self.limits
        if margin == 0.0:
            return np.minimum(np.maximum(q, lim.q_min), lim.q_max)
        return np.minimum(np.maximum(q, lim.q_min + margin), lim.q_max - margin)
