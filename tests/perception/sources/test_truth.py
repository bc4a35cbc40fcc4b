"""Hand-truth files: what is written is read back, and a bad file is a named error."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.sources.truth import read_truth, truth_path, write_truth


def test_truth_round_trips_with_unknown_hands_as_null(tmp_path):
    left = np.array([[0.1, -0.2, 2.5], [np.nan, np.nan, np.nan]])
    right = np.array([[0.3, 0.0, 2.6], [0.31, 0.01, 2.6]])
    write_truth(tmp_path / "r.hands.json", left, right, source="test", tolerance_m=0.05)
    d = json.loads((tmp_path / "r.hands.json").read_text())
    assert d["frames"][1]["left"] is None and d["frames"][0]["spine"] is None
    t = read_truth(tmp_path / "r.hands.json")
    np.testing.assert_allclose(t.left[0], left[0]) and np.testing.assert_allclose(t.right, right)
    assert np.isnan(t.left[1]).all() and np.isnan(t.spine).all() and len(t) == 2 and t.tolerance_m == 0.05
    assert truth_path(tmp_path / "a01_s1_t1.npz") == tmp_path / "a01_s1_t1.hands.json"
    assert truth_path(tmp_path / "rec") == tmp_path / "rec.hands.json"


def test_a_null_frame_has_no_truth_and_is_not_judged(tmp_path):
    hand = np.array([[0.1, -0.2, 2.5]] * 3)
    write_truth(tmp_path / "r.hands.json", hand, hand, judged=[False, True, True])
    assert json.loads((tmp_path / "r.hands.json").read_text())["frames"][0] is None
    t = read_truth(tmp_path / "r.hands.json")
    assert t.judged.tolist() == [False, True, True] and np.isnan(t.left[0]).all()


def test_a_frame_judged_without_truth_counts_every_hand_there_as_false(tmp_path):
    """One frame with no truth (null: not judged), one with no hand in view (judged)."""
    from perception.eval.real import run_recording
    from perception.hands.types import Hand

    depth = np.zeros((2, 24, 32), np.uint16)
    np.savez(tmp_path / "r.npz", depth=depth, fx=30.0, fy=30.0, cx=16.0, cy=12.0, depth_unit_m=0.001)
    nan = np.full((2, 3), np.nan)
    write_truth(tmp_path / "r.hands.json", nan, nan, judged=[False, True])

    class OneHandEverywhere:
        def reset(self):
            pass

        def process(self, frame):
            h = Hand("right", True, np.array([0.0, 0.0, 2.0]))
            return type("R", (), {"hands": {"right": h}})()

    r = run_recording(tmp_path / "r.npz", OneHandEverywhere())
    assert r["frames"] == 1 and r["frames_unjudged"] == 1 and r["false_hands"] == 1


@pytest.mark.parametrize("content,match", [
    ("{", "not a readable hand-truth file"),
    ('{"format": 2, "frames": []}', "'format': 1"),
    ('{"format": 1, "frame_id": "world", "frames": []}', "camera frame"),
    ('{"format": 1, "frames": [{"left": [0, 1]}]}', "frame 0 'left' must be"),
    ('{"format": 1, "frames": [3]}', "frame 0 is neither an object nor null"),
    ('{"format": 1, "frames": [{"right": [0, 1, "x"]}]}', "frame 0 'right' must be"),
    ('{"format": 1, "frames": [], "tolerance_m": 5}', "tolerance_m"),
])
def test_bad_truth_files_name_the_problem(tmp_path, content, match):
    (tmp_path / "t.json").write_text(content)
    with pytest.raises(PerceptionError, match=match):
        read_truth(tmp_path / "t.json")
