"""Link collisions: every link against the table, the cell's fixed boxes and the other links.

`CollisionModel` (model.py) is Pinocchio's collision model of the URDF (coal: exact
distances between the links' cylinders and boxes), less the pairs `urdf/iiwa14.srdf`
leaves out (adjacent links, which touch at their joint; the gripper against link 6),
with the cell's obstacles as boxes fixed in the world. The fingers meet the table and
the parts when grasping by design: against the world they keep margins of their own, a
few millimetres. Links 0 and 1 are not checked against the obstacles: their distance to
anything fixed in the world never changes.

Two guards (guards.py) keep the arm off them. `ReferenceDamper` projects each tick's IK
step so no pair closes faster than in proportion to its distance beyond `stop_m` (a
velocity damper; inside it the pair is pushed back out) and backs the reference away
after a stop. `BrakeGuard` watches the commanded arm, whose jerk-limited path is not the
reference's: if braking later would take a pair inside its floor, the trajectory brakes
now (`JointTrajectory.update(guard=...)`).
"""

from robot.collision.guards import BrakeGuard, ReferenceDamper
from robot.collision.model import TABLE, CollisionConfig, CollisionModel, Obstacle, default_srdf

__all__ = ["TABLE", "BrakeGuard", "CollisionConfig", "CollisionModel", "Obstacle",
           "ReferenceDamper", "default_srdf"]
