"""End to end: depth frames -> perception -> HandStates -> controller -> PyBullet."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from scenarios.teleop import TeleopRunConfig, run_lockstep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def session(tmp_path_factory, posture_model):
    out = tmp_path_factory.mktemp("teleop")
    return run_lockstep(TeleopRunConfig(), out, posture=posture_model), out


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


def test_a_short_realtime_run_with_separate_processes_reports_latency(tmp_path):
    env = {**os.environ, "PYTHONPATH": ROOT}
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "teleop", "--realtime",
                        "--duration", "5", "--out", str(tmp_path)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    import json

    m = json.loads((tmp_path / "metrics_realtime.json").read_text())
    assert m["latency_ms"]["n"] > 30 and m["latency_ms"]["p50"] > 0
    assert m["hand_states"] > 100 and not m["dropped"]
    assert any(e["engaged"] for e in m["status_log"])
