"""RealSense source without hardware: frames fed through librealsense's software device,
recorded by its recorder, played through the source. The truth is the frames put in (real
SR305 frames from a RealSense camera, or known arrays) and the numbers the writer gave them."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader

from perception.errors import PerceptionError
from perception.sources.frame import DepthFrame, Intrinsics
from perception.sources.realsense import RealSenseSource
from perception.sources.realsense_write import write_realsense
from perception.sources.recorded import SR305_CAMERA, RecordedSource
from perception.sources.rs_sdk import realsense
from tests.conftest import SHARED_DATA

SR305 = SHARED_DATA / "sr305" / "20210326-230536"
K = Intrinsics(200.0, 201.0, 79.5, 59.5, 160, 120)


def _frames(n: int, amplitude: bool, seed: int = 0) -> list[DepthFrame]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        depth = rng.integers(300, 4000, (K.height, K.width)) / 1000.0
        depth[rng.random(depth.shape) < 0.1] = 0.0  # holes stay holes
        amp = rng.integers(0, 4000, depth.shape).astype(np.float32) if amplitude else None
        out.append(DepthFrame(depth.astype(np.float32), K, stamp_ns=i * 33_333_333, amplitude=amp))
    return out


def test_recorded_frames_play_back_with_their_intrinsics_unit_stamps_and_amplitude(tmp_path):
    frames = _frames(12, amplitude=True)
    path = tmp_path / "take.db3"
    assert write_realsense(frames, path, depth_unit_m=0.001) == 12
    src = RealSenseSource(str(path))
    k = src.intrinsics
    assert (k.width, k.height) == (K.width, K.height)
    assert np.allclose([k.fx, k.fy, k.cx, k.cy], [K.fx, K.fy, K.cx, K.cy], atol=1e-4)  # float32 in the SDK
    assert src.camera["depth_unit_m"] == pytest.approx(0.001, rel=1e-6)
    got = list(src)
    assert len(got) == 12 and src.dropped == 0 and src.skipped == 0
    for a, b in zip(frames, got, strict=True):
        assert b.stamp_ns == pytest.approx(a.stamp_ns, abs=1000)
        assert np.array_equal(a.depth > 0, b.depth > 0)
        assert np.abs(a.depth - b.depth).max() < 1e-6  # whole millimetres, float32 metres
        assert np.array_equal(a.amplitude, b.amplitude)
        assert b.frame_id == "camera"


def test_a_pose_puts_the_frames_in_the_world(tmp_path):
    path = tmp_path / "take.db3"
    write_realsense(_frames(2, amplitude=False), path)
    T = np.eye(4)
    T[:3, 3] = (1.0, 0.0, 1.2)
    got = list(RealSenseSource(str(path), T_world_camera=T))
    assert got[0].frame_id == "world" and np.array_equal(got[0].T_world_camera, T)
    assert got[0].amplitude is None


def test_realtime_playback_drops_stale_frames_and_counts_them(tmp_path):
    """A consumer slower than the camera gets the newest frame; what it missed is counted
    from the writer's frame numbers (1..n), so seen + dropped spans them exactly."""
    path = tmp_path / "paced.db3"
    write_realsense(_frames(20, amplitude=False), path, paced=True)
    src = RealSenseSource(str(path), realtime=True)
    seen = []
    for f in src:
        seen.append(int(f.source.rpartition("#")[2]))
        time.sleep(0.1)  # three camera frames a perception frame
    assert seen == sorted(seen) and len(seen) < 20
    assert src.dropped == seen[-1] - seen[0] + 1 - len(seen) > 0


def test_bad_files_and_no_camera_give_named_errors(tmp_path):
    with pytest.raises(PerceptionError, match="no RealSense recording"):
        RealSenseSource(str(tmp_path / "missing.db3"))
    junk = tmp_path / "junk.db3"
    junk.write_bytes(b"not a recording" * 100)
    with pytest.raises(PerceptionError, match="junk.db3"):
        RealSenseSource(str(junk))
    with pytest.raises(PerceptionError, match=r"\.db3"):
        write_realsense(_frames(1, amplitude=False), tmp_path / "take.bag")
    rs = realsense()
    if len(rs.context().query_devices()) == 0:
        with pytest.raises(PerceptionError, match="no RealSense camera found"):
            RealSenseSource("")


@pytest.mark.skipif(not SR305.is_dir(), reason="shared SR305 recordings not present")
def test_real_sr305_frames_through_the_sdk_give_the_same_hands_as_the_folder(tmp_path):
    """Done-when of the cameras issue: `perception --source realsense:FILE` on a librealsense
    recording of real RealSense frames gives the hands of `--source recorded:DIR`."""
    db3 = tmp_path / "sr305.db3"
    cli = [sys.executable, "-m", "scenarios.cli"]
    r = subprocess.run([*cli, "export", "realsense", "--recording", str(SR305), "--sr305",
                        "--out", str(db3)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["frames"] == len(RecordedSource(SR305, SR305_CAMERA))
    dumps = {}
    for name, source in (("realsense", f"realsense:{db3}"), ("folder", f"recorded:{SR305}")):
        out = tmp_path / f"{name}.jsonl"
        r = subprocess.run([*cli, "perception", "--source", source, "--sr305", "--no-gestures",
                            "--dump", str(out), "--mcap", str(tmp_path / f"{name}.mcap")],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        dumps[name] = [json.loads(line) for line in out.read_text().splitlines()]
    # what the camera saw, with the hands drawn, recorded for Foxglove: one image a frame
    with open(tmp_path / "realsense.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["gesturearm/default/view/image"] == 8
    assert len(dumps["realsense"]) == len(dumps["folder"]) == 8
    found = 0
    for a, b in zip(dumps["realsense"], dumps["folder"], strict=True):
        for ha, hb in zip(a["hands"], b["hands"], strict=True):
            assert ha["detected"] == hb["detected"]
            if ha["detected"]:
                found += 1
                assert np.abs(np.subtract(ha["p_camera"], hb["p_camera"])).max() < 1e-3  # [m]
                assert ha["posture"] == hb["posture"]
    assert found >= 6  # the open palm is in view in every frame
