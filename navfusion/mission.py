"""Missions: what a student writes in a YAML file, as frozen, validated, SI data.

A :class:`Mission` is built by :mod:`navfusion.mission_loader` (which checks everything and
reports ``file:line: message``) and consumed by :mod:`navfusion.runner` and :mod:`navfusion.sim`.
The fusion part is the fusion registry's own :class:`~navfusion.config.FusionSpec`, so there is
one definition of controllers, laws and limits.

Units: metres, seconds, m/s; angles in the file are in degrees where the key says ``_deg``,
and in radians everywhere in this module's properties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from navfusion.config import FusionSpec

BAUD_RATES: tuple[int, ...] = (9600, 19200, 38400, 57600, 115200)
"""Line speeds a Pioneer 2 accepts (bits/s)."""

MOCK_PORT = "mock"
"""The ``robot.port`` (or ``--port``) value meaning: the in-process mock robot."""


@dataclass(frozen=True, slots=True)
class RobotSettings:
    """How to reach the robot.

    Attributes:
        port: device path, pyserial URL (``socket://``, ``rfc2217://``) or ``mock``.
        baud: line speed (bits/s), one of :data:`BAUD_RATES`.
        model: robot model name of :func:`p2dx.params.model_params` (``p2dx``, ``p3dx``...).
    """

    port: str = MOCK_PORT
    baud: int = 9600
    model: str = "p2dx"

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
    """A goal position (m) and how close (m) counts as reached."""

    x: float
    y: float
    tolerance_m: float = 0.2


@dataclass(frozen=True, slots=True)
class MissionLimits:
    """Limits of the whole mission (the fused loop's hard limits plus the mission's own).

    Attributes:
        max_speed_m_s: cap on abs(v) (m/s).
        max_turn_rate_deg_s: cap on abs(omega) (deg/s).
        timeout_s: the mission fails if the last goal is not reached within this time (s).
        stop_distance_m: no forward motion with a front obstacle this close (m, sonar range).
        slow_distance_m: forward speed ramps down from here to ``stop_distance_m`` (m).
        blind_speed_m_s: speed cap while no fresh front sonar reading exists (m/s).
        allow_reverse: permit v < 0 (only with rear sensing).
        bumper_stop: a pressed front bumper forbids forward motion.
        stall_abort_s: abort after the wheels report a stall for this long (s).
    """

    max_speed_m_s: float = 0.5
    max_turn_rate_deg_s: float = 100.0
    timeout_s: float = 240.0
    stop_distance_m: float = 0.3
    slow_distance_m: float = 1.0
    blind_speed_m_s: float = 0.1
    allow_reverse: bool = False
    bumper_stop: bool = True
    stall_abort_s: float = 1.0

    @property
    def max_turn_rate_rad_s(self) -> float:
        """Turn-rate cap in rad/s."""
        return math.radians(self.max_turn_rate_deg_s)


@dataclass(frozen=True, slots=True)
class Mission:
    """A complete, validated mission.

    Attributes:
        name: the mission's name (text).
        robot: how to reach the robot.
        world: built-in world name or absolute path of a world file; used only with the mock.
        start: start pose (world frame; for the mock it places the robot).
        waypoints: the goals, in order; the last one ends the mission.
        limits: speed, turn-rate, distance and time limits.
        fusion: the fused loop's spec (method, controllers with gains and laws, hard limits).
        preset: the fusion preset the controllers were based on.
        log: telemetry log path (JSON lines) or None; relative paths are relative to the
            current directory.
        capture: raw wire capture path or None.
        seed: random seed of the simulator (sonar/odometry noise).
        source: where the mission came from (file path, or ``<built-in mission paper>``).
        overrides: command-line options merged into the file (recorded in the log header).
        data: the mission as plain data in the file format, all defaults filled in
            (``--print-mission`` and the log header).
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

    @property
    def goal(self) -> Waypoint:
        """The final waypoint."""
        return self.waypoints[-1]
