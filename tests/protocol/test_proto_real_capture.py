"""The real capture of ARIA's own client talking to AMRISim (tests/data/captures/).

Alignment with ARIA's probe: the probe's ``"sip"`` counter is the 1-based index of the SIP in
the r2c stream (probe sip k = the k-th SIP our decoder finds, index k-1). It was checked on
every line of both captures; the first probe line is sip 2 (TCP) / 3 (serial) because the probe
starts logging after connect. With that alignment all 16 sonar ranges match exactly (the
±1 mm allowance is not needed), pose to ARIA's 0.1 mm / 0.01 deg print rounding.
"""

from __future__ import annotations

import json
import math

import pytest

from p2dx.capture import ROBOT_TO_HOST, read_capture
from p2dx.convert import SipConverter
from p2dx.params import params_for_subclass
from p2dx.protocol import Framer, parse_command
from p2dx.protocol.sip import Config, Identity, Sip, decode_packet
from tests.protocol.proto_helpers import CAPTURES

NAMES = ["aria-amrisim-p3dx", "aria-serial-amrisim-p3dx"]


def streams(name: str) -> dict[int, list[tuple[float, bytes]]]:
    _, recs = read_capture(CAPTURES / f"{name}.jsonl")
    out: dict[int, list[tuple[float, bytes]]] = {1: [], 2: []}
    for r in recs:
        out[r.direction].append((r.t, r.data))
    return out


def decode_r2c(name: str):
    f = Framer()
    msgs = []
    for t, data in streams(name)[ROBOT_TO_HOST]:
        msgs += [(p, decode_packet(p)) for p in f.feed(data, t)]
    return f, msgs


@pytest.mark.parametrize("name", NAMES)
def test_r2c_decodes_with_every_byte_accounted_for(name):
    f, msgs = decode_r2c(name)
    s = f.stats
    assert s.checksum_errors == 0
    assert s.bad_counts == 0
    assert s.garbage_bytes == 0
    assert f.pending == 0
    assert sum(len(p.to_bytes()) for p, _ in msgs) + s.garbage_bytes == s.bytes_in
    assert s.packets == len(msgs)
    kinds = [type(m).__name__ for _, m in msgs]
    assert kinds[:3] == ["SyncEcho", "SyncEcho", "Identity"]
    assert kinds.count("Config") == 1
    assert all(m.problem is None for _, m in msgs if isinstance(m, (Sip, Config, Identity)))
    cfg = next(m for _, m in msgs if isinstance(m, Config))
    assert (cfg.subtype, cfg.serial_number, cfg.autobaud) == ("p3dx", "SIM", 2)
    assert cfg.fields_present == 57
    assert cfg.extra == b""


@pytest.mark.parametrize("name", NAMES)
def test_si_values_match_what_aria_decoded(name):
    _, msgs = decode_r2c(name)
    ident = next(m for _, m in msgs if isinstance(m, Identity))
    params = params_for_subclass(ident.subclass)  # model from the SYNC2 reply
    assert params.name == "p3dx"
    conv = SipConverter(params)
    states = [conv.update(m, p.t) for p, m in msgs if isinstance(m, Sip)]
    probe = [json.loads(line) for line in (CAPTURES / f"{name}.probe.jsonl").open()]
    lines = [p for p in probe if p["type"] == "sip"]
    assert len(lines) >= 50
    for pr in lines:
        s = states[pr["sip"] - 1]
        assert s.x * 1000 == pytest.approx(pr["x"], abs=0.051)
        assert s.y * 1000 == pytest.approx(pr["y"], abs=0.051)
        assert math.degrees(s.theta) == pytest.approx(pr["th"], abs=0.0051)
        assert s.v * 1000 == pytest.approx(pr["vel"], abs=0.051)
        assert math.degrees(s.omega) == pytest.approx(pr["rotVel"], abs=0.0051)
        assert s.left_vel * 1000 == pytest.approx(pr["leftVel"], abs=0.051)
        assert s.right_vel * 1000 == pytest.approx(pr["rightVel"], abs=0.051)
        assert s.battery_v == pytest.approx(pr["battery"], abs=0.0051)
        assert (s.stall_left, s.stall_right) == (pr["stall"]["left"], pr["stall"]["right"])
        assert s.motors_enabled == pr["motorsEnabled"]
        assert len(pr["sonar"]) == 16
        for mine, aria in zip(s.sonar_range, pr["sonar"], strict=True):
            assert mine * 1000 == pytest.approx(aria, abs=1.0)
    summary = next(p for p in probe if p["type"] == "summary")
    last = states[lines[-1]["sip"] - 1]
    assert last.x * 1000 == pytest.approx(summary["x"], abs=0.051)
    if name == "aria-amrisim-p3dx":  # the drive phase turned: a real pose, not zeros
        assert summary["x"] > 900
        assert summary["th"] > 50


def commands(name: str) -> tuple[Framer, list[tuple[str, int | None]]]:
    f = Framer()
    out = []
    for t, data in streams(name)[1]:
        for p in f.feed(data, t):
            c = parse_command(p)
            assert c.problem is None
            assert c.extra == b""
            out.append((c.name, c.value))
    return f, out


@pytest.mark.parametrize(("name", "vel", "rvel"), [(NAMES[0], 300, 15), (NAMES[1], 200, 0)])
def test_c2r_is_the_command_sequence_aria_sends(name, vel, rvel):
    f, cmds = commands(name)
    serial = "serial" in name
    # SYNC0/1/2 are bare 0/1/2 (parse_command names them PULSE/OPEN/CLOSE, same numbers)
    head = [("PULSE", None), ("OPEN", None), ("CLOSE", None), ("OPEN", 1), ("CONFIG", 1)]
    if serial:
        head += [("HOSTBAUD", 2), ("PULSE", None)]
    head += [("BATTERYINFO", 1), ("ENABLE", 1), ("SETV", 3000), ("SETA", 300), ("SETA", -300),
             ("VEL", vel), ("SETRV", 150), ("SETRA", 100), ("SETRA", -100), ("RVEL", rvel)]
    assert cmds[: len(head)] == head
    assert cmds[-2:] == [("ENABLE", 0), ("CLOSE", 1)]
    middle = cmds[len(head) : -2]
    assert {n for n, _ in middle} == {"VEL", "RVEL"}
    vels = [v for n, v in middle if n == "VEL"]
    assert set(vels) == {vel, 0}
    assert vels[-1] == 0
    assert {v for n, v in middle if n == "RVEL"} == {rvel, 0}
    # over serial the WMS2\r radio-modem preamble is the only garbage
    assert f.stats.garbage_bytes == (5 if serial else 0)
    assert f.stats.checksum_errors == 0
    assert f.pending == 0
    if serial:
        assert streams(name)[1][0][1] == b"WMS2\r"
