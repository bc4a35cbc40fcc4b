"""Exporting a recording's tracked hands as posture crops: the crops are the hands (their
depths are where the renderer put the hands), named by person, and truth filters them."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.pipeline import Perception
from perception.sources.truth import write_truth
from perception.synthetic.poses import sample_front
from perception.synthetic.scene import SceneConfig, SceneRenderer
from perception.training.crops import operator
from perception.training.real_crops import export_crops


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Four rendered frames of one operator as a recorded stack, and the true hand centres."""
    rng = np.random.default_rng(5)
    op = operator(1001)
    s = sample_front(rng, "224x171", op)
    renderer = SceneRenderer(s.camera, SceneConfig())
    frames, centres = [], []
    for _ in range(4):
        rf = renderer.render(op, s.pose, rng=rng)
        frames.append(np.nan_to_num(rf.frame.depth, nan=0.0))
        centres.append({side: rf.frame.to_camera(t.centre) if rf.in_view(side) else np.full(3, np.nan)
                        for side, t in rf.hands.items()})
    k = rf.frame.intrinsics
    path = tmp_path_factory.mktemp("rec") / "take1.npz"
    np.savez(path, depth=np.array(frames, np.float32), fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy,
             depth_unit_m=1.0, T_world_camera=rf.frame.T_world_camera)
    return path, centres


def test_the_crops_written_are_the_tracked_hands_under_the_persons_name(recording, tmp_path):
    path, centres = recording
    truth = path.with_name("take1.hands.json")  # the renderer's hands in view
    write_truth(truth, np.array([c["left"] for c in centres]), np.array([c["right"] for c in centres]))
    try:
        written = export_crops([path], Perception(), tmp_path, "palm", "anna")
    finally:
        truth.unlink()
    files = sorted((tmp_path / "palm").glob("*.png"))
    assert written == {"take1": len(files)} and len(files) >= 3
    true_z = [c[2] for frame in centres for c in frame.values() if np.isfinite(c[2])]
    for f in files:
        assert f.name.startswith("anna_take1_")
        crop = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        assert crop.dtype == np.uint16
        z = np.median(crop[crop > 0]) / 1000.0  # mm
        assert min(abs(z - t) for t in true_z) < 0.08, (f.name, z)  # the hand's surface, not the body


def test_with_hand_truth_only_hands_near_it_are_written(recording, tmp_path):
    path, centres = recording
    far = np.array([[5.0, 5.0, 9.0]] * len(centres))  # the truth puts both hands elsewhere
    truth = path.with_name("take1.hands.json")
    write_truth(truth, far, far)
    try:
        assert export_crops([path], Perception(), tmp_path, "fist", "bob") == {"take1": 0}
    finally:
        truth.unlink()


@pytest.mark.parametrize("label, person", [("open", "anna"), ("palm", "an_na"), ("palm", "")])
def test_a_bad_label_or_person_is_a_named_error(recording, tmp_path, label, person):
    with pytest.raises(PerceptionError, match="label|person"):
        export_crops([recording[0]], Perception(), tmp_path, label, person)
