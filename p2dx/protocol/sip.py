"""Robot -> client packets: SIP (0x32/0x33), CONFIG (0x20), ENCODER (0x90), IO (0xF0),
gripper (0xE0), SYNC echoes and the SYNC2 identity (§2.2, §4). Raw robot units only.

Decoders never raise: a packet that ends early is returned with ``problem`` set and the
missing fields None; an unknown type comes back as a :class:`RawPacket`. Encoders (used by the
firmware mock and the round-trip tests) raise :class:`ValueError` for values that do not fit.

Why one module of this length: every robot -> client packet's layout lives here once, and each
decoder sits beside its encoder, so the mock and the client cannot drift apart (the mock packs
SIPs with :func:`pack_sip`, built from the decoder's own layout).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, fields
from typing import Any

from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import Packet, frame
from p2dx.protocol.simstat import SIMSTAT_TYPE, SimStat, decode_simstat

SIP_STOPPED = 0x32
SIP_MOVING = 0x33
SIP_TYPES = (SIP_STOPPED, SIP_MOVING)
"""The standard SIP's packet types (P2OS sends 0x33 while moving; MobileSim always 0x32)."""
THPOS_UNITS = 4096
"""Firmware heading units per revolution (THPOS, CONTROL of a HEAD): 2*pi/4096 rad each."""
CONFIG_TYPE = 0x20
ENCODER_TYPE = 0x90
IO_TYPE = 0xF0
GRIPPER_TYPE = 0xE0

_SIP_HEAD = struct.Struct("<HHhhhBHhHBB")  # XPOS .. SONAR_COUNT, 19 bytes
_SONAR = struct.Struct("<BH")


@dataclass(frozen=True, slots=True)
class SyncEcho:
    """The robot's echo of SYNC0 / SYNC1 / SYNC2 (a packet of that number, no data)."""

    number: int


@dataclass(frozen=True, slots=True)
class Identity:
    """SYNC2 reply: robot name, class and subclass (three NUL-terminated strings)."""

    name: str
    robot_class: str
    subclass: str
    problem: str | None = None


# Optional trailing SIP fields after DIGOUT, in wire order (§4.2): name, struct format.
SIP_TRAILING_FIELDS: tuple[tuple[str, str], ...] = (
    ("battery_x10", "<H"),
    ("charge_state", "<B"),
    ("rotvel", "<h"),
    ("fault_flags", "<H"),
    ("latvel", "<h"),
    ("temperature", "<b"),
    ("state_of_charge", "<b"),
    ("uc_time", "<I"),
    ("flags3", "<I"),
)
_TRAILING = tuple((n, struct.Struct(f)) for n, f in SIP_TRAILING_FIELDS)


@dataclass(frozen=True, slots=True)
class Sip:
    """Standard server information packet, raw units (§4.2).

    Positions are the robot's raw counters (XPOS/YPOS unsigned 16-bit, THPOS signed),
    velocities raw wheel units, battery in decivolts, sonar ``(number, raw range)`` pairs.
    Fields after DIGOUT are None when the firmware does not send them (P2OS stops there).
    """

    type: int
    xpos: int
    ypos: int
    thpos: int
    lvel: int
    rvel: int
    battery: int
    stall_bumpers: int
    control: int
    flags: int
    compass: int
    sonar: tuple[tuple[int, int], ...] = ()
    grip_state: int | None = None
    anport: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_x10: int | None = None
    charge_state: int | None = None
    rotvel: int | None = None
    fault_flags: int | None = None
    latvel: int | None = None
    temperature: int | None = None
    state_of_charge: int | None = None
    uc_time: int | None = None
    flags3: int | None = None
    extra: bytes = b""
    """Bytes after the last field this decoder knows."""
    problem: str | None = None
    """Set when the packet ends early inside a field (the field and later ones are None)."""


_build_sip = frozen_builder(Sip)


def _sonar_struct(n: int) -> struct.Struct:
    st = _SONAR_BLOCKS.get(n)
    if st is None:
        st = _SONAR_BLOCKS[n] = struct.Struct("<" + "BH" * n)
    return st


_SONAR_BLOCKS: dict[int, struct.Struct] = {}

# Fast path: a SIP whose bytes after DIGOUT end exactly at a trailing-field boundary (every
# real firmware) is read with one precompiled struct for the whole payload, head to last
# field. Its layout depends only on (payload size, sonar count), so it is built once per pair.
_TAIL5 = struct.Struct("<5B")
_TRAIL_FORMATS = tuple("".join(f[1:] for _, f in SIP_TRAILING_FIELDS[:k])
                       for k in range(len(SIP_TRAILING_FIELDS) + 1))
"""Number of trailing fields present -> their struct format (without "<")."""
_TRAIL_EXACT: dict[int, tuple[int, str]] = {
    struct.calcsize("<" + f): (k, f) for k, f in enumerate(_TRAIL_FORMATS)
}
"""Bytes after DIGOUT -> (trailing fields present, their struct format without "<")."""
_NONE9 = (None,) * len(_TRAILING)


def _payload_format(count: int, trailing: int) -> str:
    """The one SIP layout (without "<" and the type byte): XPOS .. SONAR_COUNT, ``count``
    (number, range) pairs, GRIP_STATE .. DIGOUT, the first ``trailing`` trailing fields.
    Decoding and encoding both build their structs from it."""
    return _SIP_HEAD.format[1:] + "BH" * count + "5B" + _TRAIL_FORMATS[trailing]

_Layout = tuple[struct.Struct, int, tuple[Any, ...]]
_LAYOUTS: dict[int, _Layout] = {}
"""size << 8 | sonar count -> (whole-payload struct, index after the sonar values, values
for the absent trailing fields + extra + problem), for the exact layouts seen recently."""
LAYOUT_CACHE_MAX = 256
"""At most this many layouts are kept (the oldest built is evicted first). A real firmware
uses a few dozen (one per sonar count); a fuzzed or corrupt stream cannot grow it further."""


def _layout(size: int, count: int) -> _Layout | None:
    """The fast-path layout of a SIP of ``size`` data bytes and ``count`` sonar readings."""
    exact = _TRAIL_EXACT.get(size - 24 - 3 * count) if size >= 24 + 3 * count else None
    if exact is None:
        return None
    k, _fmt = exact
    st = struct.Struct("<" + _payload_format(count, k))
    if len(_LAYOUTS) >= LAYOUT_CACHE_MAX:
        del _LAYOUTS[next(iter(_LAYOUTS))]  # insertion order: the oldest built
    lay = _LAYOUTS[size << 8 | count] = (st, 11 + 2 * count, _NONE9[k:] + (b"", None))
    return lay


def decode_sip(pkt: Packet) -> Sip | RawPacket:
    """Decode a standard SIP; a payload too short for the mandatory head is a RawPacket.

    A SIP that ends inside the sonar block, before DIGOUT or inside a trailing field is
    returned with ``problem`` set and the incomplete field and everything after it None
    (never guessed).
    """
    p = pkt.payload
    size = len(p)
    if size < 19:
        return RawPacket(pkt.type, p, f"SIP of {size} data bytes is shorter than 19")
    count = p[18]
    lay = _LAYOUTS.get(size << 8 | count) or _layout(size, count)
    if lay is not None:
        st, sonar_end, absent = lay
        v = st.unpack_from(p, 0)
        # v: XPOS..COMPASS, SONAR_COUNT, (number, range) * count, GRIP_STATE.., trailing
        pairs = iter(v[11:sonar_end])
        sonar = tuple(zip(pairs, pairs))  # noqa: B905 (pairs has an even length)
        return _build_sip(pkt.type, *v[:10], sonar, *v[sonar_end:], *absent)
    return _decode_sip_general(pkt, _SIP_HEAD.unpack_from(p, 0))


def _decode_sip_general(pkt: Packet, head: tuple[int, ...]) -> Sip:
    """decode_sip for SIPs that end early or carry bytes after their last known field."""
    p = pkt.payload
    size = len(p)
    count = head[10]
    need = 19 + 3 * count
    if size < need:
        have = (size - 19) // 3
        flat = _sonar_struct(have).unpack_from(p, 19)
        return Sip(
            pkt.type, *head[:10], tuple(zip(flat[0::2], flat[1::2], strict=True)),
            problem=f"SIP ends inside the sonar block ({have} of {count} readings)",
        )
    if count:
        flat = _sonar_struct(count).unpack_from(p, 19)
        sonar = tuple(zip(flat[0::2], flat[1::2], strict=True))
    else:
        sonar = ()
    pos = need
    if size < pos + 5:
        tail: list[int | None] = list(p[pos:size])
        names = ("grip_state", "anport", "analog", "digin", "digout")
        problem = f"SIP ends before {names[len(tail)]}"
        tail += [None] * (5 - len(tail))
        return Sip(pkt.type, *head[:10], sonar, *tail, problem=problem)
    tail5 = _TAIL5.unpack_from(p, pos)
    pos += 5
    vals: list[int | None] = []
    problem = None
    for name, st in _TRAILING:
        if pos >= size:
            break
        if pos + st.size > size:
            problem = f"SIP ends inside {name} ({size - pos} of {st.size} bytes)"
            break
        vals.append(st.unpack_from(p, pos)[0])
        pos += st.size
    extra = bytes(p[pos:]) if problem is None else b""
    vals += [None] * (len(_TRAILING) - len(vals))
    return Sip(pkt.type, *head[:10], sonar, *tail5, *vals, extra, problem)


def _u(name: str, v: int | None, fmt: str) -> bytes:
    try:
        return struct.pack(fmt, v)
    except struct.error:
        raise ValueError(f"SIP field {name}={v!r} does not fit {fmt}") from None


def encode_sip(sip: Sip) -> bytes:
    """Encode ``sip`` as a complete wire packet.

    Fields after DIGOUT are written up to the last one that is not None (a later field
    without its predecessors cannot be represented: ValueError).
    """
    try:
        head = _SIP_HEAD.pack(
            sip.xpos, sip.ypos, sip.thpos, sip.lvel, sip.rvel, sip.battery,
            sip.stall_bumpers, sip.control, sip.flags, sip.compass, len(sip.sonar),
        )
    except struct.error as exc:
        raise ValueError(f"SIP field out of range: {exc}") from None
    parts = [bytes((sip.type,)), head]
    for num, rng in sip.sonar:
        parts.append(_u("sonar", num, "<B") + _u("sonar range", rng, "<H"))
    tail = (sip.grip_state, sip.anport, sip.analog, sip.digin, sip.digout)
    if any(v is not None for v in tail) or any(getattr(sip, n) is not None for n, _ in _TRAILING):
        parts.append(b"".join(_u("tail", v or 0, "<B") for v in tail))
        values = [getattr(sip, n) for n, _ in _TRAILING]
        last = max((i for i, v in enumerate(values) if v is not None), default=-1)
        for i in range(last + 1):
            name, st = _TRAILING[i]
            if values[i] is None:
                raise ValueError(f"SIP field {name} is None but a later field is set")
            parts.append(_u(name, values[i], st.format))
    parts.append(sip.extra)
    return frame(b"".join(parts))


_PACKERS: dict[int, struct.Struct] = {}


def pack_sip(
    head: tuple[int, ...],
    sonar: tuple[tuple[int, int], ...],
    tail: tuple[int, ...],
    trailing: tuple[int, ...] = (),
) -> bytes:
    """A SIP wire packet straight from raw values in wire order (the firmware mock's fast path;
    byte for byte what :func:`encode_sip` makes of the same :class:`Sip`).

    Args:
        head: TYPE, XPOS, YPOS, THPOS, L VEL, R VEL, BATTERY, STALL_BUMPERS, CONTROL, FLAGS,
            COMPASS (11 raw values; SONAR_COUNT is ``len(sonar)``).
        sonar: (number, range) pairs (raw range units).
        tail: GRIP_STATE, ANPORT, ANALOG, DIGIN, DIGOUT.
        trailing: the first k trailing fields of :data:`SIP_TRAILING_FIELDS`.

    Raises:
        ValueError: a value does not fit its field.
    """
    n = len(sonar)
    key = n << 4 | len(trailing)
    st = _PACKERS.get(key)
    if st is None:
        st = _PACKERS[key] = struct.Struct("<B" + _payload_format(n, len(trailing)))
    flat = [v for pair in sonar for v in pair]
    try:
        return frame(st.pack(*head, n, *flat, *tail, *trailing))
    except struct.error as exc:
        raise ValueError(f"SIP field out of range: {exc}") from None


# CONFIG packet fields in wire order (§4.3): name, kind ("str" or a struct format).
CONFIG_FIELDS: tuple[tuple[str, str], ...] = (
    ("robot_type", "str"), ("subtype", "str"), ("serial_number", "str"), ("four_mots", "<B"),
    ("rot_vel_top", "<H"), ("trans_vel_top", "<H"), ("rot_acc_top", "<H"),
    ("trans_acc_top", "<H"), ("pwm_max", "<H"), ("name", "str"), ("sip_cycle", "<B"),
    ("host_baud", "<B"), ("aux1_baud", "<B"), ("gripper", "<H"), ("front_sonar", "<H"),
    ("rear_sonar", "<B"), ("low_battery", "<H"), ("rev_count", "<H"), ("watchdog", "<H"),
    ("p2mpacs", "<B"), ("stall_val", "<H"), ("stall_count", "<H"), ("joy_vel", "<H"),
    ("joy_rvel", "<H"), ("rot_vel_max", "<H"), ("trans_vel_max", "<H"), ("rot_accel", "<H"),
    ("rot_decel", "<H"), ("rot_kp", "<H"), ("rot_kv", "<H"), ("rot_ki", "<H"),
    ("trans_accel", "<H"), ("trans_decel", "<H"), ("trans_kp", "<H"), ("trans_kv", "<H"),
    ("trans_ki", "<H"), ("front_bumps", "<B"), ("rear_bumps", "<B"), ("charger", "<B"),
    ("sonar_cycle", "<B"), ("autobaud", "<B"), ("has_gyro", "<B"), ("drift_factor", "<h"),
    ("aux2_baud", "<B"), ("aux3_baud", "<B"), ("ticks_mm", "<H"), ("shutdown_volts", "<H"),
    ("version", "str"), ("gyro_cw", "<H"), ("gyro_ccw", "<H"), ("kinematics_delay", "<B"),
    ("lat_vel_top", "<H"), ("lat_acc_top", "<H"), ("lat_vel_max", "<H"), ("lat_accel", "<H"),
    ("lat_decel", "<H"), ("charge_threshold", "<H"), ("pdb_port", "<B"),
    ("gyro_rate_limit", "<H"), ("high_temp_shutdown", "<b"), ("power_bits", "<H"),
    ("battery_type", "<B"), ("soc_low", "<H"), ("soc_shutdown", "<H"),
    ("bootloader_version", "str"), ("config_flags", "<I"), ("gyro_fw_version", "<h"),
)


@dataclass(frozen=True, slots=True)
class Config:
    """CONFIG packet (0x20), raw units: mm/s, mm/s², deg/s, deg/s², ms, decivolts.

    Firmwares send different lengths (a P2OS Pioneer 2 only the early part, AMRISim up to
    ``charge_threshold``); fields the packet does not contain are None, as ARIA reads them 0.
    """

    robot_type: str | None = None
    subtype: str | None = None
    serial_number: str | None = None
    four_mots: int | None = None
    rot_vel_top: int | None = None
    trans_vel_top: int | None = None
    rot_acc_top: int | None = None
    trans_acc_top: int | None = None
    pwm_max: int | None = None
    name: str | None = None
    sip_cycle: int | None = None
    host_baud: int | None = None
    aux1_baud: int | None = None
    gripper: int | None = None
    front_sonar: int | None = None
    rear_sonar: int | None = None
    low_battery: int | None = None
    rev_count: int | None = None
    watchdog: int | None = None
    p2mpacs: int | None = None
    stall_val: int | None = None
    stall_count: int | None = None
    joy_vel: int | None = None
    joy_rvel: int | None = None
    rot_vel_max: int | None = None
    trans_vel_max: int | None = None
    rot_accel: int | None = None
    rot_decel: int | None = None
    rot_kp: int | None = None
    rot_kv: int | None = None
    rot_ki: int | None = None
    trans_accel: int | None = None
    trans_decel: int | None = None
    trans_kp: int | None = None
    trans_kv: int | None = None
    trans_ki: int | None = None
    front_bumps: int | None = None
    rear_bumps: int | None = None
    charger: int | None = None
    sonar_cycle: int | None = None
    autobaud: int | None = None
    has_gyro: int | None = None
    drift_factor: int | None = None
    aux2_baud: int | None = None
    aux3_baud: int | None = None
    ticks_mm: int | None = None
    shutdown_volts: int | None = None
    version: str | None = None
    gyro_cw: int | None = None
    gyro_ccw: int | None = None
    kinematics_delay: int | None = None
    lat_vel_top: int | None = None
    lat_acc_top: int | None = None
    lat_vel_max: int | None = None
    lat_accel: int | None = None
    lat_decel: int | None = None
    charge_threshold: int | None = None
    pdb_port: int | None = None
    gyro_rate_limit: int | None = None
    high_temp_shutdown: int | None = None
    power_bits: int | None = None
    battery_type: int | None = None
    soc_low: int | None = None
    soc_shutdown: int | None = None
    bootloader_version: str | None = None
    config_flags: int | None = None
    gyro_fw_version: int | None = None
    fields_present: int = 0
    """How many fields the packet carried, in wire order."""
    extra: bytes = b""
    problem: str | None = None


def _cstr(p: bytes, pos: int) -> tuple[str | None, int, bool]:
    end = p.find(b"\x00", pos)
    if end < 0:
        return p[pos:].decode("latin-1"), len(p), False
    return p[pos:end].decode("latin-1"), end + 1, True


def decode_config(pkt: Packet) -> Config:
    """Decode a CONFIG packet, tolerant of packets that end early."""
    p = pkt.payload
    pos = 0
    vals: dict[str, Any] = {}
    problem = None
    count = 0
    for name, kind in CONFIG_FIELDS:
        if pos >= len(p):
            break
        if kind == "str":
            s, pos, ok = _cstr(p, pos)
            vals[name] = s
            count += 1
            if not ok:
                problem = f"CONFIG ends inside string {name}"
                break
        else:
            st = struct.calcsize(kind)
            if pos + st > len(p):
                problem = f"CONFIG ends inside {name}"
                break
            vals[name] = struct.unpack_from(kind, p, pos)[0]
            pos += st
            count += 1
    extra = bytes(p[pos:]) if problem is None else b""
    return Config(**vals, fields_present=count, extra=extra, problem=problem)


def encode_config(cfg: Config) -> bytes:
    """Encode ``cfg`` as a wire packet, up to the last field that is not None."""
    present = [getattr(cfg, n) for n, _ in CONFIG_FIELDS]
    last = max((i for i, v in enumerate(present) if v is not None), default=-1)
    parts = [bytes((CONFIG_TYPE,))]
    for i in range(last + 1):
        name, kind = CONFIG_FIELDS[i]
        v = present[i]
        if kind == "str":
            s = (v or "").encode("latin-1")
            if b"\x00" in s:
                raise ValueError(f"CONFIG field {name} contains NUL")
            parts.append(s + b"\x00")
        else:
            try:
                parts.append(struct.pack(kind, v or 0))
            except struct.error:
                raise ValueError(f"CONFIG field {name}={v!r} does not fit {kind}") from None
    return frame(b"".join(parts) + cfg.extra)


@dataclass(frozen=True, slots=True)
class Encoder:
    """ENCODER packet (0x90): raw left and right encoder counts (signed 32-bit)."""

    left: int
    right: int


@dataclass(frozen=True, slots=True)
class IoPacket:
    """IO packet (0xF0) as ARIA parses it: digital in/out bytes and analog values (0..1023)."""

    digital_in: tuple[int, ...]
    digital_out: tuple[int, ...]
    analog: tuple[int, ...]
    extra: bytes = b""
    problem: str | None = None


@dataclass(frozen=True, slots=True)
class Gripper:
    """Gripper packet (0xE0): has-gripper code, grip state, grasp time."""

    has_gripper: int
    state: int
    grasp_time: int


@dataclass(frozen=True, slots=True)
class RawPacket:
    """A verified packet of a type this decoder does not interpret (or cannot)."""

    type: int
    payload: bytes
    problem: str | None = None


Decoded = SyncEcho | Identity | Sip | Config | Encoder | IoPacket | Gripper | SimStat | RawPacket


def decode_identity(pkt: Packet) -> Identity:
    """Decode a SYNC2 reply (three NUL-terminated strings)."""
    parts = pkt.payload.split(b"\x00")
    complete = len(parts) >= 4
    strs = [s.decode("latin-1") for s in parts[:3]] + [""] * max(0, 3 - len(parts[:3]))
    problem = None if complete else "SYNC2 reply has fewer than three NUL-terminated strings"
    return Identity(strs[0], strs[1], strs[2], problem)


def encode_identity(name: str, robot_class: str, subclass: str) -> bytes:
    """Encode a SYNC2 reply as a wire packet."""
    body = b"\x02" + b"".join(s.encode("latin-1") + b"\x00" for s in (name, robot_class, subclass))
    return frame(body)


def encode_encoder(left: int, right: int) -> bytes:
    """Encode an ENCODER packet (raw counts, signed 32-bit)."""
    return frame(bytes((ENCODER_TYPE,)) + struct.pack("<ii", left, right))


def decode_io(pkt: Packet) -> IoPacket | RawPacket:
    """Decode an IO packet (counted digital-in, digital-out bytes, then u16 analog values)."""
    p = pkt.payload
    pos = 0
    groups: list[tuple[int, ...]] = []
    for size in (1, 1, 2):
        if pos >= len(p):
            return RawPacket(pkt.type, p, "IO packet ends before a count byte")
        n = p[pos]
        pos += 1
        if pos + n * size > len(p):
            return RawPacket(pkt.type, p, "IO packet ends inside a group")
        if size == 1:
            groups.append(tuple(p[pos : pos + n]))
        else:
            groups.append(struct.unpack_from(f"<{n}H", p, pos))
        pos += n * size
    return IoPacket(groups[0], groups[1], groups[2], bytes(p[pos:]))


def decode_packet(pkt: Packet) -> Decoded:
    """Decode any robot -> client packet by type; unknown types come back as RawPacket."""
    t = pkt.type
    if t in (SIP_STOPPED, SIP_MOVING):
        return decode_sip(pkt)
    if t == CONFIG_TYPE:
        return decode_config(pkt)
    if t in (0, 1) and not pkt.payload:
        return SyncEcho(t)
    if t == 2:
        return SyncEcho(2) if not pkt.payload else decode_identity(pkt)
    if t == ENCODER_TYPE:
        if len(pkt.payload) < 8:
            return RawPacket(t, pkt.payload, "ENCODER packet shorter than 8 data bytes")
        left, right = struct.unpack_from("<ii", pkt.payload, 0)
        return Encoder(left, right)
    if t == IO_TYPE:
        return decode_io(pkt)
    if t == GRIPPER_TYPE:
        if len(pkt.payload) < 3:
            return RawPacket(t, pkt.payload, "gripper packet shorter than 3 data bytes")
        return Gripper(*pkt.payload[:3])
    if t == SIMSTAT_TYPE:
        return decode_simstat(pkt)
    return RawPacket(t, pkt.payload)


PACKET_TYPE_NAMES: dict[int, str] = {
    0x00: "SYNC0", 0x01: "SYNC1", 0x02: "SYNC2", SIP_STOPPED: "SIP", SIP_MOVING: "SIP",
    CONFIG_TYPE: "CONFIG", ENCODER_TYPE: "ENCODER", IO_TYPE: "IO", GRIPPER_TYPE: "GRIPPER",
    0xB0: "AUX1", 0xB8: "AUX2", 0xC8: "AUX3", 0x98: "GYRO", 0xA0: "ARM_STATUS",
    0xA1: "ARM_INFO", 0xC0: "COMPASS", 0xF8: "JOYSTICK", 0xFA: "BATTERY_INFO",
    0xFE: "RESET", 0xFF: "RESET", 0x60: "SIM_LASER", 0x61: "SIM_LASER_EXT",
    SIMSTAT_TYPE: "SIMSTAT", 0x63: "SIMINFO", 0x66: "SIM_MAP_CHANGED",
}
"""Robot -> client packet type names (§4.1); a SYNC2 reply with data is ``IDENTITY``."""


def packet_type_name(msg: Decoded, type_: int) -> str:
    """Name of a decoded robot -> client packet: ``SIP``, ``IDENTITY``, ``TYPE_0x42``..."""
    if isinstance(msg, Identity):
        return "IDENTITY"
    return PACKET_TYPE_NAMES.get(type_, f"TYPE_0x{type_:02X}")


def packet_fields(msg: Decoded) -> dict[str, Any]:
    """The fields of a decoded packet as a JSON-ready dict (bytes as hex strings)."""
    out: dict[str, Any] = {}
    for f in fields(msg):  # type: ignore[arg-type]
        v = getattr(msg, f.name)
        if isinstance(v, (bytes, bytearray)):
            if not v:
                continue
            v = v.hex()
        elif isinstance(v, tuple):
            v = [list(x) if isinstance(x, tuple) else x for x in v]
        if v is None:
            continue
        out[f.name] = v
    return out


__all__ = [
    "Config",
    "Decoded",
    "Encoder",
    "Gripper",
    "Identity",
    "IoPacket",
    "RawPacket",
    "Sip",
    "SyncEcho",
    "decode_config",
    "decode_identity",
    "decode_packet",
    "decode_sip",
    "encode_config",
    "encode_encoder",
    "encode_identity",
    "encode_sip",
    "pack_sip",
    "packet_fields",
    "packet_type_name",
    "PACKET_TYPE_NAMES",
    "SIP_MOVING",
    "SIP_STOPPED",
    "SIP_TYPES",
    "THPOS_UNITS",
]
