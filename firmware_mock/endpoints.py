"""Real-time endpoints: the mock behind a pseudo-terminal or a TCP port.

Both run the robot on :func:`time.monotonic` in the calling thread until ``stop`` is set.
Events (``on_event(kind, detail)``) report where to connect, clients, sessions:
``listening``, ``connect``, ``disconnect``, ``open``, ``close``, ``refused`` (a second TCP
client turned away).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import pty
import select
import socket
import termios
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

from firmware_mock.controller import MockRobot
from firmware_mock.simlink import garble

EventFn = Callable[[str, str], None]

_SPEEDS = {
    getattr(termios, f"B{b}"): b
    for b in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400)
    if hasattr(termios, f"B{b}")
}


def _noop(kind: str, detail: str) -> None:
    pass


class _Clocked:
    """Maps monotonic time onto the robot's firmware time."""

    def __init__(self, robot: MockRobot) -> None:
        self.robot = robot
        self._t0 = time.monotonic() - robot.now
        self._was_open = robot.is_open

    def now(self) -> float:
        return time.monotonic() - self._t0

    def advance(self) -> None:
        self.robot.advance_to(self.now())

    def wait_s(self) -> float:
        """How long the loop may sleep before the robot has something to do."""
        nxt = self.robot.next_output_time()
        return max(0.0, min(0.010, nxt - self.now()))

    def session_events(self, on_event: EventFn) -> None:
        o = self.robot.is_open
        if o != self._was_open:
            on_event("open" if o else "close", "")
            self._was_open = o


class PtyEndpoint:
    """The mock on a pseudo-terminal.

    The slave is put in raw mode at once and kept open by the mock, so a client can close and
    reopen the path as often as it likes. ``path`` is the tty to give the client; ``symlink``
    (optional) is a stable name pointing at it. If ``emulate_baud``, the client's tty speed
    (read with termios) must match the robot's HOST baud, otherwise bytes are garbled both ways.
    """

    def __init__(
        self, robot: MockRobot, symlink: str | Path | None = None, emulate_baud: bool = True
    ) -> None:
        self.robot = robot
        self.master, self.slave = pty.openpty()
        tty.setraw(self.slave)
        attrs = termios.tcgetattr(self.slave)
        attrs[4] = attrs[5] = termios.B9600
        termios.tcsetattr(self.slave, termios.TCSANOW, attrs)
        fl = fcntl.fcntl(self.master, fcntl.F_GETFL)
        fcntl.fcntl(self.master, fcntl.F_SETFL, fl | os.O_NONBLOCK)
        self.path = os.ttyname(self.slave)
        self.symlink = Path(symlink) if symlink else None
        if self.symlink is not None:
            if self.symlink.is_symlink() or self.symlink.exists():
                self.symlink.unlink()
            self.symlink.symlink_to(self.path)
        self.emulate_baud = emulate_baud
        self.bytes_dropped = 0

    def client_baud(self) -> int | None:
        """The line speed the client set on the tty (bits/s), or None if unknown."""
        try:
            attrs = termios.tcgetattr(self.slave)
        except termios.error:
            return None
        return _SPEEDS.get(attrs[5])

    def _mismatch(self) -> bool:
        if not self.emulate_baud:
            return False
        b = self.client_baud()
        return b is not None and b != self.robot.baud

    def serve(self, stop: threading.Event, on_event: EventFn = _noop) -> None:
        """Run until ``stop`` is set."""
        clk = _Clocked(self.robot)
        on_event("listening", f"pty {self.path}")
        last_rx = -1e9
        active = False
        while not stop.is_set():
            r, _, _ = select.select([self.master], [], [], clk.wait_s())
            clk.advance()
            if r:
                try:
                    data = os.read(self.master, 4096)
                except OSError as exc:
                    if exc.errno not in (errno.EIO, errno.EAGAIN):
                        raise
                    data = b""
                if data:
                    if not active:
                        active = True
                        self.robot.new_parser()  # a new client's bytes: nothing of the last
                        on_event("connect", self.path)
                    last_rx = clk.now()
                    self.robot.receive(garble(data) if self._mismatch() else data)
            if active and clk.now() - last_rx > 5.0:
                active = False
                on_event("disconnect", f"{self.path} (silent 5 s)")
            clk.advance()
            self._write(self.robot.read_output())
            clk.session_events(on_event)

    def _write(self, out: bytes) -> None:
        if not out:
            return
        if self._mismatch():
            out = garble(out)
        # Nobody reading: a real wire loses the bytes; keep at most 2 KiB unread.
        with contextlib.suppress(OSError):
            pending = int.from_bytes(
                fcntl.ioctl(self.slave, termios.FIONREAD, b"\0\0\0\0"), "little"
            )
            if pending > 2048:
                termios.tcflush(self.slave, termios.TCIFLUSH)
        try:
            n = os.write(self.master, out)
            self.bytes_dropped += len(out) - n
        except BlockingIOError:
            self.bytes_dropped += len(out)

    def close(self) -> None:
        """Close both pty ends and remove the symlink."""
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.symlink is not None and self.symlink.is_symlink():
            self.symlink.unlink()


class TxQueue:
    """Robot -> client bytes a slow TCP client has not taken yet, dropped whole packets at a time.

    Bytes are appended as the robot's UART delivers them (packets may arrive in pieces);
    :meth:`push` follows the ``FA FB count`` framing, so when more than ``limit`` bytes are
    waiting a new packet is dropped whole (its remaining pieces too) and counted, as a UART
    overrun would: the client never sees part of a packet. Bytes outside packets pass through.
    """

    def __init__(self, limit: int) -> None:
        self.buf = bytearray()
        self.limit = limit
        self.packets_dropped = 0
        self.bytes_dropped = 0
        self._need = 0  # bytes left of the current packet after its count byte
        self._hdr = 0  # header bytes of the current packet seen (0: between packets)
        self._keep = True  # the current packet is being kept

    def push(self, data: bytes) -> None:
        """Queue the robot's next bytes (any chunking)."""
        n = len(data)
        i = 0
        buf = self.buf
        while i < n:
            if self._need:
                k = min(self._need, n - i)
                if self._keep:
                    buf += data[i : i + k]
                else:
                    self.bytes_dropped += k
                self._need -= k
                i += k
                continue
            b = data[i]
            if self._hdr == 1 and b != 0xFB:
                self._hdr = 0  # the FA was not a header: look at this byte afresh
            elif self._hdr == 2:
                self._hdr = 0
                self._need = b
                if not self._keep:
                    self.packets_dropped += 1
                self._put(b)
                i += 1
                continue
            elif self._hdr == 1:
                self._hdr = 2
                self._put(b)
                i += 1
                continue
            if b == 0xFA:
                self._hdr = 1
                self._keep = len(buf) < self.limit  # decided once per packet
            elif len(buf) >= self.limit:
                self._keep = False
            else:
                self._keep = True
            self._put(b)
            i += 1

    def _put(self, b: int) -> None:
        if self._keep:
            self.buf.append(b)
        else:
            self.bytes_dropped += 1

    def sent(self, n: int) -> None:
        """The first ``n`` queued bytes went out."""
        del self.buf[:n]

    def clear(self) -> None:
        """Forget the queue (the client is gone); the framing restarts."""
        self.buf.clear()
        self._need = self._hdr = 0
        self._keep = True


class TcpEndpoint:
    """The mock on a TCP port, one client at a time (MobileSim / serial-bridge style).

    A second client while one is served is refused: its connection is accepted and closed at
    once (a ``refused`` event, ``clients_refused``), so it fails fast with "closed by the other
    end" instead of waiting unanswered in the backlog. With
    the mobilesim profile every connection is a new session (CLOSE ends it); with p2os the
    robot keeps its state across connections, like a robot behind a serial-to-TCP bridge.
    While no client is connected the robot's output is discarded (counted in
    ``bytes_discarded``), as a bridge with nobody connected loses the serial bytes: a new
    client gets only what the robot sends after it connected (the tail of a packet on the
    wire at that moment included).

    The socket is non-blocking; bytes the client's TCP window cannot take yet wait in a
    queue of at most ``tx_limit_bytes`` and are sent when the socket is writable. Beyond
    that whole packets are dropped and counted (``packets_dropped``), never part of one.
    ``send_buffer_bytes`` sets SO_SNDBUF of accepted connections (None: the OS default).
    """

    def __init__(
        self,
        robot: MockRobot,
        host: str = "127.0.0.1",
        port: int = 8101,
        *,
        tx_limit_bytes: int = 65536,
        send_buffer_bytes: int | None = None,
    ) -> None:
        self.robot = robot
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.listen(4)
        self.host, self.port = self.sock.getsockname()[:2]
        self.send_buffer_bytes = send_buffer_bytes
        self._tx = TxQueue(tx_limit_bytes)
        self.bytes_discarded = 0
        """Robot output thrown away because no client was connected (bytes)."""
        self.clients_refused = 0
        """Clients turned away (connection closed at once) because another one was served."""

    @property
    def packets_dropped(self) -> int:
        """Packets dropped whole because a client did not read for too long."""
        return self._tx.packets_dropped

    def _discard_output(self) -> None:
        self.bytes_discarded += len(self.robot.read_output())

    def serve(self, stop: threading.Event, on_event: EventFn = _noop) -> None:
        """Accept and serve clients until ``stop`` is set."""
        on_event("listening", f"tcp {self.host}:{self.port}")
        clk = _Clocked(self.robot)
        while not stop.is_set():
            r, _, _ = select.select([self.sock], [], [], 0.05)
            clk.advance()
            self._discard_output()  # nobody connected: the bytes are lost, not stored
            if not r:
                continue
            try:
                conn, addr = self.sock.accept()
            except OSError:
                continue
            peer = f"{addr[0]}:{addr[1]}"
            on_event("connect", peer)
            if self.robot.profile.close_ends_session:
                self.robot.new_session()
            else:
                self.robot.new_parser()  # the robot keeps its state, the stream starts afresh
            clk.advance()
            self._discard_output()
            reason = self._session(conn, stop, clk, on_event)
            with contextlib.suppress(OSError):
                conn.close()
            on_event("disconnect", f"{peer} ({reason})")
            clk.session_events(on_event)

    def _session(
        self, conn: socket.socket, stop: threading.Event, clk: _Clocked, on_event: EventFn
    ) -> str:
        try:
            return self._session_loop(conn, stop, clk, on_event)
        finally:
            self._tx.clear()

    def _session_loop(
        self, conn: socket.socket, stop: threading.Event, clk: _Clocked, on_event: EventFn
    ) -> str:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if self.send_buffer_bytes:
            conn.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.send_buffer_bytes)
        conn.setblocking(False)
        robot = self.robot
        tx = self._tx
        tx.clear()
        while not stop.is_set():
            r, w, _ = select.select([conn, self.sock], [conn] if tx.buf else [], [], clk.wait_s())
            clk.advance()
            if self.sock in r:
                self._refuse(on_event)
                r = [s for s in r if s is not self.sock]
            if r:
                try:
                    data = conn.recv(4096)
                except BlockingIOError:
                    data = None
                except OSError:
                    return "reset"
                if data == b"":
                    return "client closed"
                if data:
                    robot.receive(data)
            clk.advance()
            out = robot.read_output()
            if out:
                tx.push(out)
            if tx.buf and (w or out):
                try:
                    tx.sent(conn.send(tx.buf))
                except (BlockingIOError, InterruptedError):
                    pass  # the client's window is full: keep the bytes for later
                except OSError:
                    return "reset"
            clk.session_events(on_event)
            if robot.session_ended:
                robot.new_session()
                self._flush(conn)
                return "CLOSE ends the session"
            if robot.link_down:
                robot.link_down = False
                return "disconnect fault"
        return "stopped"

    def _refuse(self, on_event: EventFn) -> None:
        """A second client while one is served: accept and close it at once (counted), so it
        learns it is refused instead of waiting silently in the backlog."""
        try:
            extra, addr = self.sock.accept()
        except OSError:
            return
        self.clients_refused += 1
        with contextlib.suppress(OSError):
            extra.close()
        on_event("refused", f"{addr[0]}:{addr[1]} (one client at a time; another is connected)")

    def _flush(self, conn: socket.socket, timeout_s: float = 0.5) -> None:
        """Send what is still queued before closing (bounded by ``timeout_s``)."""
        end = time.monotonic() + timeout_s
        tx = self._tx
        while tx.buf and time.monotonic() < end:
            _, w, _ = select.select([], [conn], [], max(0.0, end - time.monotonic()))
            if not w:
                break
            try:
                tx.sent(conn.send(tx.buf))
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                break

    def close(self) -> None:
        """Stop listening."""
        with contextlib.suppress(OSError):
            self.sock.close()


def serve_pty(
    robot: MockRobot,
    symlink: str | Path | None = None,
    stop: threading.Event | None = None,
    on_event: EventFn = _noop,
) -> None:
    """Serve ``robot`` on a new pseudo-terminal until ``stop`` is set (blocking).

    The first event is ``("listening", "pty <path>")``.
    """
    ep = PtyEndpoint(robot, symlink)
    try:
        ep.serve(stop or threading.Event(), on_event)
    finally:
        ep.close()


def serve_tcp(
    robot: MockRobot,
    host: str = "127.0.0.1",
    port: int = 8101,
    stop: threading.Event | None = None,
    on_event: EventFn = _noop,
) -> None:
    """Serve ``robot`` on TCP ``host:port`` until ``stop`` is set (blocking).

    The first event is ``("listening", "tcp <host>:<port>")`` (port 0 picks a free port).
    """
    ep = TcpEndpoint(robot, host, port)
    try:
        ep.serve(stop or threading.Event(), on_event)
    finally:
        ep.close()
