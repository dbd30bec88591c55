"""Connection options: one frozen dataclass, given whole or field by field."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, replace

import pytest

from firmware_mock import MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.connect_options import OPTION_NAMES, ConnectOptions
from p2dx.robot import Robot


def _sim():
    bot = MockRobot(profile="p2os")
    clock = SimClock(bot.now)
    return bot, clock, SimLink(bot, clock)


def test_an_unknown_option_is_refused_before_a_byte_is_sent():
    bot, clock, link = _sim()
    with pytest.raises(TypeError, match="dead_man"):
        Robot.connect(link, clock=clock, dead_man=0.5)
    assert not bot.commands  # nothing reached the robot


def test_options_object_and_overrides_combine():
    bot, clock, link = _sim()
    base = ConnectOptions(deadman_s=None, link_timeout_s=3.0)
    with Robot.connect(link, clock=clock, options=base, deadman_s=0.2) as r:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        r.spin(1.0)  # no further set_velocity: the overriding dead-man (0.2 s) stops it
        assert r.stats().deadman_stops == 1
    assert base.deadman_s is None  # the caller's options are left as they were


def test_options_are_frozen_and_name_every_connect_keyword():
    o = ConnectOptions()
    with pytest.raises(FrozenInstanceError):
        o.deadman_s = 1.0  # type: ignore[misc]
    assert replace(o, vel2=True).vel2
    assert {"deadman_s", "reconnect", "transport_options", "handle_sigterm"} <= OPTION_NAMES
    assert o.handshake_kwargs("p3dx")["model"] == "p3dx"
