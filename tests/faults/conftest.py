"""Fixtures of the fault suite: the mock served on TCP 127.0.0.1 in this process."""

from __future__ import annotations

import pytest

from firmware_mock import MockRobot, TcpEndpoint
from tests.robot.conftest import (
    Served,
    tcp_mock,  # noqa: F401  (the robot tests' TCP mock, re-used)
)


@pytest.fixture
def tcp_served():
    """``start(profile, **MockRobot kw) -> (Served, "socket://127.0.0.1:PORT")``; all stopped
    at the end of the test."""
    made: list[Served] = []

    def start(profile: str = "p2os", **kw):
        kw.setdefault("paced", False)
        bot = MockRobot(profile=profile, **kw)
        s = Served(TcpEndpoint(bot, "127.0.0.1", 0), bot)
        made.append(s)
        return s, f"socket://127.0.0.1:{s.endpoint.port}"

    yield start
    for s in made:
        s.close()
