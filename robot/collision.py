"""Link collisions: every link against the table, the cell's fixed boxes and the other links.

`CollisionModel` is Pinocchio's collision model of the URDF (coal: exact distances
between the links' cylinders and boxes), with the pairs `urdf/iiwa14.srdf` leaves out
(adjacent links, which touch at their joint) and the cell's obstacles as boxes fixed in
the world. The fingers are not checked against the table and the obstacles: they meet
the table and the parts when grasping by design, and the workspace box bounds the TCP
(fingertips 1.5 cm below it). Links 0 and 1 are not checked against the obstacles:
their distance to anything fixed in the world never changes.

Two guards keep the arm off them. `ReferenceDamper` projects each tick's IK step so
no pair closes faster than in proportion to its distance beyond `stop_m` (a velocity
damper): the reference slows down, slides along an obstacle and can always move away.
`BrakeGuard` watches the commanded arm, whose jerk-limited path is not the reference's:
if braking now would end a closing pair inside `brake_m`, the controller brakes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from operator import attrgetter
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from robot.braking import brake_path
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
    """Margins of the link collision check [m] and the cell's fixed boxes.

    Off by default for now: the random stress test still finds contacts after many
    brake-and-resume cycles near the table (the brake's allowance adds up, and a
    reference sliding along an obstacle sinks in by curvature); see docs/safety.md.
    """

    enabled: bool = False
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

        def __init__(self, model: CollisionModel):
            self.cm = model
            self.data = model.model.createData()
            self.geom_data = pin.GeometryData(model.geom)
            self.q = None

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
            return np.array([pin.computeDistance(cm.geom, self.geom_data, int(k)).min_distance
                             for k in pairs])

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


class ReferenceDamper:
    """The IK reference's velocity damper (Faverjon & Tournassoud 1987): the joint step of
    every tick is projected so no pair closer than `influence_m` closes faster than
    `rate_per_s` x (distance - stop_m); inside stop_m a pair may not close at all. Pairs
    that open, and motion along an obstacle, are never limited.
    """

    def __init__(self, model: CollisionModel, config: CollisionConfig, q: np.ndarray, dt_s: float):
        self.config, self.dt_s = config, dt_s
        self.probe = CollisionModel.Probe(model)
        self.stop, _ = model.margins(config)
        self.reset(q)

    def reset(self, q: np.ndarray) -> None:
        """The reference jumped (a new mode starts from the commanded state)."""
        self.d = self.probe.distances(np.array(q, dtype=float))

    def constrain(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, int]:
        """The step `dq` [rad] from `q` (the configuration of the last call) within the
        damper; returns it and how many pairs bound it (0: unchanged).
        """
        cfg = self.config
        active = np.flatnonzero(self.d < cfg.influence_m)
        if active.size == 0:
            return dq, 0
        self.probe.jacobians()
        grads = [self.probe.gradient(int(k)) for k in active]
        rate = cfg.rate_per_s * self.dt_s
        bounds = [-rate * max(float(self.d[k] - self.stop[k]), 0.0) for k in active]
        bound_by = set()
        dq = dq.copy()
        for _ in range(4):  # alternating projections onto the half-spaces g . dq >= b
            moved = False
            for i, (g, b) in enumerate(zip(grads, bounds)):
                c = float(g @ dq)
                if c < b - 1e-12:
                    gg = float(g @ g)
                    if gg > 1e-12:
                        dq += g * ((b - c) / gg)
                        bound_by.add(i)
                        moved = True
            if not moved:
                break
        return dq, len(bound_by)

    def accept(self, q_new: np.ndarray) -> None:
        """The reference moved to `q_new`: distances there (for the next step)."""
        self.d = self.probe.distances(q_new)


class BrakeGuard:
    """The commanded arm's brake: if braking from the commanded state, now, would take a
    pair inside its floor anywhere on the way to rest, the controller brakes now (at the
    latest one tick before that). The floor is `brake_m`; for a pair that starts a motion
    near or inside it, 1 mm closer than it starts (at most half of the way to contact), so
    an arm that braked near the table can move on without braking again at once. Known
    flaw: over many brake-and-resume cycles that allowance adds up (why the check is off
    by default).

    The braking path is `robot.braking`'s (each axis on its own, as Ruckig brakes the
    servo): its rest configuration is checked, and seven points on the way when a pair
    there is within reach of its floor (`CollisionModel.lever`: how far a joint change can
    move the pair's bodies together).
    """

    ALLOWANCE_M = 0.001
    FEW_PAIRS = 6  # more pairs than this to check on the way: all of them at once is cheaper
    FRACTIONS = np.array([1.0, 0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875])  # rest first

    def __init__(self, model: CollisionModel, config: CollisionConfig, q: np.ndarray,
                 a_max: np.ndarray, j_max: np.ndarray):
        self.config = config
        self.probe = CollisionModel.Probe(model)
        self.stop, self.brake = model.margins(config)
        self.lever = model.lever
        self.a_max, self.j_max = np.asarray(a_max, float), np.asarray(j_max, float)
        self._path = np.empty((len(self.FRACTIONS), len(self.a_max)))
        self.samples = 0  # braking-path points checked beyond the rest configuration
        self.reset(q)

    def reset(self, q: np.ndarray) -> None:
        """The commanded arm starts a new motion from `q` (at rest or not)."""
        d = self.probe.distances(np.array(q, dtype=float))
        # a pair near or inside its brake distance: its distance less the allowance, at
        # most half of the way to contact, no deeper if it touches
        own = np.where(d > 0.0, np.maximum(d - self.ALLOWANCE_M, 0.5 * d), d)
        self.floor = np.where(d < self.brake + self.ALLOWANCE_M, np.minimum(own, self.brake),
                              self.brake)

    def near(self, q: np.ndarray) -> np.ndarray:
        """Distances at `q` and which pairs are near or inside their brake distance."""
        d = self.probe.distances(np.array(q, dtype=float))
        return d, d < self.brake + self.ALLOWANCE_M

    def safe(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> bool:
        """Whether braking may wait: braking from this commanded state [rad, rad/s,
        rad/s^2] keeps every pair outside its floor.
        """
        path = self._path
        brake_path(q, dq, ddq, self.a_max, self.j_max, self.FRACTIONS, path)
        d = self.probe.distances(path[0])
        if (d < self.floor).any():
            return False
        reach = self.lever @ np.abs(path[0] - q)
        within = np.flatnonzero(d - reach < self.floor)
        if within.size == 0:
            return True
        floor = self.floor[within]
        few = within.size <= self.FEW_PAIRS
        for row in path[1:]:
            self.samples += 1
            d = self.probe.some(row, within) if few else self.probe.distances(row)[within]
            if (d < floor).any():
                return False
        return True

    def path_clear(self, q_from: np.ndarray, q_to: np.ndarray, step_rad: float = 0.02) -> bool:
        """Whether the straight joint path keeps every pair out of `stop_m` (or no closer
        than it starts, for a pair that starts inside).
        """
        n = max(int(np.ceil(np.abs(q_to - q_from).max() / step_rad)), 1)
        d0 = self.probe.distances(q_from)
        floor = np.minimum(d0, self.stop)
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            if (self.probe.distances(q_from + s * (q_to - q_from)) < floor - 1e-9).any():
                return False
        return True
