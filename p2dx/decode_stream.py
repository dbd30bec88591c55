"""Decode recorded link traffic into JSON-ready dicts, one per packet (``navfusion decode``).

Pure: bytes or :class:`~p2dx.capture.CaptureRecord` values in, plain dicts (str keys; int,
float, str, bool, None and lists only) out; no I/O, no clock. Raw fields come from
:mod:`p2dx.protocol`, SI fields only from :mod:`p2dx.convert` and the model parameters.

Each direction of a link is framed on its own (a :class:`StreamDecoder` per direction); a
:class:`LinkDecoder` holds both and picks the conversion factors: the model it was given,
else the subclass of the first SYNC2 reply seen robot -> client, else ``p2dx``.

Dicts produced (``record`` key first):

* ``{"record": "packet", "dir": "r2c"|"c2r", "offset": int, "t": s (when known),
  "type": int, "name": str, "raw": {...}, "si": {...} (when there is an SI form),
  "model": str (on the first SIP only), "problem": str (when the packet is incomplete)}``
* ``{"record": "event", "t": s, "event": {...}}`` for capture event records;
* ``{"record": "counters", "dir": ..., <FramerStats fields>}`` once per direction, at the end.

SI units: m, rad, m/s, rad/s, V, s; ``theta_deg`` / ``omega_deg`` in degrees; sonar in m.
Floats are rounded to 9 decimals so that the output is stable text.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from p2dx.capture import EVENT, HOST_TO_ROBOT, ROBOT_TO_HOST, CaptureRecord
from p2dx.convert import SipConverter, command_si, config_si, simstat_si
from p2dx.params import ModelParams, model_params, params_for_subclass
from p2dx.protocol.commands import Cmd, CommandPacket, parse_command
from p2dx.protocol.framer import Framer
from p2dx.protocol.packet import Packet
from p2dx.protocol.simstat import SimStat
from p2dx.protocol.sip import (
    Config,
    Identity,
    Sip,
    decode_packet,
    packet_fields,
    packet_type_name,
)
from p2dx.state import RobotState

R2C = "r2c"
"""Robot -> client direction name."""
C2R = "c2r"
"""Client -> robot direction name."""
DIRECTION_OF_CODE = {HOST_TO_ROBOT: C2R, ROBOT_TO_HOST: R2C}
"""Capture direction code -> direction name."""

JsonDict = dict[str, Any]


def _r(v: float) -> float:
    return round(v, 9)


def state_si_fields(s: RobotState) -> JsonDict:
    """The SI fields of a converted SIP (m, rad, deg, m/s, rad/s, V; sonar ranges in m)."""
    return {
        "x": _r(s.x), "y": _r(s.y), "theta": _r(s.theta), "theta_deg": _r(math.degrees(s.theta)),
        "v": _r(s.v), "omega": _r(s.omega), "omega_deg": _r(math.degrees(s.omega)),
        "left_vel": _r(s.left_vel), "right_vel": _r(s.right_vel), "battery": _r(s.battery_v),
        "stall_left": s.stall_left, "stall_right": s.stall_right,
        "bumpers_front": s.bumpers_front, "bumpers_rear": s.bumpers_rear,
        "motors_enabled": s.motors_enabled,
        "sonar": [None if r is None else _r(r) for r in s.sonar_range],
        "sonar_new": sorted(s.sonar_new),
    }


def config_si_fields(c: Config) -> JsonDict:
    """The SI fields of a CONFIG packet (m/s, m/s², rad/s, rad/s², s, V; host_baud in bit/s),
    rounded for output (:func:`p2dx.convert.config_si`). Fields the packet does not carry are
    left out."""
    return {k: (v if k == "host_baud" else _r(v)) for k, v in config_si(c).items()}


def command_si_fields(c: CommandPacket, params: ModelParams) -> JsonDict:
    """The SI form of a command's argument (m, m/s, m/s², rad, rad/s), rounded for output, or
    {} if it has none (:func:`p2dx.convert.command_si`)."""
    return {k: _r(v) for k, v in command_si(c.cmd, c.value, c.high_low, params).items()}


class CommandNamer:
    """Names client commands in stream order.

    The bare commands 0, 1, 2 are SYNC0/1/2 during a handshake and PULSE/OPEN/CLOSE after it
    (docs/protocol.md §2.2); this tracks which, from the sequence itself.
    """

    def __init__(self) -> None:
        self.next_sync = 0

    def name(self, c: CommandPacket) -> str:
        """The name of ``c`` (``SYNC0``, ``OPEN``, ``VEL``...), advancing the handshake state."""
        if c.cmd in (0, 1, 2) and c.arg_type is None:
            if c.cmd == 0 and self.next_sync != 3:
                self.next_sync = 1
                return "SYNC0"
            if c.cmd == self.next_sync:
                self.next_sync += 1
                return f"SYNC{c.cmd}"
        if c.cmd == Cmd.CLOSE:
            self.next_sync = 0
        return c.name


def _default_params(model: str | None, identity: Identity | None) -> ModelParams:
    if model:
        return model_params(model)
    return params_for_subclass(identity.subclass if identity else None)


class StreamDecoder:
    """Decodes the bytes of one direction of a link into packet dicts.

    Args:
        direction: ``"r2c"`` (robot -> client packets: SIPs, CONFIG, SYNC replies...) or
            ``"c2r"`` (client -> robot commands).
        model: model name for the SI factors (see :func:`p2dx.params.model_params`); None:
            from this stream's SYNC2 reply, else ``p2dx``.
        params_source: overrides ``model``: called when factors are first needed (at the
            first SIP; at every VEL2) -- :class:`LinkDecoder` uses it to share the model
            found in the robot's SYNC2 reply with the command stream.

    Attributes:
        framer: the stream's :class:`~p2dx.protocol.framer.Framer` (its ``stats`` count drops).
        identity: the first SYNC2 reply seen in this stream (r2c), or None.
        converter: the :class:`~p2dx.convert.SipConverter`, created at the first SIP.
    """

    def __init__(
        self,
        direction: str,
        model: str | None = None,
        params_source: Callable[[], ModelParams] | None = None,
    ) -> None:
        if direction not in (R2C, C2R):
            raise ValueError(f"direction must be {R2C!r} or {C2R!r}, not {direction!r}")
        self.direction = direction
        self.framer = Framer()
        self.identity: Identity | None = None
        self.converter: SipConverter | None = None
        self._model = model
        self._params_source = params_source
        self._namer = CommandNamer()

    def params(self) -> ModelParams:
        """The conversion factors in use now."""
        if self._params_source is not None:
            return self._params_source()
        return _default_params(self._model, self.identity)

    def feed(self, data: bytes, t: float | None = None) -> list[JsonDict]:
        """Consume ``data`` (any chunking) received at time ``t`` (s; None or NaN: unknown).

        Returns one dict per packet completed by these bytes, in stream order.
        """
        if t is not None and math.isnan(t):
            t = None
        return [self.packet_record(pkt) for pkt in self.framer.feed(data, t)]

    def finish(self) -> list[JsonDict]:
        """End of stream: the packets found by rescanning what is pending, then the counters."""
        out = [self.packet_record(pkt) for pkt in self.framer.finish()]
        out.append({"record": "counters", "dir": self.direction, **self.framer.stats.as_dict()})
        return out

    def packet_record(self, pkt: Packet) -> JsonDict:
        """The dict of one verified packet of this direction (updates identity/odometry)."""
        out: JsonDict = {"record": "packet", "dir": self.direction, "offset": pkt.offset}
        if pkt.t is not None:
            out["t"] = pkt.t
        out["type"] = pkt.type
        if self.direction == C2R:
            return self._command_record(pkt, out)
        msg = decode_packet(pkt)
        out["name"] = packet_type_name(msg, pkt.type)
        raw = packet_fields(msg)
        problem = raw.pop("problem", None)
        out["raw"] = raw
        if isinstance(msg, Identity):
            if self.identity is None:
                self.identity = msg
        elif isinstance(msg, Sip):
            if self.converter is None:
                self.converter = SipConverter(self.params())
                out["model"] = self.converter.params.name
            t = 0.0 if pkt.t is None else pkt.t
            out["si"] = state_si_fields(self.converter.update(msg, t))
        elif isinstance(msg, Config):
            out["si"] = config_si_fields(msg)
        elif isinstance(msg, SimStat):
            out["si"] = simstat_si(msg)
        if problem:
            out["problem"] = problem
        return out

    def _command_record(self, pkt: Packet, out: JsonDict) -> JsonDict:
        c = parse_command(pkt)
        out["name"] = self._namer.name(c)
        raw: JsonDict = {}
        if c.arg_type is not None:
            raw["arg_type"] = c.arg_type
        if c.value is not None:
            raw["value"] = c.value
        if c.data is not None:
            raw["data"] = c.data.hex()
        if c.extra:
            raw["extra"] = c.extra.hex()
        out["raw"] = raw
        if c.cmd == Cmd.SIM_SET_POSE and c.sim_pose_args is not None:
            x, y, th = c.sim_pose_args
            raw["pose"] = [x, y, th]
            out["si"] = {"x": x / 1000.0, "y": y / 1000.0, "theta": _r(math.radians(th))}
        elif c.value is not None:
            si = command_si_fields(c, self.params())
            if si:
                out["si"] = si
        if c.problem:
            out["problem"] = c.problem
        return out


class LinkDecoder:
    """Both directions of one link, each framed on its own, sharing one model choice.

    Args:
        model: model name for the SI factors; None: the subclass of the first SYNC2 reply
            seen robot -> client (at the time it is needed), else ``p2dx``.
    """

    def __init__(self, model: str | None = None) -> None:
        self.model = model
        self.streams: dict[str, StreamDecoder] = {}
        """Direction name -> its decoder, created when the direction is first seen."""

    @property
    def identity(self) -> Identity | None:
        """The robot's first SYNC2 reply, if one was seen."""
        r2c = self.streams.get(R2C)
        return r2c.identity if r2c else None

    def params(self) -> ModelParams:
        """The conversion factors in use now (``model``, else from the SYNC2 reply)."""
        return _default_params(self.model, self.identity)

    def stream(self, direction: str) -> StreamDecoder:
        """The decoder of ``direction`` (``"r2c"`` or ``"c2r"``), created on first use."""
        dec = self.streams.get(direction)
        if dec is None:
            dec = self.streams[direction] = StreamDecoder(direction, params_source=self.params)
        return dec

    def feed(self, direction: str, data: bytes, t: float | None = None) -> list[JsonDict]:
        """Decode bytes of one direction received at ``t`` (s; None or NaN: unknown)."""
        return self.stream(direction).feed(data, t)

    def record(self, rec: CaptureRecord) -> list[JsonDict]:
        """Decode one capture record: its packets, or one ``event`` dict for an event record.

        Raises:
            ValueError: the record's direction code is not one of p2dx.capture's.
        """
        if rec.direction == EVENT:
            return [event_record(rec)]
        name = DIRECTION_OF_CODE.get(rec.direction)
        if name is None:
            raise ValueError(f"unknown capture direction code {rec.direction}")
        return self.feed(name, rec.data, rec.t)

    def finish(self) -> list[JsonDict]:
        """End of input: every direction's last packets and counters (r2c first)."""
        out: list[JsonDict] = []
        for name in (R2C, C2R):
            if name in self.streams:
                out += self.streams[name].finish()
        return out


def event_record(rec: CaptureRecord) -> JsonDict:
    """The dict of a capture event record (its JSON data, or its bytes as hex if not JSON)."""
    try:
        info = json.loads(rec.data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        info = {"hex": rec.data.hex()}
    return {"record": "event", "t": rec.t, "event": info}


def decode_records(
    records: Iterable[CaptureRecord], model: str | None = None
) -> Iterator[JsonDict]:
    """Decode capture records (both directions, each on its own framer) into dicts.

    Yields one dict per packet in arrival order and one per event record, then one
    ``counters`` dict per direction seen (r2c first). Lazy: records are read as needed.
    """
    link = LinkDecoder(model)
    for rec in records:
        yield from link.record(rec)
    yield from link.finish()


def decode_bytes(data: bytes, direction: str = R2C, model: str | None = None) -> list[JsonDict]:
    """Decode one direction's untimed bytes: one dict per packet, then the counters."""
    link = LinkDecoder(model)
    return link.feed(direction, data) + link.finish()


def parse_hex(text: str) -> bytes:
    """Bytes from hex text as people write it: ``"FA FB 03"``, ``"0xfa,0xfb"``, ``"fa:fb"``.

    Raises:
        ValueError: not hex (the message names the offending character), or an odd number
            of digits.
    """
    cleaned = re.sub(r"0[xX]|[\s,:]", "", text)
    try:
        return bytes.fromhex(cleaned)
    except ValueError:
        bad = re.search(r"[^0-9a-fA-F]", cleaned)
        where = f"character {bad.group()!r}" if bad else "odd number of digits"
        raise ValueError(f"not a hex byte string ({where})") from None


__all__ = [
    "C2R",
    "DIRECTION_OF_CODE",
    "R2C",
    "CommandNamer",
    "JsonDict",
    "LinkDecoder",
    "StreamDecoder",
    "command_si_fields",
    "config_si_fields",
    "decode_bytes",
    "decode_records",
    "event_record",
    "parse_hex",
    "state_si_fields",
]
