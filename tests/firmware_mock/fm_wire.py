"""Test-side wire helpers written from docs/protocol.md, independent of p2dx.protocol.

A bug shared by the client codec and the mock cannot hide behind these: checksum (§1.2),
packet building (§1.1, §1.4) and SIP / CONFIG parsing (§4.2, §4.3) are re-implemented here
in the plainest way.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass


def ref_checksum(body: bytes) -> int:
    """§1.2: sum of big-endian pairs mod 2**16, odd last byte XORed in."""
    c = 0
    i = 0
    while i + 1 < len(body):
        c = (c + ((body[i] << 8) | body[i + 1])) & 0xFFFF
        i += 2
    if len(body) % 2:
        c ^= body[-1]
    return c


def pkt(body_hex: str) -> bytes:
    """A wire packet from a body written in hex (type byte .. last payload byte)."""
    body = bytes.fromhex(body_hex)
    c = ref_checksum(body)
    return b"\xfa\xfb" + bytes([len(body) + 2]) + body + bytes([c >> 8, c & 0xFF])


def H(s: str) -> bytes:
    """Hex literal with spaces -> bytes."""
    return bytes.fromhex(s.replace(" ", ""))


def split_packets(stream: bytes) -> list[bytes]:
    """Bodies of every checksum-valid packet in ``stream`` (asserts nothing else is there)."""
    out = []
    i = 0
    while i < len(stream):
        assert stream[i : i + 2] == b"\xfa\xfb", f"junk at {i}: {stream[i:i+8].hex()}"
        n = stream[i + 2]
        body = stream[i + 3 : i + 1 + n]
        ck = stream[i + 1 + n : i + 3 + n]
        assert len(ck) == 2, "truncated packet"
        assert ref_checksum(body) == (ck[0] << 8 | ck[1]), "bad checksum from the mock"
        out.append(body)
        i += 3 + n
    return out


@dataclass
class RefSip:
    type: int
    xpos: int
    ypos: int
    thpos: int
    lvel: int
    rvel: int
    battery: int
    stall: int
    control: int
    flags: int
    compass: int
    sonar: list[tuple[int, int]]
    tail: bytes


def parse_sip(body: bytes) -> RefSip:
    """§4.2 standard SIP body (starting at the type byte)."""
    assert body[0] in (0x32, 0x33), hex(body[0])
    x, y, th, lv, rv, bat, stall, ctl, flags, comp, n = struct.unpack_from("<HHhhhBHhHBB", body, 1)
    sonar = [struct.unpack_from("<BH", body, 20 + 3 * k) for k in range(n)]
    tail = body[20 + 3 * n :]
    return RefSip(body[0], x, y, th, lv, rv, bat, stall, ctl, flags, comp, sonar, tail)


def parse_config(body: bytes) -> dict:
    """The first 36 CONFIG fields (§4.3) by hand."""
    assert body[0] == 0x20
    i = 1
    out: dict = {}

    def s(name):
        nonlocal i
        j = body.index(0, i)
        out[name] = body[i:j].decode()
        i = j + 1

    def u8(name):
        nonlocal i
        out[name] = body[i]
        i += 1

    def u16(name):
        nonlocal i
        out[name] = body[i] | body[i + 1] << 8
        i += 2

    s("type"); s("subtype"); s("serial"); u8("4mots")  # noqa: E702
    for n in ("rotveltop", "transveltop", "rotacctop", "transacctop", "pwmmax"):
        u16(n)
    s("name"); u8("sipcycle"); u8("hostbaud"); u8("aux1baud")  # noqa: E702
    u16("gripper"); u16("front_sonar"); u8("rear_sonar")  # noqa: E702
    for n in ("lowbattery", "revcount", "watchdog"):
        u16(n)
    u8("p2mpacs")
    for n in ("stallval", "stallcount", "joyvel", "joyrvel", "rotvelmax", "transvelmax",
              "rotaccel", "rotdecel", "rotkp", "rotkv", "rotki", "transaccel", "transdecel",
              "transkp", "transkv", "transki"):
        u16(n)
    out["_rest"] = body[i:]
    return out


class Driver:
    """Drive a MockRobot sans-I/O: send raw bytes, advance simulated time, collect bodies."""

    def __init__(self, robot):
        self.robot = robot
        self.buf = b""

    def send(self, data: bytes) -> None:
        self.robot.receive(data)

    def run(self, dt: float) -> list[bytes]:
        """Advance ``dt`` s; return bodies of the packets that arrived meanwhile."""
        self.robot.advance_to(self.robot.now + dt + 1e-9)
        self.buf += self.robot.read_output()
        # keep a trailing partial packet for the next call
        bodies = []
        i = 0
        while i + 3 <= len(self.buf):
            n = self.buf[i + 2]
            if i + 3 + n > len(self.buf):
                break
            bodies += split_packets(self.buf[i : i + 3 + n])
            i += 3 + n
        self.buf = self.buf[i:]
        return bodies

    def handshake(self) -> None:
        self.send(H("FA FB 03 00 00 00"))
        assert self.run(0.05) == [b"\x00"]
        self.send(H("FA FB 03 01 00 01"))
        assert self.run(0.05) == [b"\x01"]
        self.send(H("FA FB 03 02 00 02"))
        assert self.run(0.05)[0][0] == 0x02
        self.send(H("FA FB 03 01 00 01"))  # OPEN (no arg)
