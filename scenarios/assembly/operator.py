"""The synthetic assembly operator: does the task, waits for parts, and now and then deviates.

Frame by frame (`next_pose`), the operator works through ASSEMBLY_TASK: a
short rest (0.4-1.0 s), then the step's gesture. A take (G1, G2) needs its
part in its handover slot: until it is there the operator waits (operator
idle time); half-way through the reach the part is taken. Deviations, planned
per cycle (`plan`), each tagged so the report can say how it was handled:
- pause: a 7 s rest before the first join;
- leave: steps back out of the camera's view for 3 s;
- skip: leaves out the first screwing (G4, step 3);
- repeat: joins (G3, step 5) twice;
- out_of_order: puts in the box (G5) before the first join;
- sloppy: a half-made move toward the box before the join (the recogniser is unsure);
- hand_in_path: reaches toward the robot while it is fetching;
- drop: the robot's part slips out of the gripper on the way (done by the scenario).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bridge.messages import ASSEMBLY_TASK
from perception.synthetic.assembly_motion import gesture_angles
from perception.synthetic.human import BodyPose, Operator
from perception.training.assembly_data import OperatorStyle, TopView, rest_angles
from robot.assembly import TAKES

DEVIATIONS = ("pause", "leave", "skip", "repeat", "out_of_order", "sloppy", "hand_in_path", "drop")


@dataclass
class Activity:
    """One interval of the operator's time line (for the Gantt chart and the metrics)."""

    kind: str  # "rest", "wait", a gesture, "away", "reach"
    step: int
    cycle: int
    t0: float
    t1: float = 0.0
    deviation: str = ""
    frames: int = 0  # camera frames it lasts (0: until something happens, e.g. a wait)


@dataclass
class OperatorRun:
    """What the operator did: the time line and the true step ends."""

    activities: list[Activity] = field(default_factory=list)
    step_ends: list[tuple[int, int, float, float]] = field(default_factory=list)  # cycle, step, t0, t1
    cycle_ends: list[float] = field(default_factory=list)


class AssemblyOperator:
    """Scripted operator; `next_pose(t, slot_has_part, robot_busy)` once per camera frame."""

    def __init__(self, operators: list[int], cycles: int, deviations: dict[int, list[str]],
                 view: TopView = TopView(), seed: int = 0):
        self.view, self.fps = view, view.fps
        self.styles = [OperatorStyle.random(o, view.operator_x) for o in operators]
        self.cycles = cycles
        self.deviations = deviations  # cycle -> deviations in it
        # the script's draws (rests, gesture speeds and shapes) come from `rng` alone, so both
        # policies see the same operator; how long it waits, and when it reaches into the
        # robot's path, depend on the robot: their frames draw from their own generators
        self.rng = np.random.default_rng(seed)
        self._idle_rng = np.random.default_rng([seed, 1])
        self._reach_rng = np.random.default_rng([seed, 2])
        self.run = OperatorRun()
        self._queue: list[tuple[np.ndarray, np.ndarray]] = []
        self._cur: Activity | None = None
        self.cycle, self.step = 0, 0
        self._plan_steps()
        self.take_now: str | None = None  # a slot whose part is taken this frame
        self.done = False

    @property
    def style(self) -> OperatorStyle:
        """The style of the operator of the current cycle."""
        return self.styles[min(self.cycle, len(self.styles) - 1)]

    @property
    def current(self) -> Activity | None:
        """What the operator is doing now."""
        return self._cur

    @property
    def progress(self) -> float:
        """[0, 1] of the current activity's frames done (0 for open-ended ones)."""
        cur = self._cur
        if cur is None or cur.frames <= 0:
            return 0.0
        return float(np.clip(1.0 - len(self._queue) / cur.frames, 0.0, 1.0))

    @property
    def operator(self) -> Operator:
        """The body of the operator of the current cycle."""
        return Operator(self.style.body)

    def _plan_steps(self) -> None:
        """This cycle's items: (kind, step, gesture, deviation)."""
        dev = self.deviations.get(self.cycle, [])
        items = []
        for k, g in enumerate(ASSEMBLY_TASK):
            if k == 2 and "out_of_order" in dev:
                items.append(("gesture", k, "G5", "out_of_order"))
            if k == 3 and "skip" in dev:
                items.append(("skip", k, "", "skip"))  # a mark on the time line only
                continue
            if k == 2 and "pause" in dev:
                items.append(("pause", k, "", "pause"))
            if k == 6 and "leave" in dev:
                items.append(("away", k, "", "leave"))
            if k == 2 and "sloppy" in dev:
                items.append(("sloppy", k, "G5", "sloppy"))
            items.append(("gesture", k, g, ""))
            if k == 5 and "repeat" in dev:
                items.append(("gesture", k, "G3", "repeat"))
        self._items = items
        self._reach_pending = "hand_in_path" in dev

    def _start(self, kind: str, frames: list, step: int, t: float, deviation: str = "") -> None:
        if self._cur is not None:
            self._cur.t1 = t
        self._cur = Activity(kind, step, self.cycle, t, deviation=deviation, frames=len(frames))
        self.run.activities.append(self._cur)
        self._queue = frames

    def _frames(self, angles: tuple[np.ndarray, np.ndarray]) -> list:
        return list(zip(*angles))

    def next_pose(self, t: float, slot_has_part: dict[str, bool], robot_busy: bool) -> BodyPose | None:
        """The body pose of the next frame (None: out of the camera's view)."""
        self.take_now = None
        if not self.done and not self._queue:
            self._next_activity(t, slot_has_part, robot_busy)
        if self.done:  # at rest, for as long as the caller goes on
            return self._pose(*rest_angles(1, self._idle_rng))
        if self._cur.kind == "away":
            self._queue.pop(0)
            return None
        ql, qr = self._queue.pop(0)
        if self._cur.kind in ("G1", "G2") and not self._cur.deviation and \
                len(self._queue) == self._take_at:
            self.take_now = TAKES[self._cur.step][1]
        return self._pose(ql, qr)

    def _pose(self, ql, qr) -> BodyPose:
        return self.style.pose(np.atleast_2d(ql)[0], np.atleast_2d(qr)[0])

    def _next_activity(self, t: float, slot_has_part: dict[str, bool], robot_busy: bool) -> None:
        rng, fps = self.rng, self.fps
        if self._reach_pending and robot_busy and self._cur is not None and self._cur.kind == "rest":
            self._reach_pending = False
            reach = gesture_angles("G1", self._reach_rng, self.style.speed, 1.25, fps=fps)
            self._start("reach", self._frames(reach), self.step, t, "hand_in_path")
            return
        if self._cur is not None and self._cur.kind not in ("rest", "wait"):
            if self._cur.kind in ASSEMBLY_TASK and not self._cur.deviation:
                self.run.step_ends.append((self.cycle, self._cur.step, self._cur.t0, t))
            if not self._items:  # the cycle is over
                self.run.cycle_ends.append(t)
                self.cycle += 1
                if self.cycle >= self.cycles:
                    self._cur.t1 = t
                    self._cur = Activity("done", 0, self.cycle, t)
                    self.done = True
                    return
                self._plan_steps()
            if self._cur.kind == "reach":  # its rest too: the script's draws stay aligned
                rng = self._reach_rng
            n = int(fps * rng.uniform(0.4, 1.0))
            self._start("rest", self._frames(rest_angles(n, rng)), self._items[0][1], t)
            return
        kind, k, g, dev = self._items[0]
        self.step = k
        if kind == "gesture" and g in ("G1", "G2") and not dev and not slot_has_part[TAKES[k][1]]:
            if self._cur is None or self._cur.kind != "wait":
                self._start("wait", [], k, t)
            self._queue = self._frames(rest_angles(1, self._idle_rng))
            return
        self._items.pop(0)
        if kind == "skip":  # mark it, then go straight on to the next item
            self._start("skip", [], k, t, "skip")
            self._next_activity(t, slot_has_part, robot_busy)
            return
        if kind == "pause":
            self._start("rest", self._frames(rest_angles(int(7.0 * fps), rng)), k, t, "pause")
        elif kind == "away":
            self._start("away", [None] * int(3.0 * fps), k, t, "leave")
        else:
            amp = 0.5 if kind == "sloppy" else self.style.amp
            ang = gesture_angles(g, rng, self.style.speed * rng.uniform(0.9, 1.1), amp, fps=fps)
            frames = self._frames(ang)
            self._take_at = len(frames) // 2
            self._start(g, frames, k, t, dev)
