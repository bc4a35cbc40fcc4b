"""Speed and separation monitoring: the distance to the arm's axis, and the two speed laws."""

from __future__ import annotations

import numpy as np
import pytest

from bridge.messages import HandState
from robot.proximity import ProximityConfig, ProximityMonitor

NOW = 1_000_000_000


def _axis_distance_brute(p, pts, n=20000):
    """Distance to the polyline by dense sampling (independent of the monitor's formula)."""
    samples = np.concatenate([a + np.linspace(0, 1, n)[:, None] * (b - a)
                              for a, b in zip(pts[:-1], pts[1:])])
    return float(np.min(np.linalg.norm(samples - p, axis=1)))


def test_polyline_distance_matches_dense_sampling():
    """One point or several, random polylines with a zero-length segment among them."""
    from bridge.geometry import polyline_distance

    rng = np.random.default_rng(3)
    for _ in range(40):
        pts = rng.uniform(-1, 1, (6, 3))
        pts[3] = pts[2]  # a segment of zero length
        p = rng.uniform(-1.5, 1.5, (int(rng.integers(1, 4)), 3))
        truth = min(_axis_distance_brute(x, pts) for x in p)
        assert polyline_distance(p, pts) == pytest.approx(truth, abs=2e-4)
        assert polyline_distance(p[0], pts) == pytest.approx(_axis_distance_brute(p[0], pts),
                                                             abs=2e-4)


def _monitor(arm, **cfg):
    return ProximityMonitor(arm, ProximityConfig(**cfg))


def _hand_at(mon, arm, offset):
    """A hand at the TCP + offset; returns the true surface distance."""
    q = arm.q_home()
    pts = mon.arm_points(q)
    h = pts[-1] + np.asarray(offset, dtype=float)
    mon.on_hand(HandState(NOW, 1, "right", True, tuple(h)), NOW)
    return q, _axis_distance_brute(h, pts) - mon.config.arm_radius_m


def test_distance_is_to_the_arms_axis_not_to_its_points(arm):
    mon = _monitor(arm)
    rng = np.random.default_rng(0)
    q = arm.q_home()
    pts = mon.arm_points(q)
    for _ in range(20):
        h = pts[rng.integers(len(pts))] + rng.normal(0, 0.2, 3)
        mon.on_hand(HandState(NOW, 1, "left", True, tuple(h)), NOW)
        mon.scale(q, NOW)
        assert mon.min_distance_m == pytest.approx(
            _axis_distance_brute(h, pts) - mon.config.arm_radius_m, abs=1e-4)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.30), (0.25, 0.1, 0.0), (0.0, 0.45, 0.2)])
def test_clock_law_is_linear_in_the_distance(arm, offset):
    mon = _monitor(arm, slow_m=0.40, stop_m=0.10)
    q, d = _hand_at(mon, arm, offset)
    assert mon.scale(q, NOW) == pytest.approx(np.clip((d - 0.10) / 0.30, 0, 1), abs=1e-6)


def test_speed_law_limits_fast_motion_and_lets_slow_motion_go_on(arm):
    mon = _monitor(arm, slow_m=0.40, stop_m=0.10, v_full_mps=1.0)
    q, d = _hand_at(mon, arm, (0.0, 0.30, 0.0))
    assert 0.10 < d < 0.40
    allowed = 1.0 * (d - 0.10) / 0.30  # [m/s] at this distance
    # a motion slower than the limit is not slowed at all
    assert mon.scale(q, NOW, speed_mps=0.5 * allowed) == 1.0
    # a fast one is brought down to the limit exactly
    for v in (2 * allowed, 5 * allowed):
        assert mon.scale(q, NOW, speed_mps=v) * v == pytest.approx(allowed, rel=1e-6)
    with pytest.raises(ValueError, match="speed_mps"):
        mon.scale(q, NOW)


def test_speed_law_stops_inside_the_stop_distance_however_slow(arm):
    mon = _monitor(arm, slow_m=0.40, stop_m=0.10, v_full_mps=1.0)
    q, d = _hand_at(mon, arm, (0.0, 0.15, 0.0))
    assert d <= 0.10
    assert mon.scale(q, NOW, speed_mps=1e-4) == 0.0


def test_a_hand_not_seen_for_a_while_no_longer_counts(arm):
    mon = _monitor(arm, slow_m=0.40, stop_m=0.10, v_full_mps=1.0, forget_s=0.3)
    q, _ = _hand_at(mon, arm, (0.0, 0.15, 0.0))
    assert mon.scale(q, NOW + 400_000_000, speed_mps=0.5) == 1.0


def test_config_is_checked():
    with pytest.raises(ValueError, match="slow_m"):
        ProximityConfig(slow_m=0.1, stop_m=0.2)
    with pytest.raises(ValueError, match="v_full_mps"):
        ProximityConfig(v_full_mps=0.0)
