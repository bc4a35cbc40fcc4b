"""Fetching one component: feeder -> gripper -> handover slot, as a time-scaled TCP path.

A job is a chain of straight TCP moves with minimum-jerk timing (above the
feeder, down, grip, up, above the slot, down, release, up, back to the wait
pose), streamed to the controller at the control period. The path has its
own clock, advanced by `dt * speed_scale`: speed and separation monitoring
slows the path itself (the controller's Ruckig keeps every joint inside its
limits whatever the scale does), and a scale of 0 stands the arm still on its
path. The scale is low-passed (`scale_tau_s`) so a hand appearing does not ask
for an instant stop.

After the lift the grip is checked on the measured finger width: closed on
nothing means the part was missed or slipped (`grip_lost`); a part lost on the
way to the slot is seen the same way before the release.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

GRIP_OPEN = 0.03  # [m] per finger
GRIP_CLOSED = 0.0


@dataclass(frozen=True)
class HandoverGeometry:
    """Where things are on the robot's table [m], world (= robot base) frame."""

    feeder: dict  # component -> (x, y) of its feeder spot
    slots: dict  # slot name -> (x, y, z of the tray top)
    wait: tuple[float, float, float] = (0.40, 0.0, 0.45)  # out of the operator's way
    part_size: float = 0.04  # [m] cube edge
    clearance: float = 0.10  # [m] height of the approach above a grip or a release
    # the feeder's parts stand on a shelf as high as the trays: a fetch then travels at one
    # working height instead of lifting every part 0.3 m off the table and back down
    feeder_z: float = 0.20

    @classmethod
    def default(cls) -> HandoverGeometry:
        """The cell's default layout (trays, feeder, wait pose)."""
        # every feeder spot >= 0.25 m from its slot: a part held ahead above its feeder
        # leaves the operator room to take the part in the slot
        return cls(feeder={"c1": (0.35, 0.45), "c2": (0.35, -0.45), "c3": (0.40, 0.60)},
                   slots={"right": (0.62, 0.40, 0.20), "left": (0.62, -0.40, 0.20)})


@dataclass(frozen=True)
class PathTiming:
    """How fast a fetch moves: each straight move is a minimum-jerk profile as short as its
    peak acceleration and speed allow (a long cross-over takes longer than a short lift).
    """

    accel_mps2: float = 2.5  # peak TCP acceleration of a move [m/s^2]
    speed_mps: float = 1.0  # peak TCP speed of a move [m/s]
    min_s: float = 0.3  # shortest move [s]
    # the joints' own limits [rad/s], [rad/s^2] (None: TCP limits only): a short TCP move can
    # be a long one for the elbow, and a path the joints cannot follow lags behind its clock
    joint_speed: np.ndarray | None = None
    joint_accel: float | None = None

    def move_s(self, start: np.ndarray, end: np.ndarray, dq: np.ndarray | None = None) -> float:
        """Duration of a straight move; `dq` the joints' change over it, if known [rad]."""
        d = float(np.linalg.norm(np.asarray(end) - np.asarray(start)))
        # minimum jerk: peak acceleration 5.77 d / T^2, peak speed 1.875 d / T
        t = max(self.min_s, float(np.sqrt(5.7735 * d / self.accel_mps2)),
                1.875 * d / self.speed_mps)
        if dq is not None and self.joint_speed is not None:
            a = np.abs(np.asarray(dq, dtype=float))
            t = max(t, float(np.max(1.875 * a / self.joint_speed)))
            if self.joint_accel is not None:
                t = max(t, float(np.sqrt(5.7735 * np.max(a) / self.joint_accel)))
        return t


@dataclass(frozen=True)
class Segment:
    """One straight TCP segment of a fetch path (world frame, metres, seconds)."""
    name: str  # phase shown in the Gantt chart
    start: np.ndarray
    end: np.ndarray
    duration_s: float
    finger: float
    check_grip: bool = False  # at its end, a part must be between the fingers
    needs_slot: bool = False  # starts only once the slot is free (the part is held till then)


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def _min_jerk_rate(s: float) -> float:
    """d(_min_jerk)/ds."""
    s = min(max(s, 0.0), 1.0)
    return 30.0 * s * s * (1.0 - s) ** 2


def fetch_path(geo: HandoverGeometry, component: str, slot: str, start: np.ndarray,
               timing: PathTiming | None = None,
               joint_delta: Callable[[np.ndarray], np.ndarray] | None = None) -> list[Segment]:
    """The segments of one fetch from `start` (TCP position) to the wait pose.

    `joint_delta(p)`, if given, is the arm's joint change [rad] from the previous point it
    was asked about (first: from where the arm is) to TCP position p; the moves are then
    timed by the joints' limits too.
    """
    tm = timing or PathTiming()
    fx, fy = geo.feeder[component]
    sx, sy, sz = geo.slots[slot]
    h = geo.part_size / 2
    grasp = np.array([fx, fy, geo.feeder_z + h])
    place = np.array([sx, sy, sz + h + 0.003])
    up = np.array([0.0, 0.0, geo.clearance])
    # travel level, above the trays and the shelf: a part carried on a slope clips an edge
    travel = max(place[2], grasp[2]) + geo.clearance
    above_grasp = np.array([fx, fy, travel])
    above_place = np.array([sx, sy, travel])
    near = grasp + np.array([0.0, 0.0, 0.05])
    wait = np.array(geo.wait)
    o, c = GRIP_OPEN, GRIP_CLOSED

    def move(name, a, b_, finger, check_grip=False, needs_slot=False, min_s=0.0):
        dq = joint_delta(b_) if joint_delta is not None else None
        return Segment(name, a, b_, max(min_s, tm.move_s(a, b_, dq)), finger, check_grip,
                       needs_slot)

    return [
        move("to_feeder", start, above_grasp, o),
        move("to_feeder", above_grasp, near, o),
        # the last centimetres slowly, then a settle: a TCP still lagging a few mm sideways
        # puts a finger on the part instead of beside it
        move("to_feeder", near, grasp, o, min_s=0.35),
        Segment("to_feeder", grasp, grasp, 0.1, o),
        Segment("grip", grasp, grasp, 0.35, c),
        move("carry", grasp, above_grasp, c, check_grip=True),
        # a part picked ahead waits here, above the feeder, while the slot is in use
        move("carry", above_grasp, above_place, c, needs_slot=True),
        move("place", above_place, place, c, check_grip=True),
        Segment("place", place, place, 0.3, o),
        move("retreat", place, place + up, o),
        move("retreat", place + up, wait, o),
    ]


class PathRunner:
    """Plays a list of segments on its own clock; one `step` per control tick."""

    def __init__(self, segments: list[Segment], dt_s: float, scale_tau_s: float = 0.08):
        self.segments, self.dt, self.tau = segments, dt_s, scale_tau_s
        self.index, self.t_seg, self.scale = 0, 0.0, 1.0

    @property
    def done(self) -> bool:
        """The path has been run to its end."""
        return self.index >= len(self.segments)

    @property
    def phase(self) -> str:
        """The name of the segment under way."""
        return self.segments[min(self.index, len(self.segments) - 1)].name

    def nominal_speed(self) -> float:
        """The TCP speed the path asks for here at full scale [m/s]."""
        if self.done:
            return 0.0
        seg = self.segments[self.index]
        dist = float(np.linalg.norm(seg.end - seg.start))
        return dist / seg.duration_s * _min_jerk_rate(self.t_seg / seg.duration_s)

    def step(self, scale_target: float) -> tuple[np.ndarray, float, Segment | None]:
        """(TCP target, finger target, the segment just finished or None)."""
        self.scale += self.dt / (self.tau + self.dt) * (float(scale_target) - self.scale)
        seg = self.segments[min(self.index, len(self.segments) - 1)]
        if self.done:
            return seg.end, seg.finger, None
        self.t_seg += self.dt * self.scale
        s = _min_jerk(self.t_seg / seg.duration_s)
        p = seg.start + (seg.end - seg.start) * s
        finished = None
        if self.t_seg >= seg.duration_s:
            finished = seg
            self.index += 1
            self.t_seg = 0.0
        return p, seg.finger, finished


def holds_part(finger_measured: np.ndarray, part_size: float = 0.04, tol: float = 0.006) -> bool:
    """The fingers stopped on something about `part_size` wide (each moves half of it)."""
    return bool(np.mean(finger_measured) > part_size / 2 - tol)
