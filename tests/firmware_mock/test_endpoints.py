# ruff: noqa: PT018
"""The mock over a real pty (opened with pyserial) and over TCP on 127.0.0.1."""

from __future__ import annotations

import socket
import threading
import time

import hypothesis.strategies as st
import pytest
import serial
from hypothesis import given, settings

from firmware_mock import MockRobot, PtyEndpoint, TcpEndpoint, serve_pty, serve_tcp
from tests.firmware_mock.fm_wire import H, parse_sip, split_packets
from tests.helpers import wait_for


def _read_packets(read, want_types, timeout=3.0):
    """Read until a packet of each wanted type arrived (bounded by ``timeout``)."""
    buf = b""
    bodies = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        buf += read()
        i = buf.find(b"\xfa\xfb")
        while i >= 0 and len(buf) >= i + 3 and len(buf) >= i + 3 + buf[i + 2]:
            n = buf[i + 2]
            bodies += split_packets(buf[i : i + 3 + n])
            buf = buf[i + 3 + n :]
            i = buf.find(b"\xfa\xfb")
        if want_types <= {b[0] for b in bodies}:
            return bodies
    raise AssertionError(f"timed out; got {[hex(b[0]) for b in bodies]}")


@pytest.fixture
def pty_mock():
    robot = MockRobot("paper")
    ep = PtyEndpoint(robot)
    stop = threading.Event()
    closed = threading.Event()  # set by the serving thread when a session closes

    def on_event(kind, detail):
        if kind == "close":
            closed.set()

    th = threading.Thread(target=ep.serve, args=(stop, on_event), daemon=True)
    th.start()
    ep.closed = closed
    yield ep, robot
    stop.set()
    th.join(5)
    ep.close()


@pytest.mark.pty
def test_pty_handshake_sips_and_reopen(pty_mock):
    ep, robot = pty_mock
    for _ in range(2):  # the client closes and reopens the tty
        ep.closed.clear()
        with serial.Serial(ep.path, 9600, timeout=0.05) as s:
            s.write(H("FA FB 03 00 00 00"))
            # bytes of the last session's SIP still in the paced UART may come first, as on a
            # real wire: the echo must arrive, not necessarily be the first packet
            assert b"\x00" in _read_packets(lambda s=s: s.read(64), {0x00}, 10.0)
            s.write(H("FA FB 03 01 00 01"))
            _read_packets(lambda s=s: s.read(64), {0x01}, 10.0)
            s.write(H("FA FB 03 02 00 02"))
            _read_packets(lambda s=s: s.read(64), {0x02}, 10.0)
            s.write(H("FA FB 06 01 3B 01 00 02 3B"))  # OPEN int 1
            sips = _read_packets(lambda s=s: s.read(256), {0x32}, 10.0)
            assert parse_sip(next(b for b in sips if b[0] == 0x32)).sonar
            s.write(H("FA FB 06 02 3B 01 00 03 3B"))  # CLOSE int 1
            s.flush()
        assert ep.closed.wait(10.0), "the mock never closed the session"
        assert not robot.is_open
        wait_for(lambda: robot.uart.queued == 0, 10.0, "the mock's UART to drain")


@pytest.mark.pty
def test_pty_baud_mismatch_garbles(pty_mock):
    ep, robot = pty_mock
    with serial.Serial(ep.path, 38400, timeout=0.05) as s:
        assert ep.client_baud() == 38400
        s.write(H("FA FB 03 00 00 00"))
        got = b""
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            got += s.read(64)
        assert H("FA FB 03 00 00 00") not in got
        assert robot.counters.garbage_bytes > 0


@pytest.mark.tcp
def test_tcp_mobilesim_session_close_and_second_client():
    robot = MockRobot("paper", profile="mobilesim", paced=False)
    ep = TcpEndpoint(robot, "127.0.0.1", 0)
    stop = threading.Event()
    events = []
    th = threading.Thread(target=ep.serve, args=(stop, lambda k, d: events.append(k)), daemon=True)
    th.start()
    try:
        for _ in range(2):  # a second client connects after the first leaves
            with socket.create_connection((ep.host, ep.port), timeout=3) as c:
                c.settimeout(0.1)

                def rd(c=c):
                    try:
                        return c.recv(4096)
                    except TimeoutError:
                        return b""

                for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01", "FA FB 03 02 00 02"):
                    c.sendall(H(sync))
                    _read_packets(rd, {H(sync)[3]})
                c.sendall(H("FA FB 06 01 3B 01 00 02 3B") + H("FA FB 06 12 3B 01 00 13 3B"))
                bodies = _read_packets(rd, {0x32, 0x20})
                assert all(b[0] != 0x33 for b in bodies)
                c.sendall(H("FA FB 06 02 3B 01 00 03 3B"))  # CLOSE ends the session
                c.settimeout(3)
                end = time.monotonic() + 3
                while time.monotonic() < end:
                    try:
                        if c.recv(4096) == b"":
                            break
                    except (TimeoutError, ConnectionResetError):
                        break
                else:
                    raise AssertionError("server did not close the socket")
        assert events.count("connect") == 2
    finally:
        stop.set()
        th.join(5)
        ep.close()


def _tcp_reader(c):
    def rd():
        try:
            return c.recv(4096)
        except TimeoutError:
            return b""

    return rd


@pytest.mark.tcp
def test_serve_tcp_second_client_after_first_leaves_robot_open():
    """p2os over TCP (serial-bridge style): the first client leaves without CLOSE; the second
    finds the robot still open (SIPs answer its SYNC0), recovers with CLOSE, then syncs."""
    robot = MockRobot("paper")
    stop = threading.Event()
    events: list[tuple[str, str]] = []
    listening = threading.Event()

    def on_event(kind, detail):
        events.append((kind, detail))
        if kind == "listening":
            listening.set()

    th = threading.Thread(
        target=serve_tcp, args=(robot, "127.0.0.1", 0, stop, on_event), daemon=True
    )
    th.start()
    try:
        assert listening.wait(5)
        port = int(events[0][1].rsplit(":", 1)[1])
        with socket.create_connection(("127.0.0.1", port), timeout=3) as c:
            c.settimeout(0.1)
            rd = _tcp_reader(c)
            for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01", "FA FB 03 02 00 02"):
                c.sendall(H(sync))
                _read_packets(rd, {H(sync)[3]})
            c.sendall(H("FA FB 03 01 00 01"))  # bare OPEN (p2os)
            _read_packets(rd, {0x32})
        # the first client is gone; the robot stays open
        end = time.monotonic() + 3
        while not any(k == "disconnect" for k, _ in events) and time.monotonic() < end:
            listening.wait(0.01)
        assert any(k == "disconnect" and "client closed" in d for k, d in events)
        assert robot.is_open
        with socket.create_connection(("127.0.0.1", port), timeout=3) as c:
            c.settimeout(0.1)
            rd = _tcp_reader(c)
            c.sendall(H("FA FB 03 00 00 00"))  # SYNC0 to an open robot is a PULSE: SIPs
            assert {b[0] for b in _read_packets(rd, {0x32})} <= {0x32}
            c.sendall(H("FA FB 06 02 3B 01 00 03 3B"))  # CLOSE int 1
            end = time.monotonic() + 3
            while robot.is_open and time.monotonic() < end:
                listening.wait(0.01)
            assert not robot.is_open
            c.sendall(H("FA FB 03 00 00 00"))
            got = _read_packets(rd, {0x00})
            assert got[-1] == b"\x00"  # syncs again
        assert [k for k, _ in events].count("connect") == 2
    finally:
        stop.set()
        th.join(5)
    assert not th.is_alive()


@pytest.mark.slow
@pytest.mark.pty
def test_pty_survives_client_leaving_without_close_and_reopening_via_symlink(tmp_path):
    link = tmp_path / "robot"
    robot = MockRobot("paper", profile="mobilesim")  # 16 readings per SIP: fills up faster
    stop = threading.Event()
    events: list[str] = []
    ready = threading.Event()

    def on_event(kind, detail):
        events.append(kind)
        if kind == "listening":
            ready.set()

    th = threading.Thread(target=serve_pty, args=(robot, link, stop, on_event), daemon=True)
    th.start()
    try:
        assert ready.wait(5) and link.is_symlink()
        with serial.Serial(str(link), 9600, timeout=0.05) as s:
            for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01", "FA FB 03 02 00 02"):
                s.write(H(sync))
                _read_packets(lambda s=s: s.read(64), {H(sync)[3]})
            s.write(H("FA FB 03 01 00 01"))  # OPEN
            s.write(H("FA FB 06 13 3B 02 00 15 3B"))  # ENCODER 2 and IOREQUEST 2: more output
            s.write(H("FA FB 06 28 3B 02 00 2A 3B"))
            _read_packets(lambda s=s: s.read(256), {0x32, 0x90, 0xF0})
            sent = robot.uart.bytes_sent
        # gone without CLOSE; nobody reads, the mock keeps streaming into the pty past the
        # 2 KiB it keeps unread (then it discards, as a wire with nobody listening would)
        end = time.monotonic() + 10
        while robot.uart.bytes_sent < sent + 2300 and time.monotonic() < end:
            ready.wait(0.05)
        assert robot.uart.bytes_sent >= sent + 2300 and robot.is_open
        with serial.Serial(str(link), 9600, timeout=0.05) as s:
            s.reset_input_buffer()
            s.write(H("FA FB 03 00 00 00"))
            sips = _read_packets(lambda s=s: s.read(256), {0x32})
            assert parse_sip(next(b for b in sips if b[0] == 0x32)).sonar
            s.write(H("FA FB 06 02 3B 01 00 03 3B"))  # recover: CLOSE
            end = time.monotonic() + 3
            while robot.is_open and time.monotonic() < end:
                ready.wait(0.01)
            assert not robot.is_open
            s.reset_input_buffer()
            s.write(H("FA FB 03 00 00 00"))
            assert _read_packets(lambda s=s: s.read(64), {0x00})[-1] == b"\x00"
        assert events.count("open") >= 1 and "close" in events
    finally:
        stop.set()
        th.join(5)
    assert not th.is_alive()
    assert not link.exists() and not link.is_symlink()  # serve_pty removed its symlink


def _serve_in_thread(ep):
    stop = threading.Event()
    events: list[tuple[str, str]] = []
    th = threading.Thread(
        target=ep.serve, args=(stop, lambda k, d: events.append((k, d))), daemon=True
    )
    th.start()
    return stop, th, events


@pytest.mark.slow
@pytest.mark.tcp
def test_tcp_p2os_next_client_gets_no_stale_bytes_from_the_time_nobody_was_connected():
    """A serial bridge with nobody connected loses the robot's bytes: a client that connects
    after the previous one left the robot open gets only what is sent after it connected."""
    robot = MockRobot("paper")  # p2os, paced at 9600 baud (960 bytes/s at most)
    ep = TcpEndpoint(robot, "127.0.0.1", 0)
    stop, th, events = _serve_in_thread(ep)
    try:
        with socket.create_connection((ep.host, ep.port), timeout=3) as c:
            c.settimeout(0.1)
            rd = _tcp_reader(c)
            for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01", "FA FB 03 02 00 02"):
                c.sendall(H(sync))
                _read_packets(rd, {H(sync)[3]})
            c.sendall(H("FA FB 03 01 00 01"))  # OPEN
            c.sendall(H("FA FB 06 13 3B 02 00 15 3B"))  # ENCODER 2 and IOREQUEST 2: more output
            c.sendall(H("FA FB 06 28 3B 02 00 2A 3B"))
            _read_packets(rd, {0x32, 0x90, 0xF0})
        wait_for(lambda: any(k == "disconnect" for k, _ in events), 3, "the disconnect")
        sent = robot.uart.bytes_sent
        # ~80 bytes per SIP cycle keep leaving the UART with nobody connected (~1.5 s)
        wait_for(lambda: robot.uart.bytes_sent > sent + 1200, 10, "robot output")
        assert robot.is_open and ep.bytes_discarded > 1000
        assert robot.uart.unread < 200  # not piling up in memory either
        t0 = time.monotonic()
        with socket.create_connection((ep.host, ep.port), timeout=3) as c:
            c.settimeout(0.05)
            got = b""
            while time.monotonic() - t0 < 0.2:
                got += _tcp_reader(c)()
            elapsed = time.monotonic() - t0
            # only what the UART sent since the connect (at most 960 bytes/s, plus the SIP
            # cycle under way): before the fix ~1200 stale bytes arrived at once
            assert len(got) <= 960 * elapsed + 100, (len(got), elapsed)
            c.settimeout(0.1)
            rd = _tcp_reader(c)
            c.sendall(H("FA FB 03 00 00 00"))  # SYNC0 to the open robot: a PULSE; SIPs
            assert 0x32 in {b[0] for b in _read_packets(rd, {0x32})}
            c.sendall(H("FA FB 06 02 3B 01 00 03 3B"))  # recover: CLOSE int 1
            wait_for(lambda: not robot.is_open, 3, "CLOSE")
            c.sendall(H("FA FB 03 00 00 00"))
            assert _read_packets(rd, {0x00})[-1] == b"\x00"  # syncs again
    finally:
        stop.set()
        th.join(5)
        ep.close()
    assert not th.is_alive()


@pytest.mark.tcp
def test_tcp_client_that_stops_reading_then_resumes_gets_only_whole_packets():
    """A client whose TCP window stays full: unsent bytes wait (bounded), then whole packets
    are dropped and counted; once it reads again every byte frames cleanly."""
    from p2dx.protocol.framer import Framer

    robot = MockRobot("paper", profile="mobilesim", paced=False)
    ep = TcpEndpoint(robot, "127.0.0.1", 0, tx_limit_bytes=4096, send_buffer_bytes=4096)
    stop, th, events = _serve_in_thread(ep)
    fr = Framer()
    bodies: list[bytes] = []
    try:
        c = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        c.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a small window
        c.settimeout(3)
        c.connect((ep.host, ep.port))
        with c:
            c.settimeout(0.1)

            def rd():
                try:
                    data = c.recv(65536)
                except TimeoutError:
                    return b""
                bodies.extend(bytes(p.body) for p in fr.feed(data))
                return data

            for sync in ("FA FB 03 00 00 00", "FA FB 03 01 00 01", "FA FB 03 02 00 02"):
                c.sendall(H(sync))
                _read_packets(rd, {H(sync)[3]})
            c.sendall(H("FA FB 06 01 3B 01 00 02 3B"))  # OPEN int 1
            wait_for(lambda: robot.is_open, 3, "OPEN")
            # CONFIG requests (~150 bytes each reply) in batches of 20, nothing read: the
            # socket buffers fill, then the 4 KiB queue, then whole packets are dropped
            n_req = 0
            for _ in range(30):
                c.sendall(H("FA FB 06 12 3B 01 00 13 3B") * 20)
                n_req += 20
                wait_for(lambda n=n_req: robot.counters.commands >= n, 5, "the requests")
                if ep.packets_dropped > 5:
                    break
            n_before = len(bodies)
            end = time.monotonic() + 0.6  # resume reading: the backlog, then the SIP stream
            while time.monotonic() < end:
                rd()
        st = fr.stats
        assert st.checksum_errors == 0 and st.bad_counts == 0 and st.garbage_bytes == 0, st
        assert fr.pending < 256  # at most the start of one packet still on its way
        assert ep.packets_dropped > 5
        later = bodies[n_before:]
        n_cfg = sum(1 for b in later if b[0] == 0x20)
        assert 0 < n_cfg < n_req  # some CONFIG replies arrived whole, the rest were dropped whole
        assert sum(1 for b in later[-3:] if b[0] == 0x32) >= 1  # SIPs flow again
    finally:
        stop.set()
        th.join(5)
        ep.close()
    assert not th.is_alive()


@settings(max_examples=60, deadline=None)
@given(
    payloads=st.lists(st.binary(max_size=60), min_size=1, max_size=40),
    cuts=st.lists(st.integers(1, 50), min_size=1, max_size=40),
    drains=st.lists(st.integers(0, 200), min_size=1, max_size=40),
    limit=st.integers(1, 300),
)
@pytest.mark.slow
def test_tx_queue_only_ever_drops_whole_packets(payloads, cuts, drains, limit):
    """Packets arriving in arbitrary pieces, a client taking arbitrary amounts: what it gets
    is always whole packets, in order (a subsequence of what the robot sent)."""
    from firmware_mock.endpoints import TxQueue
    from tests.firmware_mock.fm_wire import pkt

    packets = [pkt((bytes((0x90 + k % 16,)) + b).hex()) for k, b in enumerate(payloads)]
    stream = b"".join(packets)
    q = TxQueue(limit)
    got = b""
    i = k = 0
    while i < len(stream):
        q.push(stream[i : i + cuts[k % len(cuts)]])
        i += cuts[k % len(cuts)]
        n = min(drains[k % len(drains)], len(q.buf))
        got += bytes(q.buf[:n])
        q.sent(n)
        k += 1
    got += bytes(q.buf)
    bodies = split_packets(got)  # asserts: only whole, checksum-valid packets
    kept = iter(packets)
    assert all(any(pkt(b.hex()) == p for p in kept) for b in bodies)  # in order, none twice
    assert len(bodies) + q.packets_dropped == len(packets)
    assert len(got) + q.bytes_dropped == len(stream)
