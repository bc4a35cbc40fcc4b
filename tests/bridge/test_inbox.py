"""The receiver's own checks behind the wire's: stamps from the future, replays and seq
jumps are dropped and counted by reason, and a genuine publisher is not locked out."""

from __future__ import annotations

from bridge.codec import encode
from bridge.inbox import Inbox
from bridge.messages import HandState

KEY = "gesturearm/t/perception/hand/right"
NOW = 1_800_000_000 * 10**9  # the receiving host's clock [ns]


def _hand(seq: int, stamp_ns: int) -> bytes:
    return encode(HandState(stamp_ns, seq, "right", True, (0.5, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), "palm",
                            0.9, 0.9))


def test_a_stamp_more_than_a_second_ahead_is_dropped():
    inbox = Inbox(HandState, clock=lambda: NOW)
    assert inbox.offer(KEY, _hand(1, NOW + 900_000_000)) is not None  # 0.9 s ahead: clocks differ
    assert inbox.offer(KEY, _hand(2, NOW + 1_100_000_000)) is None
    assert inbox.offer(KEY, _hand(3, NOW + 10**12)) is None
    assert inbox.dropped == {"future_stamp": 2} and inbox.accepted == 1


def test_a_replayed_sample_is_dropped_as_stale():
    inbox = Inbox(HandState, clock=lambda: NOW)
    first, second = _hand(1, NOW - 10**8), _hand(2, NOW - 6 * 10**7)
    assert inbox.offer(KEY, first) and inbox.offer(KEY, second)
    for payload in (first, second, first):  # recorded and sent again
        assert inbox.offer(KEY, payload) is None
    assert inbox.dropped == {"stale_seq": 3}


def test_a_forged_seq_jump_is_dropped_and_the_publisher_goes_on():
    inbox = Inbox(HandState, clock=lambda: NOW)
    for seq in range(1, 11):
        assert inbox.offer(KEY, _hand(seq, NOW - 10**9 + seq * 33_000_000))
    assert inbox.offer(KEY, _hand(5_000_000, NOW - 10**8)) is None  # a forged one far ahead
    assert inbox.offer(KEY, _hand(11, NOW - 5 * 10**7)) is not None  # the real publisher: taken
    assert inbox.dropped == {"seq_jump": 1}


def test_a_publisher_that_lost_many_samples_is_taken_again_on_the_third_in_a_row():
    inbox = Inbox(HandState, clock=lambda: NOW)
    assert inbox.offer(KEY, _hand(1, NOW - 10**10))
    got = [inbox.offer(KEY, _hand(2001 + k, NOW - 10**9 + k)) is not None for k in range(5)]
    assert got == [False, False, True, True, True]
    assert inbox.dropped == {"seq_jump": 2}


def test_a_lockstep_clock_of_its_own_can_turn_the_future_check_off():
    inbox = Inbox(HandState, max_future_s=None, clock=lambda: 0)
    assert inbox.offer(KEY, _hand(1, NOW))
