"""End to end: depth frames -> perception -> HandStates -> controller -> PyBullet."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from scenarios.teleop import POINT_TOLERANCE_M, TeleopRunConfig, run_lockstep
from tests.conftest import ROOT as PROJECT_ROOT

ROOT = str(PROJECT_ROOT)


@pytest.fixture(scope="module")
def session(tmp_path_factory, posture_model, five_state_model):
    out = tmp_path_factory.mktemp("teleop")
    return run_lockstep(TeleopRunConfig(), out, posture=posture_model,
                        five_state=five_state_model), out


def test_the_arm_follows_an_engaged_hand_within_centimetres(session):
    m, out = session
    assert m["tracking_rms_mm"] is not None and m["tracking_rms_mm"] < 15.0
    assert (out / "metrics.json").exists() and (out / "teleop.png").exists()
    assert (out / "report.md").read_text().startswith("# Teleop run")


def test_every_scripted_event_is_acted_on_and_no_limit_is_broken(session):
    m, _ = session
    acts = m["gesture_actions"]
    for name in ("0s palm", "12s fist", "14s palm", "17s palm", "18.5s perception_restart",
                 "19.1s palm", "22s fist"):
        assert acts[name]["acted"], (name, acts[name])
    assert acts["12s fist"]["recognised"] > 0.9 and acts["0s palm"]["recognised"] > 0.9
    assert sum(m["limit_violations"].values()) == 0
    assert m["stop_time_ms"]["n"] >= 4 and m["stop_time_ms"]["p50"] < 600


def test_the_tcp_goes_over_the_pointed_spot_and_hello_sends_it_home(session):
    m, _ = session
    point, hello = m["gesture_actions"]["26s pointing"], m["gesture_actions"]["31s hello"]
    # the true spot: where the renderer's shoulder -> hand ray meets the table
    assert point["moves"] == 1 and point["recognised"] > 0.5, point
    assert point["spot_error_m"] <= POINT_TOLERANCE_M and point["acted"], point
    assert abs(point["tcp_end"][2] - 0.15) < 0.01  # hovering 15 cm above the table
    assert hello["moves"] == 1 and hello["acted"] and hello["home_error_m"] < 0.01, hello
    # no gesture fired anywhere else in the session
    others = [k for k, v in m["gesture_actions"].items() if v.get("moves") and k not in
              ("26s pointing", "31s hello")]
    assert not others and m["gesture_moves"] == 2, m["gesture_moves"]


@pytest.mark.serial
def test_a_short_realtime_run_with_separate_processes_reports_latency(tmp_path):
    # 10 s: on a slow 2-core machine the perception process's start-up (imports, models)
    # took most of a 5 s run, and the palm clutch had not engaged before it ended
    env = {**os.environ, "PYTHONPATH": ROOT}
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "teleop", "--realtime",
                        "--duration", "10", "--out", str(tmp_path), "--mcap"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    import json

    m = json.loads((tmp_path / "metrics_realtime.json").read_text())
    # how many latency samples a 10 s run gets depends on how busy the machine is (6 on a
    # 2-core machine running two other simulations, 36 alone): the test is that they are
    # taken across the two processes, not how many
    assert m["latency_ms"]["n"] >= 5 and m["latency_ms"]["p50"] > 0
    assert m["hand_states"] > 100 and not m["dropped"]
    assert any(e["engaged"] for e in m["status_log"])
    assert json.loads((tmp_path / "metrics.json").read_text())["latency_ms"] == m["latency_ms"]
    # the wire's messages and the arm's views, recorded by the controller's process
    from mcap.reader import make_reader

    with open(tmp_path / "teleop.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["gesturearm/teleop/perception/hand/right"] >= m["hand_states"] // 2
    assert counts["gesturearm/teleop/robot/state"] > 100 and counts["gesturearm/teleop/view/tf"] > 10


def test_video_shows_the_depth_image_beside_the_arm(tmp_path, posture_model, five_state_model):
    import cv2

    run_lockstep(TeleopRunConfig(duration_s=1.0), tmp_path, video=True, posture=posture_model,
                 five_state=five_state_model)
    cap = cv2.VideoCapture(str(tmp_path / "teleop.mp4"))
    n, shape = 0, None
    while True:
        ok, img = cap.read()
        if not ok:
            break
        n, shape = n + 1, img.shape
    cap.release()
    # the 224x171 depth image drawn at x2, and the rendered arm beside it
    assert n == 30 and shape[0] == 2 * 171 and shape[1] > 2 * 224 + 300
    # H.264 in yuv420p, as browsers, GitHub and Foxglove play it (ffmpeg's own probe)
    import imageio_ffmpeg

    meta = next(imageio_ffmpeg.read_frames(str(tmp_path / "teleop.mp4")))
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
