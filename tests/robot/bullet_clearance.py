"""Independent truth for the collision tests: Bullet's closest points between the links,
the table and the cell's boxes, at a configuration (not the controller's coal model).

Bullet keeps a collision margin of 1 mm on each convex shape, so its distances read
about 2 mm below coal's (measured: |difference| <= 2.0 mm over 3350 pairs): a Bullet
clearance >= 0 is a clearance with 2 mm to spare.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from robot.collision import Obstacle


class BulletClearance:
    """A PyBullet client holding the arm and the obstacles, queried pair by pair."""

    def __init__(self, urdf: str, pairs: list[tuple[str, str]], obstacles: tuple[Obstacle, ...]):
        self.cid = c = p.connect(p.DIRECT)
        self.body = p.loadURDF(urdf, useFixedBase=True, physicsClientId=c)
        n = p.getNumJoints(self.body, physicsClientId=c)
        info = [p.getJointInfo(self.body, j, physicsClientId=c) for j in range(n)]
        links = {i[12].decode(): i[0] for i in info}
        links["iiwa_link_0"] = -1  # the base
        self.joints = [i[0] for i in info if i[2] == p.JOINT_REVOLUTE]
        bodies = {}
        for ob in obstacles:
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2 for s in ob.size],
                                           physicsClientId=c)
            bodies[ob.name] = p.createMultiBody(0, shape, -1, ob.centre, physicsClientId=c)
        self.queries = [(self.body, links[a], bodies[b], -1) if b in bodies
                        else (self.body, links[a], self.body, links[b]) for a, b in pairs]
        self.pairs = pairs

    def clearance(self, q: np.ndarray, within: float = 0.1) -> tuple[float, tuple[str, str]]:
        """The smallest distance between any pair at `q` [m] (`within` if none is closer)."""
        c = self.cid
        for j, qj in zip(self.joints, q):
            p.resetJointState(self.body, j, float(qj), physicsClientId=c)
        best, where = within, ("", "")
        for (ba, la, bb, lb), pair in zip(self.queries, self.pairs):
            pts = p.getClosestPoints(ba, bb, within, linkIndexA=la, linkIndexB=lb, physicsClientId=c)
            for pt in pts:
                if pt[8] < best:
                    best, where = pt[8], pair
        return best, where

    def close(self) -> None:
        p.disconnect(physicsClientId=self.cid)
