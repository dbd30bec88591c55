"""``navfusion decode --format table``: the decoded packets as aligned rows for people.

Reads the dicts of :mod:`p2dx.decode_stream` (never the bytes) and writes one row per packet:
time, direction, name and the fields that matter for that packet in human units (m, deg,
m/s, deg/s, V); the JSON lines keep everything, in SI.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

HEADER = f"{'t (s)':>9}  {'dir':<3}  {'offset':>7}  {'packet':<13}  fields"


def _f(v: Any, nd: int = 2) -> str:
    return f"{v:.{nd}f}" if isinstance(v, (int, float)) else "-"


def _deg(rad: Any) -> str:
    return f"{math.degrees(rad):.1f}" if isinstance(rad, (int, float)) else "-"


def _sip(si: dict[str, Any]) -> str:
    sonar = si.get("sonar") or []
    new = [i for i in si.get("sonar_new") or () if i < len(sonar) and sonar[i] is not None]
    near = min(new, key=lambda i: sonar[i]) if new else None
    flags = [k for k in ("stall_left", "stall_right", "estop") if si.get(k)]
    motors = "on" if si.get("motors_enabled") else "off"
    return (f"x {_f(si.get('x'))} m  y {_f(si.get('y'))} m  th {_f(si.get('theta_deg'), 1)} deg  "
            f"v {_f(si.get('v'))} m/s  w {_f(si.get('omega_deg'), 1)} deg/s  "
            f"bat {_f(si.get('battery'), 1)} V  motors {motors}"
            + (f"  {' '.join(flags)}" if flags else "")
            + (f"  sonar {len(new)} new, nearest #{near} {_f(sonar[near])} m"
               if near is not None else ""))


def _command(rec: dict[str, Any]) -> str:
    raw, si = rec.get("raw") or {}, rec.get("si") or {}
    if "pose" in raw:  # SIM_SET_POSE
        return f"x {_f(si.get('x'))} m  y {_f(si.get('y'))} m  th {_deg(si.get('theta'))} deg"
    parts = []
    for k, v in si.items():
        if k in ("omega", "omega_max", "heading", "delta_heading", "rot_accel"):
            parts.append(f"{k} {_deg(v)} deg" + ("/s" if k.startswith("omega") else "")
                         + ("/s^2" if k == "rot_accel" else ""))
        else:
            parts.append(f"{k} {_f(v, 3)}")
    if not parts and "value" in raw:
        parts.append(f"arg {raw['value']}")
    if "data" in raw:
        parts.append(f"data {raw['data']}")
    return "  ".join(parts)


def _fields(rec: dict[str, Any]) -> str:
    name, raw, si = rec.get("name"), rec.get("raw") or {}, rec.get("si") or {}
    if rec.get("dir") == "c2r":
        return _command(rec)
    if name == "SIP":
        return _sip(si)
    if name == "IDENTITY":
        return f"{raw.get('name')} / {raw.get('robot_class')} / {raw.get('subclass')}"
    if name == "CONFIG":
        return (f"{raw.get('robot_type')} {raw.get('subtype')} serial {raw.get('serial_number')} "
                f"v max {_f(si.get('trans_vel_max'))} m/s  w max "
                f"{_deg(si.get('rot_vel_max'))} deg/s  watchdog {_f(si.get('watchdog'), 1)} s")
    if name == "SIMSTAT" and "true_pose" in si:
        x, y, th = si["true_pose"]
        return f"true x {x:.3f} m  y {y:.3f} m  th {math.degrees(th):.0f} deg (map frame)"
    return " ".join(f"{k} {v}" for k, v in raw.items())


class TableWriter:
    """Rows to ``echo`` (one call per line); the header comes with the first row."""

    def __init__(self, echo: Callable[[str], Any]) -> None:
        self.echo = echo
        self._started = False

    def row(self, rec: dict[str, Any]) -> None:
        """One packet (or capture event) record."""
        if not self._started:
            self.echo(HEADER)
            self._started = True
        t = rec.get("t")
        ts = f"{t:9.3f}" if isinstance(t, (int, float)) and not math.isnan(t) else f"{'-':>9}"
        if rec.get("record") == "event":
            self.echo(f"{ts}  {'':<3}  {'':>7}  {'(event)':<13}  {rec.get('event')}")
            return
        line = f"{ts}  {rec.get('dir', ''):<3}  {rec.get('offset', ''):>7}  " \
            f"{rec.get('name', ''):<13}  {_fields(rec)}"
        if rec.get("problem"):
            line += f"  PROBLEM: {rec['problem']}"
        self.echo(line.rstrip())

    def counters(self, rec: dict[str, Any]) -> None:
        """A direction's framer counters, as one summary line."""
        drops = {k: v for k, v in rec.items()
                 if k not in ("record", "dir", "bytes_in", "packets") and v}
        extra = ", ".join(f"{k} {v}" for k, v in drops.items()) or "nothing dropped"
        self.echo(f"{rec.get('dir')}: {rec.get('packets')} packets in {rec.get('bytes_in')} bytes; "
                  f"{extra}")


__all__ = ["HEADER", "TableWriter"]
