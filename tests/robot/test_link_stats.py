"""``LinkStats.as_dict`` is ``dataclasses.asdict`` of the counters (the same keys in the same
order, the same values), and ``Robot.stats()`` hands out a snapshot, not the live counters."""

from __future__ import annotations

import dataclasses

from firmware_mock import MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.robot import Robot
from p2dx.session import LinkStats


def test_as_dict_is_asdict_field_for_field():
    st = LinkStats()
    for k, f in enumerate(dataclasses.fields(LinkStats)):
        setattr(st, f.name, k + 0.5 if f.type == "float" else k + 1)
    got, want = st.as_dict(), dataclasses.asdict(st)
    assert list(got.items()) == list(want.items())
    assert len(got) == len(dataclasses.fields(LinkStats)) > 15


def test_stats_is_a_snapshot_of_the_counters():
    mock = MockRobot("paper")
    clock = SimClock(mock.now)
    robot = Robot.connect(SimLink(mock, clock), clock=clock)
    try:
        robot.wait_sip()
        a = robot.stats()
        a.sips = -1  # a caller's change stays in its copy
        robot.wait_sip()
        b = robot.stats()
        assert b.sips >= 2
        assert b.bytes_in > 0
        assert b is not robot.stats_total
        assert b.as_dict() == robot.stats().as_dict()
    finally:
        robot.close()


def test_the_link_use_rate_counts_the_bytes_of_the_last_second():
    from p2dx.session import _Rate

    r = _Rate(1.0)
    for t, n in ((0.0, 50), (0.1, 0), (0.4, 30), (0.9, 0), (1.2, 20), (1.3, 0)):
        r.add(t, n)
    assert r.rate(1.3) == 50.0  # 30 + 20: the bytes at 0.0 left the window at 1.0
    assert r.rate(1.45) == 20.0
    assert r.rate(2.3) == 0.0
    r.add(2.4, 0)
    r.add(2.5, 7)
    assert r.rate(2.5) == 7.0
