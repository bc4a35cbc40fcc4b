"""Fetches on the simulated arm: timed by the joints' limits, parts delivered, picked ahead."""

from __future__ import annotations

import numpy as np
import pytest

from robot.assembly import Job
from robot.cell_robot import CellRobot
from robot.handover import PathTiming
from robot.sim import SimConfig, SimWorld

NS = 1_000_000


class _Clock:
    def __init__(self, robot):
        self.robot, self.k = robot, 0

    def tick(self):
        out = self.robot.tick(self.k * NS)
        self.k += 1
        return out

    def until_done(self, limit_s=15.0):
        for _ in range(int(limit_s * 1000)):
            outcome, job = self.tick()
            if outcome:
                return outcome
        raise AssertionError("the fetch never ended")


@pytest.fixture()
def cell_robot():
    with SimWorld(SimConfig(parts=())) as w:
        yield CellRobot(w)


def test_a_move_is_as_long_as_the_slowest_of_its_limits():
    tm = PathTiming(accel_mps2=2.0, speed_mps=1.0, min_s=0.1, joint_speed=np.full(7, 1.0))
    a, b = np.zeros(3), np.array([0.3, 0.0, 0.0])
    # minimum jerk: peak speed 1.875 d / T, peak acceleration 5.77 d / T^2
    assert tm.move_s(a, b) == pytest.approx(max(np.sqrt(5.7735 * 0.3 / 2.0), 1.875 * 0.3 / 1.0))
    dq = np.zeros(7)
    dq[3] = 1.2  # the elbow turns 1.2 rad for this short TCP move
    assert tm.move_s(a, b, dq) == pytest.approx(1.875 * 1.2 / 1.0)


def test_fetches_deliver_parts_onto_the_trays_within_the_joint_limits(cell_robot):
    r = cell_robot
    clock = _Clock(r)
    for _ in range(1500):
        clock.tick()
    for i, (comp, slot) in enumerate([("c1", "right"), ("c3", "right"), ("c2", "left")]):
        r.take(slot)  # the operator took the last one
        r.start(Job(comp, slot, 0, i), clock.k * 1e-3)
        assert clock.until_done() == "done"
        body = r.slot_parts[slot]
        pos, _ = r.world.body_pose(body)  # where PyBullet has the part, not where we put it
        sx, sy, sz = r.geo.slots[slot]
        assert np.hypot(pos[0] - sx, pos[1] - sy) < 0.015 and pos[2] > sz
        while r.busy:
            clock.tick()
    dq = np.array(r.rec.dq)
    assert np.all(np.abs(dq) <= r.arm.limits.v_max * (1 + 1e-9))


def test_a_part_picked_ahead_waits_at_the_feeder_until_its_slot_is_free(cell_robot):
    r = cell_robot
    clock = _Clock(r)
    r.stage("c3", "right")  # the slot still holds the part of the take before
    r.start(Job("c1", "right", 0, 1), 0.0)
    held = 0
    for _ in range(12000):
        outcome, _ = clock.tick()
        assert outcome != "grip_lost"
        if r.phase == "hold":
            held += 1
            tcp = r.world.link_pose("tcp")[0]
            sx, sy, _ = r.geo.slots["right"]
            assert np.hypot(tcp[0] - sx, tcp[1] - sy) > 0.25  # room for the operator's hand
    assert held > 5000 and r.job is not None  # still holding, the part in the gripper
    part = r.part
    assert r.world.body_pose(part)[0][2] > r.geo.feeder_z + 0.05  # lifted, not on the shelf
    r.take("right")  # the operator takes the old part
    assert clock.until_done() == "done"
    assert r.slot_parts["right"] == part
