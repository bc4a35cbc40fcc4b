"""The demo and the benchmark run to the end and write what they promise."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from scenarios.bench import robot as bench_robot
from scenarios.cli import build_parser, main
from scenarios.robot_demo import DemoConfig, run


def test_robot_demo_runs_to_the_end_tracks_and_places_the_part(tmp_path):
    metrics = run(tmp_path, DemoConfig(eight_periods=1))
    assert (tmp_path / "metrics.json").exists() and (tmp_path / "tracking.png").exists()
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["limit_violations"] == {"position": 0, "velocity": 0, "acceleration": 0, "jerk": 0}
    assert on_disk["tracking_rms_mm"]["figure_eight"] < 10.0
    assert metrics["pick_place"]["success"]
    assert all(v <= 1.0 + 1e-6 for v in on_disk["max_ratio_to_limit"].values())


def test_bench_robot_writes_every_key_and_beats_pybullet_on_the_same_targets(tmp_path):
    res = bench_robot.run(n=30, seed=1, ticks=300)
    for key in ("ik_track", "ik_far"):
        for sub in ("success_rate", "time_us", "pos_err_mm", "rot_err_deg"):
            assert sub in res[key]
    assert set(res["ruckig_update_us"]) == {"p50", "p99"} and set(res["tick_us"]) == {"p50", "p99"}
    assert res["ik_track"]["success_rate"] >= res["pybullet_ik"]["track"]["success_rate"]
    assert res["ik_far"]["success_rate"] >= res["pybullet_ik"]["far"]["success_rate"]
    assert res["ik_track"]["pos_err_mm"]["max"] <= res["pybullet_ik"]["track"]["pos_err_mm"]["max"]
    md = bench_robot.markdown(res)
    assert md.startswith("| IK |") and "control tick" in md


def test_cli_help_lists_every_subcommand():
    text = build_parser().format_help()
    for cmd in ("robot-demo", "bench"):
        assert cmd in text


def test_cli_rejects_bad_arguments_with_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "nonsense", "--json", "x.json"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_console_script_module_runs_help():
    out = subprocess.run([sys.executable, "-m", "scenarios.cli", "--help"], capture_output=True,
                         text=True, check=True)
    assert "robot-demo" in out.stdout


def test_teleop_config_file_is_read_and_mistakes_are_named(tmp_path):
    from bridge.errors import GesturearmError
    from scenarios.teleop import TeleopRunConfig

    good = tmp_path / "t.toml"
    good.write_text('duration_s = 5.0\nscale = 0.4\nhello_action = "acknowledge"\n')
    cfg = TeleopRunConfig.from_toml(good)
    assert (cfg.duration_s, cfg.scale, cfg.hello_action) == (5.0, 0.4, "acknowledge")
    bad = tmp_path / "bad.toml"
    bad.write_text("scael = 0.4\n")
    with pytest.raises(GesturearmError, match="scael"):
        TeleopRunConfig.from_toml(bad)
    bad.write_text('hello_action = "dance"\n')
    with pytest.raises(GesturearmError, match="hello_action"):
        TeleopRunConfig.from_toml(bad)
    bad.write_text("scale = [\n")
    with pytest.raises(GesturearmError, match="bad.toml"):
        TeleopRunConfig.from_toml(bad)


def test_the_cli_reference_page_is_what_the_parser_says():
    """docs/cli.md is made from the parser; remake it with
    `python -m scenarios.cli.reference > docs/cli.md` after changing a command."""
    from scenarios.cli.reference import markdown
    from scenarios.paths import PROJECT_ROOT

    assert (PROJECT_ROOT / "docs" / "cli.md").read_text() == markdown()
