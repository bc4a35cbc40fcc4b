"""The controller node in lockstep: following, stale stop, fresh-palm resume, record -> replay."""

from __future__ import annotations

import time

import numpy as np
import pytest

from bridge.messages import HandState
from bridge.recording import Recorder, read_records, replay
from bridge.transport import Node, TransportConfig, free_tcp_port
from robot.node import AliveChange, ControllerNode

MS = 1_000_000
T0 = 1_000_000 * MS  # an arbitrary capture clock origin [ns]


def script() -> list[HandState]:
    """30 Hz HandStates: engage, a 10 cm move, fist, silence, fresh palm elsewhere, move."""
    msgs, seq, t = [], 0, T0

    def add(centre, posture="palm", dt_ms=33):
        nonlocal seq, t
        seq += 1
        t += dt_ms * MS
        msgs.append(HandState(t, seq, "right", True, tuple(centre), (0, 0, 0, 1.0), posture,
                              0.95, 0.95))

    h0 = np.array([1.6, 0.1, 0.45])  # across the table, 1 m from the arm: no proximity slow-down
    for _ in range(4):
        add(h0)
    for k in range(1, 31):  # 1 s, +10 cm in x at 0.1 m/s
        add(h0 + [0.1 * k / 30, 0, 0])
    for _ in range(15):
        add(h0 + [0.1, 0, 0])  # still: let the arm settle
    add(h0 + [0.1, 0, 0], "fist")
    add(h0 + [0.3, 0, 0], "palm", dt_ms=600)  # silence, then one palm far away: not enough
    for k in range(1, 40):
        add(h0 + [0.3, 0, -0.05 * min(k, 20) / 20])  # fresh palms, then 5 cm down
    return msgs


def tcp_path(node: ControllerNode) -> np.ndarray:
    return np.array([node.arm.fk(q[:7]).translation for q in node.trajectory])


def test_lockstep_follows_holds_on_fist_and_resumes_only_on_a_fresh_palm():
    node = ControllerNode(connect=False)
    msgs = script()
    node.run_lockstep(msgs, tail_s=1.0)
    path = tcp_path(node)
    t = np.arange(len(path)) * MS + msgs[0].stamp_ns
    start = path[0]
    # the follow phase ends at message 49 (seq 49): the TCP moved +10 cm in x
    i_settled = np.searchsorted(t, msgs[48].stamp_ns)
    np.testing.assert_allclose(path[i_settled] - start, [0.1, 0, 0], atol=2e-3)
    # after the fist, and across the silence and the single far palm, the arm does not move
    i_fist = np.searchsorted(t, msgs[49].stamp_ns)
    i_far = np.searchsorted(t, msgs[50].stamp_ns)
    i_reengage = np.searchsorted(t, msgs[52].stamp_ns)
    assert np.abs(path[i_fist + 300:i_reengage] - path[i_fist + 300]).max() < 1e-6
    assert np.linalg.norm(path[i_far] - path[i_fist]) < 0.01  # stopped within 1 cm of the fist
    # re-engaged on the third palm (msgs[52], hand already 5 mm down), relative to that hand
    # position: the arm goes the remaining 45 mm down, with no jump of +20 cm in x
    end = path[-1] - path[i_reengage]
    np.testing.assert_allclose(end, [0, 0, -0.045], atol=1e-3)
    statuses = [s for _, s, _ in node.status_log]
    # waiting, following, fist, following again, and stale only in the silent tail after the end
    assert statuses == ["hold", "ok", "hold", "ok", "stale_input"]
    assert node.policy.engage_count == 2


def test_silence_stops_with_stale_input_then_only_a_fresh_palm_resumes():
    node = ControllerNode(connect=False)
    msgs = script()[:20]  # engaged and moving, then perception goes silent
    node.run_lockstep(msgs, tail_s=1.0)
    t_last = msgs[-1].stamp_ns
    (t_stale, status, engaged), = [e for e in node.status_log if e[1] == "stale_input"]
    assert not engaged
    assert 150 * MS < t_stale - t_last <= 152 * MS
    dq = np.diff(np.array(node.trajectory)[:, :7], axis=0) / 1e-3
    i_stale = (t_stale - msgs[0].stamp_ns) // MS
    speed = np.linalg.norm(dq, axis=1)
    assert speed[i_stale - 5] > 0.01  # it was moving
    assert speed[-100:].max() < 1e-9  # and came to rest smoothly (Ruckig), still stale
    node.run_lockstep([AliveChange(False), AliveChange(True)], tail_s=0.0)
    assert not node.policy.engaged


def _tap(items, seen: list):
    for item in items:
        seen.append(item)
        yield item


def test_record_then_replay_drives_the_same_joint_trajectory():
    port = free_tcp_port()
    cell = "rr"
    msgs = script()
    rec_path = None
    with Node("perception", TransportConfig(listen=[f"tcp/127.0.0.1:{port}"], cell=cell)) as pub, \
            Node("controller", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell=cell)) as s:
        import tempfile

        rec_path = tempfile.mktemp(suffix=".mcap")
        recorder = Recorder(rec_path)
        live = ControllerNode(node=s)
        recorder.attach(s)  # one session: the recorder sees exactly what the controller sees
        key = pub.keys.hand("right")
        assert pub.wait_for_subscriber(key, 10.0)
        time.sleep(0.1)
        pub.put_raw(key, b'{"v": 1, "type": "HandState"}')  # invalid: dropped in both runs
        for m in msgs:
            pub.publish(key, m)
        seen_live: list = []
        live.run_lockstep(_tap(live.received(len(msgs), timeout_s=10.0), seen_live), tail_s=0.5)
        recorder.close()
    assert live.hand_inbox.dropped["missing_field"] == 1
    recs = list(read_records(rec_path))
    assert sum(r.schema == "HandState" for r in recs) == len(msgs)
    assert sum(r.schema == "" for r in recs) == 1

    port2 = free_tcp_port()
    with Node("replay", TransportConfig(listen=[f"tcp/127.0.0.1:{port2}"], cell=cell)) as rp, \
            ControllerNode(transport=TransportConfig(connect=[f"tcp/127.0.0.1:{port2}"],
                                                     cell=cell)) as again:
        assert rp.wait_for_subscriber(rp.keys.hand("right"), 10.0)
        time.sleep(0.1)
        counts = replay(rec_path, rp, rate=None)
        seen_again: list = []
        again.run_lockstep(_tap(again.received(len(msgs), timeout_s=10.0), seen_again), tail_s=0.5)
    assert counts["HandState"] == len(msgs) and counts["invalid"] == 1
    assert again.hand_inbox.dropped["missing_field"] == 1
    # the same inputs in the same order; a token appearing is a no-op for the controller,
    # and Zenoh may deliver it before or after the first sample
    effective = lambda seen: [x for x in seen if not (isinstance(x, AliveChange) and x.alive)]  # noqa: E731
    assert effective(seen_again) == effective(seen_live)
    a, b = np.array(live.trajectory), np.array(again.trajectory)
    assert a.shape == b.shape and a.shape[0] > 3000
    assert np.array_equal(a, b)  # bit for bit
    assert np.ptp(a[:, :7], axis=0).max() > 0.05  # and the arm did move


def test_a_hand_near_the_arm_slows_it_and_a_hand_on_it_stops_it():
    node = ControllerNode(connect=False)
    tcp = node.arm.fk(node.arm.q_home()).translation
    far = HandState(T0, 1, "left", True, tuple(tcp + [1.0, 0, 0]), (0, 0, 0, 1.0), "fist", 0.9, 0.9)
    node.run_lockstep([far], tail_s=0.05)
    assert node.controller.speed_scale == 1.0
    for i, d in enumerate((0.40, 0.20), start=2):  # [m] from the TCP, minus the arm's radius
        near = HandState(T0 + i * 100 * MS, i, "left", True, tuple(tcp + [d, 0, 0]),
                         (0, 0, 0, 1.0), "fist", 0.9, 0.9)
        node.run_lockstep([near], tail_s=0.05)
        expected = np.clip((d - 0.07 - 0.15) / (0.50 - 0.15), 0, 1)
        assert node.controller.speed_scale == pytest.approx(expected, abs=1e-6)
    assert node.controller.speed_scale == 0.0  # 0.20 - 0.07 < 0.15: standstill
    assert node.min_hand_distance_m == pytest.approx(0.13, abs=1e-6)


def test_pointing_beyond_the_workspace_is_clamped_and_bad_gesture_payloads_are_dropped():
    """A ray that meets the table far beyond reach moves the TCP to the nearest point of the
    workspace box; a NaN ray and an unnormalised one never reach the policy."""
    import json

    from bridge.messages import GestureState, encode
    from robot.safety import Workspace

    node = ControllerNode(connect=False)
    key = node.keys.gesture("right")
    d = np.array([-2.0, 0.5, -0.3])
    ray = ((1.8, 0.0, 0.6), tuple(d / np.linalg.norm(d)))  # meets z = 0 at x = -2.2, y = 1
    good = encode(GestureState(T0, 1, "right", "pointing", {"pointing": 0.9}, *ray))
    bad_nan = json.loads(good)
    bad_nan["seq"], bad_nan["ray_origin"] = 2, [float("nan"), 0.0, 0.6]
    bad_norm = json.loads(good)
    bad_norm["seq"], bad_norm["ray_direction"] = 3, [1.0, 1.0, 0.0]
    for payload in (json.dumps(bad_nan).encode(), json.dumps(bad_norm).encode()):
        assert node.gesture_inbox.offer(key, payload) is None
    assert sum(node.gesture_inbox.dropped.values()) == 2
    node.deliver(HandState(T0, 1, "right", True, (1.6, 0.1, 0.45), (0, 0, 0, 1.0), "fist", 0.95,
                           0.95), T0)  # the pointing hand is in view
    t = T0
    for seq in range(4, 14):  # more than the policy's point_frames
        msg = node.gesture_inbox.offer(key, encode(GestureState(
            t, seq, "right", "pointing", {"pointing": 0.9}, *ray)))
        node.deliver(msg, t)
        node.advance(t)
        t += 33 * MS
    assert len(node.moves) == 1
    _, action, reason, goal, clamped, _ok = node.moves[0]
    ws = Workspace()
    assert action == "move" and reason == "pointing" and clamped
    assert np.all(goal >= np.array(ws.lo) - 1e-9) and np.all(goal <= np.array(ws.hi) + 1e-9)
    assert goal[0] == pytest.approx(ws.lo[0]) and goal[1] == pytest.approx(ws.hi[1])
