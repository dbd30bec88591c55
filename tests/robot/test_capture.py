# ruff: noqa: PT018
"""--capture on `info` and `drive`, and Robot.connect(capture=...): read back, both directions."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from cli.main import cli
from p2dx.capture import EVENT, HOST_TO_ROBOT, ROBOT_TO_HOST, read_capture
from p2dx.protocol.framer import Framer
from p2dx.robot import Robot
from tests.robot.conftest import make_sim
from tests.robot.helpers import (
    CLOSE1,
    CONFIG1,
    ENABLE0,
    HOSTBAUD2,
    OPEN1,
    PREAMBLE,
    SHUTDOWN,
    SYNC0,
    SYNC1,
    SYNC2,
)


def _load(path):
    header, it = read_capture(path)
    recs = list(it)
    c2r = b"".join(r.data for r in recs if r.direction == HOST_TO_ROBOT)
    r2c = b"".join(r.data for r in recs if r.direction == ROBOT_TO_HOST)
    return header, recs, c2r, r2c


def _check_r2c(r2c: bytes, name: str, subclass: str) -> None:
    pk = Framer().feed(r2c, 0.0)
    types = [p.type for p in pk]
    # SYNC0 and SYNC1 echoes, then the SYNC2 identity, then CONFIG and SIPs
    assert types[:2] == [0, 1]
    ident = pk[2]
    assert ident.type == 2 and ident.payload.split(b"\0")[:3] == [
        name.encode(), b"Pioneer", subclass.encode()
    ]
    assert 0x20 in types[3:]
    assert sum(t in (0x32, 0x33) for t in types) >= 2


def _check_times(recs):
    ts = [r.t for r in recs]
    assert ts[0] >= 0 and ts[0] < 1.0  # seconds since the capture started
    assert all(b >= a - 1e-6 for a, b in zip(ts, ts[1:], strict=False))
    # the first reply comes after the first command
    first_in = next(i for i, r in enumerate(recs) if r.direction == ROBOT_TO_HOST)
    assert recs[0].direction == HOST_TO_ROBOT and first_in > 0


@pytest.mark.tcp
@pytest.mark.parametrize("command", ["info", "drive"])
def test_cli_capture_over_tcp(tcp_mock, tmp_path, command):
    url, bot = tcp_mock("p2os")
    cap = tmp_path / f"{command}.p2w"
    args = [command, "--port", url, "--capture", str(cap)]
    if command == "drive":
        args += ["--speed", "0.2", "--for", "0.4"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    header, recs, c2r, r2c = _load(cap)
    assert header["port"] == url and header["version"] == 1
    # TCP: no WMS2 preamble; the handshake bytes in order
    assert c2r.startswith(SYNC0 + SYNC1 + SYNC2 + OPEN1 + CONFIG1)
    assert c2r.endswith(ENABLE0 + CLOSE1) and c2r.endswith(SHUTDOWN)
    _check_r2c(r2c, "navfusion-mock", "p2dx")
    _check_times(recs)
    if command == "drive":
        assert bytes.fromhex("FAFB06043B0100053B") in c2r  # ENABLE 1
        assert bytes.fromhex("FAFB060B3BC800D33B") in c2r  # VEL 200
    else:
        assert bytes.fromhex("FAFB06043B0100053B") not in c2r  # info never enables


@pytest.mark.parametrize("command", ["info", "drive"])
def test_cli_capture_on_builtin_mock(tmp_path, command):
    cap = tmp_path / "c.p2w"
    args = [command, "--port", "mock", "--capture", str(cap)]
    if command == "drive":
        args += ["--speed", "0.1", "--for", "0.3"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    _, recs, c2r, r2c = _load(cap)
    # a serial-style link: the radio-modem preamble, then SYNC0 ...
    assert c2r.startswith(PREAMBLE + SYNC0 + SYNC1 + SYNC2 + OPEN1 + CONFIG1)
    assert c2r.endswith(SHUTDOWN)
    _check_r2c(r2c, "navfusion-mock", "p2dx")


def test_robot_api_capture_path_records_baud_switch(tmp_path):
    clock, bot, link = make_sim("mobilesim")
    cap = tmp_path / "api.p2w"
    with Robot.connect(link, clock=clock, capture=cap) as r:
        r.wait_sip(1.0)
        assert r.baud == 38400
    header, recs, c2r, r2c = _load(cap)
    assert c2r == bytes(link.sent)  # every byte written, in order
    assert c2r.startswith(PREAMBLE + SYNC0 + SYNC1 + SYNC2 + OPEN1 + CONFIG1)
    assert c2r.endswith(SHUTDOWN)
    _check_r2c(r2c, "MobileSim", "p3dx")
    # the HOSTBAUD switch is marked so a decoder reads what follows at 38400
    ev = [(i, json.loads(r.data)) for i, r in enumerate(recs) if r.direction == EVENT]
    assert ("baud", 38400) in [(e["kind"], e.get("baud")) for _, e in ev]
    i_hb = next(i for i, r in enumerate(recs) if r.data == HOSTBAUD2)
    i_ev = next(i for i, e in ev if e.get("baud") == 38400)
    assert i_hb < i_ev


def test_robot_api_capture_writer_object():
    class Writer:
        def __init__(self):
            self.recs = []
            self.closed = False

        def write(self, direction, data, t):
            self.recs.append((direction, bytes(data), t))

        def close(self):
            self.closed = True

    w = Writer()
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, capture=w) as r:
        r.wait_sip(1.0)
    c2r = b"".join(d for k, d, _ in w.recs if k == HOST_TO_ROBOT)
    assert c2r == bytes(link.sent) and c2r.endswith(SHUTDOWN)
    assert not w.closed  # a writer the caller passed in is the caller's to close
