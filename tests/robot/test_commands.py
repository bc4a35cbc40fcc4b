"""An operator's commands in lockstep: a stop during an engaged follow brings the arm to rest
(measured in PyBullet), holds it there whatever the hand does, and only resume + a fresh
engaging palm lets it follow again."""

from __future__ import annotations

import numpy as np

from bridge.messages import HandState, RobotCommand
from robot.node import ControllerNode

MS = 1_000_000
T0 = 1_000_000 * MS
H0 = np.array([1.6, 0.1, 0.45])  # 1 m from the arm: no proximity slow-down


class Script:
    """30 Hz HandStates and commands, in order."""

    def __init__(self):
        self.items: list = []
        self.seq, self.t = 0, T0

    def palm(self, centre, n: int = 1, step=(0.0, 0.0, 0.0)):
        for _ in range(n):
            self.seq += 1
            self.t += 33 * MS
            centre = np.asarray(centre, float) + step
            self.items.append(HandState(self.t, self.seq, "right", True, tuple(centre), (0, 0, 0, 1.0),
                                        "palm", 0.95, 0.95))
        return centre

    def command(self, what: str):
        self.items.append(RobotCommand(self.t, self.seq, what, "test"))
        return self.t


def _run(script: Script):
    node = ControllerNode(connect=False)
    node.run_lockstep(script.items, tail_s=1.0)
    t = np.array([r.t_ns for r in node.ticks_log])
    dq = np.abs(np.array([r.dq for r in node.ticks_log])).max(axis=1)
    tcp = np.array([node.arm.fk(q[:7]).translation for q in node.trajectory])
    return node, t, dq, tcp


def test_stop_during_a_follow_comes_to_rest_and_stays_until_resume_and_a_fresh_palm():
    s = Script()
    c = s.palm(H0, 4)  # engage
    c = s.palm(c, 15, step=(0.004, 0.0, 0.0))  # follow at 0.12 m/s
    t_stop = s.command("stop")
    c = s.palm(c, 30, step=(0.004, 0.0, 0.0))  # the hand goes on moving: ignored
    s.command("home")  # refused while stopped
    c = s.palm(c, 10)
    t_resume = s.command("resume")
    c = s.palm(c, 1)  # resume alone does not move it
    t_fresh = s.t
    c = s.palm(c, 20, step=(0.0, 0.0, -0.002))  # fresh palms, then 4 cm down
    s.palm(c, 15)  # held still: the arm catches up before the silence stops it
    node, t, dq, tcp = _run(s)
    after = t >= t_stop
    moving = dq > 1e-3  # [rad/s]
    i_stop = np.argmax(after)
    i_rest = i_stop + np.argmax(~moving[i_stop:])
    assert moving[i_stop - 1]  # it was following when the stop came
    assert 0 < (t[i_rest] - t_stop) / 1e6 < 500  # at rest in under half a second
    i_resume = np.searchsorted(t, t_resume)
    rest = tcp[i_rest:i_resume]
    assert np.abs(rest - rest[0]).max() < 1e-4  # [m] while the hand went 12 cm on, and 'home'
    assert node.policy.stopped is False and node.policy.engage_count == 2  # before and after
    # engaged again only on fresh palms after the resume, relative to the hand there
    i_fresh = np.searchsorted(t, t_fresh)
    assert np.abs(tcp[i_resume:i_fresh] - tcp[i_resume]).max() < 1e-4
    t_engage = [ts for ts, _s, engaged in node.status_log if engaged and ts > t_resume][0]
    hand = {m.stamp_ns: np.array(m.centre) for m in s.items if isinstance(m, HandState)}
    assert t_engage > t_fresh  # on the fresh palms, and it follows the hand from there on
    expected = node.policy.config.scale * (hand[max(hand)] - hand[t_engage])
    np.testing.assert_allclose(tcp[-1] - tcp[np.searchsorted(t, t_engage)], expected, atol=2e-3)
    assert expected[2] < -0.02
    assert [c[1] for c in node.commands_log] == ["stop", "home", "resume"]


def test_a_stop_halts_a_move_that_is_not_a_follow():
    s = Script()
    s.palm(H0, 2)  # not engaged
    s.command("home")
    s.palm(H0 + [0.0, 0.3, 0.0], 3)  # (a disengaged hand far away: nothing)
    t_stop = s.command("stop")
    s.palm(H0 + [0.0, 0.3, 0.0], 20)
    node, t, dq, tcp = _run(s)
    i_stop = np.searchsorted(t, t_stop)
    i_rest = i_stop + np.argmax(dq[i_stop:] <= 1e-3)
    assert (t[i_rest] - t_stop) / 1e6 < 500 and np.abs(tcp[i_rest:] - tcp[i_rest]).max() < 1e-4


def test_commands_from_several_senders_each_with_its_own_seq_are_all_taken():
    """The CLI numbers its commands by the clock, a plant's HMI (through MQTT) from 1: the
    controller takes each newer command, whoever sent it."""
    from bridge.codec import encode

    node = ControllerNode(connect=False)
    key = node.keys.robot_command
    import time

    t = time.time_ns() - 10 * 10**9  # recent stamps: the inbox refuses ones from the future
    sent = [RobotCommand(t, 1, "hold", "hmi"), RobotCommand(t + 10**9, t // 1000, "stop", "cli"),
            RobotCommand(t + 2 * 10**9, 2, "resume", "hmi"), RobotCommand(t + 3 * 10**9, 3, "home", "hmi")]
    got = [node.command_inbox.offer(key, encode(c)) for c in sent]
    assert got == sent and not node.command_inbox.dropped
