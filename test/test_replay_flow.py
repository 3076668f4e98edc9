"""The replay's end-to-end flow-control ledger (nodes/_flow.py): what was sent and not yet seen
downstream, confirmed by header stamp in publication order."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from subsea_imu_ros.conversions import Imu, Temperature, ns_to_stamp
from subsea_imu_ros.nodes._flow import InFlight, cdr_header_stamp_ns


def _imu_cdr(t_ns: int, frame: str = "imu_link") -> bytes:
    m = Imu()
    m.header.stamp = ns_to_stamp(t_ns)
    m.header.frame_id = frame
    return serialize_message(m)


@pytest.mark.parametrize("t_ns", [0, 1, 999_999_999, 1_765_000_000_123_456_789, 2**31 * 1_000_000_000 - 1])
def test_cdr_header_stamp_is_the_serialised_messages_stamp(t_ns):
    assert cdr_header_stamp_ns(_imu_cdr(t_ns)) == t_ns
    t = Temperature()
    t.header.stamp = ns_to_stamp(t_ns)
    assert cdr_header_stamp_ns(serialize_message(t)) == t_ns


def test_cdr_header_stamp_reads_big_endian_encapsulation():
    le = _imu_cdr(1_765_000_000_500_000_000)
    sec, nsec = 1_765_000_000, 500_000_000
    be = b"\x00\x00\x00\x00" + sec.to_bytes(4, "big") + nsec.to_bytes(4, "big") + le[12:]
    assert cdr_header_stamp_ns(be) == 1_765_000_000_500_000_000
    with pytest.raises(ValueError, match="no header stamp"):
        cdr_header_stamp_ns(le[:8])


def _ledger(stamps, temperature_every=0):
    f = InFlight()
    for i, t in enumerate(stamps):
        if temperature_every and i % temperature_every == 0:
            f.sent("temp", b"T%d" % i, None)
        f.sent("imu", b"I%d" % i, t)
    return f


def test_confirmation_in_order_empties_the_ledger_and_counts_each_message_once():
    f = _ledger(range(100, 110), temperature_every=3)
    assert (f.imu, len(f)) == (10, 14)
    for t in range(100, 110):
        assert f.confirm(t) == 1
    assert (f.imu, len(f), f.confirmed, f.skipped, f.unmatched) == (0, 0, 10, 0, 0)


def test_a_stamp_dropped_downstream_is_passed_over_by_the_next_one():
    f = _ledger([1, 2, 3, 4, 5])
    assert f.confirm(1) == 1
    assert f.confirm(4) == 3  # 2 and 3 never came out (e.g. NaN dropped by the calibration node)
    assert (f.imu, f.skipped) == (1, 2)
    assert [m.stamp_ns for m in f.pending()] == [5]


def test_duplicate_and_backward_stamps_are_confirmed_one_message_at_a_time():
    stamps = [10, 20, 20, 15, 30, 20]
    f = _ledger(stamps)
    for k, t in enumerate(stamps):
        assert f.confirm(t) == 1, k
        assert f.imu == len(stamps) - k - 1
    assert f.skipped == 0


def test_an_unknown_stamp_confirms_nothing():
    f = _ledger([1, 2, 3])
    assert f.confirm(99) == 0
    assert (f.imu, f.unmatched) == (3, 1)


def test_pending_is_what_to_send_again_oldest_first_with_the_temperature_between():
    f = _ledger([1, 2, 3, 4], temperature_every=2)  # T0 I1 I2 T2 I3 I4
    f.confirm(1)
    assert [(m.topic, m.stamp_ns) for m in f.pending()] == [("imu", 2), ("temp", None), ("imu", 3), ("imu", 4)]
    f.clear()
    assert (f.imu, len(f)) == (0, 0)


def test_a_long_stream_with_random_drops_keeps_exactly_the_unconfirmed_tail():
    rng = np.random.default_rng(4)
    stamps = np.cumsum(rng.integers(0, 3, 5000)).tolist()  # with duplicates
    f = _ledger(stamps, temperature_every=7)
    seen = [k for k in range(len(stamps) - 40) if rng.random() > 0.1]  # downstream drops ~10 %
    for k in seen:
        f.confirm(stamps[k])
    assert f.confirmed == seen[-1] + 1
    assert [m.stamp_ns for m in f.pending() if m.stamp_ns is not None] == stamps[seen[-1] + 1:]
