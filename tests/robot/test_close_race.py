# ruff: noqa: PT018
"""close() during a reconnect handshake: close wins, the robot is stopped and closed, and the
bytes of two packets never interleave. Deterministic: a link wrapper blocks inside the
reconnect handshake until the test has called close()."""

from __future__ import annotations

import threading

import pytest

from firmware_mock import MockRobot, ThreadLink
from p2dx.robot import Robot
from tests.helpers import wait_for
from tests.robot.helpers import OPEN1, SHUTDOWN, SYNC1, GateLink, packets


def _connected_then_cut(gate_kw):
    bot = MockRobot(profile="p2os")
    first = GateLink(ThreadLink(bot))
    second: list[GateLink] = []

    def reopen():
        g = GateLink(ThreadLink(bot), **gate_kw)
        second.append(g)
        return g

    r = Robot.connect(first, reopen=reopen, backoff_s=(0.01, 0.05), sync_timeout_s=0.3)
    r.enable_motors()
    for _ in range(5):
        r.set_velocity(0.2, 0.0)
        r.wait_sip(1.0)
    first.cut = True  # replies vanish: link lost → reconnect through reopen()
    wait_for(lambda: second and second[0].blocked.is_set(), 10.0, "the reconnect to block")
    return bot, r, second[0]


def _close_in_thread(r):
    t = threading.Thread(target=r.close, name="closer")
    t.start()
    return t


@pytest.mark.slow
def test_close_while_reconnect_blocked_mid_write():
    bot, r, link = _connected_then_cut({"block_write": OPEN1})
    assert any(e.kind == "link_lost" for e in r.events)
    closer = _close_in_thread(r)
    wait_for(lambda: r.closed, 5.0, "close() to start")
    # close() must wait for the half-written OPEN, not write into the middle of it.
    # (Bounded check that nothing happens: a second writer would enter at once.)
    assert not link.overlap.wait(0.2)
    assert not bytes(link.sent).endswith(SHUTDOWN)
    link.release.set()
    closer.join(5.0)
    assert not closer.is_alive()
    sent = bytes(link.sent)
    # the OPEN was finished, then the four closing packets, and nothing after them
    assert sent.endswith(OPEN1 + SHUTDOWN)
    assert packets(sent)[-5:] == packets(OPEN1 + SHUTDOWN)
    assert b"".join(packets(sent)) == sent[sent.index(b"\xfa\xfb") :]  # no stray bytes
    # the mock's state: the OPEN opened it, our CLOSE closed it again
    assert not bot.is_open and not bot.motors_enabled and bot.wheel_speeds == (0.0, 0.0)
    assert [c.name for c in bot.commands][-5:] == ["OPEN", "VEL", "RVEL", "ENABLE", "CLOSE"]
    assert "reconnected" not in [e.kind for e in r.events]


def test_close_while_reconnect_blocked_in_read():
    bot, r, link = _connected_then_cut({"block_read_after": SYNC1})
    closer = _close_in_thread(r)
    # close() does not need the reader: its packets go out while the handshake waits
    wait_for(lambda: bytes(link.sent).endswith(SHUTDOWN), 5.0, "the closing packets")
    link.release.set()  # the handshake resumes: its next step must be cancelled
    closer.join(5.0)
    assert not closer.is_alive()
    sent = bytes(link.sent)
    assert sent.endswith(SYNC1 + SHUTDOWN), "the handshake wrote after close()"
    assert not bot.is_open and not bot.motors_enabled
    assert "reconnected" not in [e.kind for e in r.events]


@pytest.mark.slow
@pytest.mark.parametrize("where", ["write", "read"])
def test_reader_thread_ends_after_close_during_reconnect(where):
    kw = {"block_write": OPEN1} if where == "write" else {"block_read_after": SYNC1}
    bot, r, link = _connected_then_cut(kw)
    closer = _close_in_thread(r)
    wait_for(lambda: r.closed, 5.0, "close() to start")
    link.release.set()
    closer.join(5.0)
    assert r.threads
    for t in r.threads:
        t.join(2.0)
    assert not any(t.is_alive() for t in r.threads)
