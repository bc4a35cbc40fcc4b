"""The assembly recogniser: k-means + HMMs, the join/screw separator, online steps and the top-view node."""

from __future__ import annotations

import numpy as np
import pytest


def test_assembly_gestures_by_kmeans_and_hmms_on_operators_never_seen():
    from perception.assembly.hmm import AssemblyClassifier, confusion
    from perception.synthetic.assembly_motion import GESTURES, operator_performances

    train = [p for o in range(5) for p in operator_performances(o, repeats=3)]
    test = [p for o in range(400, 403) for p in operator_performances(o, repeats=2)]
    clf = AssemblyClassifier().fit(train)
    r = confusion(clf, test)
    assert r["accuracy"] >= 0.9
    assert set(r["recall"]) == set(GESTURES)
    # random route features are rejected, not forced into a gesture
    rng = np.random.default_rng(0)
    label, _ = clf.classify(rng.normal(0, 0.3, (40, 36)))
    assert label == "none"


def test_travel_ratio_sees_a_to_and_fro_that_the_excursion_does_not():
    """Out to 0.2 m and back: the path is twice the excursion (ratio 1); a to-and-fro of
    +-5 cm, 4 times, at the far end adds 0.8 m of path and nothing to the excursion."""
    from perception.assembly.join_screw import RIGHT, join_screw_features

    n = 60
    out_back = np.zeros((n, 36))
    s = np.r_[np.linspace(0, 1, n // 2), np.linspace(1, 0, n // 2)]
    out_back[:, RIGHT[0]] = 0.2 * s
    lo, _, _ = join_screw_features(out_back)
    assert np.exp(lo) == pytest.approx(1.0, abs=0.05)
    screw = np.zeros((3 * n, 36))
    screw[:n // 2, RIGHT[0]] = 0.2 * np.linspace(0, 1, n // 2)
    t = np.linspace(0, 4, 2 * n)
    screw[n // 2:n // 2 + 2 * n, RIGHT[0]] = 0.2
    screw[n // 2:n // 2 + 2 * n, RIGHT[1]] = 0.05 * np.sin(2 * np.pi * t)
    screw[n // 2 + 2 * n:, RIGHT[0]] = 0.2 * np.linspace(1, 0, n // 2)
    ls, _, _ = join_screw_features(screw)
    path = 0.4 + 4 * 4 * 0.05  # out and back, plus 4 periods of 4 x 5 cm
    assert np.exp(ls) == pytest.approx(path / 0.4, rel=0.15)


def test_join_and_screw_are_told_apart_on_operators_never_seen():
    from perception.assembly.join_screw import JoinScrew
    from perception.synthetic.assembly_motion import operator_performances

    train = [p for o in range(5) for p in operator_performances(o, repeats=3)]
    test = [(g, f) for o in range(400, 404) for g, f in operator_performances(o, repeats=3)
            if g in ("G3", "G4")]
    js = JoinScrew().fit(train)
    right = sum((js.p_screw(f) >= 0.5) == (g == "G4") for g, f in test)
    assert right / len(test) >= 0.95
    with pytest.raises(ValueError, match="G3 and G4"):
        JoinScrew().fit([p for p in train if p[0] != "G4"])


def test_a_half_made_move_is_no_gesture_even_where_the_task_expects_one(assembly_model):
    """The operator, about to join (G3, step 2), makes half a move toward the box, seen by
    the rendered top view; the recogniser must not take it for the join the task expects
    (nor for any step) and must take the real join after it. Truth: the script; the
    operators are not among the model's training operators."""
    from perception.assembly.online import AssemblyRecognizer
    from perception.synthetic.assembly_motion import gesture_angles
    from perception.synthetic.human import Operator
    from perception.training.assembly_data import OperatorStyle, TopView, TopViewFeatures, rest_angles

    view = TopView()
    for o in (200, 201):
        style = OperatorStyle.random(o, view.operator_x)
        op, feats = Operator(style.body), TopViewFeatures(view, seed=o)
        rng = np.random.default_rng(o)
        rec, events = AssemblyRecognizer(assembly_model), []
        for g, amp in (("G1", style.amp), ("G2", style.amp), ("G5", 0.5), ("G3", style.amp),
                       (None, 0.0)):
            left, right = rest_angles(int(view.fps * rng.uniform(0.5, 1.0)), rng)
            if g is not None:
                ql, qr = gesture_angles(g, rng, style.speed, amp, fps=view.fps)
                left, right = np.vstack([left, ql]), np.vstack([right, qr])
            for a, b in zip(left, right):
                e = rec.update(feats.frame(op, style.pose(a, b))[0])
                if e.event:
                    events.append((e.event, e.gesture, e.step_index))
        assert [e for e in events if e[0] != "rejected"] == [
            ("step_done", "G1", 1), ("step_done", "G2", 2), ("step_done", "G3", 3)], (o, events)
        assert ("rejected", "none", 2) in events, (o, events)  # seen as a motion, no gesture


class _ScriptedScorer:
    """Stands in for the HMMs: each whole motion gets the next (label, confidence)."""

    rest_ends = np.zeros(6)
    mean_frames: dict = {}
    reject_per_frame = -np.inf

    def __init__(self, script):
        self.script = list(script)


def _track(script, takes=None):
    """Feed one motion per scripted (label, confidence) through AssemblyRecognizer's
    segmentation (hands 0.3 m off rest for 10 frames); returns the events. `takes`: per
    motion, the trays whose part the hand takes half-way through it (the robot has put a
    part on every tray before each motion); None: the recogniser is told nothing of trays."""
    from perception.assembly.online import _ENDS, AssemblyRecognizer

    clf = _ScriptedScorer(script)
    rec = AssemblyRecognizer(clf)
    rec._scores = lambda frames, final=False: (  # noqa: E731 - the classifier's verdicts
        clf.script.pop(0) + ({},) if final else ("none", 1.0, {}))
    events = []
    for i in range(len(script)):
        trays = {"right": True, "left": True}
        for k in range(30):
            if takes is not None:
                if k == 10:
                    trays.update(dict.fromkeys(takes[i], False))
                rec.set_trays(trays)
            f = np.zeros(36)
            f[_ENDS] = 0.3 if 5 <= k < 15 else 0.0
            e = rec.update(f)
            if e.event:
                events.append((e.event, e.gesture, e.step_index))
    return events


def test_after_a_missed_motion_the_next_steps_gesture_keeps_the_tracker_in_place():
    """The join (G3, step 2) is seen so badly it is rejected; the screw that follows is
    recognised at only 0.7. Without the miss that screw would be too unsure to leave the
    task's order (a skip needs 0.9); after it, it means the join was made: the tracker
    moves on to the step after the screw instead of waiting for a join already done."""
    ev = _track([("G1", 1.0), ("G2", 1.0), ("none", 0.9), ("G4", 0.7), ("G1", 1.0)])
    assert ev == [("step_done", "G1", 1), ("step_done", "G2", 2), ("rejected", "none", 2),
                  ("skipped", "G4", 4), ("step_done", "G1", 5)]
    # with no miss before it, the same unsure screw leaves the step where it is
    ev = _track([("G1", 1.0), ("G2", 1.0), ("G4", 0.7), ("G3", 1.0)])
    assert ev == [("step_done", "G1", 1), ("step_done", "G2", 2), ("uncertain", "G4", 2),
                  ("step_done", "G3", 3)]


def test_a_take_gesture_that_takes_no_part_is_no_take():
    """The operator reaches toward the right tray like a take (G1) but comes back empty
    (its part stays on the tray, the tray sensor says so), then takes it. Told the trays,
    the recogniser does not call the reach the take: the step stays, and the real take
    completes it; without the trays the reach completes the step and the take reads as a
    repeat. A take whose part went completes its step as before, also through a skip."""
    script = [("G1", 1.0), ("G1", 1.0), ("G2", 1.0)]
    ev = _track(script, takes=[(), ("right",), ("left",)])
    assert ev == [("no_take", "G1", 0), ("step_done", "G1", 1), ("step_done", "G2", 2)]
    assert _track(script) == [("step_done", "G1", 1), ("repeated", "G1", 1),
                              ("step_done", "G2", 2)]
    # the take of the left part seen, that of the right missed (rejected): both are done
    ev = _track([("none", 0.9), ("G2", 1.0), ("G3", 1.0)],
                takes=[("right",), ("left",), ()])
    assert ev == [("rejected", "none", 0), ("skipped", "G2", 2), ("step_done", "G3", 3)]
    from perception.assembly.online import AssemblyRecognizer
    with pytest.raises(ValueError, match="trays"):
        AssemblyRecognizer(_ScriptedScorer([])).set_trays({"middle": True})


def test_the_top_view_node_forgets_the_trays_of_a_robot_gone_silent():
    """RobotState.tray_parts reach the recogniser; when no RobotState has come for over a
    second of frames, the trays are unknown again (takes are then not checked), so a robot
    that stopped publishing cannot make every take read as empty-handed."""
    from bridge.messages import RobotState
    from perception.assembly.node import AssemblyPerception
    from perception.sources.frame import DepthFrame, Intrinsics

    node = AssemblyPerception(_ScriptedScorer([]), heading=0.0)
    k = Intrinsics.from_fov(64, 48, 60.0, 45.0)

    def frame(t_s):
        return DepthFrame(np.zeros((48, 64), np.float32), k, stamp_ns=int(t_s * 1e9))

    node.on_robot(RobotState(0, 1, (0.0,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0, 0, 0, 1.0),
                             0.03, "servo", "idle", tray_parts=(1, 0)))
    node.process(frame(0.5))
    assert node.recognizer._trays == {"right": True, "left": False}
    out = node.process(frame(1.5))  # 1.5 s after the last RobotState
    assert node.recognizer._trays is None and out.step.event == ""
