"""The assembly state machine: policies and the reaction to every unusual event.

The cell is fed bridge messages as they would arrive from the top-view
perception; the expected decisions follow from the task (which step takes
which part) and the timing rules in robot/assembly/, not from recorded runs.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from bridge.messages import ASSEMBLY_TASK, AssemblyStep, HandState
from robot.assembly import TAKES, AssemblyCell, CellConfig, Job
from tests.robot.assembly.feed import deliver, hand, step


def test_takes_match_the_task():
    assert [ASSEMBLY_TASK[k] for k in sorted(TAKES)] == ["G1", "G2", "G1"]
    assert {TAKES[0][1], TAKES[1][1]} == {"right", "left"}  # right claw, left claw


def test_reactive_fetches_only_the_part_asked_for():
    cell = AssemblyCell(CellConfig(policy="reactive"))
    step(cell, 0.0, 0)
    job = cell.decide(0.0, robot_busy=False)
    assert job == Job("c1", "right", 0, 0)  # the operator waits for c1 from the start
    deliver(cell, job, 7.0)
    step(cell, 7.5, 0, "G1", progress=0.5)
    assert cell.decide(7.5, robot_busy=False) is None  # c2 is not asked for yet
    step(cell, 9.0, 1)  # G1 done: the operator now needs c2
    assert cell.decide(9.0, robot_busy=False) == Job("c2", "left", 1, 0)


def test_anticipative_fetches_the_next_part_while_the_operator_works():
    cell = AssemblyCell(CellConfig(policy="anticipative"))
    step(cell, 0.0, 0)
    job = cell.decide(0.0, robot_busy=False)
    deliver(cell, job, 7.0)
    step(cell, 7.5, 0, "G1", progress=0.3)
    # c2 is needed in about one step (2.5 s), less than a fetch: start now
    assert cell.decide(7.5, robot_busy=False) == Job("c2", "left", 1, 0)


def test_anticipative_is_just_in_time_for_a_slow_operator():
    cell = AssemblyCell(CellConfig(policy="anticipative", fetch_s=5.0, margin_s=1.0,
                                   start="latest"))
    t = 0.0
    for k in range(4):  # every step takes this operator 6 s; parts are there in time
        step(cell, t, k, ASSEMBLY_TASK[k])
        if k in TAKES:
            cell.placed[TAKES[k][1]] = Job(*TAKES[k], k, 0)
            cell.done_jobs.add((0, k))
        t += 6.0
    step(cell, t, 4)  # c3 (step 4) has not been fetched: needed now -> go
    cell.done_jobs.discard((0, 4))
    cell.placed["right"] = None
    job = cell.decide(t, robot_busy=False)
    assert job is not None and (job.step, job.cycle) == (4, 0)
    deliver(cell, job, t)  # there at once: the operator's step 4 takes its 6 s of work
    # the operator goes on at 6 s a step: 5 at t+6, 6 at t+12, 7 at t+18, cycle 1 at t+24
    starts = []
    for s in np.arange(t + 6.0, t + 24.0, 0.5):
        k = 5 + int((s - t - 6.0) // 6.0)
        step(cell, s, k, ASSEMBLY_TASK[k], progress=((s - t) % 6.0) / 6.0)  # at work
        if cell.decide(s, robot_busy=False) is not None:
            starts.append(s)
    assert starts, "c1 of the next cycle was never fetched"
    # c1 is needed at t+24, c2 at t+30; a fetch takes 7 s (measured), margin 1 s: c2's
    # latest start is t+22, so c1's is min(24 - 8, 22 - 7) = t+15 -- not earlier than
    # the plan needs, not later
    assert starts[0] == pytest.approx(t + 15.0, abs=0.6)


def test_low_confidence_step_is_not_acted_on():
    cell = AssemblyCell()
    step(cell, 0.0, 0)
    step(cell, 1.0, 1, "G1", conf=0.2)
    assert cell.step == 0 and cell.log.counts["low_confidence"] == 1


@pytest.mark.parametrize("event", ["out_of_order", "repeated", "no_take"])
def test_out_of_order_and_repeated_steps_keep_the_plan(event):
    cell = AssemblyCell()
    for k in range(3):
        step(cell, k * 0.3, k)
    step(cell, 1.0, 2, "G5", event=event)
    assert cell.step == 2 and cell.log.counts[event] == 1
    assert cell.decide(1.0, robot_busy=False).step == 4  # still the next take of the task


def test_skipped_step_moves_the_plan_on():
    cell = AssemblyCell()
    for k in range(3):
        step(cell, float(k), k)
    step(cell, 3.0, 4, "G4", event="skipped")
    assert cell.step == 4 and cell.log.counts["skipped"] == 1


def test_operator_away_stops_new_fetches_until_back():
    cell = AssemblyCell(CellConfig(away_s=1.5))
    step(cell, 0.0, 0)
    assert cell.decide(3.0, robot_busy=False) is None  # no hand for 3 s
    assert cell.log.counts["operator_away"] == 1 and cell.state == "paused"
    cell.on_hand(hand(3.2), 3.2)
    assert cell.decide(3.2, robot_busy=False) is not None


def test_operator_pause_is_logged_once():
    cell = AssemblyCell(CellConfig(pause_s=6.0))
    step(cell, 0.0, 2)
    for t in np.arange(0.0, 12.0, 0.1):
        cell.on_hand(hand(t), t)
        cell.decide(t, robot_busy=True)
    assert cell.log.counts["operator_paused"] == 1


def test_a_lost_part_is_fetched_again():
    cell = AssemblyCell()
    step(cell, 0.0, 0)
    job = cell.decide(0.0, robot_busy=False)
    cell.job_failed(job, 4.0, "grip_lost")
    cell.on_hand(hand(4.0), 4.0)
    assert cell.decide(4.0, robot_busy=False) == job
    assert cell.log.counts["grip_lost"] == 1


def test_policy_name_is_checked():
    with pytest.raises(ValueError, match="policy"):
        CellConfig(policy="eager")


def test_an_operator_standing_idle_gets_the_next_part_whatever_the_policy():
    """A recogniser that lost a step must not leave the operator waiting for ever."""
    cell = AssemblyCell(CellConfig(policy="reactive", wait_s=2.0))
    step(cell, 0.0, 0)
    job = cell.decide(0.0, robot_busy=False)
    deliver(cell, job, 5.0)
    for k in range(1, 4):  # the recogniser runs one step ahead: it thinks G2 (c2) is done
        step(cell, 5.0 + k * 0.1, k)
    cell.placed["left"] = None
    assert cell.decide(5.5, robot_busy=False) is None  # reactive: step 3 takes nothing
    for t in np.arange(5.5, 8.0, 0.1):
        cell.on_hand(hand(t), t)
    job = cell.decide(8.0, robot_busy=False)  # idle 2.7 s with the next take's slot empty
    assert job is not None and job.step == 4


def test_scenario_config_refuses_nonsense():
    from scenarios.assembly.scenario import AssemblyConfig

    with pytest.raises(ValueError, match="cycles"):
        AssemblyConfig(cycles=0)
    with pytest.raises(ValueError, match="policy"):
        AssemblyConfig(policy="eager")


def test_every_transition_and_event_is_published_over_zenoh():
    """A subscriber on another Zenoh session gets each CellState the cell emits, validated."""
    import time

    from bridge.inbox import Inbox
    from bridge.messages import CellState
    from bridge.transport import Node, TransportConfig, free_tcp_port

    port = free_tcp_port()
    got = []
    with Node("assembly", TransportConfig(listen=[f"tcp/127.0.0.1:{port}"], cell="asm")) as pub, \
            Node("viewer", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="asm")) as sub:
        sub.subscribe(sub.keys.cell_state, Inbox(CellState), lambda _k, m: got.append(m))
        pub.wait_for_subscriber(pub.keys.cell_state, 10.0)
        cell = AssemblyCell(CellConfig(policy="reactive"))
        cell.publish = lambda m: pub.publish(pub.keys.cell_state, m)
        step(cell, 0.0, 0)
        job = cell.decide(0.0, robot_busy=False)  # idle -> fetching
        deliver(cell, job, 7.0)  # fetching -> idle
        step(cell, 8.0, 3, "G4", event="out_of_order")  # an unusual event
        for _ in range(200):  # bounded: at most 2 s
            if len(got) >= len(cell.log.transitions) + len(cell.log.events):
                break
            time.sleep(0.01)
    assert [(m.previous, m.state, m.why) for m in got if not m.event] == \
        [(a, b, why) for _t, a, b, why in cell.log.transitions]
    assert [m.why for m in got if m.event] == [name for _t, name, _r in cell.log.events]
    assert any(m.event for m in got) and got[0].job == "c1->right" and got[0].state == "fetching"
    assert [m.seq for m in got] == list(range(1, len(got) + 1))


def test_anticipative_fetches_as_soon_as_the_arm_is_free_by_default():
    """start="asap": the next part is fetched at once, even with the take far ahead."""
    decided = {}
    for start in ("asap", "latest"):
        cell = AssemblyCell(CellConfig(policy="anticipative", step_s=20.0, start=start))
        cell.done_jobs |= {(0, 0), (0, 1)}  # c1 and c2 delivered and taken
        step(cell, 0.0, 2)  # joining; c3 (step 4) is needed in about 40 s
        decided[start] = cell.decide(0.0, robot_busy=False)
    assert decided["asap"] == Job("c3", "right", 4, 0)
    assert decided["latest"] is None  # just in time is much later
    with pytest.raises(ValueError, match="start"):
        CellConfig(start="whenever")


def test_the_cell_consumes_steps_and_hands_from_zenoh_as_it_would_directly():
    """A perception session publishes a task's HandStates and AssemblySteps (with the
    recogniser's event tags) and a few bad samples; the cell on another session, through
    CellLink, logs the same transitions and events and decides the same fetches as a cell
    fed the same messages directly; the bad samples are dropped and counted."""
    from bridge.messages import encode
    from bridge.transport import Node, TransportConfig, TransportError, free_tcp_port
    from robot.cell_link import CellLink

    frames = []  # (hands, step) per 15 Hz frame: the operator works through one cycle
    for i in range(200):
        t_ns = int(i / 15 * 1e9)
        k = min(i // 25, len(ASSEMBLY_TASK) - 1)
        ev = "step_done" if i % 25 == 0 and i > 0 else ""
        if i == 110:
            ev = "out_of_order"
        seen = i < 150 or i > 180  # the operator away for 2 s
        hands = [HandState(t_ns, i, s, seen, (0.9, 0.3 if s == "right" else -0.3, 0.35))
                 for s in ("left", "right")]
        frames.append((hands, AssemblyStep(t_ns, i, ASSEMBLY_TASK[k], k, 0.9,
                                           (i % 25) / 25, ev)))

    def decisions(cell, feed):
        out = []
        busy_until = -1.0
        for hands, msg in frames:
            feed(hands, msg)
            t = msg.stamp_ns * 1e-9
            job = cell.decide(t, robot_busy=t < busy_until)
            if job is not None:
                out.append((round(t, 3), job))
                busy_until = t + 3.0
            if busy_until <= t and cell.job is not None:
                cell.job_done(cell.job, t, 3.0)
        return out

    direct = AssemblyCell(CellConfig(policy="anticipative"))

    def feed_direct(hands, step):
        for h in hands:
            direct.on_hand(h, h.stamp_ns * 1e-9)
        direct.on_step(step, step.stamp_ns * 1e-9)

    want = decisions(direct, feed_direct)
    port = free_tcp_port()
    with Node("perception", TransportConfig(listen=[f"tcp/127.0.0.1:{port}"], cell="z")) as pub, \
            Node("cell", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="z")) as sub:
        cell = AssemblyCell(CellConfig(policy="anticipative"))
        link = CellLink(sub, cell)
        for key in link.keys:
            assert pub.wait_for_subscriber(key, 10.0)
        sent = [0]

        def feed_zenoh(hands, step):
            for h in hands:
                pub.publish(pub.keys.hand(h.side), h)
            pub.publish(pub.keys.assembly, step)
            sent[0] += 3
            if step.seq == 60:  # garbage, a wrong type and a stale repeat: dropped, counted
                pub.put_raw(pub.keys.assembly, b"{not json")
                pub.put_raw(pub.keys.assembly, encode(hands[0]))
                pub.publish(pub.keys.assembly, step)
            link.pump(expect=sent[0])

        got = decisions(cell, feed_zenoh)
        for _ in range(200):  # bounded: the three bad samples are counted within 2 s
            if sum(link.dropped.values()) >= 3:
                break
            time.sleep(0.01)
        with pytest.raises(TransportError, match="messages arrived"):
            link.pump(expect=sent[0] + 1, timeout_s=0.2)
    assert got == want and len(want) >= 3
    assert [e[1:] for e in cell.log.events] == [e[1:] for e in direct.log.events]
    assert {"out_of_order", "operator_away"} <= {e[1] for e in cell.log.events}
    assert [tr[1:] for tr in cell.log.transitions] == [tr[1:] for tr in direct.log.transitions]
    assert link.dropped == {"not_json": 1, "unexpected_type": 1, "stale_seq": 1}
