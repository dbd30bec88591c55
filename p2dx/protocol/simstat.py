"""The simulators' SIMSTAT packet (type 0x62), the reply to SIM_STAT (command 237) (§4.7).

MobileSim and AMRISim send it once for SIM_STAT 1 and before every SIP after SIM_STAT 2; it
carries the simulator's *true* pose in its map frame. Raw units only (mm, deg, ms, scaled
ints); SI conversion is :func:`p2dx.convert.simstat_si`.

Like CONFIG, the decoder reads fields in wire order until the bytes end: a field cut short is
None with ``problem`` set, bytes after the last known field are kept in ``extra``. It never
raises. The encoder (used by the firmware mock) writes up to the last field that is not None.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from p2dx.protocol.packet import Packet, frame

SIMSTAT_TYPE = 0x62
"""Robot -> client packet type of SIMSTAT."""

FLAG_MAP = 0x1
"""Flags bit 0: the simulator has a map (documented; AMRISim's code never sets it)."""
FLAG_GEO = 0x2
"""Flags bit 1: the map is georeferenced, so latitude / longitude / altitude are valid."""
FLAG_ODOM_ERROR = 0x4
"""Flags bit 2: the odometry-error fields are valid."""

GEO_SCALE = 10e6
"""Latitude, longitude and odometry error travel as value x 10e6 (= 10**7, as written in the
simulator's source; its README says 10**6) (§7 item 23)."""

# Fields after the two reserved bytes, in wire order: name, struct format, unit.
SIMSTAT_FIELDS: tuple[tuple[str, str], ...] = (
    ("flags", "<I"),
    ("sim_interval_ms", "<H"),
    ("real_interval_ms", "<H"),
    ("last_interval_ms", "<H"),
    ("x_mm", "<i"),
    ("y_mm", "<i"),
    ("z_mm", "<i"),
    ("th_deg", "<i"),
    ("lat_e7", "<i"),
    ("lon_e7", "<i"),
    ("alt_cm", "<i"),
    ("gps_dop_x100", "<i"),
    ("odom_error_x_e7", "<i"),
    ("odom_error_y_e7", "<i"),
    ("odom_error_th_e7", "<i"),
)
_STRUCTS = tuple((n, struct.Struct(f)) for n, f in SIMSTAT_FIELDS)
RESERVED = b"\x00\x00"
"""The two bytes before the flags (two empty strings, kept for older clients)."""


@dataclass(frozen=True, slots=True)
class SimStat:
    """A SIMSTAT packet in raw units.

    ``x_mm``, ``y_mm``, ``z_mm`` (mm) and ``th_deg`` (whole degrees, CCW) are the true pose
    in the simulator's map frame; the intervals are ms; ``lat_e7`` / ``lon_e7`` are degrees
    x 10**7, ``alt_cm`` cm, ``gps_dop_x100`` the simulated GPS dilution x 100 (0 inside a bad
    GPS sector, -1 without georeference); the odometry-error fields are x 10**7.
    """

    flags: int | None = None
    sim_interval_ms: int | None = None
    real_interval_ms: int | None = None
    last_interval_ms: int | None = None
    x_mm: int | None = None
    y_mm: int | None = None
    z_mm: int | None = None
    th_deg: int | None = None
    lat_e7: int | None = None
    lon_e7: int | None = None
    alt_cm: int | None = None
    gps_dop_x100: int | None = None
    odom_error_x_e7: int | None = None
    odom_error_y_e7: int | None = None
    odom_error_th_e7: int | None = None
    reserved: bytes = RESERVED
    extra: bytes = b""
    problem: str | None = None

    @property
    def has_pose(self) -> bool:
        """True if x, y and theta all arrived."""
        return None not in (self.x_mm, self.y_mm, self.th_deg)


def decode_simstat(pkt: Packet) -> SimStat:
    """Decode a SIMSTAT packet (fields until the bytes end; never raises)."""
    p = pkt.payload
    if len(p) < 2:
        return SimStat(reserved=bytes(p), problem="SIMSTAT ends before its two reserved bytes")
    pos = 2
    vals: dict[str, int] = {}
    problem = None
    for name, s in _STRUCTS:
        if pos >= len(p):
            break
        if pos + s.size > len(p):
            problem = f"SIMSTAT ends inside {name}"  # its partial bytes stay in ``extra``
            break
        vals[name] = s.unpack_from(p, pos)[0]
        pos += s.size
    return SimStat(**vals, reserved=bytes(p[:2]), extra=bytes(p[pos:]), problem=problem)


def encode_simstat(s: SimStat) -> bytes:
    """Encode ``s`` as a wire packet, up to the last field that is not None.

    Raises:
        ValueError: a value does not fit its field, or a field is missing before a later one.
    """
    values = [getattr(s, n) for n, _ in SIMSTAT_FIELDS]
    last = max((i for i, v in enumerate(values) if v is not None), default=-1)
    parts = [bytes((SIMSTAT_TYPE,)), s.reserved]
    for i in range(last + 1):
        name, st = _STRUCTS[i]
        if values[i] is None:
            raise ValueError(f"SIMSTAT field {name} is None before a later field")
        try:
            parts.append(st.pack(values[i]))
        except struct.error:
            raise ValueError(f"SIMSTAT field {name}={values[i]!r} does not fit") from None
    return frame(b"".join(parts) + s.extra)


__all__ = [
    "FLAG_GEO",
    "FLAG_MAP",
    "FLAG_ODOM_ERROR",
    "GEO_SCALE",
    "SIMSTAT_FIELDS",
    "SIMSTAT_TYPE",
    "SimStat",
    "decode_simstat",
    "encode_simstat",
]
