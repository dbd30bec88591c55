"""Fixtures: the firmware mock in-process (SimLink, simulated clock), on a pty, on TCP."""

from __future__ import annotations

import threading

import pytest

from firmware_mock import MockRobot, PtyEndpoint, SimLink, TcpEndpoint
from p2dx.clock import SimClock
from tests.robot.helpers import LinkWrapper


class RecordingLink(LinkWrapper):
    """Wraps a Transport and keeps every byte the client wrote."""

    def __init__(self, inner) -> None:
        super().__init__(inner)
        self.sent = bytearray()

    def write(self, data):
        self.sent += data
        self.inner.write(data)


def make_sim(profile="p2os", **kw):
    clock = SimClock()
    bot = MockRobot(profile=profile, **kw)
    link = RecordingLink(SimLink(bot, clock))
    return clock, bot, link


class Served:
    def __init__(self, endpoint, robot):
        self.endpoint = endpoint
        self.robot = robot
        self.stop = threading.Event()
        self.thread = threading.Thread(target=endpoint.serve, args=(self.stop,), daemon=True)
        self.thread.start()

    def close(self):
        self.stop.set()
        self.thread.join(timeout=5)
        self.endpoint.close()


@pytest.fixture
def pty_mock():
    made = []

    def start(profile="p2os", **kw):
        bot = MockRobot(profile=profile, **kw)
        s = Served(PtyEndpoint(bot), bot)
        made.append(s)
        return s.endpoint.path, bot

    yield start
    for s in made:
        s.close()


@pytest.fixture
def tcp_mock():
    made = []

    def start(profile="p2os", **kw):
        kw.setdefault("paced", False)
        bot = MockRobot(profile=profile, **kw)
        ep = TcpEndpoint(bot, "127.0.0.1", 0)
        s = Served(ep, bot)
        made.append(s)
        return f"socket://127.0.0.1:{ep.port}", bot

    yield start
    for s in made:
        s.close()
