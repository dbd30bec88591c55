# ruff: noqa: PT018
"""Recovering a robot a previous client left behind: MobileSim's session end, ARIA's dislodge.

docs/protocol.md §2.3 step 2 and §7.15: a SIP in reply to a SYNC → CLOSE int 1; MobileSim
then ends the TCP session, so the client reopens the link and resyncs. No reply twice over
serial → CLOSE int 1 at every baud; more than 3 misses → OPEN int 1.
"""

from __future__ import annotations

import pytest

from firmware_mock import Faults, MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.errors import SyncError
from p2dx.robot import Robot
from p2dx.transport import open_transport
from tests.robot.conftest import RecordingLink
from tests.robot.helpers import (
    CLOSE1,
    CONFIG1,
    HOSTBAUD2,
    OPEN1,
    PREAMBLE,
    SHUTDOWN,
    SYNC0,
    SYNC1,
    SYNC2,
    SessionLink,
    packets,
)


def _left_open_mobilesim():
    bot = MockRobot(profile="mobilesim")
    bot.receive(SYNC0 + SYNC1 + SYNC2 + OPEN1)  # a previous client opened it and vanished
    bot.advance_to(0.5)
    bot.read_output()
    assert bot.is_open
    return SimClock(bot.now), bot


@pytest.mark.parametrize("preamble", [False, True])
def test_mobilesim_close_ends_session_client_reopens_and_resyncs(preamble):
    clock, bot = _left_open_mobilesim()
    first = SessionLink(bot, clock, fresh=False)  # the connection that streams SIPs
    links = []

    def reopen():
        lk = SessionLink(bot, clock)
        links.append(lk)
        return lk

    with Robot.connect(first, clock=clock, reopen=reopen, preamble=preamble) as r:
        assert r.handshake_result.recovered == 1
        assert len(links) == 1, "exactly one new session after the CLOSE"
        assert first.ended and first.closed  # the old session died on our CLOSE
        assert bytes(first.sent).endswith(CLOSE1)
        assert CLOSE1 in bytes(first.sent) and OPEN1 not in bytes(first.sent)
        # the new session: a clean handshake from SYNC0, each step once
        assert packets(links[0].sent)[:5] == [SYNC0, SYNC1, SYNC2, OPEN1, CONFIG1]
        assert bot.is_open and not bot.session_ended
        st = r.wait_sip(1.0)
        assert st is not None and r.connected
        r.enable_motors()
        for _ in range(10):
            r.set_velocity(0.2, 0.0)
            r.wait_sip(1.0)
        assert bot.wheel_speeds[0] > 0.15
    assert bytes(links[0].sent).endswith(SHUTDOWN)
    assert bot.session_ended and not bot.is_open and bot.wheel_speeds == (0.0, 0.0)


def test_mobilesim_close_without_reopen_says_what_happened():
    clock, bot = _left_open_mobilesim()
    with pytest.raises(SyncError) as ei:
        Robot.connect(SessionLink(bot, clock, fresh=False), clock=clock, preamble=False)
    assert "closed the link on CLOSE" in str(ei.value) and "MobileSim" in str(ei.value)
    assert not bot.is_open  # our CLOSE still closed it


def test_link_closed_without_our_close_is_an_error_not_a_reopen():
    clock = SimClock()
    bot = MockRobot(profile="mobilesim")
    link = SessionLink(bot, clock)
    link.ended = True  # the peer went away before anything was sent
    opened = []
    with pytest.raises(SyncError, match="link closed by the other end during SYNC0"):
        Robot.connect(link, clock=clock, preamble=False, reopen=lambda: opened.append(1))
    assert opened == []


@pytest.mark.tcp
def test_tcp_mobilesim_left_open_socket_is_reopened(tcp_mock):
    url, bot = tcp_mock("mobilesim")
    stale = open_transport(url)  # a connection left open by a previous client, in-process
    stale.write(SYNC0 + SYNC1 + SYNC2 + OPEN1)
    got = bytearray()
    for _ in range(100):
        got += stale.read(4096, 0.05)
        if bot.is_open and len(got) > 200:
            break
    assert bot.is_open
    reopened = []

    def reopen():
        t = open_transport(url)
        reopened.append(t)
        return t

    with Robot.connect(stale, reopen=reopen) as r:
        assert r.handshake_result.recovered == 1 and len(reopened) == 1
        r.wait_sip(1.0)
        assert bot.is_open
    names = [c.name for c in bot.commands]
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"]


# ----------------------------------------------------------------------------- dislodge
class BaudLog(RecordingLink):
    """Records every set_baud() and whether the mock was open right after it."""

    def __init__(self, inner, bot) -> None:
        super().__init__(inner)
        self.bot = bot
        self.bauds: list[tuple[int, bool]] = []

    def set_baud(self, baud):
        super().set_baud(baud)
        self.bauds.append((baud, self.bot.is_open))


def _left_open_at_38400():
    """A previous client HOSTBAUD'd the robot to 38400 and left it open (SIPs at 38400)."""
    clock = SimClock()
    bot = MockRobot(profile="p2os")
    bot.receive(SYNC0 + SYNC1 + SYNC2 + OPEN1 + HOSTBAUD2)
    bot.advance_to(0.5)
    bot.read_output()
    assert bot.is_open and bot.baud == 38400
    return clock, bot


def test_dislodge_closes_a_robot_left_open_at_another_baud_then_sweep_connects():
    clock, bot = _left_open_at_38400()
    link = BaudLog(SimLink(bot, clock), bot)
    with Robot.connect(link, clock=clock, sync_timeout_s=0.3, baud_sweep=True) as r:
        # the dislodge: CLOSE at 9600, 38400, 115200, 19200, 57600, back to 9600 ...
        seq = [b for b, _ in link.bauds[:6]]
        assert seq == [9600, 38400, 115200, 19200, 57600, 9600]
        # ... the CLOSE at 38400 closed it (open before the 38400 CLOSE, closed after)
        assert link.bauds[0][1] and not link.bauds[2][1]
        closes = [c for c in bot.commands if c.name == "CLOSE" and c.value == 1]
        assert len(closes) == 1  # (a bare SYNC2 is logged as CLOSE too: same number)
        # so the sweep's SYNC0 at 38400 got an echo, not a SIP: no "left open" recovery needed
        assert r.handshake_result.recovered == 0 and r.baud == 38400
        r.wait_sip(1.0)
    sent = packets(link.sent)
    i = sent.index(CLOSE1)
    assert sent[:i] == [SYNC0, SYNC0] and sent[i : i + 5] == [CLOSE1] * 5
    assert bot.state == "wait"


def test_dislodge_stops_a_robot_left_driving_even_when_connect_fails():
    clock, bot = _left_open_at_38400()
    link = BaudLog(SimLink(bot, clock), bot)
    with pytest.raises(SyncError) as ei:
        Robot.connect(link, clock=clock, sync_timeout_s=0.3, tries=3)
    msg = str(ei.value)
    assert ei.value.stage == "SYNC0" and "at 9600 baud after 3 tries" in msg
    assert "CLOSE was sent at 9600, 38400" in msg and "baud_sweep" in msg
    assert not bot.is_open  # the robot a crashed client left open is closed after all
    assert link.baud == 9600  # back at the starting baud


def test_dislodge_can_be_disabled():
    clock = SimClock()
    bot = MockRobot(profile="p2os", baud=38400)
    link = BaudLog(SimLink(bot, clock), bot)
    with pytest.raises(SyncError):
        Robot.connect(link, clock=clock, sync_timeout_s=0.2, tries=5, dislodge=False)
    assert link.bauds == [] and packets(link.sent)[-1] == CLOSE1  # only the failure's CLOSE
    assert packets(link.sent)[:5] == [SYNC0] * 5


def test_no_baud_changes_on_tcp_but_open_dislodge_still_sent():
    clock = SimClock()
    bot = MockRobot(profile="mobilesim")
    bot.faults = Faults(hook=lambda d, t, data: None if d == "c2r" else data)  # deaf robot
    link = SessionLink(bot, clock)
    with pytest.raises(SyncError, match="no answer to SYNC0 on mobilesim-session"):
        Robot.connect(link, clock=clock, sync_timeout_s=0.2, tries=6)
    assert link.bauds == []
    # misses 4 and 5 are each followed by OPEN; the 6th ends it; CLOSE on the way out
    assert packets(link.sent) == [SYNC0] * 4 + [OPEN1, SYNC0, OPEN1, SYNC0, CLOSE1]


def test_open_dislodges_a_robot_connected_but_not_open():
    """A robot that ignores SYNCs until it gets OPEN (the mock has no such state natively:
    a fault hook drops every client packet until OPEN int 1 arrives)."""
    clock = SimClock()
    bot = MockRobot(profile="p2os")
    seen = {"dislodged": False}

    def hook(direction, t, data):
        if direction != "c2r" or seen["dislodged"]:
            return data
        if data == OPEN1:
            seen["dislodged"] = True
            return data
        return None

    bot.faults = Faults(hook=hook)
    link = RecordingLink(SimLink(bot, clock))
    with Robot.connect(link, clock=clock, sync_timeout_s=0.3) as r:
        assert seen["dislodged"]
        assert r.handshake_result.recovered == 1  # OPEN made it stream SIPs; CLOSE; resync
        r.wait_sip(1.0)
        assert bot.is_open
    sent = bytes(link.sent)
    assert sent.startswith(PREAMBLE)
    pk = packets(sent)
    # two misses, CLOSE at 5 bauds, two more misses, OPEN (the 4th miss), then SYNC0 → SIP
    assert pk[:12] == [SYNC0, SYNC0] + [CLOSE1] * 5 + [SYNC0, SYNC0, OPEN1, SYNC0, CLOSE1]
    j = pk.index(SYNC1)
    assert pk[j - 1 : j + 4] == [SYNC0, SYNC1, SYNC2, OPEN1, CONFIG1]
