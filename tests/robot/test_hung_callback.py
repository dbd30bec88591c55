# ruff: noqa: PT018
"""A hung or crashing callback must never leave the robot driving (issue 4).

Real time, against the mock over a real pty and over ThreadLink. Everything is synchronised
on the mock's own state or the driver's counters, polled with bounded deadlines; the "hung"
callback blocks on an Event the test releases at the end.
"""

from __future__ import annotations

import logging
import threading
import time

import pytest

from firmware_mock import MockRobot, SimLink, ThreadLink
from p2dx.clock import SimClock
from p2dx.protocol.commands import Cmd, encode_command
from p2dx.robot import CLOSE_CALLBACK_WAIT_S, Robot
from tests.helpers import wait_for
from tests.robot.helpers import RVEL0, VEL0, GateLink

DEADMAN_S = 0.3
V = 0.25  # m/s driven by the callback
DECEL = 0.3  # m/s², the mock's default translational deceleration
QUEUE = 16  # Robot's default callback_queue (SIPs)
# dead-man period + the mock's braking time + slack for scheduling and the SIP cycle
STOP_BOUND_S = DEADMAN_S + V / DECEL + 0.6


def _connect(kind, pty_mock, **kw):
    if kind.startswith("pty"):
        path, bot = pty_mock(kind.split("-")[1])
        return Robot.connect(path, deadman_s=DEADMAN_S, **kw), bot
    bot = MockRobot(profile=kind.split("-")[1])
    return Robot.connect(ThreadLink(bot), deadman_s=DEADMAN_S, **kw), bot


def _assert_stopped_and_closed(bot):
    wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), V / DECEL + 1.0, "the wheels to stop")
    names = [c.name for c in bot.commands]
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"], names[-8:]
    assert [c.value for c in list(bot.commands)[-4:]] == [0, 0, 0, 1]
    assert not bot.is_open and not bot.motors_enabled


def _threads(r):
    return list(r.threads)


def _by_name(r, name):
    """The robot's background thread called ``name`` (p2dx-reader, -deadman, -callbacks)."""
    return next(t for t in r.threads if t.name == name)


class HungDriver:
    """An on_sip control callback: drives at V until the robot reports moving, then blocks
    (a deadlock in user code) until ``release``; afterwards it only records the SIPs."""

    def __init__(self, r):
        self.r = r
        self.blocked = threading.Event()
        self.release = threading.Event()
        self.t_last_cmd = 0.0
        self.after: list = []  # states delivered after the release
        self.all_seq: list[int] = []  # SIP counters, in delivery order

    def __call__(self, st):
        self.all_seq.append(st.seq)
        if self.blocked.is_set():
            self.after.append(st)
            return
        self.r.set_velocity(V, 0.0)
        self.t_last_cmd = time.monotonic()
        if st.v > 0.15:
            self.blocked.set()
            assert self.release.wait(60.0)  # "forever" (released by the test)


def _start_hung(r, bot):
    hung = HungDriver(r)
    kinds: list[str] = []
    r.on_event(lambda e: kinds.append(e.kind))
    r.enable_motors()
    r.on_sip(hung)
    assert hung.blocked.wait(10.0), "the callback never got the robot moving"
    assert bot.wheel_speeds[0] > 0.1 and bot.motors_enabled
    return hung, kinds


@pytest.mark.slow
@pytest.mark.pty
@pytest.mark.parametrize("kind", ["pty-p2os", "pty-mobilesim", "thread-mobilesim"])
def test_hung_on_sip_callback_deadman_stops_robot_link_stays_up(pty_mock, kind):
    r, bot = _connect(kind, pty_mock)
    hung = None
    try:
        hung, kinds = _start_hung(r, bot)
        n_block = r.stats().sips  # SIPs decoded when the callback blocked (or a few later)
        # 1. the dead-man stops the wheels although the callback thread is stuck
        left = hung.t_last_cmd + STOP_BOUND_S - time.monotonic()
        wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), max(0.0, left), "the dead-man stop")
        assert time.monotonic() - hung.t_last_cmd <= STOP_BOUND_S
        vel = [(c.name, c.value) for c in bot.commands if c.name in ("VEL", "RVEL")]
        assert vel[-2:] == [("VEL", 0), ("RVEL", 0)]
        assert bot.is_open and bot.motors_enabled  # stopped by the dead-man, not closed
        assert r.stats().deadman_stops == 1
        assert [e.kind for e in r.events].count("deadman") == 1

        # 2. the link stays up for longer than the firmware watchdog: SIPs decoded,
        #    keep-alive sent, wait_sip still serviced, nothing tripped
        n0 = r.stats().sips
        wait_for(lambda: r.stats().sips >= n0 + 25, 6.0, "25 more SIPs decoded (2.5 s)")
        assert r.wait_sip(1.0) is not None and r.connected
        assert bot.is_open
        assert bot.counters.watchdog_trips == 0 and bot.counters.watchdog_warnings == 0
        assert bot.wheel_speeds == (0.0, 0.0)
        s = r.stats()
        assert s.callback_stalls == 1 and "callback_stalled" in [e.kind for e in r.events]
        blocked_sips = s.sips - n_block
        # the callback queue is bounded: everything beyond it was dropped and counted
        assert s.callback_sips_dropped >= blocked_sips - QUEUE - 1 > 0
        assert not hung.after and not kinds  # on_event shares the (stuck) callback thread
        newest = r.state.t

        # 3. release: the backlog (at most QUEUE SIPs, newest kept) and the events arrive in
        #    order, then everything shuts down cleanly
        hung.release.set()
        wait_for(lambda: "callback_stalled" in kinds, 5.0, "the queued events")
        wait_for(lambda: len(hung.after) > QUEUE, 5.0, "the backlog and new SIPs")
        # in order, none twice (by SIP counter: two SIPs read in one chunk share a timestamp)
        assert hung.all_seq == sorted(set(hung.all_seq))
        assert newest - hung.after[0].t <= QUEUE * 0.1 + 0.3  # only the newest were kept
        assert kinds.index("deadman") < kinds.index("callback_stalled")
    finally:
        if hung is not None:
            hung.release.set()
        r.close()
    _assert_stopped_and_closed(bot)
    for t in _threads(r):
        t.join(5.0)
        assert not t.is_alive(), t.name
    assert kinds[-1] == "closed"


@pytest.mark.slow
def test_close_while_callback_hung_is_bounded_and_stops_robot():
    bot = MockRobot(profile="mobilesim")  # its watchdog only warns: nothing else would stop it
    r = Robot.connect(ThreadLink(bot), deadman_s=DEADMAN_S)
    hung, kinds = _start_hung(r, bot)
    try:
        n_block = r.stats().sips
        wait_for(lambda: r.stats().sips >= n_block + 3, 2.0, "SIPs queued behind the hang")
        t0 = time.monotonic()
        r.close()  # from another thread than the hung one
        assert time.monotonic() - t0 <= CLOSE_CALLBACK_WAIT_S + 1.0
        assert r.closed
        assert not _by_name(r, "p2dx-reader").is_alive()
        assert not _by_name(r, "p2dx-deadman").is_alive()
        _assert_stopped_and_closed(bot)
        assert _by_name(r, "p2dx-callbacks").is_alive()  # still inside the hung callback
        assert "closed" not in kinds
    finally:
        hung.release.set()
    _by_name(r, "p2dx-callbacks").join(5.0)
    assert not any(t.is_alive() for t in r.threads)
    assert kinds[-1] == "closed"  # pending events still delivered once it returned
    assert not hung.after  # pending SIPs were dropped at close, not delivered late
    assert r.stats().callback_sips_dropped >= 2  # the ones pending at close


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["threaded", "simclock"])
def test_raising_callbacks_are_logged_counted_and_never_kill_the_reader(mode, caplog):
    bot = MockRobot(profile="p2os")
    if mode == "threaded":
        r = Robot.connect(ThreadLink(bot), deadman_s=0.2)
    else:
        clock = SimClock()
        r = Robot.connect(SimLink(bot, clock), clock=clock, deadman_s=0.2)
    raised = {"sip": 0, "event": 0}
    good: list = []

    def bad_sip(st):
        raised["sip"] += 1
        raise ValueError("bug in on_sip")

    def bad_event(e):
        raised["event"] += 1
        raise RuntimeError(f"bug in on_event ({e.kind})")

    caplog.set_level(logging.ERROR, logger="p2dx.robot")
    with r:
        r.on_sip(bad_sip)
        r.on_sip(good.append)  # registered after the raising one: still called every time
        r.on_event(bad_event)
        r.enable_motors()
        r.set_velocity(0.1, 0.0)  # then nothing: the dead-man fires → an event to raise on
        for _ in range(15):
            r.wait_sip(1.0)
        if mode == "threaded":
            wait_for(lambda: raised["event"] >= 1 and len(good) >= 10, 5.0, "callbacks")
            alive = {t.name for t in r.threads if t.is_alive()}
            assert {"p2dx-reader", "p2dx-callbacks"} <= alive
        else:
            assert r.threads == ()  # single-threaded, as before
        assert r.stats().deadman_stops == 1
        assert r.connected and r.wait_sip(1.0) is not None
        assert raised["sip"] >= len(good) - 1 >= 9
    if mode == "threaded":
        assert not any(t.is_alive() for t in r.threads)
    # after close (callbacks drained): every exception counted once, including "closed"
    assert raised["event"] >= 2
    assert r.stats().callback_errors == raised["sip"] + raised["event"]
    assert raised["sip"] == len(good)
    msgs = [rec for rec in caplog.records if rec.name == "p2dx.robot" and rec.exc_info]
    assert sum("on_sip callback failed" in m.getMessage() for m in msgs) == raised["sip"]
    assert sum("on_event callback failed" in m.getMessage() for m in msgs) == raised["event"]
    assert bot.wheel_speeds == (0.0, 0.0) or mode == "threaded"
    assert not bot.is_open


@pytest.mark.slow
def test_deadman_timer_works_with_the_reader_stuck():
    """The safety timer enforces the dead-man on its own: here the reader thread is stuck in
    a transport read that ignores its timeout, and the application has stopped calling."""
    bot = MockRobot(profile="mobilesim")
    vel = encode_command(Cmd.VEL, round(V * 1000))
    link = GateLink(ThreadLink(bot), block_read_after=vel)
    r = Robot.connect(link, deadman_s=DEADMAN_S)
    try:
        r.enable_motors()
        r.set_velocity(V, 0.0)
        t_cmd = time.monotonic()
        wait_for(link.blocked.is_set, 2.0, "the reader to be stuck in read")
        wait_for(lambda: bot.wheel_speeds[0] > 0.0, 2.0, "the mock to start moving")
        wait_for(lambda: bytes(link.sent).endswith(VEL0 + RVEL0), STOP_BOUND_S, "VEL 0, RVEL 0")
        assert time.monotonic() - t_cmd <= STOP_BOUND_S
        assert not link.release.is_set()  # the reader was stuck the whole time
        assert r.stats().deadman_stops == 1
        wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), V / DECEL + 0.5, "the wheels to stop")
        assert bot.is_open and bot.motors_enabled
    finally:
        link.release.set()
    assert r.wait_sip(2.0) is not None and r.connected  # the reader resumes
    assert [e.kind for e in r.events].count("deadman") == 1
    r.close()
    _assert_stopped_and_closed(bot)
