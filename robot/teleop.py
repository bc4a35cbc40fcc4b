"""The hand-guiding clutch: open palm engages, fist holds, lost or stale input stops.

Pure logic between validated HandStates and the controller (no I/O), so the
rules are tested alone:

- An open palm raised to at least `engage_min_z_m` (world height; a relaxed
  hanging hand is open too) on `engage_frames` consecutive messages engages: the TCP
  then follows the hand's displacement since the engage instant, times
  `scale` (a clutch, like lifting a mouse); orientation stays as at engage
  unless `follow_orientation`.
- A fist (posture confidence >= `min_posture_confidence`) disengages: hold.
- Hand not detected or tracking confidence below `min_tracking_confidence`:
  disengage ("hand_lost").
- No HandState for longer than `stale_timeout_s` (receive time), or the
  perception node's liveliness token gone: disengage ("stale_input" /
  "perception_lost").
After any disengage the counter of palms starts again from zero, so the arm
resumes only on a fresh open palm, never on an old target. While engaged, the
hand centre passes a One Euro filter (robot/filters.py) against depth noise.

Dynamic gestures (GestureStates of the steering arm, already debounced by
perception) act when they hold for `gesture_frames` messages in a row and the
steering hand is in view (the newest HandState):
- pointing, only while disengaged (an engaged hand steers; a fist lets go
  first): the TCP moves, keeping its orientation, to `point_hover_m` above
  where the pointing ray meets the table plane (`table_z_m`), the median of
  the stroke's last `point_frames` spots; once per stroke (until the arm retracts for
  `gesture_frames` messages or rests for `rearm_idle_frames`).
- hello, with the hand in view all along: disengage and go home
  (`hello_action = "home"`), or only acknowledge (`"acknowledge"`: the gripper
  closes and opens, the arm stays); once per wave.
While the arm's state is preparation, pointing, hello or retraction, open
palms do not count toward engaging: a palm raised to wave, or coming down
after a gesture, is not a clutch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from bridge.geometry import matrix_from_quat_xyzw, ray_plane
from bridge.messages import GestureState, HandState
from robot.filters import OneEuro


@dataclass
class TeleopConfig:
    """Settings of the clutch."""

    side: str = "right"  # which hand steers
    scale: float = 1.0  # TCP displacement per hand displacement
    engage_frames: int = 3  # consecutive open palms needed to engage
    min_tracking_confidence: float = 0.5
    min_posture_confidence: float = 0.6
    stale_timeout_s: float = 0.15
    follow_orientation: bool = False
    max_hand_step_m: float = 0.12  # a jump larger than this between frames disengages
    engage_max_step_m: float = 0.04  # the engaging palms must hold this still (per frame)
    engage_dwell_m: float = 0.0  # > 0: the engaging palms must also all lie within this of
    # their mean (a hold: the turning points of a wave are still for a frame or two, not longer)
    filter_min_cutoff_hz: float = 1.0  # One Euro filter on the hand centre (0: off)
    filter_beta: float = 4.0
    engage_min_z_m: float = 0.25  # [m] world height (above the robot's table top) the palm
    # must be raised to: a relaxed, hanging hand is an open hand too, at about table height
    gesture_frames: int = 4  # consecutive GestureStates of one gesture before it acts
    point_hover_m: float = 0.15  # [m] the TCP goes this far above the pointed spot
    point_frames: int = 8  # the spot is the median of the stroke's last 8 rays (the tracked
    # centre of a hand pointing toward the camera jumps between its parts by up to 10 cm)
    table_z_m: float = 0.0  # [m] world height of the table the operator points at
    hello_action: str = "home"  # "home" or "acknowledge"
    rearm_idle_frames: int = 60  # a new stroke acts after a retraction or this many idle states
    # (a held pointing arm is read as idle now and then: that does not end the stroke)

    def __post_init__(self):
        if self.hello_action not in ("home", "acknowledge"):
            raise ValueError(f"hello_action must be 'home' or 'acknowledge', got {self.hello_action!r}")
        if self.gesture_frames < 1 or self.point_frames < 1:
            raise ValueError(f"gesture_frames and point_frames must be >= 1, got "
                             f"{self.gesture_frames} and {self.point_frames}")


GESTURING = ("preparation", "pointing", "hello", "retraction")  # no engaging meanwhile


class Decision(NamedTuple):
    """What the controller should do after an input."""

    action: str  # "none", "target", "hold", "move" (a far move to target), "home", "acknowledge"
    target: pin.SE3 | None = None
    reason: str = ""


NONE = Decision("none")


class TeleopPolicy:
    """The clutch state machine; see the module docstring."""

    def __init__(self, config: TeleopConfig | None = None):
        self.config = config or TeleopConfig()
        self.engaged = False
        self.stopped = False  # an operator's stop holds until 'resume'
        self.reason = "waiting_for_palm"  # why not engaged (or "engaged")
        self.last_rx_ns: int | None = None
        self.last_stamp_ns = 0
        self._palms = 0
        self._hand0: np.ndarray | None = None
        self._rot_hand0: np.ndarray | None = None
        self._tcp0: pin.SE3 | None = None
        self._last_centre: np.ndarray | None = None
        self._last_palm: np.ndarray | None = None
        self._palm_run: list[np.ndarray] = []  # the counted palms' centres
        self.engage_count = 0
        self.gesture_state = "idle"  # the steering arm's newest GestureState
        self._gesture_rx_ns: int | None = None  # when it came
        self._hand_seen = False  # the steering hand is in view (newest HandState)
        self._seen_run = 0  # for that many HandStates in a row
        self._g_count = 0
        self._spots: list[np.ndarray] = []
        self._acted: set[str] = set()  # the gestures acted on in this stroke
        c = self.config
        self._filter = OneEuro(c.filter_min_cutoff_hz, c.filter_beta) if c.filter_min_cutoff_hz > 0 else None

    def _disengage(self, reason: str) -> Decision:
        was = self.engaged
        self.engaged, self.reason, self._palms, self._last_palm = False, reason, 0, None
        self._palm_run = []
        self._last_centre = None
        return Decision("hold", None, reason) if was else Decision("none", None, reason)

    def on_hand(self, msg: HandState, rx_ns: int, tcp_now: pin.SE3) -> Decision:
        """A validated HandState received at `rx_ns`; `tcp_now` is the commanded TCP pose."""
        cfg = self.config
        if msg.side != cfg.side:
            return NONE
        self.last_rx_ns, self.last_stamp_ns = rx_ns, msg.stamp_ns
        self._hand_seen = msg.detected and msg.tracking_confidence >= cfg.min_tracking_confidence
        self._seen_run = self._seen_run + 1 if self._hand_seen else 0
        if self.stopped:  # latched by a stop: only 'resume' lets a hand act again
            return NONE
        if not msg.detected or msg.tracking_confidence < cfg.min_tracking_confidence:
            return self._disengage("hand_lost")
        centre = np.asarray(msg.centre, dtype=float)
        confident = msg.posture_confidence >= cfg.min_posture_confidence
        if confident and msg.posture == "fist":
            return self._disengage("fist")
        if self.engaged:
            if np.linalg.norm(centre - self._last_centre) > cfg.max_hand_step_m:
                return self._disengage("hand_jump")
            self._last_centre = centre
            smooth = self._filter(centre, msg.stamp_ns) if self._filter else centre
            return Decision("target", self._target(smooth, msg.orientation))
        steady = self._last_palm is None or np.linalg.norm(centre - self._last_palm) <= cfg.engage_max_step_m
        gesturing = self.gesture_state in GESTURING and \
            self._gesture_rx_ns is not None and \
            rx_ns - self._gesture_rx_ns <= round(cfg.stale_timeout_s * 1e9)  # a fresh one
        if confident and msg.posture == "palm" and centre[2] >= cfg.engage_min_z_m and not gesturing:
            self._palms = self._palms + 1 if steady else 1
            self._last_palm = centre
            self._palm_run = (self._palm_run if steady else [])[-(cfg.engage_frames - 1):] + [centre]
            held = cfg.engage_dwell_m <= 0 or bool(np.all(np.linalg.norm(
                np.array(self._palm_run) - np.mean(self._palm_run, axis=0), axis=1) <= cfg.engage_dwell_m))
            if self._palms >= cfg.engage_frames and held:
                self.engaged, self.reason = True, "engaged"
                self.engage_count += 1
                self._hand0, self._tcp0, self._last_centre = centre, tcp_now, centre
                self._rot_hand0 = matrix_from_quat_xyzw(msg.orientation)
                if self._filter:
                    self._filter.reset()
                    self._filter(centre, msg.stamp_ns)
                return Decision("target", self._target(centre, msg.orientation))
        else:
            self._palms, self._last_palm, self._palm_run = 0, None, []
        return NONE

    def on_gesture(self, msg: GestureState, tcp_now: pin.SE3, rx_ns: int | None = None) -> Decision:
        """A validated GestureState received at `rx_ns` (default: its stamp); `tcp_now` is the
        commanded TCP pose.
        """
        cfg = self.config
        if msg.side != cfg.side:
            return NONE
        self._gesture_rx_ns = msg.stamp_ns if rx_ns is None else rx_ns
        spot = None
        if msg.state == "pointing" and msg.ray_origin is not None:
            spot = ray_plane(np.asarray(msg.ray_origin), np.asarray(msg.ray_direction), cfg.table_z_m)
        state = msg.state if (msg.state != "pointing" or spot is not None) else "preparation"
        if state == self.gesture_state:
            self._g_count += 1
        else:
            self.gesture_state, self._g_count = state, 1
        if (state == "retraction" and self._g_count >= cfg.gesture_frames) or \
                (state == "idle" and self._g_count >= cfg.rearm_idle_frames):
            self._acted, self._spots = set(), []  # the stroke is over: the next one may act
        if spot is not None:
            self._spots = (self._spots + [spot])[-cfg.point_frames:]  # only the last ones count
        if self.stopped or state in self._acted or self._g_count < cfg.gesture_frames or \
                not self._hand_seen:
            return NONE  # (a gesture is read off a hand in view, not off an arm alone)
        if state == "hello" and self._seen_run >= self._g_count:
            # a wave is deliberate, seen all along (not an arm coming back into view): it
            # also lets go of an engaged clutch
            self._acted.add("hello")
            if cfg.hello_action == "acknowledge":
                return Decision("acknowledge", None, "hello")
            self._disengage("hello")
            return Decision("home", None, "hello")
        if self.engaged:  # an engaged hand steers: pointing acts from a disengaged arm
            return NONE
        if state == "pointing":
            if len(self._spots) < cfg.point_frames:
                return NONE  # a pointing is held: wait for enough of the stroke's rays
            p = np.median(np.array(self._spots[-cfg.point_frames:]), axis=0)
            self._acted.add("pointing")
            p = p + np.array([0.0, 0.0, cfg.point_hover_m])
            return Decision("move", pin.SE3(tcp_now.rotation, p), "pointing")
        return NONE

    def _target(self, centre: np.ndarray, quat_xyzw) -> pin.SE3:
        cfg = self.config
        p = self._tcp0.translation + cfg.scale * (centre - self._hand0)
        rot = self._tcp0.rotation
        if cfg.follow_orientation:
            # the hand's rotation since engage
            rot = matrix_from_quat_xyzw(quat_xyzw) @ self._rot_hand0.T @ rot
        return pin.SE3(rot, p)

    def check(self, now_ns: int) -> Decision:
        """Periodic check (every control tick): stale input disengages."""
        if not self.engaged or self.last_rx_ns is None:
            return NONE
        if now_ns - self.last_rx_ns > round(self.config.stale_timeout_s * 1e9):
            return self._disengage("stale_input")
        return NONE

    def on_perception_alive(self, alive: bool) -> Decision:
        """The perception node's liveliness token appeared (True) or went (False)."""
        if alive:
            return NONE
        self.last_rx_ns = None
        self.gesture_state, self._g_count, self._gesture_rx_ns = "idle", 0, None
        return self._disengage("perception_lost")

    def on_command(self, command: str) -> Decision:
        """A RobotCommand: 'hold'/'home' disengage; 'stop' disengages and latches (no hand
        or gesture acts) until 'resume', after which a fresh engaging palm is needed.
        """
        if command == "stop":
            self.stopped = True
            return self._disengage("command_stop")
        if command == "resume":
            if self.stopped:
                self.stopped = False
                self._disengage("waiting_for_palm")  # counts palms from here: a fresh one
            return NONE
        if command in ("hold", "home"):
            return self._disengage(f"command_{command}")
        return NONE


