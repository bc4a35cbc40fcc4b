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

from dataclasses import dataclass

import numpy as np

GRIP_OPEN = 0.03  # [m] per finger
GRIP_CLOSED = 0.0


@dataclass(frozen=True)
class HandoverGeometry:
    """Where things are on the robot's table [m], world (= robot base) frame."""

    feeder: dict  # component -> (x, y) of its feeder spot on the table
    slots: dict  # slot name -> (x, y, z of the tray top)
    wait: tuple[float, float, float] = (0.40, 0.0, 0.45)  # out of the operator's way
    part_size: float = 0.04  # [m] cube edge
    clearance: float = 0.12  # [m] height of the approach above a grip or a release

    @classmethod
    def default(cls) -> HandoverGeometry:
        return cls(feeder={"c1": (0.35, 0.45), "c2": (0.35, -0.45), "c3": (0.45, 0.45)},
                   slots={"right": (0.62, 0.40, 0.20), "left": (0.62, -0.40, 0.20)})


@dataclass(frozen=True)
class Segment:
    name: str  # phase shown in the Gantt chart
    start: np.ndarray
    end: np.ndarray
    duration_s: float
    finger: float
    check_grip: bool = False  # at its end, a part must be between the fingers


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def fetch_path(geo: HandoverGeometry, component: str, slot: str, start: np.ndarray,
               move_s: float = 0.9) -> list[Segment]:
    """The segments of one fetch from `start` (TCP position) to the wait pose."""
    fx, fy = geo.feeder[component]
    sx, sy, sz = geo.slots[slot]
    h = geo.part_size / 2
    grasp = np.array([fx, fy, h])
    place = np.array([sx, sy, sz + h + 0.003])
    up = np.array([0.0, 0.0, geo.clearance])
    # travel level, above the trays: a part carried on a slope clips a tray's edge
    high = np.array([0.0, 0.0, place[2] + geo.clearance - grasp[2]])
    near = np.array([0.0, 0.0, 0.05])
    wait = np.array(geo.wait)
    o, c = GRIP_OPEN, GRIP_CLOSED
    return [
        Segment("to_feeder", start, grasp + high, 1.4 * move_s, o),
        Segment("to_feeder", grasp + high, grasp + near, 0.8 * move_s, o),
        # the last centimetres slowly, then a settle: a TCP still lagging a few mm sideways
        # puts a finger on the part instead of beside it
        Segment("to_feeder", grasp + near, grasp, 0.5, o),
        Segment("to_feeder", grasp, grasp, 0.15, o),
        Segment("grip", grasp, grasp, 0.35, c),
        Segment("carry", grasp, grasp + high, 0.9 * move_s, c, check_grip=True),
        Segment("carry", grasp + high, place + up, 1.2 * move_s, c),
        Segment("place", place + up, place, 0.6 * move_s, c, check_grip=True),
        Segment("place", place, place, 0.3, o),
        Segment("retreat", place, place + up, 0.5 * move_s, o),
        Segment("retreat", place + up, wait, 0.9 * move_s, o),
    ]


class PathRunner:
    """Plays a list of segments on its own clock; one `step` per control tick."""

    def __init__(self, segments: list[Segment], dt_s: float, scale_tau_s: float = 0.08):
        self.segments, self.dt, self.tau = segments, dt_s, scale_tau_s
        self.index, self.t_seg, self.scale = 0, 0.0, 1.0

    @property
    def done(self) -> bool:
        return self.index >= len(self.segments)

    @property
    def phase(self) -> str:
        return self.segments[min(self.index, len(self.segments) - 1)].name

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
