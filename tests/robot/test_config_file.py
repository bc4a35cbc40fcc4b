"""Controller parameters from a TOML file: applied (the arm stops after the file's stale
timeout, the file's box clamps targets), and every bad file refused with its key named."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from bridge.messages import HandState
from robot.config_file import load_controller_config
from robot.errors import ConfigError
from robot.node import ControllerNode
from tests.conftest import ROOT

GOOD = """
[safety]
stale_timeout_s = 0.4
min_singularity_scale = 0.1
[safety.workspace]
lo = [0.2, -0.5, 0.05]
hi = [0.9, 0.5, 0.8]
[safety.singularity]
slow = 0.04
halt = 0.01
[proximity]
slow_m = 0.6
stop_m = 0.2
v_full_mps = 0.3
[teleop]
scale = 0.5
side = "left"
"""


def test_every_setting_is_applied(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(GOOD)
    cfg = load_controller_config(f)
    s = cfg.controller.safety
    assert s.stale_timeout_s == 0.4 and cfg.teleop.stale_timeout_s == 0.4 and s.min_singularity_scale == 0.1
    assert s.workspace.lo == (0.2, -0.5, 0.05) and s.workspace.hi == (0.9, 0.5, 0.8)
    assert (s.singularity.slow, s.singularity.halt) == (0.04, 0.01)
    assert (cfg.proximity.slow_m, cfg.proximity.stop_m, cfg.proximity.v_full_mps) == (0.6, 0.2, 0.3)
    assert (cfg.teleop.scale, cfg.teleop.side) == (0.5, "left")
    p, clamped = s.workspace.clamp(np.array([1.5, 0.0, 1.0]))
    assert clamped and np.allclose(p, [0.9, 0.0, 0.8])  # the file's box, not the default one


def test_the_files_stale_timeout_is_when_the_arm_stops(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[safety]\nstale_timeout_s = 0.4\n")
    node = ControllerNode(load_controller_config(f), connect=False)
    t0 = 10**15
    msgs = [HandState(t0 + k * 33_000_000, k + 1, "right", True, (1.6, 0.1, 0.45), (0, 0, 0, 1.0), "palm",
                      0.95, 0.95) for k in range(10)]
    node.run_lockstep(msgs, tail_s=1.0)
    (t_stale, _s, _e), = [e for e in node.status_log if e[1] == "stale_input"]
    assert 0.4 <= (t_stale - msgs[-1].stamp_ns) / 1e9 <= 0.41


@pytest.mark.parametrize("text, named", [
    ("[safety]\nstale_timout_s = 0.2\n", "stale_timout_s"),
    ("[brakes]\nforce = 1\n", "brakes"),
    ("[safety]\nstale_timeout_s = \"fast\"\n", "safety.stale_timeout_s must be a number"),
    ("[safety]\nstale_timeout_s = 30.0\n", r"safety.stale_timeout_s = 30.0 is out of range \[0.01, 2.0\] s"),
    ("[safety.workspace]\nlo = [0.9, 0, 0]\nhi = [0.2, 1, 1]\n", "must be below hi"),
    ("[safety.workspace]\nlo = [0, 0]\n", r"safety.workspace.lo must be \[x, y, z\]"),
    ("[safety.workspace]\nhi = [0, 0, 10]\n", "out of range"),
    ("[safety.singularity]\nslow = 0.01\nhalt = 0.02\n", "halt .* must be below slow"),
    ("[proximity]\nslow_m = 0.1\nstop_m = 0.3\n", "slow_m .* must be larger than stop_m"),
    ("[teleop]\nside = \"both\"\n", "teleop.side"),
    ("[safety\n", "not valid TOML"),
])
def test_bad_files_are_refused_with_the_key_named(tmp_path, text, named):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=named) as err:
        load_controller_config(f)
    assert str(f) in str(err.value)


def test_the_commands_refuse_a_bad_file_with_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[safety]\nstale_timeout_s = -1\n")
    cli = [sys.executable, "-m", "scenarios.cli"]
    for cmd in (["controller", "--config", str(bad), "--duration", "0.1", "--no-sim"],
                ["teleop", "--config", str(bad), "--duration", "0.1", "--out", str(tmp_path)]):
        r = subprocess.run(cli + cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "safety.stale_timeout_s = -1" in r.stderr and "Traceback" not in r.stderr
