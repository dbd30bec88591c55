"""Firmware profiles by declaration: the worked example of docs/architecture.md (a new robot
model for the mock is one Profile plus one registration line)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from firmware_mock import MockRobot, Profile, SimLink, register_profile
from firmware_mock.profiles import P2OS, get_profile, profile_names
from p2dx.clock import SimClock
from p2dx.robot import Robot

AROS = replace(P2OS, name="aros-test", robot_name="AROS-mock", subclass="p3dx",
               serial="AROS-0001")
"""A Pioneer 3 DX on AROS: P2OS's wire behaviour, the p3dx identity and parameters."""


@pytest.fixture(scope="module", autouse=True)
def _registered():
    register_profile(AROS)  # the one registration line


def test_a_registered_profile_is_found_by_name():
    assert "aros-test" in profile_names()
    assert get_profile("aros-test") is AROS
    assert MockRobot(profile="aros-test").profile is AROS


def test_a_client_sees_the_new_models_identity_and_parameters():
    bot = MockRobot(profile="aros-test")
    clock = SimClock(bot.now)
    with Robot.connect(SimLink(bot, clock), clock=clock) as r:
        assert (r.identity.name, r.identity.subclass) == ("AROS-mock", "p3dx")
        assert r.params.name == "p3dx"
        assert r.config is not None
        assert r.config.serial_number == "AROS-0001"
        r.wait_sip(1.0)


def test_the_mock_url_selects_it():
    with Robot.connect("mock://?profile=aros-test", deadman_s=None, reconnect=False) as r:
        assert r.identity.name == "AROS-mock"


def test_profiles_are_keyword_only_and_names_unique():
    with pytest.raises(TypeError):
        Profile("x", "y", "p2dx")  # type: ignore[misc]
    with pytest.raises(ValueError, match="already registered"):
        register_profile(replace(AROS, serial="other"))
    with pytest.raises(ValueError, match="unknown profile 'nope'"):
        get_profile("nope")
