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
