"""The URDF: regenerated exactly, loads in both libraries, same kinematics in both."""

from __future__ import annotations

import math
import runpy

import numpy as np
import pinocchio as pin
import pybullet as p

from robot.model import ARM_JOINTS, FINGER_JOINTS, default_urdf

DATASHEET_LIMITS_DEG = [170, 120, 170, 120, 170, 120, 175]
DATASHEET_VEL_DEG_S = [85, 85, 100, 75, 130, 135, 135]


def test_committed_urdf_equals_generator_output():
    build = runpy.run_path(str(default_urdf().with_name("build_iiwa14.py")))["build"]
    assert default_urdf().read_text() == build()


def test_limits_are_the_datasheet_values(arm):
    np.testing.assert_allclose(np.degrees(arm.limits.q_max), DATASHEET_LIMITS_DEG, atol=1e-6)
    np.testing.assert_allclose(np.degrees(-arm.limits.q_min), DATASHEET_LIMITS_DEG, atol=1e-6)
    np.testing.assert_allclose(np.degrees(arm.limits.v_max), DATASHEET_VEL_DEG_S, atol=1e-6)


def test_link_offsets_match_datasheet(arm):
    """At q = 0 the axes A2, A4, A6 and the flange sit at 0.36, 0.78, 1.18, 1.306 m."""
    q0 = np.zeros(7)
    z = {name: arm.fk(q0, arm.frame_id(name)).translation[2] for name in arm.frame_names[1:]}
    assert math.isclose(z["iiwa_link_2"], 0.36, abs_tol=1e-12)
    assert math.isclose(z["iiwa_link_4"], 0.36 + 0.42, abs_tol=1e-12)
    assert math.isclose(z["iiwa_link_6"], 0.36 + 0.42 + 0.40, abs_tol=1e-12)
    assert math.isclose(z["tool0"], 0.36 + 0.42 + 0.40 + 0.126, abs_tol=1e-12)


def test_axes_are_z_y_z_minus_y_z_y_z(arm):
    """Each joint's axis, seen in its parent link at q = 0 (the datasheet's order)."""
    expected = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
    for i, axis in enumerate(expected):
        q = np.zeros(7)
        q[i] = 1e-6
        base = arm.fk(np.zeros(7), arm.frame_id(f"iiwa_link_{i + 1}"))
        moved = arm.fk(q, arm.frame_id(f"iiwa_link_{i + 1}"))
        omega = pin.log3(base.rotation.T @ moved.rotation) / 1e-6
        np.testing.assert_allclose(omega, axis, atol=1e-6)


def test_pinocchio_and_pybullet_fk_agree_on_every_link_over_1000_configs():
    """Same file, two libraries: every link frame agrees to 1e-6 m (and 1e-6 rad)."""
    full = pin.buildModelFromUrdf(str(default_urdf()))
    data = full.createData()
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(default_urdf()), useFixedBase=True, physicsClientId=cid)
        joints = {}
        links = {}
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, j, physicsClientId=cid)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        names = list(ARM_JOINTS) + list(FINGER_JOINTS)
        rng = np.random.default_rng(7)
        worst_p, worst_r = 0.0, 0.0
        for _ in range(1000):
            q = rng.uniform(full.lowerPositionLimit, full.upperPositionLimit)
            for name in names:
                # pinocchio orders q by joint tree order; look each joint's index up by name
                p.resetJointState(
                    body, joints[name], q[full.idx_qs[full.getJointId(name)]], physicsClientId=cid
                )
            pin.framesForwardKinematics(full, data, q)
            for link, j in links.items():
                ls = p.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=cid)
                oMf = data.oMf[full.getFrameId(link)]
                worst_p = max(worst_p, float(np.abs(np.array(ls[4]) - oMf.translation).max()))
                R_bullet = np.array(p.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
                worst_r = max(worst_r, float(np.linalg.norm(pin.log3(R_bullet.T @ oMf.rotation))))
        assert len(links) == 12
        assert worst_p < 1e-6, worst_p
        assert worst_r < 1e-6, worst_r
    finally:
        p.disconnect(physicsClientId=cid)


def test_world_loads_and_steps_without_nan(world, arm):
    world.reset_arm(arm.q_home(), 0.02)
    for _ in range(500):
        world.command(arm.q_home(), np.zeros(7), 0.02)
        world.step()
    q, dq = world.arm_state()
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
    np.testing.assert_allclose(q, arm.q_home(), atol=2e-3)
    for body in world.parts.values():
        pos, _ = world.body_pose(body)
        assert np.all(np.isfinite(pos)) and pos[2] > 0.0  # resting on the table
