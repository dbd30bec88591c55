"""Wire constants and link wrappers shared by the robot tests."""

from __future__ import annotations

import threading

from firmware_mock import SimLink
from p2dx.errors import LinkClosed
from p2dx.protocol.framer import Framer

H = bytes.fromhex
SYNC0, SYNC1, SYNC2 = H("FAFB03000000"), H("FAFB03010001"), H("FAFB03020002")
OPEN1 = H("FAFB06013B0100023B")
CONFIG1 = H("FAFB06123B0100133B")
CLOSE1 = H("FAFB06023B0100033B")
ENABLE1, ENABLE0 = H("FAFB06043B0100053B"), H("FAFB06043B0000043B")
HOSTBAUD2 = H("FAFB06323B0200343B")
VEL0 = H("FAFB060B3B00000B3B")
RVEL0 = H("FAFB06153B0000153B")
SHUTDOWN = VEL0 + RVEL0 + ENABLE0 + CLOSE1
PREAMBLE = b"WMS2\r"


class LinkWrapper:
    """A Transport that delegates to ``inner``; subclasses override what they watch or bend."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.description = inner.description

    def read(self, max_bytes, timeout_s):
        return self.inner.read(max_bytes, timeout_s)

    def write(self, data):
        self.inner.write(data)

    def set_baud(self, baud):
        self.inner.set_baud(baud)

    @property
    def baud(self):
        return self.inner.baud

    @property
    def is_serial(self):
        return self.inner.is_serial

    def close(self):
        self.inner.close()


def packets(data: bytes) -> list[bytes]:
    """Split a client byte stream into whole packets (the preamble is skipped as garbage)."""
    return [p.to_bytes() for p in Framer().feed(bytes(data), 0.0)]


class SessionLink:
    """MobileSim over TCP, staged on a SimLink: a CLOSE ends the session and the link with it.

    The mock sets ``session_ended`` on a mobilesim CLOSE but SimLink does not act on it, so
    this wrapper does what MobileSim's socket does: bytes already received are delivered,
    then reads raise LinkClosed and writes fail. A new SessionLink is a new connection
    (``new_session()``), unless ``fresh=False`` (the connection a previous client left open).
    """

    def __init__(self, bot, clock, fresh: bool = True) -> None:
        if fresh:
            bot.new_session()
        self.bot = bot
        self.inner = SimLink(bot, clock)
        self.description = "mobilesim-session"
        self.sent = bytearray()
        self.ended = False
        self.closed = False
        self.bauds: list[int] = []

    def _poll(self) -> None:
        if self.bot.session_ended:
            self.ended = True

    def read(self, max_bytes, timeout_s):
        if self.ended or self.closed:
            raise LinkClosed(f"{self.description}: socket disconnected")
        data = self.inner.read(max_bytes, timeout_s)
        self._poll()
        return data

    def write(self, data):
        if self.ended or self.closed:
            raise LinkClosed(f"{self.description}: broken pipe")
        self.sent += data
        self.inner.write(data)
        self._poll()

    def set_baud(self, baud):
        self.bauds.append(baud)

    @property
    def baud(self):
        return 0

    @property
    def is_serial(self):
        return False

    def close(self):
        self.closed = True
        self.inner.close()


class GateLink(LinkWrapper):
    """Wraps a Transport; can block inside one write (half the packet sent) or one read.

    ``block_write``: the packet whose write stops half-way until ``release`` is set.
    ``block_read_after``: the first read after this packet was written blocks until release.
    ``overlap`` is set if a second thread enters write() while another write is in progress.
    ``cut``: reads raise LinkClosed (the robot's replies vanish; writes still work).
    """

    def __init__(self, inner, block_write: bytes | None = None,
                 block_read_after: bytes | None = None) -> None:
        super().__init__(inner)
        self.sent = bytearray()
        self.block_write = block_write
        self.block_read_after = block_read_after
        self.blocked = threading.Event()
        self.release = threading.Event()
        self.overlap = threading.Event()
        self._writers = 0
        self._lk = threading.Lock()
        self._armed_read = False
        self.cut = False

    def read(self, max_bytes, timeout_s):
        if self.cut:
            raise LinkClosed("cut")
        if self._armed_read and not self.blocked.is_set():
            self.blocked.set()
            assert self.release.wait(10.0)
        return self.inner.read(max_bytes, timeout_s)

    def write(self, data):
        with self._lk:
            self._writers += 1
            if self._writers > 1:
                self.overlap.set()
        try:
            data = bytes(data)
            if data == self.block_write and not self.blocked.is_set():
                half = len(data) // 2
                self.sent += data[:half]
                self.inner.write(data[:half])
                self.blocked.set()
                assert self.release.wait(10.0)
                self.sent += data[half:]
                self.inner.write(data[half:])
            else:
                self.sent += data
                self.inner.write(data)
            if data == self.block_read_after:
                self._armed_read = True
        finally:
            with self._lk:
                self._writers -= 1
