"""Controller: tracking in the sim, hold, stale input, bad targets, randomized stress."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot.collision import TABLE, CollisionConfig
from robot.controller import Controller, ControllerConfig, Mode
from robot.errors import InvalidTarget
from robot.safety import Status
from tests.robot.bullet_clearance import BulletClearance

DT_NS = 1_000_000


def _quat(T: pin.SE3) -> np.ndarray:
    return pin.Quaternion(T.rotation).coeffs()  # x, y, z, w


def test_follows_a_circle_in_the_sim_with_small_rms_error(arm, world):
    """The TCP measured by PyBullet (not our FK) stays within a few mm of a 0.16 m/s circle."""
    q0 = arm.q_home()
    ctl = Controller(arm, q0)
    world.reset_arm(q0, 0.03)
    T0 = arm.fk(q0)
    centre, r, period = T0.translation + [0, 0, 0.1], 0.1, 4.0
    errs = []
    for k in range(7000):
        t = k * 1e-3
        ramp = min(1.0, t)
        p = centre + r * ramp * np.array([0, np.sin(2 * np.pi * t / period),
                                          np.cos(2 * np.pi * t / period) - 1])
        ctl.set_target(p, _quat(T0), k * DT_NS)
        tick = ctl.step(k * DT_NS)
        world.command(tick.q, tick.dq, tick.finger)
        world.step()
        if t > 2.0:
            errs.append(np.linalg.norm(world.link_pose("tcp")[0] - p))
    assert np.sqrt(np.mean(np.square(errs))) < 5e-3


def test_hold_decelerates_to_rest_and_stays(arm):
    ctl = Controller(arm, arm.q_home())
    T0 = arm.fk(arm.q_home())
    goal = T0.translation + [0.0, 0.3, 0.0]
    for k in range(400):
        ctl.set_target(goal, _quat(T0), k * DT_NS)
        tick = ctl.step(k * DT_NS)
    assert np.abs(tick.dq).max() > 0.1
    ctl.hold()
    for k in range(400, 1400):
        tick = ctl.step(k * DT_NS)
    assert tick.mode is Mode.HOLD and tick.status is Status.HOLD
    assert np.abs(tick.dq).max() < 1e-9
    q_rest = tick.q
    for k in range(1400, 1600):
        tick = ctl.step(k * DT_NS)
    np.testing.assert_allclose(tick.q, q_rest, atol=1e-12)


def test_stale_input_stops_smoothly_and_resumes_without_a_jump(arm):
    ctl = Controller(arm, arm.q_home())
    T0 = arm.fk(arm.q_home())
    goal = T0.translation + [0.0, 0.3, 0.0]
    for k in range(300):
        ctl.set_target(goal, _quat(T0), k * DT_NS)
        ctl.step(k * DT_NS)
    last_stamp = 299 * DT_NS
    statuses, qs = [], []
    for k in range(300, 1300):  # no more targets
        tick = ctl.step(k * DT_NS)
        statuses.append(tick.status)
        qs.append(tick.q)
    first_stale = statuses.index(Status.STALE_INPUT)
    assert (300 + first_stale) * DT_NS - last_stamp > 0.15e9  # after the timeout, not before
    assert (300 + first_stale) * DT_NS - last_stamp <= 0.152e9
    assert np.abs(tick.dq).max() < 1e-9  # at rest
    # resume: the first commanded step is a small continuation, not a jump to an old target
    ctl.set_target(goal, _quat(T0), 1300 * DT_NS)
    tick2 = ctl.step(1300 * DT_NS)
    assert np.abs(tick2.q - qs[-1]).max() < 1e-4


def test_bad_targets_are_rejected_counted_and_the_last_safe_target_kept(arm):
    ctl = Controller(arm, arm.q_home())
    T0 = arm.fk(arm.q_home())
    good = T0.translation + [0.0, 0.05, 0.0]
    ctl.set_target(good, _quat(T0), 0)
    for bad in ([np.nan, 0, 0], [0, 0, np.inf], [1, 2]):
        with pytest.raises(InvalidTarget):
            ctl.set_target(bad, _quat(T0), DT_NS)
    with pytest.raises(InvalidTarget, match="older"):
        ctl.set_target(good, _quat(T0), -5)
    assert sum(ctl.rejected.values()) == 4
    for k in range(1500):
        ctl.set_target(good, _quat(T0), k * DT_NS)
        ctl.step(k * DT_NS)
    np.testing.assert_allclose(arm.fk(ctl.traj.position[:7]).translation, good, atol=2e-4)


def test_workspace_clamp_keeps_the_tcp_in_the_box(arm):
    cfg = ControllerConfig()
    ctl = Controller(arm, arm.q_home(), cfg)
    T0 = arm.fk(arm.q_home())
    below_table = np.array([0.6, 0.0, -0.3])
    seen = set()
    for k in range(3000):
        ctl.set_target(below_table, _quat(T0), k * DT_NS)
        seen.add(ctl.step(k * DT_NS).status)
    assert Status.WORKSPACE_BOUND in seen
    z = arm.fk(ctl.traj.position[:7]).translation[2]
    assert z >= cfg.safety.workspace.lo[2] - 1e-3


STRESS_SEEDS = (1234, 1235, 1236, 1237)  # 4 x 2.5 = 10 simulated minutes
# with the link collision check (it triples a seed's time: two seeds keep the suite short)
COLLISION_SEEDS = (1234, 1235)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [pytest.param(s, marks=pytest.mark.xdist_group(f"stress-{s}"))
                                  for s in STRESS_SEEDS])
def test_randomized_stress_ten_simulated_minutes_no_limit_violation_no_nan(arm, seed):
    """Random reachable, unreachable, NaN and out-of-box targets, gaps, holds and far moves
    for 10 simulated minutes at 1 kHz, in four runs of fixed seeds (each its own xdist
    group: they run on every core): the commanded trajectory never breaks a position,
    velocity, acceleration or jerk limit (checked by finite differences) and is always finite;
    with the collision check (5 of the 10 minutes), no link touches another, the table or
    itself (Bullet's closest points every 10 ms, not the controller's coal model)."""
    rng = np.random.default_rng(seed)
    cfg = ControllerConfig(collision=CollisionConfig(enabled=seed in COLLISION_SEEDS))
    ctl = Controller(arm, arm.q_home(), cfg)
    n = 600_000 // len(STRESS_SEEDS)
    Q = np.empty((n, 7))
    DQ = np.empty((n, 7))
    DDQ = np.empty((n, 7))
    target = arm.fk(arm.q_home())
    sending, next_event = True, 0
    kinds = ["reach", "reach", "reach", "unreachable", "nan", "box", "gap", "hold", "move"]
    for k in range(n):
        if k == next_event:
            kind = kinds[rng.integers(len(kinds))]
            sending = True
            if kind == "reach":
                target = arm.fk(arm.random_q(rng, np.radians(5)))
            elif kind == "unreachable":
                target = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-3, 3, size=3))
            elif kind == "box":
                target = pin.SE3(target.rotation, np.array([0.6, 0.0, -0.5]))
            elif kind == "nan":
                with pytest.raises(InvalidTarget):
                    ctl.set_target([np.nan, 0.0, 0.5], [0, 0, 0, 1], k * DT_NS)
            elif kind == "gap":
                sending = False
            elif kind == "hold":
                ctl.hold()
                sending = False
            elif kind == "move":
                ctl.move_to(arm.fk(arm.random_q(rng, np.radians(5))), rng)
                sending = False
            next_event = k + int(rng.integers(30, 3000))
        if sending and k % 33 == 0:
            ctl.set_target(target.translation, _quat(target), k * DT_NS)
        tick = ctl.step(k * DT_NS)
        Q[k], DQ[k], DDQ[k] = tick.q, tick.dq, tick.ddq
    assert np.isfinite(Q).all() and np.isfinite(DQ).all() and np.isfinite(DDQ).all()
    lim = arm.limits
    assert np.all(Q >= lim.q_min) and np.all(Q <= lim.q_max)
    assert np.all(np.abs(DQ) <= lim.v_max * (1 + 1e-9))
    assert np.all(np.abs(DDQ) <= cfg.a_max * (1 + 1e-9))
    jerk = np.diff(DDQ, axis=0) / 1e-3
    assert np.all(np.abs(jerk) <= cfg.j_max * (1 + 1e-6))
    vel_fd = np.diff(Q, axis=0) / 1e-3
    assert np.all(np.abs(vel_fd) <= lim.v_max * (1 + 1e-6))
    assert ctl.status_counts[Status.OK] > 0 and ctl.status_counts[Status.STALE_INPUT] > 0
    if not cfg.collision.enabled:
        return
    # random targets often lie in or beyond the table: the arm stopped for them, and no
    # link came within reach of another, the table or itself
    assert ctl.status_counts[Status.COLLISION] > 0
    bullet = BulletClearance(str(arm.urdf_path), ctl.collision.probe.cm.pairs, (TABLE,))
    try:
        clearance = min(bullet.clearance(q, within=0.05)[0] for q in Q[::10])
    finally:
        bullet.close()
    assert clearance >= 0.0, clearance


def test_a_30hz_target_stream_is_followed_smoothly_and_its_noise_is_not_amplified(arm):
    """Camera-rate targets: the reference interpolates between samples (no ringing)."""

    q0 = arm.q_home()
    T0 = arm.fk(q0)
    quat = pin.Quaternion(T0.rotation)
    qx = (quat.x, quat.y, quat.z, quat.w)

    def path(t):
        return T0.translation + np.array([0.05 * np.sin(1.26 * t), 0.08 * np.sin(1.57 * t),
                                          0.05 * np.sin(0.94 * t)])

    rng = np.random.default_rng(0)
    for noise, bound in ((0.0, 0.006), (0.005, 0.02)):
        c = Controller(arm, q0)
        P = []
        for k in range(6000):
            if k % 33 == 0:
                c.set_target(path(k / 1000) + rng.normal(0, noise, 3) * (noise > 0), qx, k * 1_000_000)
            P.append(arm.fk(c.step(k * 1_000_000).q).translation)
        P = np.array(P[1000:])
        T = np.arange(1000, 6000) / 1000
        rms = min(np.sqrt(np.mean(np.sum((P - np.array([path(t - lag) for t in T])) ** 2, 1)))
                  for lag in np.arange(0, 0.15, 0.005))
        # noise: 5 mm per axis = 8.7 mm per sample; the TCP stays within ~2x of it
        assert rms < bound, (noise, rms)
