"""Hand tracking against the renderer's ground truth, and on the real SR305 frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.pipeline import Perception, dump_line
from perception.sources.recorded import SR305_CAMERA, RecordedSource
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import sample_front, torso_distance
from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X, default_operator, teleop_pose
from perception.training.crops import operator
from tests.conftest import ROOT, SHARED_DATA


def _random_scenes(n, seed, noise=TofNoise(), distance=(1.3, 1.7)):
    rng = np.random.default_rng(seed)
    for i in range(n):
        op = operator(2000 + i)
        s = sample_front(rng, "224x171", op, distance)
        yield s, SceneRenderer(s.camera, SceneConfig(noise=noise)).render(op, s.pose, rng=rng)


def test_hands_in_view_are_found_within_centimetres_of_the_truth():
    found = total = 0
    errors = []
    for s, rf in _random_scenes(60, 5):
        res = Perception().process(rf.frame)
        for side, gt in rf.hands.items():
            if not rf.in_view(side) or torso_distance(s.operator, s.pose, gt.centre) < 0.08:
                continue
            total += 1
            d = [np.linalg.norm(h.p_world - gt.centre) for h in res.hands.values() if h.detected]
            if d and min(d) < 0.10:
                found += 1
                errors.append(min(d))
    assert total > 60
    assert found / total > 0.85
    assert np.median(errors) < 0.015  # posture unknown here: bias as for a round hand


def test_a_scripted_session_keeps_left_and_right_apart_and_follows_the_hand(posture_model):
    cam = Camera.front("224x171", operator_x=OPERATOR_X)
    op = default_operator()
    renderer = SceneRenderer(cam, SceneConfig(noise=TofNoise()))
    per = Perception(posture_model)
    postures = []
    rng = np.random.default_rng(0)
    errs, sides = [], []
    for i in range(0, 240, 4):
        sf = teleop_pose(i / 30, op, cam)
        rf = renderer.render(op, sf.pose, i, rng)
        res = per.process(rf.frame)
        right = res.hands["right"]
        if right.detected:
            errs.append(np.linalg.norm(right.p_world - rf.hands["right"].centre))
            postures.append(right.posture == sf.posture)
        sides.append(right.detected and np.linalg.norm(right.p_world - rf.hands["right"].centre) < 0.1)
    assert np.mean(sides) > 0.9  # the right hand is reported as the right one
    assert np.median(errs) < 0.015
    assert np.mean(postures) > 0.9  # palm and fist told apart


def test_reset_forgets_the_debounced_posture_of_the_previous_frame(posture_model):
    """Independent frames (an evaluation): after `reset` each hand's reported posture, and the
    surface bias that follows it, is this frame's classification, not the last operator's."""
    from perception.posture.features import hand_crop

    per = Perception(posture_model)
    checked = 0
    for _s, rf in _random_scenes(24, 9):
        per.reset()
        res = per.process(rf.frame)
        for h in res.hands.values():
            if h.detected:
                label, _ = posture_model.predict(hand_crop(rf.frame.depth, *h.pixels))
                assert h.posture == label
                checked += 1
    assert checked > 20


def test_dump_line_has_the_documented_fields():
    s, rf = next(_random_scenes(1, 9))
    res = Perception().process(rf.frame)
    line = json.loads(json.dumps(dump_line(3, res, rf.frame)))
    assert line["frame"] == 3 and {h["side"] for h in line["hands"]} == {"left", "right"}
    for h in line["hands"]:
        if h["detected"]:
            assert len(h["p_camera"]) == 3 and len(h["q_world"]) == 4
            assert abs(np.linalg.norm(h["q_world"]) - 1) < 1e-4
            assert h["posture"] in ("palm", "fist", "unknown")


def test_an_empty_frame_gives_no_hands_and_no_error():
    s, rf = next(_random_scenes(1, 3))
    rf.frame.depth[:] = 0
    res = Perception().process(rf.frame)
    assert not any(h.detected for h in res.hands.values())


SR305 = SHARED_DATA / "sr305"


@pytest.mark.skipif(not SR305.is_dir(), reason="shared SR305 recordings not present")
def test_real_sr305_open_palm_is_found_in_front_of_the_body():
    src = RecordedSource(SR305 / "20210326-230536", camera=SR305_CAMERA)
    per = Perception()
    good = 0
    for frame in src:
        res = per.process(frame)
        d = frame.depth[frame.depth > 0]
        body = np.percentile(d, 60)  # most of the image is the torso
        for h in res.hands.values():
            # the open palm: nearer than the body by 10 cm, palm-sized
            if h.detected and h.p_camera[2] < body - 0.10 and 0.006 < h.area_m2 < 0.02:
                good += 1
                break
    assert len(src) == 8 and src.skipped == 0
    assert good >= 6, f"palm found in {good} of 8 frames"


def test_recorded_source_errors_name_the_file(tmp_path):
    import cv2

    from perception.errors import PerceptionError

    with pytest.raises(PerceptionError, match="no .png"):
        RecordedSource(tmp_path)
    cv2.imwrite(str(tmp_path / "0.png"), np.zeros((4, 4), np.uint16))
    with pytest.raises(PerceptionError, match="camera.json"):
        RecordedSource(tmp_path)
    (tmp_path / "camera.json").write_text('{"fx": 100, "fy": 100, "cx": 2, "cy": 2}')
    with pytest.raises(PerceptionError, match="depth_unit_m"):
        RecordedSource(tmp_path)
    (tmp_path / "camera.json").write_text(
        '{"fx": 100, "fy": 100, "cx": 2, "cy": 2, "depth_unit_m": 0.001}')
    (tmp_path / "1.png").write_bytes(b"not a png")
    cv2.imwrite(str(tmp_path / "2.png"), np.zeros((5, 5), np.uint16))
    src = RecordedSource(tmp_path)
    frames = list(src)
    assert len(frames) == 1 and src.skipped == 2
    assert any("1.png" in e and "corrupt" in e for e in src.errors)
    assert any("2.png" in e and "size" in e for e in src.errors)
    cv2.imwrite(str(tmp_path / "0.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(PerceptionError, match="16-bit"):
        RecordedSource(tmp_path)


def test_eval_perception_quick_writes_the_documented_keys(tmp_path):
    import os
    import subprocess
    import sys

    root = str(ROOT)
    out = tmp_path / "perception.json"
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "eval", "perception", "--quick",
                        "--json", str(out)], cwd=root, capture_output=True, text=True, timeout=900,
                       env={**os.environ, "PYTHONPATH": root})
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    run = res["runs"][0]
    assert run["resolution"] == "224x171" and run["noise_mm"] == 5.0
    for key in ("detection_rate", "centre_err_mm", "centre_err_mm_constant_offset",
                "orientation_err_deg", "posture", "ms_per_frame"):
        assert key in run
    assert set(run["posture"]) == {"sift_bow_svm", "ours", "ours_depth_only"}
    assert set(run["ms_per_frame"]) >= {"p50", "p99"}
    assert (tmp_path / "perception.md").exists() and (tmp_path / "perception_examples.png").exists()


def test_top_view_finds_both_hands_through_joins_and_screws():
    """Seen from above, a hand held edge-on (the join's and the screw's grip) is a strip a
    few pixels wide whose wrist the flying-pixel filter cuts off the forearm in the image:
    the tracker keeps such cut-off parts, so the hand, not the forearm's end, is found."""
    from perception.synthetic.assembly_motion import gesture_angles
    from perception.synthetic.human import Operator
    from perception.training.assembly_data import OperatorStyle, TopView, TopViewFeatures

    view = TopView()
    near = {"left": [], "right": []}
    for o in (300, 301):
        style = OperatorStyle.random(o, view.operator_x)
        rng = np.random.default_rng(123_000 + o)
        op, feats = Operator(style.body), TopViewFeatures(view, seed=o)
        for g in ("G3", "G4"):
            ql, qr = gesture_angles(g, rng, rng.uniform(0.6, 1.4), style.amp, fps=view.fps)
            feats.reset()
            for a, b in zip(ql, qr):
                _, rf, res = feats.frame(op, style.pose(a, b))
                for side, found in near.items():
                    h = res.hands[side]
                    found.append(h.detected and np.linalg.norm(h.p_world - rf.hands[side].centre) < 0.06)
    assert len(near["right"]) > 80
    for side, found in near.items():
        assert np.mean(found) > 0.72, side  # 0.88 and 0.78 here; 0.62 for the right hand when
        # only the largest image part was kept (the forearm's end taken for the hand)
