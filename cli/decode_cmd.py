"""``navfusion decode``: a byte stream or wire capture -> one JSON line per packet."""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Iterable, Iterator
from typing import Any

import click

from cli.common import EXIT_USAGE, fail, handle_errors
from p2dx.capture import (
    EVENT,
    HOST_TO_ROBOT,
    ROBOT_TO_HOST,
    CaptureError,
    CaptureRecord,
    detect_format,
    read_capture,
    read_capture_bytes,
)
from p2dx.convert import SipConverter
from p2dx.params import ModelParams, known_models, model_params, params_for_subclass
from p2dx.protocol.commands import Cmd, CommandPacket, parse_command
from p2dx.protocol.framer import Framer
from p2dx.protocol.packet import Packet
from p2dx.protocol.sip import (
    Config,
    Identity,
    Sip,
    decode_packet,
    packet_fields,
    packet_type_name,
)

_DIR = {HOST_TO_ROBOT: "c2r", ROBOT_TO_HOST: "r2c"}


def _r(v: float) -> float:
    return round(v, 9)


def _sip_si(conv: SipConverter, sip: Sip, t: float | None) -> dict[str, Any]:
    s = conv.update(sip, 0.0 if t is None else t)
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


def _config_si(c: Config) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, scale in (
        ("trans_vel_top", 1e-3), ("trans_acc_top", 1e-3), ("trans_vel_max", 1e-3),
        ("trans_accel", 1e-3), ("trans_decel", 1e-3), ("rot_vel_top", math.pi / 180),
        ("rot_acc_top", math.pi / 180), ("rot_vel_max", math.pi / 180),
        ("rot_accel", math.pi / 180), ("rot_decel", math.pi / 180), ("watchdog", 1e-3),
        ("sip_cycle", 1e-3), ("low_battery", 0.1),
    ):
        v = getattr(c, name)
        if v is not None:
            out[name] = _r(v * scale)
    bauds = (9600, 19200, 38400, 57600, 115200)
    if c.host_baud is not None and c.host_baud < len(bauds):
        out["host_baud"] = bauds[c.host_baud]
    return out


# Command argument -> SI: (key, factor) per command (raw mm, mm/s, deg, deg/s).
_CMD_SI = {
    Cmd.VEL: ("v", 1e-3), Cmd.SETV: ("v_max", 1e-3), Cmd.SETA: ("accel", 1e-3),
    Cmd.MOVE: ("distance", 1e-3), Cmd.RVEL: ("omega", math.pi / 180),
    Cmd.ROTATE: ("omega", math.pi / 180), Cmd.SETRV: ("omega_max", math.pi / 180),
    Cmd.SETRA: ("rot_accel", math.pi / 180), Cmd.HEAD: ("heading", math.pi / 180),
    Cmd.DHEAD: ("delta_heading", math.pi / 180), Cmd.DCHEAD: ("delta_heading", math.pi / 180),
}


class _CommandNamer:
    """Names bare 0/1/2 as SYNC0/1/2 during a handshake, PULSE/OPEN/CLOSE after it (§2.2)."""

    def __init__(self) -> None:
        self.next_sync = 0

    def name(self, c: CommandPacket) -> str:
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


class StreamDecoder:
    """Decodes one direction of a link into JSON-ready dicts (one per packet)."""

    def __init__(self, direction: str, decoders: dict[str, StreamDecoder], model: str | None):
        self.direction = direction
        self.framer = Framer()
        self._all = decoders
        self._model = model
        self._conv: SipConverter | None = None
        self._namer = _CommandNamer()
        self.identity: Identity | None = None

    def _params(self) -> ModelParams:
        if self._model:
            return model_params(self._model)
        ident = self._all["r2c"].identity if "r2c" in self._all else None
        return params_for_subclass(ident.subclass if ident else None)

    def feed(self, data: bytes, t: float | None) -> Iterator[dict[str, Any]]:
        if t is not None and math.isnan(t):
            t = None  # raw bytes: no time stamps
        for pkt in self.framer.feed(data, t):
            yield self._line(pkt)

    def finish(self) -> Iterator[dict[str, Any]]:
        for pkt in self.framer.finish():
            yield self._line(pkt)
        yield {"record": "counters", "dir": self.direction, **self.framer.stats.as_dict()}

    def _line(self, pkt: Packet) -> dict[str, Any]:
        out: dict[str, Any] = {"record": "packet", "dir": self.direction, "offset": pkt.offset}
        if pkt.t is not None:
            out["t"] = pkt.t
        out["type"] = pkt.type
        if self.direction == "c2r":
            c = parse_command(pkt)
            out["name"] = self._namer.name(c)
            raw: dict[str, Any] = {}
            if c.arg_type is not None:
                raw["arg_type"] = c.arg_type
            if c.value is not None:
                raw["value"] = c.value
            if c.data is not None:
                raw["data"] = c.data.hex()
            if c.extra:
                raw["extra"] = c.extra.hex()
            out["raw"] = raw
            si = self._command_si(c)
            if si:
                out["si"] = si
            if c.problem:
                out["problem"] = c.problem
            return out
        msg = decode_packet(pkt)
        out["name"] = packet_type_name(msg, pkt.type)
        raw = packet_fields(msg)
        problem = raw.pop("problem", None)
        out["raw"] = raw
        if isinstance(msg, Identity) and self.identity is None:
            self.identity = msg
        elif isinstance(msg, Sip):
            if self._conv is None:
                self._conv = SipConverter(self._params())
                out["model"] = self._conv.params.name
            out["si"] = _sip_si(self._conv, msg, pkt.t)
        elif isinstance(msg, Config):
            out["si"] = _config_si(msg)
        if problem:
            out["problem"] = problem
        return out

    def _command_si(self, c: CommandPacket) -> dict[str, Any]:
        if c.value is None:
            return {}
        if c.cmd in _CMD_SI:
            key, f = _CMD_SI[c.cmd]
            return {key: _r(c.value * f)}
        if c.cmd == Cmd.VEL2:
            left, right = c.high_low or (0, 0)
            d = self._params().vel2_divisor / 1000.0
            return {"left_vel": _r(left * d), "right_vel": _r(right * d)}
        return {}


def decode_records(
    records: Iterable[CaptureRecord], model: str | None = None
) -> Iterator[dict[str, Any]]:
    """Decode capture records (both directions, each on its own framer) into JSON-ready dicts.

    Yields one dict per packet in arrival order, event records as ``{"record": "event"}``,
    then one ``{"record": "counters"}`` per direction seen.
    """
    decoders: dict[str, StreamDecoder] = {}
    for rec in records:
        if rec.direction == EVENT:
            try:
                info = json.loads(rec.data.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                info = {"hex": rec.data.hex()}
            yield {"record": "event", "t": rec.t, "event": info}
            continue
        name = _DIR[rec.direction]
        if name not in decoders:
            decoders[name] = StreamDecoder(name, decoders, model)
        yield from decoders[name].feed(rec.data, rec.t)
    for name in ("r2c", "c2r"):
        if name in decoders:
            yield from decoders[name].finish()


def _parse_hex(text: str) -> bytes:
    cleaned = re.sub(r"0[xX]|[\s,:]", "", text)
    try:
        return bytes.fromhex(cleaned)
    except ValueError:
        bad = re.search(r"[^0-9a-fA-F]", cleaned)
        where = f" (character {bad.group()!r})" if bad else " (odd number of digits)"
        raise click.UsageError(f"--hex: not a hex byte string{where}") from None


def _records_for(file: str | None, hex_text: str | None, direction: str) -> Iterator[CaptureRecord]:
    code = HOST_TO_ROBOT if direction == "c2r" else ROBOT_TO_HOST
    if hex_text is not None:
        yield _untimed(code, _parse_hex(hex_text))
        return
    assert file is not None
    if file == "-":
        data = sys.stdin.buffer.read()
        if detect_format(data[:64]) == "raw":
            yield _untimed(code, data)
            return
        _, recs = read_capture_bytes(data, "<stdin>")
    else:
        with open(file, "rb") as f:
            head = f.read(64)
        if detect_format(head) == "raw":
            with open(file, "rb") as f:
                while chunk := f.read(1 << 16):
                    yield _untimed(code, chunk)
            return
        _, recs = read_capture(file)
    yield from recs


def _untimed(code: int, data: bytes) -> CaptureRecord:
    return CaptureRecord(math.nan, code, data)


@click.command("decode")
@click.argument("file", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--hex", "hex_text", metavar="BYTES",
              help='Decode these bytes instead of a file, e.g. "FA FB 03 00 00 00".')
@click.option("--model", type=click.Choice(sorted(known_models()), case_sensitive=False),
              default=None,
              help="Conversion factors for SI fields (default: the SYNC2 reply's subclass "
                   "in the stream, else p2dx).")
@click.option("--direction", type=click.Choice(["r2c", "c2r"]), default="r2c", show_default=True,
              help="Direction of raw bytes and --hex input: r2c robot->client packets, c2r "
                   "client->robot commands. Captures carry their own directions.")
@handle_errors
def decode(file: str | None, hex_text: str | None, model: str | None, direction: str) -> None:
    """Decode FILE (raw bytes, a .p2w wire capture or a JSON-lines capture; - = stdin).

    Prints one JSON line per packet: dir, stream byte offset, t (s, when known), type number
    and name, raw fields (robot units) and SI fields (m, rad, m/s, rad/s, V; sonar in m), then
    one line per direction with the framer's counters (bytes, packets, every kind of drop).
    """
    if (file is None) == (hex_text is None):
        raise click.UsageError("give either FILE (or -) or --hex BYTES")
    where = "--hex" if hex_text is not None else file
    out = click.get_text_stream("stdout")
    try:
        for line in decode_records(_records_for(file, hex_text, direction), model):
            out.write(json.dumps(line, separators=(", ", ": ")) + "\n")
    except BrokenPipeError:  # e.g. piped into head: not an error
        sys.stderr.close()
    except CaptureError as exc:
        fail(str(exc), EXIT_USAGE)
    except FileNotFoundError as exc:
        fail(f"{where}: {exc.strerror}", EXIT_USAGE)
    except IsADirectoryError as exc:
        fail(f"{where}: {exc.strerror}", EXIT_USAGE)
