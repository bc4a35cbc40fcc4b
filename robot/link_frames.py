"""The arm's link frames in the world for a joint configuration, for viewers (Foxglove's
3D panel as FrameTransforms): one forward-kinematics pass of the Pinocchio model.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from robot.model import ArmModel


class LinkFrames:
    """Poses of the URDF's links (`iiwa_link_0..7`, the gripper's, `tcp`) in the world frame."""

    def __init__(self, model: ArmModel | None = None):
        self.arm = model or ArmModel()
        m = self.arm.model
        bodies = [f.name for f in m.frames if f.type == pin.FrameType.BODY]
        self.names = bodies + [n for n in ("tcp",) if m.existFrame(n) and n not in bodies]
        self._ids = [m.getFrameId(n) for n in self.names]

    def poses(self, q: Sequence[float]) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """`(name, position [m], quaternion x y z w)` of every link at `q` [rad]."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.arm.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {self.arm.nq} finite joint angles [rad], got {q.shape}")
        m, d = self.arm.model, self.arm.data
        pin.framesForwardKinematics(m, d, q)
        out = []
        for name, fid in zip(self.names, self._ids, strict=True):
            M = d.oMf[fid]
            out.append((name, M.translation.copy(), pin.Quaternion(M.rotation).coeffs().copy()))
        return out
