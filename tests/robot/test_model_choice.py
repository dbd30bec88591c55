# ruff: noqa: PT018
"""Choosing the model parameters: an unknown --model / model= is a clear error before anything
is opened; an unknown SYNC2 subclass falls back to p2dx loudly (property, event, log)."""

from __future__ import annotations

import logging

import pytest
from click.testing import CliRunner

from firmware_mock import MockRobot, SimLink
from p2dx.clock import SimClock
from p2dx.errors import P2dxError, UnknownModel
from p2dx.params import model_params, params_for_subclass
from p2dx.robot import Robot
from tests.robot.conftest import RecordingLink, make_sim


def test_model_params_unknown_is_a_p2dx_error_listing_the_models():
    with pytest.raises(UnknownModel) as ei:
        model_params("p9dx")
    assert isinstance(ei.value, P2dxError) and isinstance(ei.value, ValueError)
    assert not isinstance(ei.value, KeyError)
    assert "'p9dx'" in str(ei.value) and "p2dx, p3at, p3dx" in str(ei.value)
    with pytest.raises(UnknownModel):
        model_params(None)  # type: ignore[arg-type]
    assert params_for_subclass("p9dx").name == "p2dx"  # the silent helper still falls back


def test_connect_checks_the_model_before_opening_anything():
    clock, bot, link = make_sim("p2os")
    with pytest.raises(UnknownModel, match="p9dx"):
        Robot.connect(link, clock=clock, model="p9dx")
    assert bytes(link.sent) == b""  # not one byte to the robot
    assert bot.counters.sips_sent == 0
    # a port string is not even opened (else this would be a TransportError)
    with pytest.raises(UnknownModel):
        Robot.connect("/dev/nonexistent-p2dx-port", model="P9DX")


def test_cli_unknown_model_is_one_error_line_not_a_traceback():
    from cli.main import cli

    res = CliRunner().invoke(cli, ["info", "--port", "mock", "--model", "p9dx"])
    assert res.exit_code == 2  # a usage error, refused before the port is opened
    assert "Invalid value for '--model': 'p9dx' is not one of" in res.output
    assert "p2dx" in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("subclass", ["zz9", "p3dx-sh"])
def test_unknown_subclass_falls_back_to_p2dx_loudly(subclass, caplog):
    clock = SimClock()
    bot = MockRobot(subclass=subclass)
    caplog.set_level(logging.WARNING, logger="p2dx.handshake")
    with Robot.connect(SimLink(bot, clock), clock=clock) as r:
        assert r.params.name == "p2dx"
        w = r.model_warning
        assert w and repr(subclass) in w and "model=" in w
        ev = [e for e in r.events if e.kind == "model_fallback"]
        assert len(ev) == 1 and ev[0].detail == w
        assert w in caplog.text
        # -sh is not mapped to p3dx: SH firmware reports other units (ARIA p3dx-sh.p)
        assert ("SH (ARCOS)" in w) == subclass.endswith("-sh")


@pytest.mark.parametrize(("profile", "model"), [("p2os", "p2dx"), ("mobilesim", "p3dx")])
def test_known_subclass_or_forced_model_has_no_warning(profile, model):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        assert r.params.name == model and r.model_warning is None
        assert "model_fallback" not in [e.kind for e in r.events]
    clock = SimClock()
    with Robot.connect(RecordingLink(SimLink(MockRobot(subclass="zz9"), clock)), clock=clock,
                       model="p2de") as r:
        assert r.params.name == "p2de" and r.model_warning is None
