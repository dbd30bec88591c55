"""SIP/CONFIG/other decoders and the SI conversion (docs/protocol.md §4, §5, §6.4)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from p2dx.convert import SipConverter, signed15, unwrap_delta
from p2dx.params import model_params
from p2dx.protocol import Framer
from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import Packet, frame
from p2dx.protocol.sip import (
    Config,
    Gripper,
    IoPacket,
    RawPacket,
    Sip,
    decode_config,
    decode_packet,
    decode_sip,
    encode_config,
    encode_sip,
)
from p2dx.state import RobotState
from tests.protocol.proto_helpers import SIP_A, SIP_B


def packet(wire: bytes) -> Packet:
    (p,) = Framer().feed(wire)
    return p


def sip_of(wire: bytes) -> Sip:
    msg = decode_packet(packet(wire))
    assert isinstance(msg, Sip)
    return msg


def test_sip_a_si_values_p2dx():
    s = SipConverter(model_params("p2dx")).update(sip_of(SIP_A), 1.0)
    assert s.x == pytest.approx(0.840)
    assert s.y == pytest.approx(0.420)
    assert math.degrees(s.theta) == pytest.approx(89.77, abs=0.005)  # 1024 * 0.00153 rad
    assert s.left_vel == pytest.approx(0.100)
    assert s.right_vel == pytest.approx(0.120)
    assert s.battery_v == pytest.approx(12.5)
    assert s.sonar_range[0] == pytest.approx(0.268)
    assert s.sonar_range[7] == pytest.approx(1.340)
    assert all(r is None for i, r in enumerate(s.sonar_range) if i not in (0, 7))
    assert s.sonar_new == frozenset({0, 7})
    # no ROTVEL field: (RVEL - LVEL)/2 * DiffConvFactor = 10 * 0.0056 rad/s = 3.21 deg/s
    assert math.degrees(s.omega) == pytest.approx(3.21, abs=0.005)
    assert s.motors_enabled
    assert not s.moving
    assert not s.stalled


def test_sip_b_rotvel_stall_and_wrap():
    conv = SipConverter(model_params("p2dx"))
    prev = dataclasses.replace(sip_of(SIP_B), xpos=0x0010)
    conv.update(prev, 0.0)
    s = conv.update(sip_of(SIP_B), 0.1)
    assert math.degrees(s.omega) == pytest.approx(-10.0)  # ROTVEL -100 = -10.0 deg/s
    assert s.stall_left
    assert s.stall_right
    assert s.battery_v == pytest.approx(13.0)  # BATTERYX10 preferred
    assert math.degrees(s.theta) == pytest.approx(-512 * 0.00153 * 180 / math.pi)
    assert s.moving  # type 0x33
    # XPOS 0x0010 then 0x7FF0: -32 units = -26.88 mm from the first SIP's 16 units
    assert s.x == pytest.approx((16 - 32) * 0.84 / 1000)
    assert unwrap_delta(0x0010, 0x7FF0) == -32
    assert unwrap_delta(0x7FF0, 0x0010) == 32


def test_wrap_accumulated_across_many_sips():
    """Driving 100 m forward in 300-unit steps wraps the 15-bit counter several times."""
    conv = SipConverter(model_params("p2dx"))
    base = sip_of(SIP_A)
    units = 0
    for _ in range(400):
        conv.update(dataclasses.replace(base, xpos=units & 0xFFFF, ypos=(-units) & 0xFFFF), 0.0)
        units += 300
    last = conv.update(dataclasses.replace(base, xpos=units & 0xFFFF, ypos=(-units) & 0xFFFF), 0)
    assert units > 3 * 0x8000
    assert last.x == pytest.approx(units * 0.84 / 1000)
    assert last.y == pytest.approx(-units * 0.84 / 1000)  # y counts down through the wrap
    assert conv.seq == 401


def test_build_state_matches_the_dataclass_constructor():
    s = SipConverter(model_params("p2dx")).update(sip_of(SIP_A), 2.0)
    kwargs = {f.name: getattr(s, f.name) for f in dataclasses.fields(RobotState)}
    assert RobotState(**kwargs) == s
    assert frozen_builder(RobotState)(*kwargs.values()) == s
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.x = 1.0  # type: ignore[misc]


def test_sonar_number_beyond_count_is_counted_not_used():
    conv = SipConverter(model_params("p2dx"))
    s = conv.update(dataclasses.replace(sip_of(SIP_A), sonar=((20, 100), (3, 1000))), 0.0)
    assert conv.ignored_sonar == 1
    assert s.sonar_range[3] == pytest.approx(0.268)


# --- truncated SIPs: reported, never guessed ------------------------------------------------

def truncated(wire: bytes, drop: int) -> Packet:
    """The SIP with its last ``drop`` data bytes removed, re-framed with a valid checksum."""
    body = packet(wire).body
    return packet(frame(body[: len(body) - drop]))


def test_sip_ending_inside_the_sonar_block():
    msg = decode_sip(truncated(SIP_A, 5 + 1))  # tail gone, 2nd reading cut to 2 bytes
    assert isinstance(msg, Sip)
    assert msg.sonar == ((0, 1000),)
    assert "sonar block (1 of 2" in msg.problem
    assert msg.grip_state is None
    assert msg.digout is None


def test_sip_ending_before_digout():
    msg = decode_sip(truncated(SIP_A, 1))
    assert msg.problem == "SIP ends before digout"
    assert msg.digin == 0xFF
    assert msg.digout is None
    assert msg.sonar == ((0, 1000), (7, 5000))


def test_sip_ending_inside_a_trailing_field():
    msg = decode_sip(truncated(SIP_B, 1))  # FAULTFLAGS cut to 1 byte
    assert msg.problem == "SIP ends inside fault_flags (1 of 2 bytes)"
    assert msg.rotvel == -100
    assert msg.fault_flags is None
    assert msg.extra == b""
    msg = decode_sip(truncated(SIP_B, 3))  # ROTVEL cut to 1 byte
    assert msg.problem.startswith("SIP ends inside rotvel")
    assert msg.charge_state == 0
    assert msg.rotvel is None


def test_sip_shorter_than_the_head_is_raw():
    msg = decode_packet(packet(frame(bytes([0x32]) + bytes(10))))
    assert isinstance(msg, RawPacket)
    assert "shorter than 19" in msg.problem


def test_sip_every_length_decodes_without_raising():
    body = packet(SIP_B).body
    for n in range(1, len(body) + 1):
        msg = decode_packet(packet(frame(body[:n])))
        assert isinstance(msg, (Sip, RawPacket))


def test_sip_bytes_after_known_fields_are_kept_as_extra():
    full = Sip(0x32, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, (), 0, 0, 0, 0, 0,
               130, 0, 5, 0, 0, -127, 0, 123, 456, extra=b"\x01\x02")
    assert decode_sip(packet(encode_sip(full))) == full


# --- CONFIG, IO, gripper, unknown types -----------------------------------------------------

CFG = Config(robot_type="Pioneer", subtype="p2dx", serial_number="1234", four_mots=0,
             rot_vel_top=300, trans_vel_top=2000, rot_acc_top=300, trans_acc_top=2000,
             pwm_max=500, name="robbie", sip_cycle=100, host_baud=0, aux1_baud=0, gripper=0,
             front_sonar=1, rear_sonar=1, low_battery=110, rev_count=16570, watchdog=2000)


def test_config_short_packets():
    wire = encode_config(CFG)
    full = decode_config(packet(wire))
    assert full == dataclasses.replace(CFG, fields_present=19)
    body = packet(wire).body
    # cut inside the watchdog u16: the field and later are None, problem says where
    short = decode_config(packet(frame(body[:-1])))
    assert short.rev_count == 16570
    assert short.watchdog is None
    assert short.problem == "CONFIG ends inside watchdog"
    # cut inside the NAME string
    i = body.index(b"robbie")
    s2 = decode_config(packet(frame(body[: i + 3])))
    assert s2.name == "rob"
    assert s2.problem == "CONFIG ends inside string name"
    assert s2.sip_cycle is None
    assert s2.pwm_max == 500
    # no payload at all
    empty = decode_config(packet(frame(b"\x20")))
    assert empty == Config()


def test_io_gripper_and_unknown_types():
    io_body = bytes([0xF0, 2, 0xAA, 0x55, 1, 0x0F, 2, 0x10, 0x00, 0xFF, 0x03])
    io = decode_packet(packet(frame(io_body)))
    assert io == IoPacket((0xAA, 0x55), (0x0F,), (16, 1023))
    bad_io = decode_packet(packet(frame(bytes([0xF0, 3, 1]))))
    assert isinstance(bad_io, RawPacket)
    assert bad_io.problem
    assert decode_packet(packet(frame(bytes([0xE0, 1, 2, 3])))) == Gripper(1, 2, 3)
    assert isinstance(decode_packet(packet(frame(bytes([0xE0, 1])))), RawPacket)
    for t in (0x98, 0xB0, 0xFF, 0x42):  # 0x62 is SIMSTAT (tests/protocol/test_simstat.py)
        msg = decode_packet(packet(frame(bytes([t, 9, 8, 7]))))
        assert msg == RawPacket(t, bytes([9, 8, 7]))
    assert isinstance(decode_packet(packet(frame(bytes([0x90, 1, 2])))), RawPacket)


# --- the first reading is signed; SETO re-origins at the SIP that shows it -----------------

@pytest.mark.parametrize(
    ("model", "xpos", "ypos", "x_mm", "y_mm"),
    [
        # docs/protocol.md §5.1, ARIA against AMRISim: YPOS 64504 → −1032 units → −500.5 mm
        ("p3dx", 1907, 64504, 924.895, -500.52),
        ("p2dx", 5000, 5000, 4200.0, 4200.0),  # +5000 units stays +5000
        ("p2dx", 0x3FFF, 0x4000, 0x3FFF * 0.84, -0x4000 * 0.84),  # the sign boundary
    ],
)
def test_first_sip_position_is_a_signed_15_bit_value(model, xpos, ypos, x_mm, y_mm):
    conv = SipConverter(model_params(model))
    s = conv.update(dataclasses.replace(sip_of(SIP_A), xpos=xpos, ypos=ypos), 0.0)
    assert s.x * 1000 == pytest.approx(x_mm, abs=0.01)
    assert s.y * 1000 == pytest.approx(y_mm, abs=0.01)
    assert signed15(ypos & 0x7FFF) == round(y_mm / model_params(model).dist_conv_factor)
    # later SIPs add deltas as before (here 10 units back across the sign boundary)
    s = conv.update(dataclasses.replace(sip_of(SIP_A), xpos=xpos, ypos=(ypos + 10) & 0xFFFF), 0.1)
    assert s.y * 1000 == pytest.approx(y_mm + 10 * model_params(model).dist_conv_factor, abs=0.01)


def _feed(conv, base, counters):
    return [conv.update(dataclasses.replace(base, xpos=x & 0xFFFF, ypos=y & 0xFFFF), 0.1 * i)
            for i, (x, y) in enumerate(counters)]


def test_seto_ignores_the_old_sips_on_the_wire_then_reorigins():
    conv = SipConverter(model_params("p2dx"))
    base = sip_of(SIP_A)
    _feed(conv, base, [(7100, 0), (7160, 0)])  # 6 m out
    conv.reset_odometry()
    assert conv.reset_pending
    # one SIP still with the old counters, then the reset ones (the robot moved 40 units)
    a, b, c = _feed(conv, base, [(7220, 0), (40, -3), (100, -3)])
    assert a.x == pytest.approx(7220 * 0.00084)  # still the old origin: never a wrap
    assert conv.reset_pending is False
    assert (b.x, b.y) == pytest.approx((40 * 0.00084, -3 * 0.00084))
    assert c.x == pytest.approx(100 * 0.00084)
    assert conv.resets_timed_out == 0


def test_seto_after_counter_wraps_and_near_the_origin():
    conv = SipConverter(model_params("p2dx"))
    base = sip_of(SIP_A)
    # 30 m driven: the counter wrapped once and reads about 2.5 m
    _feed(conv, base, [(u, 0) for u in range(0, 35800, 300)])
    assert conv.update(dataclasses.replace(base, xpos=35800 & 0x7FFF), 1.0).x == pytest.approx(
        35800 * 0.00084
    )
    conv.reset_odometry()
    # the stale SIP continues the old counters (no jump towards 0): ignored
    (s1, s2) = _feed(conv, base, [(35850 & 0x7FFF, 0), (20, 0)])
    assert s1.x == pytest.approx(35850 * 0.00084)
    assert s2.x == pytest.approx(20 * 0.00084)
    # already at the origin: old and new counters coincide and both are right
    conv.reset_odometry()
    assert _feed(conv, base, [(30, 0)])[0].x == pytest.approx(30 * 0.00084)
    assert not conv.reset_pending


def test_seto_that_never_shows_reorigins_at_the_timeout():
    conv = SipConverter(model_params("p2dx"))
    base = sip_of(SIP_A)
    _feed(conv, base, [(7100, 0)])
    conv.reset_odometry(timeout_sips=3)
    states = _feed(conv, base, [(7100, 0), (7110, 0), (7120, 0), (7130, 0)])
    assert [round(s.x / 0.00084) for s in states] == [7100, 7110, 0, 10]
    assert conv.resets_timed_out == 1
    assert not conv.reset_pending


def test_reset_before_the_first_sip_changes_nothing():
    conv = SipConverter(model_params("p2dx"))
    conv.reset_odometry()
    assert not conv.reset_pending
    s = conv.update(dataclasses.replace(sip_of(SIP_A), xpos=64504, ypos=0), 0.0)
    assert s.x == pytest.approx(-1032 * 0.00084)
