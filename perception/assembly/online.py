"""Online assembly-gesture recognition and the operator's place in the task.

Between gestures the hands rest at the work pose; every gesture takes them
away from it. `AssemblyRecognizer.update(feature)`, once per top-view frame:
1. motion: the distance of the two hand ends of the route feature (median of
   3 frames against tracking outliers) from this operator's rest position (the
   training rest position at first, then followed while the operator rests);
   above `on` for 2 frames a gesture starts, below `off` for 3 frames it ends;
2. the window of the gesture, padded by `pad` frames each side (its slow start
   and end near the work pose), is scored by every gesture's HMM (the seed's
   k-means symbols + discrete HMMs) and the "none" model; the task prior
   favours the expected step by `expected_bonus` nats; below the classifier's
   rejection threshold per frame, hardly better explained than by "none" (a
   half-made move: `AssemblyClassifier.is_gesture`), or won by "none", the
   motion was no gesture;
   a window won by the join or the screw gets a second look at how far the
   hands travel (`perception.assembly.join_screw`);
3. while the gesture is under way the same scoring of the window so far gives
   the gesture and its progress (frames over the gesture's mean length);
4. the task tracker follows ASSEMBLY_TASK: the expected gesture completes its
   step ("step_done"), the one after it means the expected one was left out
   ("skipped": both are done), the one before it is a repeat ("repeated"),
   any other is "out_of_order"; the step index then stays. Leaving the task's
   order needs a posterior of `deviate_conf`; below it the gesture is reported
   "uncertain" and the step stays, except that right after a motion at this
   step was rejected or uncertain (the expected gesture may have been it, seen
   badly, e.g. behind the robot's arm), the next step's gesture is taken as
   it stands: both steps are done ("skipped"), and the tracker keeps its place
   instead of waiting for a gesture the operator has already made;
5. a take (G1, G2) takes a part: when the cell tells which trays hold one
   (`set_trays`, from its tray sensors), a take gesture after which no part
   left its tray since that tray's last take is "no_take" (the hand came back
   empty: a reach toward the robot, a feint), and the step stays.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from bridge.messages import ASSEMBLY_TASK as TASK
from perception.assembly.hmm import AssemblyClassifier

_ENDS = np.r_[15:18, 33:36]  # the hand ends of the two routes in the 36-number feature
TAKE_TRAY = {"G1": "right", "G2": "left"}  # the tray each take gesture takes its part from


@dataclass
class StepEstimate:
    """What the recogniser says after one frame."""

    gesture: str  # the gesture under way (or just recognised) or "none"
    step_index: int  # index into TASK of the step under way or expected next
    cycle: int  # completed task cycles
    confidence: float  # posterior of the gesture among the models over its window
    progress: float  # [0, 1] of the gesture under way (0 when none)
    active: bool  # the expected step's gesture is under way
    event: str = ""  # "", "step_done", "skipped", "out_of_order", "repeated", "rejected",
    # "uncertain", "no_take"


class AssemblyRecognizer:
    """Motion segmentation + HMM classification + task tracking, one frame at a time."""

    def __init__(self, clf: AssemblyClassifier, task: tuple[str, ...] = TASK, on: float = 0.09,
                 off: float = 0.075, pad: int = 4, expected_bonus: float = 2.0,
                 rest_ref: np.ndarray | None = None, deviate_conf: float = 0.9):
        self.clf, self.task = clf, task
        self.deviate_conf = deviate_conf  # leaving the task's order needs this posterior
        self.on, self.off, self.pad, self.expected_bonus = on, off, pad, expected_bonus
        ref = rest_ref if rest_ref is not None else getattr(clf, "rest_ends", None)
        if ref is None:
            raise ValueError("the classifier has no rest position: fit it with 'none' performances")
        self._ref0 = np.asarray(ref, float)
        self.reset()

    def reset(self) -> None:
        """Back to the task's first step, at rest, with no gesture under way."""
        self.ref = self._ref0.copy()
        self.step, self.cycle = 0, 0
        self._ends: deque[np.ndarray] = deque(maxlen=3)
        self._buf: deque[np.ndarray] = deque(maxlen=self.pad + 1)  # frames before an onset
        self._seg: list[np.ndarray] = []
        self._moving, self._above, self._below = False, 0, 0
        self._missed = False  # a motion at this step was rejected or uncertain
        self._trays: dict[str, bool] | None = None  # tray -> holds a part (None: not told)
        self._took = dict.fromkeys(TAKE_TRAY.values(), False)  # a part left it since its take
        self.last = StepEstimate("none", 0, 0, 1.0, 0.0, False)

    def set_trays(self, parts: dict[str, bool] | None) -> None:
        """The trays' presence sensors (tray -> a part lies on it), or None: not known (then
        take gestures are not checked). Call it before each frame's `update`.
        """
        if parts is None:
            self._trays = None
            return
        if set(parts) != set(self._took):
            raise ValueError(f"trays must be {sorted(self._took)}, got {sorted(parts)}")
        for tray, has in parts.items():
            if self._trays is not None and self._trays[tray] and not has:
                self._took[tray] = True
        self._trays = {t: bool(v) for t, v in parts.items()}

    def _empty_handed(self, label: str) -> bool:
        """A take gesture after which no part left its tray (known only with `set_trays`)."""
        tray = TAKE_TRAY.get(label)
        return tray is not None and self._trays is not None and not self._took[tray]

    def _scores(self, frames: list[np.ndarray],
                final: bool = False) -> tuple[str, float, dict[str, float]]:
        """(gesture, confidence, per-frame log-likelihoods) of a window; `final`: the whole
        gesture (its start looks like rest, so only a whole one must beat "none" clearly).
        """
        s = self.clf._score(self.clf.km.predict(np.asarray(frames)))
        names = list(s)
        n = len(frames)
        expected = self.task[self.step]
        ll = np.array([s[g] * n + (self.expected_bonus if g == expected else 0.0) for g in names])
        post = np.exp(ll - ll.max())
        post /= post.sum()
        i = int(np.argmax(ll))
        best, conf = names[i], float(post[i])
        no_gesture = (not self.clf.is_gesture(best, s)) if final else \
            s[best] < self.clf.reject_per_frame
        if best != "none" and no_gesture:
            best = "none"
        elif best in ("G3", "G4") and getattr(self.clf, "join_screw", None) is not None:
            # the symbols confuse a join with a screwing: a second look, the task's order as
            # the prior, in log odds: the expected gesture its bonus, the one just done half
            # of it (a repeat keeps the plan; a skip, which the other would be, moves it)
            previous = self.task[(self.step - 1) % len(self.task)]
            bonus = {g: self.expected_bonus if g == expected else
                     0.5 * self.expected_bonus if g == previous else 0.0 for g in ("G3", "G4")}
            prior = bonus["G4"] - bonus["G3"]
            pair = sum(float(post[names.index(g)]) for g in ("G3", "G4") if g in names)
            best, p = self.clf.join_or_screw(np.asarray(frames), prior)
            conf = pair * p
        return best, conf, s

    def update(self, feature: np.ndarray) -> StepEstimate:
        """One frame's 36-number feature in, the current estimate out."""
        f = np.asarray(feature, float)
        self._ends.append(f[_ENDS])
        d = float(np.linalg.norm(np.median(np.array(self._ends), axis=0) - self.ref))
        event, gesture, conf, progress, active = "", "none", 1.0, 0.0, False
        if not self._moving:
            self._above = self._above + 1 if d > self.on else 0
            self._buf.append(f)
            if self._above >= 2:
                self._moving, self._below = True, 0
                self._seg = list(self._buf)
            elif d < self.off:  # follow this operator's rest position
                self.ref += 0.05 * (f[_ENDS] - self.ref)
        else:
            self._seg.append(f)
            self._below = self._below + 1 if d < self.off else 0
            if self._below >= self.pad:  # the gesture is over: classify all of it
                label, conf, _ = self._scores(self._seg, final=True)
                after_miss = self._missed and label == self.task[(self.step + 1) % len(self.task)]
                if label not in ("none", self.task[self.step]) and conf < self.deviate_conf \
                        and not after_miss:
                    event = "uncertain"  # not sure enough to leave the task's order
                elif self._empty_handed(label):
                    event = "no_take"  # no part went: whatever the motion was, no take
                else:
                    event = self._advance(label)
                if event in ("rejected", "uncertain"):
                    self._missed = True
                elif event in ("step_done", "skipped"):
                    self._missed = False
                gesture = label
                self._moving, self._above = False, 0
                self._buf.clear()
            elif len(self._seg) >= 6:
                gesture, conf, _ = self._scores(self._seg)
                active = gesture == self.task[self.step]
                mean = self.clf.mean_frames.get(gesture, 20.0) if gesture != "none" else 20.0
                progress = min(len(self._seg) / mean, 1.0)
        self.last = StepEstimate(gesture, self.step, self.cycle, conf, progress, active, event)
        return self.last

    def _advance(self, label: str) -> str:
        n = len(self.task)
        if label == "none":
            return "rejected"
        if label == self.task[self.step]:
            self._next()
            return "step_done"
        if label == self.task[(self.step + 1) % n]:
            self._next()
            self._next()
            return "skipped"
        if label == self.task[(self.step - 1) % n]:
            return "repeated"
        return "out_of_order"

    def _next(self) -> None:
        tray = TAKE_TRAY.get(self.task[self.step])
        if tray is not None:
            self._took[tray] = False  # this take is done: the tray's next part is another's
        self.step += 1
        if self.step == len(self.task):
            self.step, self.cycle = 0, self.cycle + 1


def score_steps(truth: list[tuple[str, float, float]], calls: list[tuple[float, str]],
                tol_s: float = 1.5) -> tuple[int, list[float]]:
    """How many true steps (gesture, start, end [s]) the recogniser called done (time,
    gesture) with their gesture, between the start and `tol_s` after the end; each call
    counts once. Returns the count and each hit's delay after the gesture's end [s].
    """
    used: set[int] = set()
    delays = []
    for g, t0, t1 in truth:
        for i, (t, gg) in enumerate(calls):
            if i not in used and gg == g and t0 <= t <= t1 + tol_s:
                used.add(i)
                delays.append(t - t1)
                break
    return len(delays), delays
