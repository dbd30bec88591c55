"""``navfusion can-monitor``: decoded CAN range-board frames, live, for bring-up on a real bus.

Like ``candump`` with meaning: every frame the board's layout (the DBC, docs/can.md) knows is
printed decoded (sensor, range mm, signal kcps, status, counter, checksum), the heartbeat
with its NMT state and alive mask, error frames with their classes, anything else as raw hex.
Bounded: it stops after ``--count`` frames or ``--seconds`` of wall time, whichever is first.
"""

from __future__ import annotations

import json
import time
from typing import Any

import click

from cli.common import EXIT_CONNECT, fail, handle_errors, stop_on_signals
from cli.params import finite
from p2dx.can_range import HeartbeatFrame, RangeFrame, RangeLayout, error_classes

_NMT = {0: "boot_up", 4: "stopped", 5: "operational", 127: "pre_operational"}


def frame_record(layout: RangeLayout, msg: Any) -> dict[str, Any]:
    """One received python-can message as a plain record (timestamps in s, ranges in mm)."""
    cid = int(msg.arbitration_id)
    rec: dict[str, Any] = {"t": float(msg.timestamp or 0.0), "id": f"0x{cid:03X}"}
    if msg.is_error_frame:
        return rec | {"kind": "error_frame", "classes": list(error_classes(cid))}
    data = bytes(msg.data)
    rec["data"] = data.hex(" ")
    try:
        f = layout.decode(cid, data)
    except ValueError as exc:
        return rec | {"kind": "bad_frame", "error": str(exc)}
    if isinstance(f, RangeFrame):
        st = f.status
        return rec | {"kind": "range", "sensor": f.sensor, "range_mm": f.range_mm,
                      "signal_kcps": f.signal_kcps,
                      "status": st.name.lower() if hasattr(st, "name") else int(st),
                      "counter": f.counter, "checksum_ok": f.checksum_ok}
    if isinstance(f, HeartbeatFrame):
        return rec | {"kind": "heartbeat", "state": _NMT.get(f.state, f.state),
                      "alive": [n for n in range(8) if f.alive(n)], "counter": f.counter,
                      "checksum_ok": f.checksum_ok}
    return rec | {"kind": "other"}


def frame_text(rec: dict[str, Any]) -> str:
    """The record as one aligned line."""
    head = f"{rec['t']:14.4f}  {rec['id']:>5}  "
    k = rec["kind"]
    crc = "" if rec.get("checksum_ok", True) else "  BAD CHECKSUM"
    if k == "range":
        return (head + f"RANGE_S{rec['sensor']}  {rec['range_mm']:5d} mm  "
                f"{rec['signal_kcps']:5d} kcps  {rec['status']:<13} #{rec['counter']}{crc}")
    if k == "heartbeat":
        alive = ",".join(map(str, rec["alive"])) or "-"
        return head + f"HEARTBEAT  {rec['state']}  alive {alive}  #{rec['counter']}{crc}"
    if k == "error_frame":
        return head + "ERROR FRAME  " + (", ".join(rec["classes"]) or "unknown class")
    if k == "bad_frame":
        return head + f"BAD FRAME  {rec['data']}  ({rec['error']})"
    return head + f"[{rec['data']}]"


@click.command("can-monitor")
@click.option("--interface", required=True,
              help="python-can interface: socketcan, slcan, pcan, kvaser, virtual...")
@click.option("--channel", required=True, help="Channel: can0, /dev/ttyACM0, PCAN_USBBUS1...")
@click.option("--bitrate", type=click.IntRange(10000, 1000000), default=None,
              help="Bus speed (bits/s); default: leave the adapter's setting.")
@click.option("--dbc", type=click.Path(exists=True, dir_okay=False), default=None,
              help="The board's DBC layout (default: the shipped one, docs/can.md).")
@click.option("--count", type=click.IntRange(1), default=None, help="Stop after N frames.")
@click.option("--seconds", type=finite(0.0, min_open=True), default=None,
              help="Stop after this many seconds (default 10 when --count is not given).")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per frame.")
@handle_errors
def can_monitor(interface: str, channel: str, bitrate: int | None, dbc: str | None,
                count: int | None, seconds: float | None, as_json: bool) -> None:
    """Print the CAN range board's frames, decoded, as they arrive (bring-up: docs/can.md).

    \b
    Examples:
      navfusion can-monitor --interface socketcan --channel can0 --seconds 5
      navfusion can-monitor --interface slcan --channel /dev/ttyACM0 --bitrate 500000 --count 20
      navfusion can-monitor --interface virtual --channel demo --json
    """
    import can

    layout = RangeLayout(dbc)
    if seconds is None and count is None:
        seconds = 10.0
    kw: dict[str, Any] = {"interface": interface, "channel": channel}
    if bitrate is not None:
        kw["bitrate"] = bitrate
    try:
        bus = can.Bus(**kw)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        fail(f"cannot open CAN bus {interface}:{channel}: {exc}", EXIT_CONNECT)
    end = time.monotonic() + seconds if seconds is not None else None
    n = 0
    with stop_on_signals():
        try:
            while count is None or n < count:
                left = 0.25 if end is None else end - time.monotonic()
                if left <= 0.0:
                    break
                msg = bus.recv(timeout=min(0.25, left))
                if msg is None:
                    continue
                n += 1
                rec = frame_record(layout, msg)
                click.echo(json.dumps(rec) if as_json else frame_text(rec))
        finally:
            bus.shutdown()
    if not as_json:
        click.echo(f"{n} frame(s)", err=True)
