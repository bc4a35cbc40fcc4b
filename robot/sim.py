"""PyBullet world: the arm on a table with a few graspable parts.

Headless (`p.DIRECT`) by default, fixed time step, stepped in lockstep by its
owner. Every call passes `physicsClientId`, so several worlds live in one
process without touching each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet as p

from robot.model import ARM_JOINTS, FINGER_JOINTS, default_urdf

TABLE_TOP_Z = 0.0  # [m] the robot stands on the table top (world = base frame)


class PartSpec(NamedTuple):
    """A graspable box on the table."""

    name: str
    size: tuple[float, float, float]  # [m]
    position: tuple[float, float, float]  # [m] world, centre of the box
    mass: float = 0.1  # [kg]
    rgba: tuple[float, float, float, float] = (0.2, 0.5, 0.9, 1.0)


DEFAULT_PARTS = (
    PartSpec("part_1", (0.04, 0.04, 0.04), (0.55, 0.30, 0.02)),
    PartSpec("part_2", (0.035, 0.035, 0.05), (0.55, -0.30, 0.025), rgba=(0.9, 0.6, 0.1, 1.0)),
    PartSpec("part_3", (0.03, 0.03, 0.03), (0.45, 0.40, 0.015), rgba=(0.3, 0.8, 0.3, 1.0)),
)


@dataclass
class SimConfig:
    """Settings of the simulated world."""

    dt_s: float = 1e-3  # physics and control period [s]
    gui: bool = False
    urdf: Path | None = None
    parts: tuple[PartSpec, ...] = DEFAULT_PARTS
    table: bool = True
    gravity: float = -9.81  # [m/s^2]
    position_gain: float = 0.3  # pybullet POSITION_CONTROL kp
    velocity_gain: float = 1.0  # pybullet POSITION_CONTROL kd
    finger_force: float = 40.0  # [N] grip force


class SimWorld:
    """One PyBullet physics client with the arm, a table and parts."""

    def __init__(self, config: SimConfig | None = None):
        self.config = config or SimConfig()
        cfg = self.config
        self.cid = p.connect(p.GUI if cfg.gui else p.DIRECT)
        c = self.cid
        p.resetSimulation(physicsClientId=c)
        p.setTimeStep(cfg.dt_s, physicsClientId=c)
        p.setGravity(0, 0, cfg.gravity, physicsClientId=c)
        urdf = str(cfg.urdf or default_urdf())
        self.robot = p.loadURDF(
            urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c
        )
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for j in range(p.getNumJoints(self.robot, physicsClientId=c)):
            info = p.getJointInfo(self.robot, j, physicsClientId=c)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.arm_idx = [self.joint_index[n] for n in ARM_JOINTS]
        self.finger_idx = [self.joint_index[n] for n in FINGER_JOINTS]
        self._arm_forces = [
            p.getJointInfo(self.robot, j, physicsClientId=c)[10] for j in self.arm_idx
        ]
        for j in self.finger_idx + [self.link_index["gripper_palm"]]:
            p.changeDynamics(
                self.robot, j, lateralFriction=1.5, spinningFriction=0.01, physicsClientId=c
            )
        # Joint damping from the URDF is for the motors; disable the default velocity motors.
        p.setJointMotorControlArray(
            self.robot, self.arm_idx + self.finger_idx, p.VELOCITY_CONTROL,
            forces=[0.0] * 9, physicsClientId=c,
        )
        self.table = self._add_table() if cfg.table else None
        self.parts: dict[str, int] = {spec.name: self._add_part(spec) for spec in cfg.parts}
        self.time_s = 0.0

    # -- scene ---------------------------------------------------------------------------
    def _add_table(self) -> int:
        half = (0.75, 0.9, 0.025)
        centre = (0.35, 0.0, TABLE_TOP_Z - half[2])
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=(0.75, 0.65, 0.5, 1), physicsClientId=self.cid
        )
        body = p.createMultiBody(0, col, vis, centre, physicsClientId=self.cid)
        p.changeDynamics(body, -1, lateralFriction=0.8, physicsClientId=self.cid)
        return body

    def _add_part(self, spec: PartSpec) -> int:
        half = [s / 2 for s in spec.size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=spec.rgba, physicsClientId=self.cid
        )
        body = p.createMultiBody(spec.mass, col, vis, spec.position, physicsClientId=self.cid)
        p.changeDynamics(
            body, -1, lateralFriction=1.2, spinningFriction=0.01, physicsClientId=self.cid
        )
        return body

    def add_part(self, spec: PartSpec) -> int:
        """A new graspable box (a feeder handing out a component); returns its body id."""
        body = self._add_part(spec)
        self.parts[f"{spec.name}#{body}"] = body
        return body

    def add_fixture(self, size: tuple[float, float, float], position: tuple[float, float, float],
                    rgba=(0.5, 0.5, 0.55, 1.0)) -> int:
        """A static box (a handover tray, a feeder stand) [m], world centre."""
        half = [v / 2 for v in size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba,
                                  physicsClientId=self.cid)
        body = p.createMultiBody(0, col, vis, position, physicsClientId=self.cid)
        p.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=self.cid)
        return body

    def remove(self, body: int) -> None:
        """Take a body out of the world (the operator took the part)."""
        p.removeBody(body, physicsClientId=self.cid)
        self.parts = {k: v for k, v in self.parts.items() if v != body}

    def move_body(self, body: int, position, quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> None:
        """Teleport a body, at rest (a part slipping out of the gripper)."""
        p.resetBasePositionAndOrientation(body, position, quat_xyzw, physicsClientId=self.cid)
        p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=self.cid)

    # -- state ---------------------------------------------------------------------------
    def reset_arm(self, q: np.ndarray, finger: float = 0.0) -> None:
        """Teleport the arm to `q` [rad] with both fingers at `finger` [m], at rest."""
        for j, qj in zip(self.arm_idx, q):
            p.resetJointState(self.robot, j, float(qj), 0.0, physicsClientId=self.cid)
        for j in self.finger_idx:
            p.resetJointState(self.robot, j, float(finger), 0.0, physicsClientId=self.cid)
        self.command(np.asarray(q, dtype=float), np.zeros(len(q)), finger)

    def command(self, q: np.ndarray, dq: np.ndarray, finger: float) -> None:
        """Position control of the arm toward `q` with feed-forward `dq`; fingers to `finger`."""
        cfg = self.config
        p.setJointMotorControlArray(
            self.robot, self.arm_idx, p.POSITION_CONTROL,
            targetPositions=q.tolist(), targetVelocities=dq.tolist(), forces=self._arm_forces,
            positionGains=[cfg.position_gain] * 7, velocityGains=[cfg.velocity_gain] * 7,
            physicsClientId=self.cid,
        )
        p.setJointMotorControlArray(
            self.robot, self.finger_idx, p.POSITION_CONTROL,
            targetPositions=[float(finger)] * 2, forces=[cfg.finger_force] * 2,
            physicsClientId=self.cid,
        )

    def step(self) -> None:
        """Advance the physics by one time step."""
        p.stepSimulation(physicsClientId=self.cid)
        self.time_s += self.config.dt_s

    def arm_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured arm joint positions [rad] and velocities [rad/s]."""
        states = p.getJointStates(self.robot, self.arm_idx, physicsClientId=self.cid)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def finger_state(self) -> np.ndarray:
        """Measured finger positions [m] (left, right)."""
        states = p.getJointStates(self.robot, self.finger_idx, physicsClientId=self.cid)
        return np.array([s[0] for s in states])

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """URDF frame of `link` in the world: position [m] and quaternion (x, y, z, w)."""
        if link not in self.link_index:
            raise KeyError(f"no link '{link}'; links: {', '.join(self.link_index)}")
        s = p.getLinkState(
            self.robot, self.link_index[link], computeForwardKinematics=True,
            physicsClientId=self.cid,
        )
        return np.array(s[4]), np.array(s[5])

    def body_pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """Base pose of a body: position [m] and quaternion (x, y, z, w)."""
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=self.cid)
        return np.array(pos), np.array(quat)

    # -- images --------------------------------------------------------------------------
    def render(
        self, width: int = 480, height: int = 360, eye=(1.6, -1.2, 1.1), target=(0.4, 0.0, 0.25),
        fovy_deg: float = 50.0,
    ) -> np.ndarray:
        """An RGB image (H, W, 3) uint8 from TinyRenderer."""
        view = p.computeViewMatrix(eye, target, (0, 0, 1), physicsClientId=self.cid)
        proj = p.computeProjectionMatrixFOV(
            fovy_deg, width / height, 0.05, 6.0, physicsClientId=self.cid
        )
        img = p.getCameraImage(
            width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=self.cid
        )
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if self.cid >= 0:
            p.disconnect(physicsClientId=self.cid)
            self.cid = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
