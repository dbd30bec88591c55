"""A mobilesim CLOSE ends the session and the in-process link with it (as MobileSim's socket
does); a P2OS robot behind a serial line stays connected. Raw bytes from the protocol doc."""

from __future__ import annotations

import pytest

from firmware_mock import MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.errors import LinkClosed

SYNC0 = bytes.fromhex("FAFB03000000")
SYNC1 = bytes.fromhex("FAFB03010001")
SYNC2 = bytes.fromhex("FAFB03020002")
OPEN1 = bytes.fromhex("FAFB06013B0100023B")
CLOSE1 = bytes.fromhex("FAFB06023B0100033B")


def _drain(link: SimLink, seconds: float) -> bytes:
    out = b""
    end = link.clock.now() + seconds
    while link.clock.now() < end:
        out += link.read(4096, 0.05)
    return out


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_close_ends_the_link_only_for_mobilesim(profile):
    clock = SimClock()
    bot = MockRobot(profile=profile)
    link = SimLink(bot, clock)
    link.write(SYNC0 + SYNC1 + SYNC2 + OPEN1)
    assert b"\xfa\xfb" in _drain(link, 0.5)
    assert bot.is_open
    link.write(CLOSE1)
    if profile == "mobilesim":
        with pytest.raises(LinkClosed):
            _drain(link, 0.5)
        # a new link is a new session: it answers SYNC0 with the echo again
        again = SimLink(bot, clock)
        again.write(SYNC0)
        assert _drain(again, 0.3).startswith(SYNC0)
    else:
        _drain(link, 0.3)  # still connected: reads time out quietly
        link.write(SYNC0)
        assert SYNC0 in _drain(link, 0.3)
    assert not bot.is_open
