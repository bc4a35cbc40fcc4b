"""Perception scored on real Kinect recordings of people: raised hands are found, and no
hand is reported where only feet and legs are."""

from __future__ import annotations

import numpy as np
import pytest

from perception.eval.real import counted, evaluate_real, markdown, summary
from tests.conftest import SHARED_DATA

UTD = SHARED_DATA / "utdmhad"


def test_a_hand_counts_when_raised_above_the_spine_or_held_out_before_it():
    spine = np.array([[0.0, 0.0, 3.0]] * 4)
    hands = np.array([[0.2, -0.1, 3.0],   # above the spine (y down)
                      [0.2, 0.3, 2.7],    # below it, 30 cm before it
                      [0.2, 0.3, 2.9],    # below, only 10 cm before: down at the side
                      [np.nan] * 3])
    assert counted(hands, spine).tolist() == [True, True, False, False]


def test_pooled_figures_weigh_every_hand_and_frame_alike():
    runs = [{"hands": 3, "frames": 10, "found_10cm": 3, "found_5cm": 1, "false_hands": 1,
             "errors_m": [0.01, 0.02, 0.09], "ms": [1.0] * 10},
            {"hands": 1, "frames": 30, "found_10cm": 0, "found_5cm": 0, "false_hands": 3,
             "errors_m": [], "ms": [3.0] * 30}]
    s = summary(runs)
    assert s["detection_10cm"] == 0.75 and s["detection_5cm"] == 0.25
    assert s["false_hands_per_frame"] == 0.1 and s["centre_err_mm"]["p50"] == 20.0
    assert s["ms_per_frame"]["p50"] == 3.0


@pytest.mark.skipif(not (UTD / "Depth").is_dir(), reason="shared UTD-MHAD recordings not present")
def test_on_real_frames_raised_hands_are_found_and_no_hand_stands_on_the_floor(tmp_path):
    from perception.pipeline import Perception
    from perception.sources import RecordedSource
    from perception.sources.utdmhad import import_utdmhad
    from perception.training.defaults import default_candidate_model, default_centre_model

    src = tmp_path / "src"
    for sub in ("Depth", "Skeleton"):
        (src / sub).mkdir(parents=True)
    for a, s in ((3, 2), (18, 5), (20, 6)):  # wave, push, catch: hands well away from the body
        for sub, kind in (("Depth", "depth"), ("Skeleton", "skeleton")):
            (src / sub / f"a{a}_s{s}_t1_{kind}.mat").symlink_to(UTD / sub / f"a{a}_s{s}_t1_{kind}.mat")
    import_utdmhad(src, tmp_path / "rec")
    per = Perception(centre=default_centre_model(), ranker=default_candidate_model())
    res = evaluate_real(tmp_path / "rec", per)
    assert res["pooled"]["hands"] > 100
    assert res["pooled"]["detection_10cm"] > 0.6
    assert "| **pooled** |" in markdown(res)
    # no reported hand near the floor (where the feet are), in any frame
    for rec in sorted((tmp_path / "rec").glob("*.npz")):
        per.reset()
        for frame in RecordedSource(rec):
            for h in per.process(frame).hands.values():
                if h.detected:
                    assert h.p_world[2] > -0.75 + 0.35, (rec.name, h.p_world)
