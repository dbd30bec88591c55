"""Is the robot at the other end a simulator that obeys SIM_STAT, SIM_SET_POSE and SIM_RESET?

MobileSim and AMRISim say so in CONFIG: serial number ``SIM`` (and a version starting with
``S.``), which is how ARIA's own clients detect them (§4.3, §3). The navfusion firmware mock
(every profile) obeys the same commands and reports a serial starting with ``NFM-``. A real
Pioneer must never be sent a simulator command (what its firmware does with command numbers
it does not know is unverified), so everything in :class:`p2dx.robot.Robot` that sends one
checks :func:`simulator_name` first.
"""

from __future__ import annotations

from p2dx.protocol.sip import Config, Identity

SIM_SERIAL = "SIM"
"""CONFIG serial number of MobileSim and AMRISim."""
MOCK_SERIAL_PREFIX = "NFM-"
"""CONFIG serial number prefix of the navfusion firmware mock."""


def simulator_name(identity: Identity | None, config: Config | None) -> str | None:
    """A name for the simulator (the SYNC2 name, e.g. ``MobileSim``, ``AMRISim``,
    ``navfusion-mock``), or None if CONFIG does not identify one (a real robot, or no CONFIG)."""
    serial = config.serial_number if config is not None else None
    if not serial or not (serial == SIM_SERIAL or serial.startswith(MOCK_SERIAL_PREFIX)):
        return None
    name = identity.name if identity is not None and identity.name else ""
    return name or serial


__all__ = ["MOCK_SERIAL_PREFIX", "SIM_SERIAL", "simulator_name"]
