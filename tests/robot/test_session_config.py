"""The session's CONFIG-derived figures (SIP cycle, watchdog, the speed tops) follow the CONFIG
it holds: they are worked out once per CONFIG object (``Session._cfg``), and a CONFIG that
arrives later, one assigned, or none at all is what they show from then on."""

from __future__ import annotations

import dataclasses

from firmware_mock import MockRobot
from p2dx.conventions import FIRMWARE_WATCHDOG_S
from p2dx.convert import SIP_CYCLE_S
from p2dx.params import model_params
from p2dx.protocol.framer import Framer
from p2dx.protocol.sip import Identity
from p2dx.session import Session

PARAMS = model_params("p2dx")


def _config_packet(watchdog_s: float, trans_vel_top: int, rot_vel_top: int):
    robot = MockRobot(watchdog_s=watchdog_s)
    robot.limits.trans_vel_top = trans_vel_top
    robot.limits.rot_vel_top = rot_vel_top
    (pkt,) = Framer().feed(robot.config_packet())
    return pkt


def test_the_figures_follow_the_config_held():
    s = Session(Identity("mock", "Pioneer", "p2dx"), PARAMS, None, 0.0)
    assert (s.sip_cycle_s, s.watchdog_s) == (SIP_CYCLE_S, FIRMWARE_WATCHDOG_S)
    assert s.max_speed() == (PARAMS.max_velocity_m_s, "p2dx MaxVelocity")
    assert s.max_turn_rate()[1] == "p2dx MaxRVelocity"

    s.on_packets([_config_packet(1.5, 300, 50)], 0.0)  # a CONFIG reply arrives
    assert s.watchdog_s == 1.5
    assert s.max_speed() == (0.3, "the robot's CONFIG TRANSVELTOP")
    assert s.max_turn_rate()[1] == "the robot's CONFIG ROTVELTOP"

    s.config = dataclasses.replace(s.config, watchdog=4000, sip_cycle=50, trans_vel_top=250)
    assert (s.sip_cycle_s, s.watchdog_s) == (0.05, 4.0)
    assert s.max_speed()[0] == 0.25

    s.config = None
    assert (s.sip_cycle_s, s.watchdog_s) == (SIP_CYCLE_S, FIRMWARE_WATCHDOG_S)
    assert s.max_speed()[0] == PARAMS.max_velocity_m_s
