# ruff: noqa: PT018
"""ThreadLink (real time, ``--port mock``), SimLink pacing, and every fault-injection kind.

Real-time tests synchronise on the link itself (its ``read`` blocks on a condition variable
with a timeout) and bound every wait; none sleeps and hopes.
"""

from __future__ import annotations

import math
import time

import pytest

from firmware_mock import Faults, MockRobot, SimLink, ThreadLink
from p2dx.clock import SimClock
from p2dx.errors import LinkClosed
from tests.firmware_mock.fm_wire import Driver, H, parse_sip, ref_checksum, split_packets
from tests.helpers import wait_for

OPEN_INT1 = H("FA FB 06 01 3B 01 00 02 3B")
ENABLE_1 = H("FA FB 06 04 3B 01 00 05 3B")
VEL_300 = H("FA FB 06 0B 3B 2C 01 37 3C")
PULSE = H("FA FB 03 00 00 00")


def raw_packets(stream: bytes) -> list[tuple[bytes, bool]]:
    """Split a stream at FA FB headers by the count byte: [(body, checksum ok)]."""
    out = []
    i = 0
    while i + 3 <= len(stream):
        assert stream[i : i + 2] == b"\xfa\xfb", stream[i : i + 8].hex()
        n = stream[i + 2]
        if i + 3 + n > len(stream):
            break
        body = stream[i + 3 : i + 1 + n]
        ck = stream[i + 1 + n : i + 3 + n]
        out.append((body, ref_checksum(body) == (ck[0] << 8 | ck[1])))
        i += 3 + n
    return out


class _Reader:
    """Collect whole packets from a Transport, with a bounded wait for each."""

    def __init__(self, link) -> None:
        self.link = link
        self.buf = b""

    def packet(self, timeout_s: float = 3.0) -> tuple[bytes, float]:
        """The next packet body and the monotonic time its last byte arrived."""
        end = time.monotonic() + timeout_s
        while True:
            if len(self.buf) >= 3 and len(self.buf) >= 3 + self.buf[2]:
                n = self.buf[2]
                (body,) = split_packets(self.buf[: 3 + n])
                self.buf = self.buf[3 + n :]
                return body, time.monotonic()
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no packet within {timeout_s} s (have {self.buf.hex()})")
            self.buf += self.link.read(256, min(left, 0.5))


# ---------------------------------------------------------------------- ThreadLink
def test_threadlink_handshake_sips_at_10hz_and_close_stops_thread():
    robot = MockRobot("paper")
    now0, t_made = robot.now, time.monotonic()
    link = ThreadLink(robot)
    try:
        rd = _Reader(link)
        for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01"):
            link.write(H(sync))
            assert rd.packet()[0] == H(sync)[3:4]  # echoed byte for byte
        link.write(H("FA FB 03 02 00 02"))
        assert rd.packet()[0] == b"\x02navfusion-mock\x00Pioneer\x00p2dx\x00"
        t_open = time.monotonic()
        link.write(OPEN_INT1)
        arrivals = []
        for _ in range(6):
            body, t = rd.packet()
            assert body[0] == 0x32 and parse_sip(body).flags & 1 == 0
            arrivals.append(t)
        # SIP k is sent at firmware time >= OPEN + (k - 1) * 100 ms and the firmware clock
        # never runs ahead of the monotonic clock: six SIPs take at least 0.5 s of real time.
        assert arrivals[-1] - t_open >= 0.5 - 0.005
        assert arrivals[-1] - t_open < 0.6 + 2.5  # and not much more (generous for a busy CI)
        assert robot.counters.sips_sent >= 6
        # firmware time follows the monotonic clock from the link's creation
        assert robot.now - now0 == pytest.approx(time.monotonic() - t_made, abs=0.25)
    finally:
        link.close()
    assert not link.running  # close() joined the robot thread
    frozen = robot.now
    with pytest.raises(LinkClosed):
        link.read(10, 0.05)
    with pytest.raises(LinkClosed):
        link.write(PULSE)
    assert robot.now == frozen  # nobody advances the firmware any more
    link.close()  # idempotent


def test_threadlink_disconnect_fault_ends_thread_and_reads_raise():
    f = Faults()
    robot = MockRobot(faults=f, t0=0.0)
    link = ThreadLink(robot)
    try:
        f.add("disconnect", at_s=robot.now + 0.2)
        rd = _Reader(link)
        link.write(PULSE)
        assert rd.packet()[0] == b"\x00"
        with pytest.raises(LinkClosed):
            rd.packet(timeout_s=3.0)
        wait_for(lambda: not link.running, 3.0, "the robot thread to end")
        assert robot.link_down
    finally:
        link.close()


def test_threadlink_wrong_client_baud_garbles_both_ways():
    robot = MockRobot()
    link = ThreadLink(robot, baud=38400)
    try:
        link.write(PULSE)
        end = time.monotonic() + 0.3
        got = b""
        while time.monotonic() < end:
            got += link.read(64, 0.05)
        assert PULSE not in got
        assert robot.counters.garbage_bytes > 0
        link.set_baud(9600)
        assert link.baud == 9600
        rd = _Reader(link)
        link.write(PULSE)
        assert rd.packet()[0] == b"\x00"
    finally:
        link.close()


# ---------------------------------------------------------------------- SimLink pacing
def test_simlink_delivers_a_packet_when_its_last_byte_has_left_the_uart():
    r = MockRobot("paper", profile="mobilesim")
    clock = SimClock()
    link = SimLink(r, clock)
    for k in (0, 1, 2):
        link.write(bytes((0xFA, 0xFB, 3, k, 0, k)))
        link.read(64, 1.0)
    link.write(OPEN_INT1)
    t0 = clock.now()
    first = link.read(256, 1.0)  # the first SIP, sent at the next 100 ms tick
    t1 = clock.now()
    assert len(first) == 89  # 16 readings + extended tail
    t_sip = math.ceil(t0 * 10 + 1e-9) / 10
    assert t1 == pytest.approx(t_sip + 89 / 960, abs=1e-6)  # 9600 baud, 8N1, not a tick later
    # reading byte by byte: byte k arrives at t_sip + k / 960
    r2 = link.read(256, 1.0)
    t2 = clock.now()
    assert len(r2) == 89 and t2 == pytest.approx(t_sip + 0.1 + 89 / 960, abs=1e-6)


# ---------------------------------------------------------------------- faults
def _open_driver(robot) -> Driver:
    d = Driver(robot)
    d.handshake()
    return d


def _stream(robot, seconds: float, step: float = 0.01, pulse_every: float | None = None):
    """Raw output with arrival times: [(t, body, checksum ok)] over ``seconds``."""
    out = []
    buf = b""
    t_end = robot.now + seconds
    next_pulse = robot.now
    while robot.now < t_end - 1e-9:
        if pulse_every is not None and robot.now >= next_pulse - 1e-9:
            robot.receive(PULSE)
            next_pulse += pulse_every
        robot.advance_to(robot.now + step + 1e-9)
        buf += robot.read_output()
        pk = raw_packets(buf)
        used = sum(3 + len(b) + 2 for b, _ in pk)
        buf = buf[used:]
        out += [(round(robot.now, 3), b, ok) for b, ok in pk]
    return out


def test_fault_corrupt_r2c_flips_one_bit_in_each_packet_of_the_window():
    f = Faults(seed=1)
    f.add("corrupt", at_s=0.45, duration_s=0.3)  # the SIPs sent at 0.5, 0.6, 0.7
    r = MockRobot(faults=f)
    _open_driver(r)
    pk = _stream(r, 1.2)
    bad = [t for t, _, ok in pk if not ok]
    assert len(bad) == 3 and all(0.5 <= t <= 0.8 for t in bad)
    assert sum(1 for _, _, ok in pk if ok) >= 8
    assert f.faults[0].hits == 3


def test_fault_corrupt_c2r_makes_the_robot_reject_the_command():
    f = Faults(seed=2)
    r = MockRobot(faults=f)
    d = _open_driver(r)
    d.send(ENABLE_1)
    f.add("corrupt", at_s=r.now, direction="c2r")  # duration 0: only the next chunk
    d.send(VEL_300)
    d.run(1.0)
    assert r.velocity == (0.0, 0.0)
    assert r.counters.bad_packets + r.counters.garbage_bytes > 0
    d.send(VEL_300)  # the fault is spent: the next one is obeyed
    d.run(1.5)
    assert r.velocity[0] == pytest.approx(0.3)


def test_fault_drop_c2r_and_count_limit():
    f = Faults()
    r = MockRobot(faults=f)
    d = _open_driver(r)
    d.send(ENABLE_1)
    f.add("drop", at_s=r.now, duration_s=10.0, direction="c2r", count=2)
    d.send(VEL_300)  # dropped
    d.send(VEL_300)  # dropped
    d.run(0.5)
    assert r.velocity == (0.0, 0.0)
    d.send(VEL_300)  # count exhausted: delivered
    d.run(1.5)
    assert r.velocity[0] == pytest.approx(0.3)
    assert f.faults[0].hits == 2


def test_fault_drop_with_zero_duration_hits_only_the_first_packet():
    f = Faults()
    f.add("drop", at_s=0.45)  # duration 0: the first packet at or after 0.45 s
    r = MockRobot(faults=f)
    _open_driver(r)
    sips = [t for t, b, _ in _stream(r, 1.5) if b[0] in (0x32, 0x33)]
    assert f.faults[0].hits == 1
    assert not any(0.5 <= t < 0.6 for t in sips)  # the 0.5 s SIP never arrived
    assert any(0.6 <= t < 0.7 for t in sips) and any(0.7 <= t < 0.8 for t in sips)


def test_fault_delay_r2c_holds_a_packet_back_and_it_arrives_out_of_order():
    f = Faults()
    f.add("delay", at_s=0.95, duration_s=0.1, delay_s=0.25)  # only the SIP sent at 1.0 s
    r = MockRobot(faults=f)
    d = _open_driver(r)
    d.send(ENABLE_1)
    d.send(VEL_300)
    pk = _stream(r, 2.0, pulse_every=0.5)
    xs = [(t, parse_sip(b).xpos) for t, b, ok in pk if ok and b[0] in (0x32, 0x33)]
    assert all(ok for _, _, ok in pk)
    drops = [i for i in range(1, len(xs)) if xs[i][1] < xs[i - 1][1]]
    assert len(drops) == 1  # exactly one SIP arrived after newer ones
    t_late = xs[drops[0]][0]
    assert 1.25 <= t_late < 1.35  # sent at 1.0 s, held 0.25 s, then ~40 ms on the wire
    assert not any(1.0 <= t < 1.1 for t, _ in xs)  # nothing arrived in its slot
    assert f.faults[0].hits == 1


def test_fault_hook_sees_every_packet_and_may_drop_or_rewrite():
    seen = []

    def hook(direction, t, data):
        seen.append((direction, data[3] if len(data) > 3 else None))
        if direction == "r2c" and data[3] == 0x00:
            return None  # drop SYNC0 echoes
        if direction == "c2r" and data == VEL_300:
            return H("FA FB 06 0B 3B 64 00 6F 3B")  # VEL 100 instead
        return data

    r = MockRobot(faults=Faults(hook=hook))
    r.receive(PULSE)
    r.advance_to(0.05)
    assert r.read_output() == b""  # the echo was dropped by the hook
    r.receive(H("FA FB 03 01 00 01"))
    r.advance_to(0.1)
    assert r.read_output() == H("FA FB 03 01 00 01")
    d = Driver(r)
    d.send(H("FA FB 03 02 00 02"))
    d.send(H("FA FB 03 01 00 01"))
    d.send(ENABLE_1)
    d.send(VEL_300)
    d.run(1.5)
    assert r.velocity[0] == pytest.approx(0.1)
    assert ("c2r", 0x00) in seen and ("r2c", 0x01) in seen
    assert ("r2c", 0x33) in seen  # SIPs (moving) pass through the hook too


def test_fault_disconnect_sets_link_down_at_its_time_and_simlink_raises():
    f = Faults()
    r = MockRobot(faults=f)
    d = _open_driver(r)
    f.add("disconnect", at_s=r.now + 0.5)
    d.run(0.45)
    assert not r.link_down
    d.run(0.1)
    assert r.link_down and f.faults[0].hits == 1
    link = SimLink(r, SimClock(r.now))
    with pytest.raises(LinkClosed):
        link.read(100, 0.5)


def test_faults_reject_unknown_kind():
    with pytest.raises(ValueError, match="unknown fault kind"):
        Faults().add("explode", at_s=0)
