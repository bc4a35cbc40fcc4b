"""Link collisions, the model: the checked pairs, their distances, gradients and levers
(see `robot.collision`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from operator import attrgetter
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from robot.model import FINGER_JOINTS, ArmModel

_FINGERS = ("finger_left", "finger_right")
_FIXED_TO_WORLD = ("iiwa_link_0", "iiwa_link_1")  # their distance to an obstacle is constant
_MIN_DIST = attrgetter("min_distance")


@dataclass(frozen=True)
class Obstacle:
    """A box fixed in the cell: world-frame centre and edge lengths [m]."""

    name: str
    size: tuple[float, float, float]  # [m] x, y, z edges
    centre: tuple[float, float, float]  # [m] world frame

    def __post_init__(self):
        if len(self.size) != 3 or min(self.size) <= 0:
            raise ValueError(f"obstacle {self.name!r}: size must be 3 positive edges [m], got {self.size}")
        if len(self.centre) != 3:
            raise ValueError(f"obstacle {self.name!r}: centre must be [x, y, z] [m], got {self.centre}")


TABLE = Obstacle("table", (1.5, 1.8, 0.05), (0.35, 0.0, -0.025))  # robot.sim's table, top at z = 0


@dataclass(frozen=True)
class CollisionConfig:
    """Margins of the link collision check [m] and the cell's fixed boxes."""

    enabled: bool = True
    stop_m: float = 0.02  # the IK reference never brings a pair closer than this
    influence_m: float = 0.10  # pairs closer than this limit the reference's approach speed
    rate_per_s: float = 5.0  # [1/s] approach speed <= rate x (distance - stop_m)
    brake_m: float = 0.01  # the commanded arm brakes when braking would end closer than this
    # the fingers meet the table and the parts when grasping: they only keep off
    finger_stop_m: float = 0.003
    finger_brake_m: float = 0.0015
    obstacles: tuple[Obstacle, ...] = field(default=(TABLE,))

    def __post_init__(self):
        if not 0.0 <= self.brake_m <= self.stop_m < self.influence_m:
            raise ValueError(f"collision margins must be 0 <= brake_m ({self.brake_m}) <= stop_m "
                             f"({self.stop_m}) < influence_m ({self.influence_m})")
        if not 0.0 <= self.finger_brake_m <= self.finger_stop_m < self.influence_m:
            raise ValueError(f"collision finger margins must be 0 <= finger_brake_m "
                             f"({self.finger_brake_m}) <= finger_stop_m ({self.finger_stop_m}) < "
                             f"influence_m ({self.influence_m})")
        if not self.rate_per_s > 0:
            raise ValueError(f"collision rate_per_s must be > 0, got {self.rate_per_s}")


def default_srdf() -> Path:
    """Path of the packaged iiwa14 SRDF (the pairs left out)."""
    return Path(str(resources.files("urdf") / "iiwa14.srdf"))


class CollisionModel:
    """The checked pairs of bodies and their geometry (module docstring); shared by guards.

    Args:
        arm: the kinematic model (its URDF's collision geometry is used).
        obstacles: boxes fixed in the world.
        srdf: the pairs to leave out; the packaged SRDF by default.
    """

    def __init__(self, arm: ArmModel, obstacles: tuple[Obstacle, ...] = (TABLE,),
                 srdf: Path | None = None):
        full = arm.full
        geom = pin.buildGeomFromUrdf(full, str(arm.urdf_path), pin.GeometryType.COLLISION)
        locked = [full.getJointId(n) for n in FINGER_JOINTS if full.existJointName(n)]
        self.model, (geom,) = pin.buildReducedModel(full, [geom], locked, pin.neutral(full))
        links = [self.model.frames[o.parentFrame].name for o in geom.geometryObjects]
        geom.addAllCollisionPairs()
        pin.removeCollisionPairs(self.model, geom, str(srdf or default_srdf()))
        for ob in obstacles:
            gid = geom.addGeometryObject(pin.GeometryObject(
                ob.name, 0, pin.SE3(np.eye(3), np.array(ob.centre, dtype=float)), coal.Box(*ob.size)))
            for i, link in enumerate(links):
                if link not in _FIXED_TO_WORLD:
                    geom.addCollisionPair(pin.CollisionPair(i, gid))
        self.geom = geom
        objs = geom.geometryObjects
        names = [o.name.rsplit("_", 1)[0] if i < len(links) else o.name for i, o in enumerate(objs)]
        self.pairs = [(names[p.first], names[p.second]) for p in geom.collisionPairs]
        # the joint that moves each side of each pair (0: fixed in the world)
        self.joints = [(objs[p.first].parentJoint, objs[p.second].parentJoint)
                       for p in geom.collisionPairs]
        self.finger_vs_world = np.array([b not in links and a in _FINGERS for a, b in self.pairs])
        self.lever = self._levers(objs)

    def _levers(self, objs) -> np.ndarray:
        """lever[k, i]: how far [m] a point of pair k's second body can be from joint i+1's
        axis, for the joints that move it relative to the first body (0 for the others):
        a joint change of dq then moves the pair's bodies apart or together by at most
        sum_i lever[k, i] |dq_i|. From the joint offsets along the chain and each
        body's bounding sphere.
        """
        m = self.model
        offset = [float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(m.njoints)]
        radius = []
        for o in objs:
            g = o.geometry
            if isinstance(g, coal.Cylinder):
                r = float(np.hypot(g.radius, g.halfLength))
            elif isinstance(g, coal.Box):
                r = float(np.linalg.norm(g.halfSide))
            else:
                r = float(g.aabb_radius)
            radius.append(float(np.linalg.norm(o.placement.translation)) + r)
        lever = np.zeros((len(self.pairs), m.nv))
        for k, p in enumerate(self.geom.collisionPairs):
            ja, jb = objs[p.first].parentJoint, objs[p.second].parentJoint
            if jb < ja:
                ja, jb = jb, ja
            far = p.second if objs[p.second].parentJoint == jb else p.first
            for i in range(ja + 1, jb + 1):  # joint i turns the far body about its axis
                lever[k, i - 1] = sum(offset[i + 1:jb + 1]) + radius[far]
        return lever

    def margins(self, config: CollisionConfig) -> tuple[np.ndarray, np.ndarray]:
        """Each pair's stop and brake distance [m] (the fingers' own against the world)."""
        f = self.finger_vs_world
        return (np.where(f, config.finger_stop_m, config.stop_m),
                np.where(f, config.finger_brake_m, config.brake_m))

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Distance of every pair in `self.pairs` at `q` [m]; negative when they overlap
        (a probe of its own each call: for tools and tests, not the control tick).
        """
        return self.Probe(self).distances(np.asarray(q, dtype=float))

    def closest(self, q: np.ndarray) -> tuple[float, tuple[str, str]]:
        """The smallest distance at `q` [m] and the pair it is between."""
        d = self.distances(q)
        k = int(np.argmin(d))
        return float(d[k]), self.pairs[k]

    class Probe:
        """Distances and their gradients with data of its own (one per guard)."""

        REFRESH = 200  # calls of `bounded` between two exact computations of every pair
        FEW_PAIRS = 6  # more pairs than this to compute: all of them at once is cheaper

        def __init__(self, model: CollisionModel):
            self.cm = model
            self.data = model.model.createData()
            self.geom_data = pin.GeometryData(model.geom)
            self.q = None
            self._low: np.ndarray | None = None  # lower bounds at _low_q (`bounded`)
            self._low_q = np.zeros(model.model.nq)
            self._age = 0

        def distances(self, q: np.ndarray) -> np.ndarray:
            """Every pair's distance at `q` [m]; the witness points are kept for `gradient`."""
            cm = self.cm
            pin.computeDistances(cm.model, self.data, cm.geom, self.geom_data, q)
            self.q = q
            return np.fromiter(map(_MIN_DIST, self.geom_data.distanceResults), float, len(cm.pairs))

        def some(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
            """The distances of `pairs` (indices) only, at `q` [m] (a few pairs cost a tenth
            of all of them); leaves the witness points of the others stale.
            """
            cm = self.cm
            pin.updateGeometryPlacements(cm.model, self.data, cm.geom, self.geom_data, q)
            self.q = q
            return np.array([pin.computeDistance(cm.geom, self.geom_data, int(k)).min_distance
                             for k in pairs])

        def bounded(self, q: np.ndarray, threshold) -> np.ndarray:
            """Lower bounds on every pair's distance at `q` [m], exact (witness points too)
            for each pair whose bound is below `threshold` (scalar or per pair).

            The bounds come from the last call's by `CollisionModel.lever` (a pair's
            distance changes by at most lever @ |dq|); on a path that moves a little each
            tick only the pairs near the threshold are computed again (all of them every
            REFRESH calls, or when more than FEW_PAIRS are).
            """
            if self._low is None or self._age >= self.REFRESH:
                low = self.distances(q)
                self._age = 0
            else:
                low = self._low - self.cm.lever @ np.abs(q - self._low_q)
                need = np.flatnonzero(low < threshold)
                if need.size > self.FEW_PAIRS:
                    low = self.distances(q)
                elif need.size:
                    low[need] = self.some(q, need)
                self._age += 1
            self._low, self._low_q[:] = low, q
            return low

        def forget(self) -> None:
            """The next `bounded` call computes every pair."""
            self._low = None

        def gradient(self, k: int) -> np.ndarray:
            """d(distance of pair k)/dq at the last `distances` call [m/rad] (7,)."""
            r = self.geom_data.distanceResults[k]
            p1, p2 = r.getNearestPoint1(), r.getNearestPoint2()
            n = p2 - p1
            norm = float(np.sqrt(n @ n))
            n = n / norm if norm > 1e-9 else np.asarray(r.normal)
            j1, j2 = self.cm.joints[k]
            return n @ (self._point_jacobian(j2, p2) - self._point_jacobian(j1, p1))

        def _point_jacobian(self, joint: int, p: np.ndarray) -> np.ndarray:
            if joint == 0:
                return np.zeros((3, self.cm.model.nv))
            J = pin.getJointJacobian(self.cm.model, self.data, joint, pin.ReferenceFrame.WORLD)
            # v_p = v + w x p = v - p x w
            return J[:3] - pin.skew(p) @ J[3:]

        def jacobians(self) -> None:
            """Compute the joint Jacobians at the last `distances` configuration."""
            pin.computeJointJacobians(self.cm.model, self.data, self.q)
