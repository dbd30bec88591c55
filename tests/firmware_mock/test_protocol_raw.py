# ruff: noqa: PT018
"""The mock driven with raw byte vectors from docs/protocol.md (§2.2, §6), sans-I/O."""

from __future__ import annotations

import math

import pytest

from firmware_mock import MockRobot
from tests.firmware_mock.fm_wire import Driver, H, parse_config, parse_sip, pkt, ref_checksum


def test_reference_checksum_matches_doc_vectors():
    assert ref_checksum(H("0B 3B 2C 01")) == 0x373C
    assert ref_checksum(H("20 1B F6 09")) == 0x1624
    assert ref_checksum(H("0F 2B 04 01 06 02 45")) == 0x196B
    assert pkt("0B3B2C01") == H("FA FB 06 0B 3B 2C 01 37 3C")


def test_sync_echoes_byte_for_byte_and_sync2_reply_matches_doc():
    r = MockRobot(name="ROBOT")
    r.receive(H("FA FB 03 00 00 00"))
    r.advance_to(0.05)
    assert r.read_output() == H("FA FB 03 00 00 00")
    r.receive(H("FA FB 03 01 00 01"))
    r.advance_to(0.1)
    assert r.read_output() == H("FA FB 03 01 00 01")
    r.receive(H("FA FB 03 02 00 02"))
    r.advance_to(0.15)
    assert r.read_output() == H(
        "FA FB 16 02 52 4F 42 4F 54 00 50 69 6F 6E 65 65 72 00 70 32 64 78 00 89 52"
    )
    assert not r.is_open


def test_mobilesim_sync2_reply_matches_doc_vector():
    r = MockRobot(profile="mobilesim", subclass="p2de")
    r.receive(H("FA FB 03 02 00 02"))
    r.advance_to(0.05)
    assert r.read_output() == H(
        "FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 32 64 65 00 7F 45"
    )


@pytest.mark.parametrize("open_bytes", ["FA FB 03 01 00 01", "FA FB 06 01 3B 01 00 02 3B"])
def test_open_starts_sips_every_100ms_and_motors_disabled(open_bytes):
    d = Driver(MockRobot())
    d.send(H("57 4D 53 32 0D"))  # WMS2\r preamble: ignored, counted
    if open_bytes.startswith("FA FB 03"):
        d.handshake()
    else:
        d.send(H("FA FB 03 00 00 00"))
        d.send(H("FA FB 03 01 00 01"))
        d.send(H("FA FB 03 02 00 02"))
        d.run(0.1)
        d.send(H(open_bytes))
    times = []
    t0 = d.robot.now
    for _ in range(35):
        for b in d.run(0.01):
            assert b[0] == 0x32
            s = parse_sip(b)
            assert s.flags & 1 == 0  # motors disabled after OPEN
            times.append(round(d.robot.now - t0, 3))
    assert d.robot.is_open
    assert len(times) == 3  # arrival times, paced at 9600 baud
    assert math.isclose(times[1] - times[0], 0.1, abs_tol=1e-6)
    assert math.isclose(times[2] - times[1], 0.1, abs_tol=1e-6)
    assert d.robot.counters.garbage_bytes == 5


def test_config_reply_fields():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 12 3B 01 00 13 3B"))  # CONFIG 1
    bodies = d.run(0.2)  # ~100 bytes at 9600 baud take ~0.1 s
    cfg = parse_config(next(b for b in bodies if b[0] == 0x20))
    assert cfg["type"] == "Pioneer" and cfg["subtype"] == "p2dx"
    assert cfg["name"] == "navfusion-mock"
    assert cfg["sipcycle"] == 100 and cfg["watchdog"] == 2000 and cfg["hostbaud"] == 0
    assert cfg["transvelmax"] == 1200 and cfg["transaccel"] == 300 and cfg["transdecel"] == 300
    assert cfg["rotvelmax"] == 300 and cfg["rotaccel"] == 100
    assert cfg["transveltop"] >= cfg["transvelmax"]
    assert cfg["_rest"] == b""  # P2OS CONFIG ends after TRANSKI


def _enable_vel(d, vel_hex="FA FB 06 0B 3B 2C 01 37 3C"):
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))  # ENABLE 1
    d.send(H(vel_hex))


def test_vel_300_ramps_at_accel_limit_and_settles():
    d = Driver(MockRobot())
    _enable_vel(d)
    speeds = []
    for _ in range(20):  # 2 s
        d.send(H("FA FB 03 00 00 00"))  # PULSE keeps the watchdog fed
        speeds += [(parse_sip(b).lvel + parse_sip(b).rvel) / 2 for b in d.run(0.1)]
    # 300 mm/s^2 default: +30 mm/s per 100 ms cycle until 300
    diffs = [b - a for a, b in zip(speeds, speeds[1:], strict=False) if b < 300]
    assert all(abs(x - 30) <= 1 for x in diffs[1:]), speeds
    assert speeds[-1] == 300 and speeds[-5] == 300
    assert 0.40 < d.robot.true_pose.x < 0.50  # 0.15 m ramp + ~0.3 m/s thereafter


def test_vel_negative_and_seta_changes_ramp():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))
    d.send(pkt("053BE803"))  # SETA 1000
    d.send(H("FA FB 06 0B 1B 2C 01 37 1C"))  # VEL -300
    d.run(0.1)
    v = [(parse_sip(b).lvel + parse_sip(b).rvel) / 2 for b in d.run(0.2)]
    assert len(v) == 2 and v[1] - v[0] == -100  # 1000 mm/s^2 = 100 mm/s per cycle
    assert d.robot.true_pose.x < 0


def test_rvel_turns_ccw():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))
    d.send(H("FA FB 06 15 3B 14 00 29 3B"))  # RVEL 20 deg/s
    last = None
    for _ in range(10):
        d.send(H("FA FB 03 00 00 00"))
        for b in d.run(0.1):
            last = parse_sip(b)
    assert last.rvel > 0 > last.lvel and last.rvel == -last.lvel
    # (R - L)/2 * DiffConvFactor = 20 deg/s
    assert math.isclose(math.degrees((last.rvel - last.lvel) / 2 * 0.0056), 20, rel_tol=0.02)
    assert 0 < last.thpos < 4096 * 20 / 360


@pytest.mark.parametrize(
    ("raw", "left", "right"),
    [("FA FB 06 20 3B 0A 0A 2A 45", 200, 200), ("FA FB 06 20 1B F6 09 16 24", -200, 200)],
)
def test_vel2_both_forms(raw, left, right):
    d = Driver(MockRobot(limits=None))
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))
    d.send(H(raw))
    last = None
    for _ in range(30):
        d.send(H("FA FB 03 00 00 00"))
        for b in d.run(0.1):
            last = parse_sip(b)
    assert (last.lvel, last.rvel) == (left, right)


def test_watchdog_stops_wheels_after_2s_and_next_command_resumes():
    d = Driver(MockRobot())
    _enable_vel(d)
    d.run(1.5)
    assert d.robot.velocity[0] == pytest.approx(0.3)
    d.run(0.6)  # 2.1 s since the last command
    assert d.robot.watchdog_tripped
    d.run(1.5)
    assert d.robot.velocity[0] == 0.0 and d.robot.counters.watchdog_trips == 1
    d.send(H("FA FB 03 00 00 00"))  # PULSE: drives resume
    d.run(1.5)
    assert not d.robot.watchdog_tripped and d.robot.velocity[0] == pytest.approx(0.3)


def test_mobilesim_watchdog_only_warns():
    d = Driver(MockRobot(profile="mobilesim"))
    _enable_vel(d)
    d.run(4.0)
    assert d.robot.velocity[0] == pytest.approx(0.3)
    assert d.robot.counters.watchdog_warnings == 1 and d.robot.counters.watchdog_trips == 0


def test_close_stops_sips_and_returns_to_waiting():
    d = Driver(MockRobot())
    d.handshake()
    assert d.run(0.3)
    d.send(H("FA FB 06 02 3B 01 00 03 3B"))  # CLOSE int 1
    d.run(0.01)
    assert not d.robot.is_open
    assert d.run(0.5) == []
    d.send(H("FA FB 03 00 00 00"))
    assert d.run(0.05) == [b"\x00"]  # syncs again


def test_robot_left_open_recovers_via_close():
    d = Driver(MockRobot())
    d.handshake()
    d.run(0.5)
    # a new client starts the handshake: SYNC0 is a PULSE to an open robot -> SIPs
    d.send(H("FA FB 03 00 00 00"))
    bodies = d.run(0.15)
    assert bodies and all(b[0] == 0x32 for b in bodies)
    d.send(H("FA FB 06 02 3B 01 00 03 3B"))  # ARIA's CLOSE int 1
    d.run(0.01)
    d.send(H("FA FB 03 00 00 00"))
    bodies = d.run(0.05)
    assert bodies[-1] == b"\x00"  # a SIP already on the wire may precede the echo
    assert all(b[0] == 0x32 for b in bodies[:-1])


def test_garbage_and_corrupt_packets_ignored_and_counted():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))
    d.send(b"\x00\x13\x37garbage")
    d.send(H("FA FB 06 0B 3B 2C 01 37 3D"))  # VEL 300, bad checksum
    d.send(pkt("63"))  # unknown command 99
    d.send(pkt("0B3B"))  # VEL with a truncated argument
    d.run(1.0)
    c = d.robot.counters
    assert c.bad_packets == 1 and c.unknown_commands == 1 and c.garbage_bytes >= 10
    assert d.robot.velocity == (0.0, 0.0)  # the corrupt VEL was not obeyed
    d.send(H("FA FB 06 0B 3B 2C 01 37 3C"))
    d.run(1.5)
    assert d.robot.velocity[0] == pytest.approx(0.3)


def test_stop_estop_and_motors_disable():
    d = Driver(MockRobot())
    _enable_vel(d)
    d.run(1.2)
    d.send(H("FA FB 03 1D 00 1D"))  # STOP: decelerates at 300 mm/s^2
    d.run(0.5)
    assert 0 < d.robot.velocity[0] < 0.3
    d.send(H("FA FB 06 0B 3B 2C 01 37 3C"))
    d.run(1.2)
    d.send(H("FA FB 03 37 00 37"))  # E_STOP: immediately
    d.run(0.011)
    assert d.robot.velocity == (0.0, 0.0)
    d.send(H("FA FB 06 04 3B 00 00 04 3B"))  # ENABLE 0
    d.send(H("FA FB 06 0B 3B 2C 01 37 3C"))
    d.run(0.5)
    assert not d.robot.motors_enabled and d.robot.velocity == (0.0, 0.0)


def test_encoder_ioreq_hostbaud_and_harmless_commands():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 13 3B 02 00 15 3B"))  # ENCODER 2: continuous
    d.send(H("FA FB 06 28 3B 02 00 2A 3B"))  # IOREQUEST 2
    d.send(H("FA FB 09 0F 2B 04 01 06 02 45 19 6B"))  # SAY
    d.send(pkt("3E3B0100"))  # 62 BATTERYINFO
    d.send(pkt("2C3B0100"))  # BUMPSTALL 1
    d.send(H("FA FB 06 1E 1B FF 00 1D 1B"))  # DIGOUT mask 0xFF value 0x01 (ARIA form)
    types = [b[0] for b in d.run(0.25)]
    assert types.count(0x90) == 2 and types.count(0xF0) == 2
    assert d.robot.digout == 0x01
    assert d.robot.counters.unknown_commands == 0
    d.send(H("FA FB 06 32 3B 02 00 34 3B"))  # HOSTBAUD 2
    d.run(0.01)
    assert d.robot.baud == 38400 and d.robot.uart.baud == 38400



def test_a_mobilesim_close_returns_the_host_port_to_its_power_on_baud():
    # CLOSE ends the session; otherwise an autobaud client (ARIA, p2dx: CONFIG says AUTOBAUD
    # 2) leaves the port at 38400 and the next client, syncing at 9600, hears nothing
    d = Driver(MockRobot(profile="mobilesim", paced=True))
    d.handshake()
    d.send(H("FA FB 06 32 3B 02 00 34 3B"))  # HOSTBAUD 2
    d.run(0.01)
    assert d.robot.baud == 38400
    d.send(H("FA FB 03 02 00 02"))  # CLOSE
    d.run(0.01)
    assert d.robot.baud == 9600
    assert d.robot.uart.baud == 9600

def test_odometry_counters_wrap_16_bits():
    r = MockRobot()
    d = Driver(r)
    d.handshake()
    d.run(0.1)
    r.drive.odo_x = 30000 * 0.84 + 10000 * 0.84  # 40000 units: past 0x7FFF and 0xFFFF/2
    r.drive.odo_th = math.radians(-90)
    s = parse_sip(d.run(0.1)[-1])
    assert s.xpos == 40000 and s.thpos == 3072  # THPOS 12-bit, 0..4095
    r.drive.odo_x = 70000 * 0.84
    s = parse_sip(d.run(0.1)[-1])
    assert s.xpos == 70000 - 65536


def test_polling_sets_the_firing_order_per_bank():
    d = Driver(MockRobot())
    d.handshake()
    d.run(0.2)
    d.send(pkt("032B0400040C08"))  # POLLING "00 04 0C 08": bank 0 fires 0, 4; bank 1 12, 8
    flat = []
    for _ in range(6):
        d.send(H("FA FB 03 00 00 00"))
        flat += [n for b in d.run(0.1) for n, _ in parse_sip(b).sonar]
    start = next(i for i, n in enumerate(flat) if n == 0 and flat[i + 1] == 12)
    assert flat[start : start + 8] == [0, 12, 4, 8, 0, 12, 4, 8]
    assert set(flat[start:]) == {0, 4, 8, 12}
    assert d.robot.polling == ((0, 4), (12, 8))
    d.send(pkt("032B0111"))  # sonar 17 does not exist: refused, order unchanged
    d.run(0.1)
    assert d.robot.counters.bad_arguments == 1 and d.robot.polling == ((0, 4), (12, 8))
    d.send(pkt("032B00"))  # empty sequence: back to the default ring order
    d.run(0.1)  # the SIP in flight still carries firings of the old order
    got = []
    for _ in range(4):
        d.send(H("FA FB 03 00 00 00"))
        got += [n for b in d.run(0.1) for n, _ in parse_sip(b).sonar]
    assert len(got) >= 12
    for i in range(0, len(got) - 2, 2):  # the default ring: (k, k + 8), then (k + 1, k + 9)
        assert got[i + 1] == got[i] + 8 and got[i + 2] == (got[i] + 1) % 8, got
    d.send(H("FA FB 06 02 3B 01 00 03 3B"))  # CLOSE: a new connection starts with the default
    d.run(0.05)
    assert d.robot.polling == (tuple(range(8)), tuple(range(8, 16)))


def test_polling_is_ignored_by_mobilesim():
    d = Driver(MockRobot(profile="mobilesim"))
    d.handshake()
    d.send(pkt("032B020003"))
    d.run(0.15)
    s = parse_sip(d.run(0.1)[-1])
    assert [n for n, _ in s.sonar] == list(range(16))
    assert d.robot.counters.unknown_commands == 0


def test_seto_with_x_y_th_sets_the_odometry_in_mobilesim():
    d = Driver(MockRobot(profile="mobilesim", subclass="p2dx"))
    _enable_vel(d)
    d.run(1.0)
    # SETO 3B, x = 1000 mm, y = -500 mm (two's complement), th = 90 deg
    d.send(pkt("073BE8030CFE5A00"))
    d.run(0.01)
    o = d.robot.odometry
    assert (o.x, o.y) == pytest.approx((1.0, -0.5), abs=0.0031)  # + one 10 ms tick at 0.3 m/s
    assert o.theta == pytest.approx(math.pi / 2)
    d.send(H("FA FB 03 00 00 00"))
    s = parse_sip(d.run(0.2)[-1])
    assert s.thpos == 1024 and s.xpos == round(1000 / 0.84)
    assert s.ypos > (-500 / 0.84) % 65536  # heading +y in the new frame: YPOS grows
    d.send(pkt("073B"))  # the bare p2os form: back to (0, 0, 0)
    d.run(0.01)
    assert abs(d.robot.odometry.x) < 0.01 and d.robot.odometry.theta == pytest.approx(0, abs=1e-3)


def test_seto_arguments_ignored_by_p2os():
    d = Driver(MockRobot())
    _enable_vel(d)
    d.run(1.0)
    d.send(pkt("073BE8030CFE5A00"))
    d.run(0.01)
    o = d.robot.odometry
    assert abs(o.x) < 0.005 and o.y == 0.0 and o.theta == 0.0


SYNC0, SYNC1, SYNC2 = H("FA FB 03 00 00 00"), H("FA FB 03 01 00 01"), H("FA FB 03 02 00 02")


@pytest.mark.parametrize(
    ("skipped", "out_of_order"),
    [
        ([SYNC2], 1),  # straight to SYNC2
        ([SYNC1, SYNC2], 2),  # no SYNC0: both refused (a refusal restarts the sequence)
        ([SYNC0, SYNC2], 1),  # no SYNC1
        ([SYNC1], 1),  # SYNC1 first
    ],
)
def test_p2os_ignores_out_of_order_syncs_and_restarts_the_sequence(skipped, out_of_order):
    d = Driver(MockRobot())
    got = []
    for s in skipped:
        d.send(s)
        got += d.run(0.05)
    assert not any(b[0] == 0x02 for b in got)  # never an identity reply
    assert b"\x01" not in got  # SYNC1 is not echoed without SYNC0 before it
    assert d.robot.counters.sync_out_of_order == out_of_order
    assert d.robot.state == "wait"
    if skipped == [SYNC0, SYNC2]:
        # the out-of-order SYNC2 reset the sequence: SYNC1 now is out of order too
        d.send(SYNC1)
        assert d.run(0.05) == [] and d.robot.counters.sync_out_of_order == 2
    d.handshake()  # the full sequence from SYNC0 still works
    assert d.robot.is_open


def test_p2os_answers_a_repeated_sync_as_a_client_retrying_after_a_lost_echo_does():
    d = Driver(MockRobot())
    d.send(SYNC0)
    d.send(SYNC0)
    assert d.run(0.05) == [b"\x00", b"\x00"]
    d.send(SYNC1)
    d.send(SYNC1)
    assert d.run(0.05) == [b"\x01", b"\x01"]
    d.send(SYNC2)
    d.send(SYNC2)
    assert [b[0] for b in d.run(0.1)] == [0x02, 0x02]
    d.send(SYNC1)  # after SYNC2 a bare 01 is OPEN
    d.run(0.01)
    assert d.robot.is_open and d.robot.counters.sync_out_of_order == 0


def test_mobilesim_answers_out_of_order_syncs_with_the_number_sent():
    d = Driver(MockRobot(profile="mobilesim"))
    d.send(SYNC2)
    assert d.run(0.05)[0].startswith(b"\x02MobileSim\x00")
    d.send(SYNC1)  # after SYNC2 a bare 01 is OPEN
    d.run(0.01)
    assert d.robot.is_open
    d2 = Driver(MockRobot(profile="mobilesim"))
    d2.send(SYNC1)
    assert d2.run(0.05) == [b"\x01"]
    d2.send(SYNC0)
    d2.send(SYNC2)
    assert [b[0] for b in d2.run(0.1)] == [0x00, 0x02]
    assert d2.robot.counters.sync_out_of_order == 0
