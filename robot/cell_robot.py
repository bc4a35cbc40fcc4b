"""The robot side of the assembly cell: fetches run on the controller and the simulated arm.

`CellRobot.tick(now_ns)` is one control period: the speed limit from speed
and separation monitoring (the perceived hands against the arm), one step of
the current fetch path (or the wait pose), IK + Ruckig (velocity follower),
PyBullet. Trays for the two handover slots stand on the table; the feeder
hands out a new part on its shelf for every fetch. A part fetched while its
slot still holds the part before waits, lifted above its feeder, until the
slot is free (the tray's part gone and, if `slot_free` is given, the cell
agreeing). Every tick is recorded for the limit check and the Gantt chart.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bridge.messages import TRAY_SLOTS, HandState, RobotState
from robot.assembly import Job
from robot.collision import Obstacle
from robot.controller import Controller, ControllerConfig
from robot.handover import (
    GRIP_OPEN,
    HandoverGeometry,
    PathRunner,
    PathTiming,
    Segment,
    fetch_path,
    holds_part,
)
from robot.ik import pose_from, solve_ik
from robot.model import ArmModel
from robot.proximity import ProximityConfig, ProximityMonitor
from robot.sim import PartSpec, SimWorld

ARM_LINKS = ("iiwa_link_1", "iiwa_link_2", "iiwa_link_3", "iiwa_link_4", "iiwa_link_5",
             "iiwa_link_6", "iiwa_link_7", "tcp")


@dataclass
class TickRecord:
    """The commanded joint state of every tick (for the limit check)."""

    q: list = field(default_factory=list)
    dq: list = field(default_factory=list)
    ddq: list = field(default_factory=list)


class CellRobot:
    """Controller + fetch paths + proximity monitoring on one simulated arm."""

    def __init__(self, world: SimWorld, geo: HandoverGeometry | None = None,
                 ctrl_cfg: ControllerConfig | None = None,
                 proximity: ProximityConfig | None = None, timing: PathTiming | None = None):
        self.world, self.geo = world, geo or HandoverGeometry.default()
        self.arm = ArmModel()
        # fetch paths are smooth and fast: the joints follow them by velocity
        cfg = ctrl_cfg or ControllerConfig(follow_velocity=True)
        fixtures = self._fixtures()
        # the arm keeps off the trays and the feeder's stands as off the table
        self.cfg = dataclasses.replace(cfg, collision=dataclasses.replace(
            cfg.collision, obstacles=cfg.collision.obstacles + fixtures))
        q0 = self.arm.q_home()
        self.quat = pin.Quaternion(self.arm.fk(q0).rotation).coeffs()  # TCP pointing down
        self.ctl = Controller(self.arm, q0, self.cfg)
        world.reset_arm(q0, GRIP_OPEN)
        # a handover cell works closer to the operator than free teleoperation, and limits
        # the arm's speed by the distance (a slow placing goes on beside a reaching hand)
        self.monitor = ProximityMonitor(self.arm, proximity or ProximityConfig(
            slow_m=0.40, stop_m=0.10, v_full_mps=1.0))
        for box in fixtures:
            world.add_fixture(box.size, box.centre)
        self.target = self.arm.fk(q0).translation.copy()
        # fetches as fast as the joints allow, with a margin for the straight TCP lines
        self.timing = timing or PathTiming(joint_speed=0.9 * self.arm.limits.v_max,
                                           joint_accel=0.8 * self.cfg.a_max)
        self.runner: PathRunner | None = None
        self.job: Job | None = None
        self.part: int | None = None
        self.job_started_s = 0.0
        self.held_s = 0.0  # [s] the current fetch's part held above its feeder, so far
        self.slot_parts: dict[str, int | None] = {s: None for s in self.geo.slots}
        self.q_cmd = q0.copy()
        self._tcp_cmd = self.target.copy()  # the commanded TCP position of the last tick
        self.tcp_speed_mps = 0.0  # the commanded TCP's speed [m/s]
        self.rec = TickRecord()
        self.slowdowns = 0
        self.stops = 0
        self._scale_state = "full"
        self.finger = GRIP_OPEN
        self.holding = False  # a part picked ahead waits for its slot
        self.slot_free: Callable[[str], bool] | None = None  # the cell's view of the slots
        # start at the wait pose
        self.runner = PathRunner([Segment("to_wait", self.target, np.array(self.geo.wait), 1.2,
                                          GRIP_OPEN)], self.cfg.dt_s)

    def _fixtures(self) -> tuple[Obstacle, ...]:
        """The trays, and the feeder's shelf (one stand under each spot), as boxes."""
        geo = self.geo
        boxes = [Obstacle(f"tray_{name}", (0.14, 0.14, sz), (sx, sy, sz / 2))
                 for name, (sx, sy, sz) in geo.slots.items()]
        if geo.feeder_z > 0:
            boxes += [Obstacle(f"feeder_{c}", (0.10, 0.10, geo.feeder_z), (fx, fy, geo.feeder_z / 2))
                      for c, (fx, fy) in geo.feeder.items()]
        return tuple(boxes)

    @property
    def busy(self) -> bool:
        """A fetch is under way (going back to the wait pose is not: a new fetch may start)."""
        if self.job is not None:
            return True
        return self.runner is not None and not self.runner.done and not self._clear_of_slots()

    def _clear_of_slots(self) -> bool:
        """The TCP is up and away from the trays: a new fetch can start from here."""
        if self.runner is None or self.runner.done:
            return True
        # the last segment of a fetch (or of a recovery) leads from above the trays to
        # the wait pose: a new fetch may start from wherever the arm is on it
        seg = self.runner.segments[self.runner.index]
        return self.runner.index == len(self.runner.segments) - 1 and \
            seg.name in ("retreat", "recover", "to_wait") and self.runner.t_seg > 0.0

    @property
    def phase(self) -> str:
        """The robot's activity for the Gantt chart (idle, hold, or the path's phase)."""
        if self.runner is None or self.runner.done:
            return "idle"
        return "hold" if self.holding else self.runner.phase

    def on_hand(self, msg: HandState, now_ns: int) -> None:
        """A validated HandState for the proximity monitor."""
        self.monitor.on_hand(msg, now_ns)

    def start(self, job: Job, now_s: float) -> None:
        """Begin a fetch: a new part appears at the component's feeder spot."""
        fx, fy = self.geo.feeder[job.component]
        size = self.geo.part_size
        self.part = self.world.add_part(PartSpec(job.component, (size,) * 3,
                                                 (fx, fy, self.geo.feeder_z + size / 2)))
        self.job, self.job_started_s = job, now_s
        self.held_s = 0.0
        self.runner = PathRunner(fetch_path(self.geo, job.component, job.slot, self.target,
                                            self.timing, self._joint_chain()), self.cfg.dt_s)

    def _joint_chain(self):
        """joint_delta for fetch_path: IK from the arm's commanded joints along the points."""
        q = [self.q_cmd.copy()]

        def delta(p: np.ndarray) -> np.ndarray:
            res = solve_ik(self.arm, q[0], pose_from(p, self.quat), self.cfg.ik)
            dq, q[0] = res.q - q[0], res.q
            return dq

        return delta

    def tick(self, now_ns: int) -> tuple[str, Job | None]:
        """One control period; returns ("", None), ("done", job) or ("grip_lost", job)."""
        path_speed = 0.0 if self.runner is None else self.runner.nominal_speed()
        # the path's own speed, or the arm's if it is still catching up with the path
        scale = self.monitor.scale(self.q_cmd, now_ns, max(path_speed, self.tcp_speed_mps))
        state = "stop" if scale <= 0.0 else ("slow" if scale < 1.0 else "full")
        if state != self._scale_state:
            if state == "stop":
                self.stops += 1
            elif state == "slow" and self._scale_state == "full":
                self.slowdowns += 1
            self._scale_state = state
        outcome: tuple[str, Job | None] = ("", None)
        self.holding = self._must_hold()
        if self.holding:
            self.held_s += self.cfg.dt_s
        if self.runner is not None and not self.runner.done and not self.holding:
            p, self.finger, finished = self.runner.step(scale)
            self.target = p
            if finished is not None and finished.check_grip and self.job is not None \
                    and not holds_part(self.world.finger_state(), self.geo.part_size):
                outcome = ("grip_lost", self.job)
                self._abort_to_wait()
            elif finished is not None and finished.name == "place" and finished.finger > 0 \
                    and self.job is not None:  # released on the tray: the part is there
                self.slot_parts[self.job.slot] = self.part
                outcome = ("done", self.job)
                self.job, self.part = None, None
        self.ctl.set_target(self.target, self.quat, now_ns)
        self.ctl.set_gripper(self.finger)
        t = self.ctl.step(now_ns)
        self.q_cmd = t.q
        tcp = self.arm.fk(t.q).translation
        self.tcp_speed_mps = float(np.linalg.norm(tcp - self._tcp_cmd)) / self.cfg.dt_s
        self._tcp_cmd = tcp
        self.world.command(t.q, t.dq, t.finger)
        self.world.step()
        self.rec.q.append(t.q.copy())
        self.rec.dq.append(t.dq.copy())
        self.rec.ddq.append(t.ddq.copy())
        return outcome

    def _must_hold(self) -> bool:
        """A part picked ahead waits above its feeder until its slot is free."""
        r, job = self.runner, self.job
        if r is None or r.done or job is None or r.t_seg > 0.0 or \
                not r.segments[r.index].needs_slot:
            return False
        # the tray's own sensor (a part lies on it) and the cell's plan (its take was seen)
        return self.slot_parts[job.slot] is not None or \
            (self.slot_free is not None and not self.slot_free(job.slot))

    def _abort_to_wait(self) -> None:
        """The part is gone: open the gripper and go back up, then to the wait pose."""
        up = self.target + np.array([0.0, 0.0, 0.08])
        self.runner = PathRunner([Segment("recover", self.target, up, 0.5, GRIP_OPEN),
                                  Segment("recover", up, np.array(self.geo.wait), 1.2, GRIP_OPEN)],
                                 self.cfg.dt_s)
        self.job = None
        self.part = None

    def arm_points(self) -> np.ndarray:
        """World positions of the links (for the depth scene and the contact check)."""
        return np.array([self.world.link_pose(n)[0] for n in ARM_LINKS])

    def state_message(self, now_ns: int, seq: int, points: np.ndarray | None = None) -> RobotState:
        """The RobotState to publish, with the arm's points (`arm_points()` unless given) for
        the cameras' self-filter.
        """
        pts = self.arm_points() if points is None else points
        tcp = pts[-1]
        return RobotState(now_ns, seq, tuple(float(v) for v in self.q_cmd), (0.0,) * 7,
                          tuple(float(v) for v in tcp), tuple(float(v) for v in self.quat),
                          float(self.finger), "servo", self.phase,
                          arm_points=tuple(float(v) for v in pts.ravel()),
                          tray_parts=tuple(int(self.part_in_slot(s)) for s in TRAY_SLOTS))

    def stage(self, component: str, slot: str) -> None:
        """Put a part on the slot's tray directly (the cell starts with loaded trays)."""
        sx, sy, sz = self.geo.slots[slot]
        size = self.geo.part_size
        self.slot_parts[slot] = self.world.add_part(PartSpec(component, (size,) * 3,
                                                             (sx, sy, sz + size / 2)))

    def take(self, slot: str) -> bool:
        """The operator takes the part in `slot` (False if there is none)."""
        body = self.slot_parts.get(slot)
        if body is None:
            return False
        self.world.remove(body)
        self.slot_parts[slot] = None
        return True

    def part_in_slot(self, slot: str) -> bool:
        """A part rests on the slot's tray (the operator sees it there)."""
        body = self.slot_parts.get(slot)
        if body is None:
            return False
        pos, _ = self.world.body_pose(body)
        sx, sy, sz = self.geo.slots[slot]
        return bool(abs(pos[0] - sx) < 0.06 and abs(pos[1] - sy) < 0.06 and pos[2] > sz)
