"""Issue 13 items 8 and 9 (mock side): every TCP connection starts with a fresh command parser,
and a second client while one is served is refused at once, with a message that says so."""

from __future__ import annotations

import socket

import pytest

from p2dx.errors import SyncError
from p2dx.robot import Robot
from tests.helpers import wait_for


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1])


def test_a_client_leaving_fa_fb_pairs_does_not_swallow_the_next_handshake(tcp_served):
    served, url = tcp_served("p2os")
    with socket.create_connection(("127.0.0.1", _port(url)), timeout=2.0) as s:
        s.sendall(b"\xfa\xfb" * 60)  # a header whose count byte is 0xFA: a 250-byte candidate
        wait_for(lambda: served.robot.framer.pending > 0, 3.0, "the mock to hold the bytes")
    # before the fix the next handshake vanished into that candidate for ~30 s (5 tries fail)
    with Robot.connect(url, tries=3, sync_timeout_s=0.5, handle_sigterm=False) as r:
        assert r.wait_sip(2.0) is not None


def test_a_second_tcp_client_is_refused_at_once_and_told_so(tcp_served):
    served, url = tcp_served("p2os")
    with Robot.connect(url, handle_sigterm=False) as first:
        first.wait_sip(2.0)
        with pytest.raises(SyncError) as ei:
            Robot.connect(url, tries=2, sync_timeout_s=0.5, handle_sigterm=False,
                          reconnect=False)
        msg = str(ei.value)
        assert "another client may be connected" in msg
        assert "one client at a time" in msg
        assert "cable" not in msg
        assert served.endpoint.clients_refused == 1
        first.wait_sip(2.0)  # the first client is untouched
