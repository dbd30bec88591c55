"""The CAN range-sensor board's frames: the message layout of a DBC file, through cantools.

Pure codec, like :mod:`p2dx.protocol` for the Pioneer's bytes: no bus, no clock. The board's
driver (:mod:`navfusion.sources.can_range`) decodes with it, the simulated board
(:mod:`firmware_mock.can_board`) encodes with it, so the two cannot disagree.

The default layout ships as ``p2dx/data/can_range.dbc`` (docs/can.md has the table):

* ``RANGE_S<n>`` (n = 0..7, standard ids 0x510 + n, 8 bytes, little-endian), one per sensor
  and cycle: ``Range_mm`` (u16, mm), ``Signal_kcps`` (u16, return signal rate: the signal
  strength), ``Status`` (u8, :class:`Status`), ``Counter`` (u8, +1 per frame of that sensor),
  ``Checksum`` (u8, CRC-8 SAE J1850 of bytes 0..6).
* ``HEARTBEAT`` (0x710, 4 bytes): ``State`` (CANopen NMT state: 5 = operational),
  ``AliveMask`` (bit n: sensor n answers), ``Counter``, ``Checksum`` (CRC-8 of bytes 0..2).

The readings follow VL53L1X-class time-of-flight sensors (ST: range in mm, a signal rate in
kcps and a per-reading range status); the heartbeat follows CANopen's (0x700 + node id 0x10,
first byte the NMT state). The frame layout itself is this project's, not a vendor's.

A custom DBC works if it names its messages ``RANGE_S<n>`` (any ids) and ``HEARTBEAT`` with at
least ``Range_mm`` and ``Status`` (``Signal_kcps``, ``Counter``, ``Checksum`` optional).

cantools is imported when a layout is loaded (the ``can`` extra), never by ``import p2dx``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum
from importlib import resources
from pathlib import Path
from typing import Any

DEFAULT_DBC = "can_range.dbc"
"""The shipped layout's file name in ``p2dx/data``."""

NMT_OPERATIONAL = 5
"""CANopen NMT state of a board that is measuring."""

_RANGE_NAME = re.compile(r"^RANGE_S(\d+)$")

# Linux can/error.h: class bits of an error frame's id (python-can passes them through)
ERROR_CLASSES: tuple[tuple[int, str], ...] = (
    (0x001, "tx_timeout"), (0x002, "lost_arbitration"), (0x004, "controller"),
    (0x008, "protocol"), (0x010, "transceiver"), (0x020, "no_ack"), (0x040, "bus_off"),
    (0x080, "bus_error"), (0x100, "restarted"),
)
"""(bit, name) of an error frame's class bits (SocketCAN's ``CAN_ERR_*``)."""
ERR_BUSOFF = 0x040
ERR_RESTARTED = 0x100


class Status(IntEnum):
    """A reading's range status (VL53L1X RangeStatus meanings, regrouped)."""

    VALID = 0
    SIGMA_FAIL = 1  # the range's estimated spread is too large: noisy
    SIGNAL_FAIL = 2  # the return is too weak to trust
    OUT_OF_RANGE = 3  # no target within the sensor's range
    SATURATED = 4  # too close or too bright: the range is a floor, not a measurement
    HARDWARE_FAIL = 5


@dataclass(frozen=True, slots=True)
class RangeFrame:
    """One decoded ``RANGE_S<n>`` frame: ``sensor`` n, ``range_mm`` (mm), ``signal_kcps``
    (kilo counts/s), ``status``, ``counter`` (None if the layout has none), ``checksum_ok``."""

    sensor: int
    range_mm: int
    signal_kcps: int
    status: Status | int
    counter: int | None
    checksum_ok: bool


@dataclass(frozen=True, slots=True)
class HeartbeatFrame:
    """One decoded ``HEARTBEAT``: NMT ``state``, ``alive_mask`` (bit n: sensor n), ``counter``,
    ``checksum_ok``."""

    state: int
    alive_mask: int
    counter: int | None
    checksum_ok: bool

    def alive(self, sensor: int) -> bool:
        """True if the board says ``sensor`` answers."""
        return bool(self.alive_mask >> sensor & 1)


def crc8_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final xor 0xFF) of ``data``."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def error_classes(arbitration_id: int) -> tuple[str, ...]:
    """Names of the error classes set in an error frame's id (empty if none is known)."""
    return tuple(name for bit, name in ERROR_CLASSES if arbitration_id & bit)


def default_dbc_path() -> Path:
    """Path of the shipped DBC file."""
    return Path(str(resources.files("p2dx.data").joinpath(DEFAULT_DBC)))


class RangeLayout:
    """The board's messages, from a DBC file (``None``: the shipped default).

    Raises ValueError (naming the file) if the file has no ``RANGE_S<n>`` message, no
    ``HEARTBEAT``, or a range message without ``Range_mm`` / ``Status``.
    """

    def __init__(self, dbc: str | Path | None = None) -> None:
        import cantools  # the `can` extra

        path = Path(dbc) if dbc is not None else default_dbc_path()
        try:
            self.db = cantools.database.load_file(str(path), strict=True)
        except Exception as exc:  # cantools raises parser-specific errors: all mean "bad file"
            raise ValueError(f"{path}: cannot read the CAN layout: {exc}") from None
        self.path = path
        self._by_id: dict[int, tuple[str, int | None, Any]] = {}
        self._range_msg: dict[int, Any] = {}
        hb = None
        for m in self.db.messages:
            got = _RANGE_NAME.match(m.name)
            if got:
                names = {s.name for s in m.signals}
                missing = {"Range_mm", "Status"} - names
                if missing:
                    raise ValueError(f"{path}: message {m.name} lacks {sorted(missing)}")
                n = int(got.group(1))
                self._range_msg[n] = m
                self._by_id[m.frame_id] = ("range", n, m)
            elif m.name == "HEARTBEAT":
                hb = m
                self._by_id[m.frame_id] = ("heartbeat", None, m)
        if not self._range_msg:
            raise ValueError(f"{path}: no RANGE_S<n> message (docs/can.md)")
        if hb is None:
            raise ValueError(f"{path}: no HEARTBEAT message (docs/can.md)")
        self._hb = hb

    @property
    def sensors(self) -> tuple[int, ...]:
        """Sensor numbers the layout has a message for."""
        return tuple(sorted(self._range_msg))

    def range_id(self, sensor: int) -> int:
        """CAN id of sensor ``sensor``'s range frame (KeyError if the layout has none)."""
        return int(self._range_msg[sensor].frame_id)

    @property
    def heartbeat_id(self) -> int:
        """CAN id of the heartbeat."""
        return int(self._hb.frame_id)

    def knows(self, arbitration_id: int) -> bool:
        """True if ``arbitration_id`` is one of the board's messages."""
        return arbitration_id in self._by_id

    def decode(self, arbitration_id: int, data: bytes) -> RangeFrame | HeartbeatFrame | None:
        """Decode one data frame; None if the id is not the board's.

        Raises ValueError if the payload is too short for its message (a corrupt frame).
        """
        got = self._by_id.get(arbitration_id)
        if got is None:
            return None
        kind, n, msg = got
        data = bytes(data)
        if len(data) < msg.length:
            raise ValueError(f"{msg.name}: {len(data)} bytes, the layout says {msg.length}")
        sig = msg.decode(data, decode_choices=False, scaling=True)
        ok = _checksum_ok(msg, data, sig)
        if kind == "range":
            st = int(sig["Status"])
            status: Status | int = Status(st) if st in Status._value2member_map_ else st
            return RangeFrame(n, int(sig["Range_mm"]), int(sig.get("Signal_kcps", 0)), status,
                              _opt_int(sig.get("Counter")), ok)
        return HeartbeatFrame(int(sig.get("State", NMT_OPERATIONAL)), int(sig.get("AliveMask", 0)),
                              _opt_int(sig.get("Counter")), ok)

    def encode_range(self, sensor: int, range_mm: int, signal_kcps: int, status: int,
                     counter: int) -> tuple[int, bytes]:
        """(CAN id, payload) of a range frame, the checksum filled in (values are clamped to
        their signal's range: a real board saturates, it does not wrap)."""
        msg = self._range_msg[sensor]
        vals = {"Range_mm": range_mm, "Signal_kcps": signal_kcps, "Status": int(status),
                "Counter": counter % 256}
        return int(msg.frame_id), _encode(msg, vals)

    def encode_heartbeat(self, state: int, alive_mask: int, counter: int) -> tuple[int, bytes]:
        """(CAN id, payload) of a heartbeat, the checksum filled in."""
        vals = {"State": state, "AliveMask": alive_mask, "Counter": counter % 256}
        return int(self._hb.frame_id), _encode(self._hb, vals)


def _opt_int(v: Any) -> int | None:
    return None if v is None else int(v)


def _encode(msg: Any, vals: dict[str, int]) -> bytes:
    names = {s.name: s for s in msg.signals}
    full = {}
    for s in msg.signals:
        v = vals.get(s.name, 0)
        lo = 0 if s.minimum is None else int(s.minimum)
        hi = (1 << s.length) - 1 if s.maximum is None else int(s.maximum)
        full[s.name] = min(max(int(v), lo), hi)
    if "Checksum" in names:
        full["Checksum"] = 0
    data = bytearray(msg.encode(full, scaling=True, strict=False))
    if "Checksum" in names:
        k = names["Checksum"].start // 8
        data[k] = crc8_j1850(bytes(data[:k]))
    return bytes(data)


def _checksum_ok(msg: Any, data: bytes, sig: dict[str, Any]) -> bool:
    cs = next((s for s in msg.signals if s.name == "Checksum"), None)
    if cs is None:
        return True
    k = cs.start // 8
    return int(sig["Checksum"]) == crc8_j1850(data[:k])
