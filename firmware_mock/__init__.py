"""firmware_mock: a software Pioneer 2 DX microcontroller that speaks the bytes.

Public API::

    MockRobot(world=None, profile="p2os", *, seed=None, ...)   # sans-I/O firmware
    Profile(...), register_profile(p)   # firmware profiles (p2os, mobilesim, yours)
    load_world(name_or_path) -> World; World.raycast(ox, oy, angle, max_range)
    SimLink(robot, clock)      # Transport on a SimClock (fast simulation)
    ThreadLink(robot)          # Transport in real time (``--port mock``, ``mock://?...``)
    serve_pty(robot, ...), serve_tcp(robot, ...)   # real-time endpoints
    Faults / Fault             # fault injection
"""

from __future__ import annotations

from firmware_mock.controller import Counters, LoggedCommand, MockRobot
from firmware_mock.endpoints import PtyEndpoint, TcpEndpoint, serve_pty, serve_tcp
from firmware_mock.link import Fault, Faults, Uart
from firmware_mock.physics import MotionLimits, OdometryNoise
from firmware_mock.profiles import PROFILES, Profile, register_profile
from firmware_mock.simlink import SimLink, ThreadLink
from firmware_mock.sonar import SonarRing
from firmware_mock.world import BUILTIN_WORLDS, Pose, World, load_world, load_world_text

__all__ = [
    "BUILTIN_WORLDS",
    "PROFILES",
    "Profile",
    "Counters",
    "Fault",
    "Faults",
    "LoggedCommand",
    "MockRobot",
    "MotionLimits",
    "OdometryNoise",
    "Pose",
    "PtyEndpoint",
    "SimLink",
    "SonarRing",
    "TcpEndpoint",
    "ThreadLink",
    "Uart",
    "World",
    "load_world",
    "load_world_text",
    "register_profile",
    "serve_pty",
    "serve_tcp",
]
