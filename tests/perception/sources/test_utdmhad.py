"""UTD-MHAD's Kinect recordings imported as recorded sources with hand truth, checked
against the depth images themselves (the truth must fall on the person) and the floor."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.sources import RecordedSource
from perception.sources.truth import read_truth
from tests.conftest import SHARED_DATA

UTD = SHARED_DATA / "utdmhad"
pytestmark = pytest.mark.skipif(not (UTD / "Depth").is_dir(), reason="shared UTD-MHAD recordings not present")
RECS = [(3, 1), (12, 2), (18, 3), (21, 4)]  # wave, bowling, push, pick up and throw


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    from perception.sources.utdmhad import import_utdmhad

    src = tmp_path_factory.mktemp("utd_src")
    for sub in ("Depth", "Skeleton"):
        (src / sub).mkdir()
    for a, s in RECS:
        for sub, kind in (("Depth", "depth"), ("Skeleton", "skeleton")):
            (src / sub / f"a{a}_s{s}_t1_{kind}.mat").symlink_to(UTD / sub / f"a{a}_s{s}_t1_{kind}.mat")
    dst = tmp_path_factory.mktemp("utd")
    return import_utdmhad(src, dst), dst


def test_every_recording_gets_depth_intrinsics_pose_and_truth_frame_for_frame(imported):
    summary, dst = imported
    assert summary["recordings"] == len(RECS)
    cam = json.loads((dst / "camera.json").read_text())
    assert 265 <= cam["fx"] <= 300 and abs(cam["cx"] - 160) < 10 and abs(cam["cy"] - 120) < 10
    for key in ("fit", "floor_fit", "sync"):
        assert key in cam  # the fits' residuals are said
    for a, s in RECS:
        src = RecordedSource(dst / f"a{a:02d}_s{s}_t1.npz")
        truth = read_truth(dst / f"a{a:02d}_s{s}_t1.hands.json")
        assert len(src) == len(truth) and src.frame_id == "world"


def test_the_truth_hands_fall_on_the_person_at_their_depth(imported):
    """Independent of the fit's own cost: each true hand, projected, lands on a depth pixel
    of the person within 25 cm of the hand's range in most frames."""
    _, dst = imported
    on, n = 0, 0
    for a, s in RECS:
        src = RecordedSource(dst / f"a{a:02d}_s{s}_t1.npz")
        truth = read_truth(dst / f"a{a:02d}_s{s}_t1.hands.json")
        k = src.intrinsics
        for i, frame in enumerate(src):
            for side in ("left", "right"):
                p = truth.hand(side)[i]
                if not np.all(np.isfinite(p)):
                    continue
                u, v = (int(round(c)) for c in k.project(p))
                patch = frame.depth[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3]
                n += 1
                on += bool(np.any((patch > 0) & (np.abs(patch - p[2]) < 0.25)))
    assert n > 400 and on / n > 0.9


def test_the_floor_lies_under_the_feet(imported):
    """The fitted camera pose puts the person's lowest depth pixels at the floor (z = -0.75 m)."""
    _, dst = imported
    for a, s in RECS:
        src = RecordedSource(dst / f"a{a:02d}_s{s}_t1.npz")
        frame = next(iter(src))
        v, u = np.nonzero(frame.depth > 0)
        z = frame.depth[v, u]
        pts = np.stack([(u - src.intrinsics.cx) * z / src.intrinsics.fx, (v - src.intrinsics.cy) * z /
                        src.intrinsics.fy, z], 1)
        world_z = pts @ frame.T_world_camera[2, :3] + frame.T_world_camera[2, 3]
        assert abs(np.percentile(world_z, 0.5) - (-0.75)) < 0.12
        assert 1.4 < np.percentile(world_z, 99.5) + 0.75 < 2.1  # the head: a person's height above it
