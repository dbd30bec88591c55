"""The mission's ``can:`` section: which bus, which layout, where each sensor sits, its law.

```yaml
can:
  interface: socketcan        # any python-can interface: socketcan, slcan, pcan, kvaser, virtual
  channel: can0
  bitrate: 500000             # bits/s; null = leave the adapter's setting alone
  dbc: null                   # null = the shipped layout (docs/can.md); else a path
  stale_s: 0.1                # a reading older than this (s) is stale: logged, never used
  silent_s: 0.3               # a sensor (or heartbeat) unheard this long (s) is silent
  reconnect_s: 1.0            # retry a lost bus this often (s)
  covariance: {law: inverse_distance, activation: 2.0, d_min: 0.1}
  sensors:
    - {id: 0, x: 0.26, y: 0.0, heading_deg: 0}     # mounting pose on the body (m, deg)
    - {id: 1, x: 0.24, y: 0.12, heading_deg: 30, fov_deg: 27, min_range: 0.04, max_range: 4.0}
```

Pure data and its checks (``file:line`` problems through the mission loader's
:class:`~navfusion.mission_errors.ProblemLog`); nothing here opens a bus. Units: m, s, rad inside
(``_deg`` keys in the file), bits/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from navfusion.fields import Field
from navfusion.mission_errors import ProblemLog, fill, mapping_of
from navfusion.spec import LawSpec
from p2dx.yamlsource import name_problem

CAN_DEFAULT_LAW = LawSpec("inverse_distance", {"activation": 2.0, "d_min": 0.1})
"""The CAN sensors' covariance law: a few narrow (27 deg) cones see an obstacle late, so the
ramp starts farther out than the sonar's (2 m, not 1.5 m); mm accuracy lets it cap nearer
(0.1 m, not 0.15 m)."""


@dataclass(frozen=True, slots=True)
class CanSensor:
    """One sensor: its number on the board (``RANGE_S<id>``) and its mounting pose on the body
    (x, y m; heading rad CCW from forward), field of view (rad) and ranges (m)."""

    id: int
    x_m: float
    y_m: float
    heading_rad: float = 0.0
    fov_rad: float = math.radians(27.0)
    min_range_m: float = 0.04
    max_range_m: float = 4.0


@dataclass(frozen=True, slots=True)
class CanSettings:
    """The board's bus, layout, timing (s), sensors and covariance law."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int | None = 500000
    dbc: str | None = None
    stale_s: float = 0.1
    silent_s: float = 0.3
    reconnect_s: float = 1.0
    law: LawSpec = CAN_DEFAULT_LAW
    sensors: tuple[CanSensor, ...] = field(default_factory=tuple)

    def bus_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``can.Bus`` for this bus."""
        kw: dict[str, Any] = {"interface": self.interface, "channel": self.channel}
        if self.bitrate is not None:
            kw["bitrate"] = self.bitrate
        return kw


CAN_FIELDS: tuple[Field, ...] = (
    Field("interface", "interface", doc="python-can interface (`socketcan`, `slcan`, `pcan`, "
          "`kvaser`, `virtual`...)", kind="text"),
    Field("channel", "channel", doc="the adapter's channel (`can0`, `/dev/ttyACM0`, "
          "`PCAN_USBBUS1`...)", kind="text"),
    Field("bitrate", "bitrate", "bits/s", 10000, 1000000, "bus speed; null = as configured",
          kind="int", nullable=True),
    Field("dbc", "dbc", doc="DBC file (relative to the mission); null = the shipped layout",
          kind="text", nullable=True),
    Field("stale_s", "stale_s", "s", 0.0, 10.0, "readings older than this are stale",
          lo_open=True),
    Field("silent_s", "silent_s", "s", 0.0, 60.0,
          "a sensor or the heartbeat unheard this long is silent", lo_open=True),
    Field("reconnect_s", "reconnect_s", "s", 0.0, 600.0, "retry a lost bus this often",
          lo_open=True),
)
SENSOR_FIELDS: tuple[Field, ...] = (
    Field("id", "id", "", 0, 63, "sensor number on the board (its RANGE_S<id> message)",
          kind="int"),
    Field("x", "x_m", "m", -2.0, 2.0, "mounting position, forward of the axle"),
    Field("y", "y_m", "m", -2.0, 2.0, "mounting position, left of the centre line"),
    Field("heading_deg", "heading_rad", "deg", -180.0, 180.0, "facing, CCW from forward",
          scale=math.pi / 180.0),
    Field("fov_deg", "fov_rad", "deg", 0.0, 180.0, "field of view (full angle)",
          scale=math.pi / 180.0, lo_open=True),
    Field("min_range", "min_range_m", "m", 0.0, 10.0, "nearer reads saturated"),
    Field("max_range", "max_range_m", "m", 0.0, 50.0, "farther reads out of range",
          lo_open=True),
)
_KEYS = (*(f.key for f in CAN_FIELDS), "sensors", "covariance")


def parse_can(src: ProblemLog, d: Any, base_dir: Path) -> CanSettings | None:
    """The ``can:`` section (None if absent); problems go to ``src``."""
    if d is None:
        return None
    m = mapping_of(src, ("can",), d, "can", _KEYS)
    if m is None:
        return None
    kw = fill(src, ("can",), m, CAN_FIELDS)
    bad = name_problem(kw["dbc"]) if isinstance(kw.get("dbc"), str) else None
    if bad:  # a NUL or an over-long name would crash the path calls below
        src.err(("can", "dbc"), bad)
        kw.pop("dbc")
    if kw.get("dbc") is not None:
        p = Path(kw["dbc"])
        p = p if p.is_absolute() else base_dir / p
        if not p.is_file():
            src.err(("can", "dbc"), f"no such DBC file {str(p)!r}")
        kw["dbc"] = str(p.resolve())
    law = CAN_DEFAULT_LAW
    if "covariance" in m:
        cov = mapping_of(src, ("can", "covariance"), m["covariance"], "can.covariance")
        if cov is not None:
            name = cov.get("law", law.name)
            params = {k: v for k, v in cov.items() if k != "law"}
            law = LawSpec(name, {**law.params, **params} if name == law.name else params)
    sensors = []
    raw = m.get("sensors")
    if not isinstance(raw, list) or not raw:
        src.err(("can", "sensors"), "must be a non-empty list of {id, x, y, heading_deg}")
        raw = []
    seen: set[int] = set()
    for i, sd in enumerate(raw):
        path = ("can", "sensors", i)
        sm = mapping_of(src, path, sd, f"can.sensors[{i}]", [f.key for f in SENSOR_FIELDS])
        if sm is None:
            continue
        missing = [k for k in ("id", "x", "y") if k not in sm]
        for k in missing:
            src.err(path, f"can.sensors[{i}] needs {k!r}", named=False)
        n = len(src.errors)
        skw = fill(src, path, sm, SENSOR_FIELDS)
        if missing or len(src.errors) != n:
            continue
        s = CanSensor(**skw)
        if s.id in seen:
            src.err((*path, "id"), f"sensor id {s.id} is given twice")
        if s.min_range_m >= s.max_range_m:
            src.err((*path, "min_range"), "must be below max_range")
        seen.add(s.id)
        sensors.append(s)
    return CanSettings(**kw, law=law, sensors=tuple(sensors))


def check_can_law(src: ProblemLog, can: CanSettings) -> None:
    """Report an unknown law or bad law parameters at ``can.covariance``."""
    from navfusion.laws import LAWS

    info = LAWS.get(can.law.name)
    path = ("can", "covariance")
    if info is None:
        src.err((*path, "law"), f"unknown covariance law {can.law.name!r} (known: "
                f"{', '.join(LAWS)})")
        return
    known = {p.name: p for p in info.params}
    for k, v in can.law.params.items():
        p = known.get(k)
        if p is None:
            src.err((*path, k), f"unknown parameter of law {info.name!r} (known: "
                    f"{', '.join(known)})")
        elif (problem := p.check(v)) is not None:
            src.err((*path, k), problem)


def check_can_layout(src: ProblemLog, can: CanSettings) -> None:
    """Report a missing ``can`` extra, a DBC that does not load, or a sensor the layout has
    no ``RANGE_S<id>`` message for (at the sensor's ``id``)."""
    import importlib.util

    missing = [m for m in ("can", "cantools") if importlib.util.find_spec(m) is None]
    if missing:
        src.err(("can",), f"needs {' and '.join(missing)}: pip install '.[can]' (docs/can.md)")
        return
    from p2dx.can_range import RangeLayout

    try:
        layout = RangeLayout(can.dbc)
    except ValueError as exc:
        src.err(("can", "dbc"), str(exc))
        return
    for i, s in enumerate(can.sensors):
        if s.id not in layout.sensors:
            src.err(("can", "sensors", i, "id"), f"the layout has no RANGE_S{s.id} message "
                    f"(it has {', '.join(map(str, layout.sensors))})")


def can_to_data(can: CanSettings) -> dict[str, Any]:
    """The section back to the file format (every default filled in)."""
    out: dict[str, Any] = {f.key: f.from_attr(getattr(can, f.attr)) for f in CAN_FIELDS}
    out["covariance"] = {"law": can.law.name, **dict(can.law.params)}
    out["sensors"] = [
        {f.key: f.from_attr(getattr(s, f.attr)) for f in SENSOR_FIELDS} for s in can.sensors
    ]
    return out
