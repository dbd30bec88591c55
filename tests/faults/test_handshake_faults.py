"""Issue 13 items 3 and 7: an echoing port is recognised and bounded (exit 3, "the port echoes
what we send (loopback?)"), a robot behind an echoing modem still connects, and one corrupted
OPEN no longer fails the connection (OPEN is re-sent within the handshake's deadline)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from firmware_mock import MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.errors import SyncError
from p2dx.robot import Robot
from tests.robot.helpers import OPEN1, LinkWrapper

ROOT = Path(__file__).resolve().parents[2]
ECHO_MESSAGE = "the port echoes what we send (loopback?)"  # the words issue 13 asks for


class EchoingModem(LinkWrapper):
    """Every byte the client writes comes back to it (modem echo), then the robot's bytes."""

    def __init__(self, inner, clock: SimClock) -> None:
        super().__init__(inner)
        self.echo = bytearray()
        self.clock = clock

    def write(self, data):
        self.echo += data
        self.inner.write(data)

    def read(self, max_bytes, timeout_s):
        if self.clock.now() > 120.0:
            raise AssertionError("the handshake is still going after 120 simulated seconds")
        if self.echo:
            out, self.echo = bytes(self.echo[:max_bytes]), self.echo[max_bytes:]
            return out
        return self.inner.read(max_bytes, timeout_s)


class LoopbackPlug:
    """Nothing but the client's own bytes come back (a loopback plug), on a simulated clock."""

    description = "loopback-plug"
    baud = 9600
    is_serial = True

    def __init__(self, clock: SimClock) -> None:
        self.clock = clock
        self.buf = bytearray()

    def read(self, max_bytes, timeout_s):
        if self.clock.now() > 120.0:  # the unbounded loop of issue 13: fail, do not hang
            raise AssertionError("the handshake is still going after 120 simulated seconds")
        if not self.buf:
            self.clock.advance(timeout_s)
            return b""
        out, self.buf = bytes(self.buf[:max_bytes]), self.buf[max_bytes:]
        return out

    def write(self, data):
        self.buf += data

    def set_baud(self, baud):
        pass

    def close(self):
        pass


def test_a_loopback_plug_fails_the_handshake_in_bounded_time_naming_the_echo():
    clock = SimClock()
    with pytest.raises(SyncError) as ei:
        Robot.connect(LoopbackPlug(clock), clock=clock, handle_sigterm=False)
    assert ECHO_MESSAGE in str(ei.value)
    assert ei.value.stage == "SYNC2"
    assert clock.now() < 10.0  # simulated seconds: two SYNC2 timeouts, not an endless loop


def test_a_robot_behind_an_echoing_modem_still_connects():
    clock = SimClock()
    link = EchoingModem(SimLink(MockRobot(profile="p2os"), clock), clock)
    with Robot.connect(link, clock=clock, handle_sigterm=False) as r:
        assert r.identity.name == "navfusion-mock"
        assert r.wait_sip(1.0) is not None


@pytest.mark.slow
def test_run_on_loop_url_exits_3_with_the_echo_message(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-c", "from cli.main import cli; cli()", "run", "paper", "--port",
         "loop://", "-q",
         "--log", str(tmp_path / "l.jsonl")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 3, proc.stderr
    assert ECHO_MESSAGE in proc.stderr
    assert time.monotonic() - t0 < 30


class CorruptFirstOpen(LinkWrapper):
    """Flips one bit of the first OPEN the client sends (a ~2 % byte-error line can do this)."""

    def __init__(self, inner) -> None:
        super().__init__(inner)
        self.hit = 0

    def write(self, data):
        if bytes(data) == OPEN1 and not self.hit:
            self.hit += 1
            data = data[:5] + bytes([data[5] ^ 0x10]) + data[6:]
        self.inner.write(data)


def test_one_corrupted_open_is_retried_within_the_deadline():
    clock = SimClock()
    bot = MockRobot(profile="p2os")
    link = CorruptFirstOpen(SimLink(bot, clock))
    t0 = clock.now()
    with Robot.connect(link, clock=clock, handle_sigterm=False) as r:
        assert link.hit == 1
        assert bot.is_open
        assert r.wait_sip(1.0) is not None
        assert clock.now() - t0 < 3.0
    opens = [c for c in bot.commands if c.name == "OPEN"]
    assert len(opens) >= 1  # the robot saw only the retried OPEN (the first was garbage)
