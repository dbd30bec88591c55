"""Client -> robot commands: numbers, argument types, encoding and parsing (§1.4, §3).

Arguments are raw robot units (mm, mm/s, mm/s², deg, deg/s, codes); SI conversion is the
session's job. Encoding never clips: a value that does not fit raises :class:`ValueError`
naming the command and the range.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import Enum, IntEnum

from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import MAX_BODY, Packet, frame


class Cmd(IntEnum):
    """Command numbers (ARIA ``ArCommands`` names; P2OS / AROS / MobileSim manuals)."""

    PULSE = 0  # also SYNC0
    OPEN = 1  # also SYNC1
    CLOSE = 2  # also SYNC2
    POLLING = 3
    ENABLE = 4
    SETA = 5
    SETV = 6
    SETO = 7
    MOVE = 8
    ROTATE = 9
    SETRV = 10
    VEL = 11
    HEAD = 12
    DHEAD = 13
    SAY = 15
    JOYINFO = 17
    CONFIG = 18
    ENCODER = 19
    SETRVDIR = 20
    RVEL = 21
    DCHEAD = 22
    SETRA = 23
    SONAR = 28
    STOP = 29
    DIGOUT = 30
    VEL2 = 32
    GRIPPER = 33
    ADSEL = 35
    GRIPPERVAL = 36
    GRIPREQUEST = 37
    IOREQUEST = 40
    PTUPOS = 41
    TTY2 = 42
    GETAUX = 43
    BUMPSTALL = 44
    TCM2 = 45
    DOCK = 46
    JOYDRIVE = 47
    HOSTBAUD = 50
    AUX1BAUD = 51
    AUX2BAUD = 52
    ESTOP = 55
    ESTALL = 56
    GYRO = 58
    BATTERYINFO = 62
    CALCOMP = 65
    ROTKP = 82
    ROTKV = 83
    ROTKI = 84
    TRANSKP = 85
    TRANSKV = 86
    TRANSKI = 87
    SOUND = 90
    PLAYLIST = 91
    SOUNDTOG = 92
    SIM_SET_POSE = 224
    SIM_RESET = 225
    SIM_STAT = 237
    SIM_MESSAGE = 238
    SIM_EXIT = 239
    BATTEST = 250


SYNC0, SYNC1, SYNC2 = 0, 1, 2
"""Handshake packets share numbers with PULSE, OPEN and CLOSE (§2.2)."""


class ArgType(IntEnum):
    """Argument-type byte that follows the command number (§1.4)."""

    INT = 0x3B
    """Positive (or zero) integer: 2 bytes, LSB first."""
    NINT = 0x1B
    """Negative integer: 2 bytes of the absolute value, LSB first."""
    STR = 0x2B
    """String: length byte, then that many bytes."""


class ArgKind(Enum):
    """What argument a command takes."""

    NONE = "none"
    OPT_INT = "none or int"  # ARIA sends OPEN/CLOSE/CONFIG/E_STOP with an int; manuals: none
    UINT = "int 0..32767"
    SINT = "int -32767..32767"
    STR = "string"
    TWO_BYTES = "two bytes"


INT_MAX = 32767
"""ARIA passes a C short and negates negatives, so -32768 cannot be encoded (§1.4)."""
STR_MAX = 199

_KIND: dict[int, ArgKind] = {
    Cmd.PULSE: ArgKind.OPT_INT,
    Cmd.OPEN: ArgKind.OPT_INT,
    Cmd.CLOSE: ArgKind.OPT_INT,
    Cmd.POLLING: ArgKind.STR,
    Cmd.ENABLE: ArgKind.UINT,
    Cmd.SETA: ArgKind.SINT,
    Cmd.SETV: ArgKind.UINT,
    Cmd.SETO: ArgKind.NONE,
    Cmd.MOVE: ArgKind.SINT,
    Cmd.ROTATE: ArgKind.SINT,
    Cmd.SETRV: ArgKind.UINT,
    Cmd.VEL: ArgKind.SINT,
    Cmd.HEAD: ArgKind.SINT,
    Cmd.DHEAD: ArgKind.SINT,
    Cmd.SAY: ArgKind.STR,
    Cmd.JOYINFO: ArgKind.UINT,
    Cmd.CONFIG: ArgKind.OPT_INT,
    Cmd.ENCODER: ArgKind.UINT,
    Cmd.SETRVDIR: ArgKind.SINT,
    Cmd.RVEL: ArgKind.SINT,
    Cmd.DCHEAD: ArgKind.SINT,
    Cmd.SETRA: ArgKind.SINT,
    Cmd.SONAR: ArgKind.UINT,
    Cmd.STOP: ArgKind.OPT_INT,
    Cmd.DIGOUT: ArgKind.TWO_BYTES,
    Cmd.VEL2: ArgKind.TWO_BYTES,
    Cmd.GRIPPER: ArgKind.UINT,
    Cmd.ADSEL: ArgKind.UINT,
    Cmd.GRIPPERVAL: ArgKind.SINT,
    Cmd.GRIPREQUEST: ArgKind.UINT,
    Cmd.IOREQUEST: ArgKind.UINT,
    Cmd.PTUPOS: ArgKind.TWO_BYTES,
    Cmd.TTY2: ArgKind.STR,
    Cmd.GETAUX: ArgKind.UINT,
    Cmd.BUMPSTALL: ArgKind.UINT,
    Cmd.TCM2: ArgKind.UINT,
    Cmd.DOCK: ArgKind.UINT,
    Cmd.JOYDRIVE: ArgKind.UINT,
    Cmd.HOSTBAUD: ArgKind.UINT,
    Cmd.AUX1BAUD: ArgKind.UINT,
    Cmd.AUX2BAUD: ArgKind.UINT,
    Cmd.ESTOP: ArgKind.OPT_INT,
    Cmd.ESTALL: ArgKind.UINT,
    Cmd.GYRO: ArgKind.UINT,
    Cmd.BATTERYINFO: ArgKind.UINT,
    Cmd.CALCOMP: ArgKind.UINT,
    Cmd.ROTKP: ArgKind.UINT,
    Cmd.ROTKV: ArgKind.UINT,
    Cmd.ROTKI: ArgKind.UINT,
    Cmd.TRANSKP: ArgKind.UINT,
    Cmd.TRANSKV: ArgKind.UINT,
    Cmd.TRANSKI: ArgKind.UINT,
    Cmd.SOUND: ArgKind.UINT,
    Cmd.PLAYLIST: ArgKind.UINT,
    Cmd.SOUNDTOG: ArgKind.UINT,
    Cmd.SIM_RESET: ArgKind.NONE,
    Cmd.SIM_STAT: ArgKind.UINT,
    Cmd.SIM_MESSAGE: ArgKind.STR,
    Cmd.SIM_EXIT: ArgKind.SINT,
    Cmd.BATTEST: ArgKind.UINT,
}

_RANGE: dict[int, tuple[int, int]] = {
    Cmd.ENABLE: (0, 1),
    Cmd.HOSTBAUD: (0, 4),
    Cmd.AUX1BAUD: (0, 4),
    Cmd.AUX2BAUD: (0, 4),
    Cmd.BUMPSTALL: (0, 3),
    Cmd.SOUNDTOG: (0, 1),
    Cmd.SIM_STAT: (0, 2),
}
"""Commands whose argument is a code with a documented range (§3)."""

BAUD_CODES = {9600: 0, 19200: 1, 38400: 2, 57600: 3, 115200: 4}
"""HOSTBAUD argument for each line speed (§2.3 step 5); also CONFIG's HOSTBAUD field."""
BAUD_BY_CODE = {code: baud for baud, code in BAUD_CODES.items()}
"""Line speed (bits/s) for each HOSTBAUD code 0..4."""
PIONEER_BAUDS = tuple(BAUD_CODES)
"""Line speeds a Pioneer HOST port supports, in code order (bits/s)."""


_OWN_ENCODER: dict[int, str] = {Cmd.SIM_SET_POSE: "encode_sim_set_pose"}
"""Commands whose argument no generic form fits (SIM_SET_POSE: three 4-byte ints)."""


def arg_kind(cmd: int) -> ArgKind:
    """The argument kind of command ``cmd``; unknown numbers take an optional int."""
    return _KIND.get(cmd, ArgKind.OPT_INT)


def arg_range(cmd: int) -> tuple[int, int]:
    """The (lowest, highest) int argument ``encode_command(cmd, n)`` accepts (raw units)."""
    signed = _KIND.get(cmd) is ArgKind.SINT or cmd not in _KIND  # unknown numbers: any short
    lo, hi = (-INT_MAX, INT_MAX) if signed else (0, INT_MAX)
    return _RANGE.get(cmd, (lo, hi))


_NAMES: dict[int, str] = {c.value: c.name for c in Cmd}
"""``Cmd(n).name`` by number (the canonical member's, as ``Cmd(n)`` finds it)."""


def command_name(cmd: int) -> str:
    """``Cmd`` name of ``cmd`` (e.g. ``VEL``), or ``CMD_<n>`` for numbers not in the table."""
    name = _NAMES.get(cmd)
    return name if name is not None else f"CMD_{cmd}"


def _int_arg(cmd: int, value: int) -> bytes:
    if value >= 0:
        return bytes((ArgType.INT, value & 0xFF, value >> 8))
    m = -value
    return bytes((ArgType.NINT, m & 0xFF, m >> 8))


def _check_cmd(cmd: int) -> None:
    if not isinstance(cmd, int) or isinstance(cmd, bool) or not 0 <= cmd <= 255:
        raise ValueError(f"command number must be an int 0..255, got {cmd!r}")


_ENCODED: dict[tuple[int, int | None], bytes] = {}
"""Packets of int-argument (and bare) commands already built: a run sends VEL and RVEL every
cycle, ~15 µs each to build and check here, from a few thousand distinct values."""

_ENCODED_MAX = 8192
"""Most packets kept in :data:`_ENCODED` (bytes objects of 6-9 bytes: well under 1 MB)."""


def encode_command(cmd: int, arg: int | bytes | str | None = None) -> bytes:
    """Encode a command as a complete wire packet.

    Args:
        cmd: command number (:class:`Cmd`).
        arg: None for no argument; an int (raw units) for int commands; bytes (sent as
            ``2B len bytes``, ARIA ``comStrN``) or str (``2B len chars 00``, ARIA ``comStr``)
            for string commands. Two-byte commands (VEL2, DIGOUT, PTUPOS) have their own
            encoders: :func:`encode_vel2`, :func:`encode_digout`, :func:`encode_ptupos`;
            so has SIM_SET_POSE (:func:`encode_sim_set_pose`).

    Raises:
        ValueError: the argument is missing, of the wrong kind, or out of range; the message
            names the command and the range.
    """
    if (type(arg) is int or arg is None) and isinstance(cmd, int) and type(cmd) is not bool:
        key = (cmd, arg)  # an int (or Cmd) and an int or nothing: the key is the packet
        pkt = _ENCODED.get(key)
        if pkt is None:
            pkt = _encode_command(cmd, arg)  # raises before anything is kept
            if len(_ENCODED) < _ENCODED_MAX:
                _ENCODED[key] = pkt
        return pkt
    return _encode_command(cmd, arg)


def _encode_command(cmd: int, arg: int | bytes | str | None) -> bytes:
    _check_cmd(cmd)
    name = command_name(cmd)
    own = _OWN_ENCODER.get(cmd)
    if own is not None:
        raise ValueError(f"{name} cannot be built by encode_command(): use {own}()")
    kind = arg_kind(cmd)
    if kind is ArgKind.TWO_BYTES and isinstance(arg, int) and not isinstance(arg, bool):
        raise ValueError(f"{name} takes two bytes: use encode_{name.lower()}()")
    if arg is None:
        if kind in (ArgKind.UINT, ArgKind.SINT, ArgKind.STR, ArgKind.TWO_BYTES):
            raise ValueError(f"{name} needs an argument ({kind.value})")
        return frame(bytes((cmd,)))
    if isinstance(arg, bool):
        arg = int(arg)
    if isinstance(arg, int):
        if kind in (ArgKind.STR, ArgKind.NONE):
            raise ValueError(f"{name} takes {kind.value}, not an int")
        lo, hi = arg_range(cmd)
        if not lo <= arg <= hi:
            raise ValueError(f"{name} argument {arg} is out of range {lo}..{hi}")
        return frame(bytes((cmd,)) + _int_arg(cmd, arg))
    if isinstance(arg, (bytes, bytearray, str)):
        if kind is not ArgKind.STR:
            raise ValueError(f"{name} takes {kind.value}, not a string")
        if isinstance(arg, str):
            try:
                data = arg.encode("ascii")
            except UnicodeEncodeError:
                raise ValueError(f"{name} string must be ASCII") from None
            if len(data) > STR_MAX:
                raise ValueError(f"{name} string of {len(data)} bytes exceeds {STR_MAX}")
            return frame(bytes((cmd, ArgType.STR, len(data))) + data + b"\x00")
        data = bytes(arg)
        if len(data) > STR_MAX:
            raise ValueError(f"{name} string of {len(data)} bytes exceeds {STR_MAX}")
        return frame(bytes((cmd, ArgType.STR, len(data))) + data)
    raise ValueError(f"{name}: unsupported argument type {type(arg).__name__}")


def _two_bytes(cmd: int, high: int, low: int, aria_form: bool) -> bytes:
    value = ((high & 0xFF) << 8) | (low & 0xFF)
    if aria_form and value >= 0x8000:
        # ARIA's comInt(short): the 16-bit value is negative, so it sends 0x1B and its
        # magnitude (§3, VEL2 encoding note).
        m = 0x10000 - value
        return frame(bytes((cmd, ArgType.NINT, m & 0xFF, m >> 8)))
    return frame(bytes((cmd, ArgType.INT, value & 0xFF, value >> 8)))


def encode_vel2(left: int, right: int, *, aria_form: bool = False) -> bytes:
    """VEL2: independent wheel velocities in Vel2Divisor units (20 mm/s on a p2dx).

    The low byte is the right wheel, the high byte the left wheel, each a signed byte. The
    default sends raw bytes with ``0x3B`` (Player p2os form, no firmware ambiguity);
    ``aria_form=True`` sends ARIA's sign-magnitude ``0x1B`` form when the left wheel is
    negative. MobileSim decodes both identically.

    Raises:
        ValueError: a wheel value outside -127..127.
    """
    for side, v in (("left", left), ("right", right)):
        if not -127 <= v <= 127:
            raise ValueError(f"VEL2 {side} wheel {v} is out of range -127..127 (units)")
    return _two_bytes(Cmd.VEL2, left, right, aria_form)


def encode_digout(mask: int, value: int, *, aria_form: bool = False) -> bytes:
    """DIGOUT: set the output bits selected by ``mask`` (high byte) to ``value`` (low byte)."""
    for what, v in (("mask", mask), ("value", value)):
        if not 0 <= v <= 255:
            raise ValueError(f"DIGOUT {what} {v} is out of range 0..255")
    return _two_bytes(Cmd.DIGOUT, mask, value, aria_form)


def encode_ptupos(port: int, pulse: int) -> bytes:
    """PTUPOS: servo ``port`` 1..4 (high byte), pulse width 0..255 (low byte, 10 µs units)."""
    if not 1 <= port <= 4:
        raise ValueError(f"PTUPOS port {port} is out of range 1..4")
    if not 0 <= pulse <= 255:
        raise ValueError(f"PTUPOS pulse {pulse} is out of range 0..255")
    return _two_bytes(Cmd.PTUPOS, port, pulse, False)


def encode_sim_set_pose(x_mm: int, y_mm: int, th_deg: int) -> bytes:
    """SIM_SET_POSE (simulator only): arg-type byte then x, y (mm), th (deg) as 4-byte LE ints."""
    for what, v in (("x", x_mm), ("y", y_mm), ("th", th_deg)):
        if not -(2**31) <= v < 2**31:
            raise ValueError(f"SIM_SET_POSE {what} {v} does not fit a 32-bit int")
    body = bytes((Cmd.SIM_SET_POSE, ArgType.INT))
    body += b"".join(v.to_bytes(4, "little", signed=True) for v in (x_mm, y_mm, th_deg))
    return frame(body)


def encode_raw(body: bytes) -> bytes:
    """Frame an arbitrary command body, for forms the helpers do not cover.

    Example: p2os sends SETO as ``07 3B`` (an argument-type byte with no value).
    """
    if len(body) > MAX_BODY:
        raise ValueError(f"command body of {len(body)} bytes exceeds {MAX_BODY}")
    return frame(body)


@dataclass(frozen=True, slots=True)
class CommandPacket:
    """A command as the robot reads it.

    ``value`` is the signed int argument (already negated for ``0x1B``), ``data`` the bytes of
    a string argument, ``extra`` whatever follows the parsed argument, ``problem`` a short
    description when the argument is malformed (the packet is still returned).
    """

    cmd: int
    arg_type: int | None = None
    value: int | None = None
    data: bytes | None = None
    extra: bytes = b""
    problem: str | None = None

    @property
    def name(self) -> str:
        """Command name, e.g. ``VEL`` or ``CMD_99``."""
        return command_name(self.cmd)

    @property
    def raw16(self) -> int | None:
        """The argument as the 16-bit pattern ARIA meant (two-byte commands such as VEL2)."""
        if self.value is None:
            return None
        return self.value & 0xFFFF

    @property
    def high_low(self) -> tuple[int, int] | None:
        """(high, low) signed bytes of a two-byte argument: VEL2 (left, right) wheel units."""
        r = self.raw16
        if r is None:
            return None
        hi, lo = r >> 8, r & 0xFF
        return (hi - 256 if hi > 127 else hi, lo - 256 if lo > 127 else lo)

    @property
    def sim_pose_args(self) -> tuple[int, int, int] | None:
        """SIM_SET_POSE's (x mm, y mm, th deg): three little-endian int32 after an argument-type
        byte the simulators ignore (ARIA writes 0x00 there, :func:`encode_sim_set_pose` 0x3B);
        None if fewer than 12 bytes follow it."""
        if self.arg_type is None:
            return None
        if self.value is not None:  # a 3B / 1B type byte: the first two bytes became ``value``
            raw = abs(self.value).to_bytes(2, "little") + self.extra
        else:
            raw = self.extra
        if len(raw) < 12:
            return None
        x, y, th = struct.unpack_from("<iii", raw, 0)
        return x, y, th

    @property
    def pose_args(self) -> tuple[int, int, int] | None:
        """MobileSim's SETO with a pose: (x mm, y mm, th deg) as three int16, or None.

        The first value is the int argument (with ``0x1B`` ARIA sends a magnitude, already
        negated in ``value``; with ``0x3B`` a two's-complement pattern); y and th follow as
        little-endian int16 in ``extra``."""
        if self.value is None or len(self.extra) < 4:
            return None
        x = self.value if self.arg_type == ArgType.NINT else (self.value ^ 0x8000) - 0x8000
        y = int.from_bytes(self.extra[0:2], "little", signed=True)
        th = int.from_bytes(self.extra[2:4], "little", signed=True)
        return x, y, th


_build_command = frozen_builder(CommandPacket)  # a CommandPacket from all six fields


def parse_command(pkt: Packet) -> CommandPacket:
    """Parse the argument of a command packet (never raises)."""
    p = pkt.payload
    if not p:
        return _build_command(pkt.type, None, None, None, b"", None)
    at = p[0]
    if at in (ArgType.INT, ArgType.NINT):
        if len(p) < 3:
            # "07 3B" (p2os SETO: an argument-type byte and no value) is not an error.
            problem = None if len(p) == 1 else "int argument of 1 byte"
            return _build_command(pkt.type, at, None, None, p[1:], problem)
        m = p[1] | (p[2] << 8)
        return _build_command(pkt.type, at, m if at == ArgType.INT else -m, None, p[3:], None)
    if at == ArgType.STR:
        if len(p) < 2:
            return _build_command(pkt.type, at, None, b"", b"", "string without length")
        n = p[1]
        data = p[2 : 2 + n]
        problem = None if len(data) == n else f"string length {n} but {len(data)} bytes"
        return _build_command(pkt.type, at, None, data, p[2 + n :], problem)
    return _build_command(pkt.type, at, None, None, p[1:], f"unknown argument type 0x{at:02X}")
