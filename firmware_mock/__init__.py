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

import importlib
from typing import TYPE_CHECKING, Any

# Names are resolved on first use (PEP 562), so that ``import firmware_mock.world`` -- the world
# file format navfusion reads to validate missions and build world families -- loads the world
# module alone, not the firmware, physics and endpoints.
_EXPORTS: dict[str, str] = {
    "Counters": "controller", "LoggedCommand": "controller", "MockRobot": "controller",
    "PtyEndpoint": "endpoints", "TcpEndpoint": "endpoints", "serve_pty": "endpoints",
    "serve_tcp": "endpoints",
    "Fault": "link", "Faults": "link", "Uart": "link",
    "MotionLimits": "physics", "OdometryNoise": "physics",
    "PROFILES": "profiles", "Profile": "profiles", "register_profile": "profiles",
    "SimLink": "simlink", "ThreadLink": "simlink",
    "SonarRing": "sonar",
    "BUILTIN_WORLDS": "world", "Pose": "world", "World": "world", "load_world": "world",
    "load_world_text": "world",
}

if TYPE_CHECKING:
    from firmware_mock.controller import Counters, LoggedCommand, MockRobot
    from firmware_mock.endpoints import PtyEndpoint, TcpEndpoint, serve_pty, serve_tcp
    from firmware_mock.link import Fault, Faults, Uart
    from firmware_mock.physics import MotionLimits, OdometryNoise
    from firmware_mock.profiles import PROFILES, Profile, register_profile
    from firmware_mock.simlink import SimLink, ThreadLink
    from firmware_mock.sonar import SonarRing
    from firmware_mock.world import BUILTIN_WORLDS, Pose, World, load_world, load_world_text


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'firmware_mock' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"firmware_mock.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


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
