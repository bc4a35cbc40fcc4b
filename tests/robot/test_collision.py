"""Link collisions: coal's distances against Bullet's, the damper and the brake in the
controller, far moves, and the pairs the SRDF leaves out."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pinocchio as pin
import pytest

from robot.braking import brake_duration, brake_path
from robot.collision import TABLE, CollisionConfig, CollisionModel
from robot.controller import Controller, ControllerConfig
from robot.safety import Status
from robot.trajectory import JointTrajectory, TrajectoryLimits
from tests.robot.bullet_clearance import BulletClearance

DT_NS = 1_000_000
ON = ControllerConfig(collision=CollisionConfig(enabled=True))


@pytest.fixture(scope="module")
def cmodel(arm):
    return CollisionModel(arm)


@pytest.fixture(scope="module")
def bullet(arm, cmodel):
    b = BulletClearance(str(arm.urdf_path), cmodel.pairs, (TABLE,))
    yield b
    b.close()


def _quat(T: pin.SE3) -> np.ndarray:
    return pin.Quaternion(T.rotation).coeffs()


def test_distances_agree_with_bullets_closest_points(arm, cmodel):
    """Another library on the same URDF: within 2.5 mm (Bullet keeps 1 mm margins)."""
    rng = np.random.default_rng(3)
    diffs = []
    for _ in range(60):
        q = arm.random_q(rng)
        d = cmodel.distances(q)
        diffs += [(k, q, d[k]) for k in np.flatnonzero(d < 0.2)]
    assert len(diffs) > 100
    errs = []
    for k, q, dk in diffs[:300]:
        one = BulletClearance(str(arm.urdf_path), [cmodel.pairs[k]], (TABLE,))
        try:
            db, _ = one.clearance(q, within=0.5)
        finally:
            one.close()
        errs.append(dk - db)
    errs = np.abs(errs)
    assert np.percentile(errs, 50) < 2.5e-3 and errs.max() < 4e-3, np.percentile(errs, [50, 100])


def test_gradients_match_finite_differences(arm, cmodel):
    rng = np.random.default_rng(4)
    probe = CollisionModel.Probe(cmodel)
    errs = []
    for _ in range(20):
        q = arm.random_q(rng, 0.1)
        d = probe.distances(q)
        probe.jacobians()
        for k in np.flatnonzero((d > 0.01) & (d < 0.3))[:6]:
            g = probe.gradient(int(k))
            fd = np.array([(cmodel.distances(q + h)[k] - cmodel.distances(q - h)[k]) / 2e-6
                           for h in np.eye(7) * 1e-6])
            errs.append(np.abs(g - fd).max() / max(np.abs(fd).max(), 1e-3))
    # a witness point may jump along a cylinder's flat face: a few pairs differ
    assert np.median(errs) < 1e-3 and np.mean(np.array(errs) < 0.01) > 0.9


def test_levers_bound_how_fast_a_joint_change_moves_a_pair(arm, cmodel):
    rng = np.random.default_rng(5)
    for _ in range(300):
        q = arm.random_q(rng)
        dq = rng.normal(size=7) * 0.05
        change = np.abs(cmodel.distances(q + dq) - cmodel.distances(q))
        assert (change <= cmodel.lever @ np.abs(dq) + 1e-9).all()


def test_the_pairs_left_out_touch_at_their_joint_or_never_change(arm, cmodel):
    """Adjacent links overlap at their joint; the 'Never' pairs keep one distance."""
    kept = set(cmodel.pairs)
    assert ("iiwa_link_2", "table") in kept and ("iiwa_link_0", "gripper_palm") in kept
    assert ("iiwa_link_3", "iiwa_link_4") not in kept and ("iiwa_link_6", "gripper_palm") not in kept
    full = CollisionModel(arm, srdf=_empty_srdf())
    rng = np.random.default_rng(6)
    D = np.array([full.distances(arm.random_q(rng)) for _ in range(200)])
    for name_a, name_b in [("iiwa_link_6", "gripper_palm"), ("iiwa_link_6", "finger_left")]:
        k = full.pairs.index((name_a, name_b))
        assert D[:, k].std() < 1e-6
    for i in range(7):
        k = full.pairs.index((f"iiwa_link_{i}", f"iiwa_link_{i + 1}"))
        assert (D[:, k] <= 1e-9).all()


def _empty_srdf():
    import tempfile
    from pathlib import Path
    path = Path(tempfile.mkdtemp()) / "none.srdf"
    path.write_text('<?xml version="1.0"?><robot name="iiwa14"></robot>')
    return path


def test_the_braking_path_is_ruckigs():
    """robot.braking's closed-form path against Ruckig braking each axis on its own."""
    lim = TrajectoryLimits.for_arm(np.full(7, 2.0), 8.0, 80.0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        tr = JointTrajectory(lim, 1e-3, np.zeros(8))
        goal = rng.uniform(-2, 2, 8)
        for k in range(int(rng.integers(50, 400))):
            tr.update(goal * min(1, k / 300), np.zeros(8))
        p, v, a = tr.position, tr.velocity, tr.acceleration
        a_max, j_max = np.asarray(lim.a_max, float), np.asarray(lim.j_max, float)
        tr.stop()
        path = [p]
        while not tr.at_rest() and len(path) < 3000:
            path.append(tr.update().position)
        path = np.array(path)
        # the closed form at Ruckig's own ticks
        out = np.empty((len(path) - 1, 8))
        T = max(brake_duration(v[i], a[i], a_max[i], j_max[i]) for i in range(8))
        brake_path(p, v, a, a_max, j_max, np.arange(1, len(path)) * 1e-3 / T, out)
        assert np.abs(path[1:] - out).max() < 1e-9


def _servo(ctl, T, k0, n, bullet=None, every=5):
    seen, worst = Counter(), np.inf
    for k in range(k0, k0 + n):
        ctl.set_target(T.translation, _quat(T), k * DT_NS)
        tick = ctl.step(k * DT_NS)
        seen[tick.status] += 1
        if bullet is not None and k % every == 0:
            worst = min(worst, bullet.clearance(tick.q)[0])
    return tick, seen, worst


def test_a_tcp_pointed_along_the_table_stops_the_arm_before_contact_and_it_moves_away(arm, bullet):
    """The target would put the wrist through the table: the arm stops short (Bullet's
    clearance stays >= 0), says `collision`, and goes back home when told to."""
    ctl = Controller(arm, arm.q_home(), ON)
    low = pin.SE3(pin.utils.rpyToMatrix(0, np.pi / 2, 0), np.array([0.6, 0.0, 0.03]))
    tick, seen, worst = _servo(ctl, low, 0, 4000, bullet)
    assert seen[Status.COLLISION] > 0
    assert worst >= 0.0, worst
    home = arm.fk(arm.q_home())
    tick, seen, _ = _servo(ctl, home, 4000, 4000)
    assert np.linalg.norm(arm.fk(tick.q).translation - home.translation) < 1e-3
    assert tick.status is Status.OK


def test_a_far_move_through_the_table_is_refused(arm, cmodel):
    ctl = Controller(arm, arm.q_home(), ON)
    # a configuration on the far side of a path that sweeps the wrist through the table
    q_goal = np.array(arm.q_home())
    q_goal[1], q_goal[3] = np.radians(110), np.radians(-20)
    assert cmodel.distances(q_goal).min() < 0
    line = [cmodel.distances(arm.q_home() + s * (q_goal - arm.q_home())).min() for s in (0.5, 1.0)]
    assert min(line) < 0
    assert not ctl.move_to(arm.fk(q_goal))
    assert any(k.startswith("move:collision") for k in ctl.rejected)
