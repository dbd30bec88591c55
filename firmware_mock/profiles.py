"""Firmware profiles: what a kind of robot controller does differently, one keyword dataclass
each. ``p2os`` is a Pioneer 2 DX running P2OS; ``mobilesim`` is what MobileSim / AMRISim send.

A new profile is one :class:`Profile` (every field by keyword) passed to
:func:`register_profile`; ``MockRobot(profile="name")`` and ``mock://?profile=name`` then
find it. Its ``subclass`` must name a model p2dx knows (``p2dx/data/models.json``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class Profile:
    """How one firmware behaves on the wire (docs/mock.md)."""

    name: str
    robot_name: str
    """SYNC2 name (the default ``MockRobot(name=...)``)."""
    subclass: str
    """SYNC2 subclass; also selects the model parameters."""
    sip_type_fixed: bool
    """Always SIP type 0x32 with CONTROL 0 (MobileSim); else 0x33 while moving and CONTROL =
    the HEAD setpoint (P2OS)."""
    thpos_signed: bool
    """THPOS in -2048..2047 (MobileSim) instead of 0..4095 (P2OS)."""
    anport: int
    """The SIP's ANPORT byte."""
    extended_sip: bool
    """SIPs carry BATTERYX10 .. STATE_OF_CHARGE after DIGOUT."""
    all_sonar_each_cycle: bool
    """Every transducer fires every SIP cycle (MobileSim); else one per bank every 40 ms."""
    watchdog_stops: bool
    """The firmware watchdog stops the wheels (P2OS); else it only warns."""
    close_ends_session: bool
    """CLOSE ends the connection (MobileSim's TCP socket closes)."""
    extended_config: bool
    """CONFIG carries the fields after TRANSKI (AUTOBAUD, version ...)."""
    strict_sync: bool
    """SYNC0 -> SYNC1 -> SYNC2 enforced (p2os); mobilesim answers any sync with its number."""
    seto_with_pose: bool
    """SETO takes x, y, th (MobileSim); P2OS's SETO only resets to the origin."""
    serial: str
    version: str
    digout: int
    """DIGOUT after a (re)connection."""
    sim_commands: bool = True
    """Obeys the simulator commands SIM_STAT (SIMSTAT packets), SIM_SET_POSE and SIM_RESET as
    MobileSim / AMRISim do. The built-in p2os profile does too (a real P2OS would not): the
    mock is a simulator whatever firmware it speaks, and says so with its ``NFM-`` serial
    (p2dx.simulator)."""


P2OS = Profile(
    name="p2os", robot_name="navfusion-mock", subclass="p2dx", sip_type_fixed=False,
    thpos_signed=False, anport=5, extended_sip=False, all_sonar_each_cycle=False,
    watchdog_stops=True, close_ends_session=False, extended_config=False, strict_sync=True,
    seto_with_pose=False, serial="NFM-0001", version="1.M", digout=0x00,
)
MOBILESIM = Profile(
    name="mobilesim", robot_name="MobileSim", subclass="p3dx", sip_type_fixed=True,
    thpos_signed=True, anport=0, extended_sip=True, all_sonar_each_cycle=True,
    watchdog_stops=False, close_ends_session=True, extended_config=True, strict_sync=False,
    seto_with_pose=True, serial="SIM", version="S.0", digout=0xFF,
)

_REGISTRY: dict[str, Profile] = {p.name: p for p in (P2OS, MOBILESIM)}
PROFILES = tuple(_REGISTRY)
"""The built-in profile names."""


def register_profile(profile: Profile, *, replace: bool = False) -> None:
    """Make ``profile`` available by name. Raises ValueError if the name is taken."""
    if profile.name in _REGISTRY and not replace and _REGISTRY[profile.name] != profile:
        raise ValueError(f"profile {profile.name!r} is already registered")
    _REGISTRY[profile.name] = profile


def get_profile(name: str | Profile) -> Profile:
    """The profile called ``name`` (a Profile is returned as is). Raises ValueError."""
    if isinstance(name, Profile):
        return name
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown profile {name!r}; known: {', '.join(_REGISTRY)}") from None


def profile_names() -> tuple[str, ...]:
    """Every registered profile name (built-in first)."""
    return tuple(_REGISTRY)


__all__ = ["MOBILESIM", "P2OS", "PROFILES", "Profile", "get_profile", "profile_names",
           "register_profile"]
