"""Missions: what a student writes in a YAML file, as frozen, validated, SI data.

A :class:`Mission` is built by :mod:`navfusion.mission_loader` (which checks everything and
reports ``file:line: message``) and consumed by :mod:`navfusion.runner` and :mod:`navfusion.sim`.
The fusion part is the fusion registry's own :class:`~navfusion.spec.FusionSpec`, so there is
one definition of controllers, laws and limits.

Units: metres, seconds, m/s; angles in the file are in degrees where the key says ``_deg``,
and in radians everywhere in this module's properties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from navfusion.fields import Field
from navfusion.sources.camera_config import CameraSettings
from navfusion.sources.can_config import CanSettings
from navfusion.spec import FusionSpec, LimitsSpec

BAUD_RATES: tuple[int, ...] = (9600, 19200, 38400, 57600, 115200)
"""Line speeds a Pioneer 2 accepts (bits/s)."""

MOCK_PORT = "mock"
"""The ``robot.port`` (or ``--port``) value meaning: the in-process mock robot."""

AUTO_MODEL = "auto"
"""``robot.model`` (the default) meaning: the parameter set the robot's SYNC2 subclass names,
as ARIA chooses it."""

DEFAULT_TOLERANCE_M = 0.2
"""Goal tolerance (m) when the file (or ``--goal X,Y``) gives none."""


@dataclass(frozen=True, slots=True)
class RobotSettings:
    """How to reach the robot.

    Attributes:
        port: device path, pyserial URL (``socket://``, ``rfc2217://``) or ``mock``.
        baud: line speed (bits/s), one of :data:`BAUD_RATES`.
        model: ``auto`` (the robot's SYNC2 subclass decides) or a model name of
            :func:`p2dx.params.model_params` (``p2dx``, ``p3dx``...) that forces it.
    """

    port: str = MOCK_PORT
    baud: int = 9600
    model: str = AUTO_MODEL

    @property
    def forced_model(self) -> str | None:
        """The model the mission forces, or None for ``auto``."""
        return None if self.model == AUTO_MODEL else self.model

    @property
    def is_mock(self) -> bool:
        """True if the port is the in-process mock robot."""
        return self.port == MOCK_PORT


@dataclass(frozen=True, slots=True)
class StartPose:
    """Where the robot stands at the start, in the world frame (m, deg)."""

    x: float = 0.0
    y: float = 0.0
    heading_deg: float = 0.0

    @property
    def theta(self) -> float:
        """Heading in rad."""
        return math.radians(self.heading_deg)


@dataclass(frozen=True, slots=True)
class Waypoint:
    """A goal position (m) and how close (m) counts as reached; ``name`` is the map place it
    came from (``goal: room1``), if any."""

    x: float
    y: float
    tolerance_m: float = DEFAULT_TOLERANCE_M
    name: str | None = None


@dataclass(frozen=True, slots=True)
class MissionLimits:
    """Limits of the whole mission: the fused loop's hard limits plus the mission's own.

    Attributes:
        hard: the post-fusion hard limits (speed, turn rate, sonar distances, reverse,
            bumper); the same object as ``Mission.fusion.limits``. Its fields can also be
            read directly (``limits.max_speed_m_s``).
        timeout_s: the mission fails if the last goal is not reached within this time (s).
        stall_abort_s: abort after the wheels report a stall for this long (s).
        blind_abort_s: abort after no fresh front sonar reading for this long (s).
    """

    hard: LimitsSpec = field(default_factory=LimitsSpec)
    timeout_s: float = 240.0
    stall_abort_s: float = 1.0
    blind_abort_s: float = 3.0

    def __getattr__(self, name: str) -> Any:
        """The hard limits' fields read through: ``limits.max_speed_m_s`` is
        ``limits.hard.max_speed_m_s`` (SI)."""
        if name in LimitsSpec.__dataclass_fields__:
            return getattr(self.hard, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def max_turn_rate_deg_s(self) -> float:
        """Cap on abs(omega) (deg/s)."""
        return math.degrees(self.hard.max_turn_rate_rad_s)


@dataclass(frozen=True, slots=True)
class Mission:
    """A complete, validated mission.

    Attributes:
        name: the mission's name (text).
        robot: how to reach the robot.
        world: built-in world name or absolute path of a world (or ``.map``) file; used only
            with the mock.
        start: start pose (world frame; for the mock it places the robot).
        waypoints: the goals, in order; the last one ends the mission.
        limits: speed, turn-rate, distance and time limits.
        fusion: the fused loop's spec (method, controllers with gains and laws, hard limits).
        preset: the fusion preset the controllers were based on.
        log: telemetry log path (JSON lines) or None; the loader makes a file's relative path
            relative to the mission file (``--log`` stays relative to the current directory).
        capture: raw wire capture path or None.
        seed: random seed of the simulator (sonar/odometry noise).
        source: where the mission came from (file path, or ``<built-in mission paper>``).
        overrides: command-line options merged into the file (recorded in the log header).
        data: the mission as plain data in the file format, all defaults filled in
            (``--print-mission`` and the log header).
        can: the CAN range-sensor board (``can:``, docs/can.md), or None.
        camera: the camera (``camera:``, docs/flow.md), or None.
        map: absolute path of the mission's ARIA map (``map:``, docs/maps.md) or None: what
            the robot knows (named goals are its places, the global planner
            :mod:`navfusion.planner` drives the route). ``world`` is the same file unless the
            mission names a world too (what the mock simulates, e.g. with unmapped obstacles).
        localise: the pose the controllers, the planner and the goal test use: ``mcl`` (Monte
            Carlo localisation on the map, :mod:`navfusion.run_localise`; the default with a
            map) or ``odometry`` (the start pose composed with odometry; the only choice
            without a map). docs/localisation.md, "In the loop".
    """

    name: str
    robot: RobotSettings
    world: str | None
    start: StartPose
    waypoints: tuple[Waypoint, ...]
    limits: MissionLimits
    fusion: FusionSpec
    preset: str = "default"
    log: str | None = None
    capture: str | None = None
    seed: int = 0
    source: str = "<mission>"
    overrides: tuple[str, ...] = ()
    data: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    can: CanSettings | None = None
    map: str | None = None
    localise: str = "odometry"
    camera: CameraSettings | None = None

    @property
    def goal(self) -> Waypoint:
        """The final waypoint."""
        return self.waypoints[-1]


# Field tables of the file format (docs/missions.md): key, attribute, unit, range, doc. Defaults
# are the dataclasses' above; ``limits:`` also takes :data:`navfusion.spec.LIMIT_FIELDS`.

TOP_FIELDS: tuple[Field, ...] = (
    Field("mission", "name", doc="name, written in the log header", kind="text"),
    Field("log", "log", doc="telemetry log (JSON lines; `--log`)", kind="text", nullable=True),
    Field("capture", "capture", doc="raw wire capture (`--capture`)", kind="text", nullable=True),
    Field("seed", "seed", "", 0, math.inf, "simulator noise seed (`--seed`)", kind="int"),
)
ROBOT_FIELDS: tuple[Field, ...] = (
    Field("port", "port", doc="device (`/dev/ttyUSB0`, `COM3`), pyserial URL "
          "(`socket://host:8101`, `rfc2217://`), a pty, or `mock` (`--port`)", kind="text"),
    Field("baud", "baud", "bits/s", doc="line speed", kind="int", choices=BAUD_RATES),
    Field("model", "model", doc="parameter set: `auto` (default: the subclass the robot reports, "
          "as ARIA does) or `p2dx`, `p2de`, `p3dx`... to force one (conversion factors, sonar "
          "poses; `--model`)", kind="text"),
)
START_FIELDS: tuple[Field, ...] = (
    Field("x", "x", "m", doc="start position in the world frame"),
    Field("y", "y", "m", doc="start position in the world frame"),
    Field("heading_deg", "heading_deg", "deg", -360.0, 360.0,
          "start heading; the robot's odometry (0 at connection) is placed at this pose"),
)
GOAL_FIELDS: tuple[Field, ...] = (
    Field("x", "x", "m", doc="goal position in the world frame"),
    Field("y", "y", "m", doc="goal position in the world frame"),
    Field("tolerance", "tolerance_m", "m", 0.0, 10.0,
          "reached when the robot centre is within this distance", lo_open=True),
)
LOCALISE_CHOICES: tuple[str, ...] = ("mcl", "odometry")
"""The values of the mission's ``localise:`` (``--localise``); default ``mcl`` with a map."""

MISSION_LIMIT_FIELDS: tuple[Field, ...] = (
    Field("timeout_s", "timeout_s", "s", 0.0, 86400.0,
          "the mission fails if the last goal is not reached in time", lo_open=True),
    Field("stall_abort_s", "stall_abort_s", "s", 0.0, 60.0,
          "abort when the wheels report a stall for this long"),
    Field("blind_abort_s", "blind_abort_s", "s", 0.0, 60.0,
          "abort (outcome `blind`, exit 5) when no front sonar (2..5) has had a fresh reading "
          "for this long; a `blind` event is logged when it starts"),
)
