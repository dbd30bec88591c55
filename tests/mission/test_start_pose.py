"""The start-pose hook: what it sends to a simulator and to a real robot, and when a SIMSTAT
is too old to be the robot's pose (navfusion.start_pose)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from navfusion.mission import StartPose
from navfusion.start_pose import PLACE_WAIT_SIPS, place_at_start, simstat_truth


class Robot:
    """The Robot calls the hook makes, recorded; SIMSTAT appears once the pose was set."""

    def __init__(self, simulator, *, serial=True, baud=9600, obeys=True):
        self.simulator = simulator
        self.transport = SimpleNamespace(is_serial=serial)
        self.baud = baud
        self.obeys = obeys
        self.sent: list[tuple] = []
        self.sim_truth = None
        self.sim_stat_streaming = False
        self.state = SimpleNamespace(t=0.0)
        self._pose = None

    def reset_odometry(self):
        self.sent.append(("SETO",))

    def sim_set_pose(self, x, y, th):
        self.sent.append(("SIM_SET_POSE", x, y, th))
        if self.obeys:
            self._pose = [x, y, math.radians(round(math.degrees(th)))]

    def request_sim_stat(self, mode):
        self.sent.append(("SIM_STAT", mode))
        if mode != 1:
            self.sim_stat_streaming = mode == 2

    def wait_sip(self, timeout_s=1.0):
        self.state = SimpleNamespace(t=self.state.t + 0.1)
        if self._pose is not None:
            self.sim_truth = {"t": self.state.t, "true_pose": self._pose}
        return self.state


START = StartPose(1.0, -2.0, 30.0)


def test_a_real_robot_only_gets_seto_and_the_header_says_what_the_frame_is():
    r = Robot(None)
    out = place_at_start(r, START)
    assert r.sent == [("SETO",)]
    assert out["placement"] == "seto"
    assert "where the robot stood" in out["frame"]


def test_a_simulator_on_tcp_is_placed_then_streams_simstat():
    r = Robot("MobileSim", serial=False)
    out = place_at_start(r, START)
    assert r.sent[:3] == [("SIM_SET_POSE", 1.0, -2.0, pytest.approx(math.radians(30))),
                          ("SETO",), ("SIM_STAT", 1)]
    assert r.sent[-1] == ("SIM_STAT", 2)
    assert out == {"frame": pytest.approx(out["frame"]), "placement": "sim_set_pose",
                   "simulator": "MobileSim", "placed": True, "simstat": "every SIP"}


def test_a_slow_serial_simulator_is_placed_but_simstat_is_not_streamed():
    r = Robot("navfusion-mock", serial=True, baud=9600)
    out = place_at_start(r, START)
    assert ("SIM_STAT", 2) not in r.sent
    assert out["placed"] is True
    assert out["simstat"].startswith("off: a 9600-baud serial line")
    assert "true_pose" not in out["frame"]


def test_a_placement_that_never_shows_is_said_in_the_header():
    r = Robot("AMRISim", serial=False, obeys=False)
    out = place_at_start(r, START)
    assert out["placed"] is False
    assert sum(1 for s in r.sent if s == ("SIM_STAT", 1)) == PLACE_WAIT_SIPS // 5


def test_a_stale_simstat_is_not_the_true_pose():
    r = Robot("MobileSim", serial=False)
    r.sim_truth = {"t": 1.0, "true_pose": [1.0, 2.0, 0.0]}
    r.state = SimpleNamespace(t=1.1)
    assert simstat_truth(r) is None  # fresh, but not streamed: a one-off is not logged
    r.sim_stat_streaming = True
    r.state = SimpleNamespace(t=1.1)
    assert simstat_truth(r) == {"true_pose": [1.0, 2.0, 0.0], "truth_source": "simstat"}
    r.state = SimpleNamespace(t=1.5)  # five SIPs later, nothing new: the robot moved since
    assert simstat_truth(r) is None
