# ruff: noqa: PT018
"""Replay the exact bytes ARIA sent to AMRISim (real captures) into the mock."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from firmware_mock import MockRobot
from tests.firmware_mock.fm_wire import parse_config, parse_sip, split_packets

CAPS = Path(__file__).resolve().parents[1] / "data" / "captures"


def _c2r(name):
    rows = [json.loads(line) for line in (CAPS / name).read_text().splitlines() if line.strip()]
    return [(r["t"], bytes.fromhex(r["hex"])) for r in rows if r["dir"] == "c2r"]


def _replay(robot, chunks):
    """Feed each chunk at its capture time; return [(chunk, reply bodies until the next)]."""
    out = []
    buf = b""
    for i, (t, data) in enumerate(chunks):
        robot.advance_to(t)
        robot.receive(data)
        t_next = chunks[i + 1][0] if i + 1 < len(chunks) else t + 1.0
        robot.advance_to(t_next)
        buf += robot.read_output()
        # split complete packets only
        bodies, j = [], 0
        while j + 3 <= len(buf) and j + 3 + buf[j + 2] <= len(buf):
            bodies += split_packets(buf[j : j + 3 + buf[j + 2]])
            j += 3 + buf[j + 2]
        buf = buf[j:]
        out.append((data, bodies))
    return out


@pytest.mark.parametrize(
    ("capture", "profile"),
    [
        ("aria-amrisim-p3dx.jsonl", "mobilesim"),
        ("aria-amrisim-p3dx.jsonl", "p2os"),
        ("aria-serial-amrisim-p3dx.jsonl", "p2os"),
        ("aria-serial-amrisim-p3dx.jsonl", "mobilesim"),
    ],
)
def test_aria_connect_drive_disconnect(capture, profile):
    robot = MockRobot(profile=profile)
    steps = _replay(robot, _c2r(capture))
    by_cmd = {}
    for data, bodies in steps:
        by_cmd.setdefault(data[:4].hex(), bodies)
    assert by_cmd["fafb0300"] == [b"\x00"]  # SYNC0 echo
    assert by_cmd["fafb0301"] == [b"\x01"]  # SYNC1 echo
    ident = by_cmd["fafb0302"][0]
    assert ident[0] == 0x02 and ident.count(b"\x00") == 3
    if profile == "mobilesim":
        assert ident.startswith(b"\x02MobileSim\x00Pioneer\x00p3dx\x00")
    all_bodies = [b for _, bs in steps for b in bs]
    cfgs = [parse_config(b) for b in all_bodies if b[0] == 0x20]
    assert len(cfgs) == 1 and cfgs[0]["watchdog"] == 2000
    sips = [parse_sip(b) for b in all_bodies if b[0] in (0x32, 0x33)]
    assert len(sips) > 40
    assert max((s.lvel + s.rvel) / 2 for s in sips) > 150  # VEL 300 / 200 was obeyed
    assert any(s.flags & 1 for s in sips)  # ENABLE 1 took effect
    assert robot.counters.bad_packets == 0 and robot.counters.unknown_commands == 0
    if "serial" in capture:
        assert robot.counters.garbage_bytes == 5  # WMS2\r
        assert [c.value for c in robot.commands if c.name == "HOSTBAUD"] == [2]  # then PULSE
        # CLOSE ends a MobileSim session: the next starts at the power-on rate; P2OS keeps it
        assert robot.baud == (9600 if profile == "mobilesim" else 38400)
    assert robot.true_pose.x > 0.3
    # ENABLE 0 then CLOSE int 1 at the end
    assert not robot.is_open and not robot.motors_enabled
    if profile == "mobilesim":
        assert robot.session_ended
