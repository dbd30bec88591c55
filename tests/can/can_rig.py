"""A board and the source on one in-process virtual bus, on a hand-moved clock (no sleeps)."""

from __future__ import annotations

import itertools
import math

import can

from firmware_mock.can_board import SensorMount, SimCanBoard
from firmware_mock.world import World, load_world_text
from navfusion.sources.can_config import CanSensor, CanSettings
from navfusion.sources.can_range import CanRangeSource
from navfusion.sources.can_records import CanRangeObservation
from p2dx.state import RobotState

_ids = itertools.count()
SENSORS = (CanSensor(0, 0.26, 0.0, 0.0), CanSensor(1, 0.24, 0.12, math.radians(25)))
LOW_BOX = "boxes: [{center: [1.5, 0.0], size: [0.3, 0.6], low: true}]\n"


def state(t: float, x: float = 0.0) -> RobotState:
    return RobotState(t=t, seq=1, x=x, y=0.0, theta=0.0, v=0.0, omega=0.0, left_vel=0.0,
                      right_vel=0.0, battery_v=12.5, sonar_range=(5.0,) * 16,
                      sonar_time=(t,) * 16)


class Rig:
    """The board ticks every 10 ms (as MockRobot drives it), the source observes every 100 ms."""

    def __init__(self, world: World | None = None, bus_factory=None) -> None:
        self.world = world if world is not None else load_world_text(LOW_BOX)
        self.channel = f"can-test-{next(_ids)}"
        self.tx = can.Bus(interface="virtual", channel=self.channel, preserve_timestamps=True)
        self.board = SimCanBoard(self.world, tuple(
            SensorMount(s.id, s.x_m, s.y_m, s.heading_rad) for s in SENSORS), self.tx)
        self.settings = CanSettings(interface="virtual", channel=self.channel, bitrate=None,
                                    sensors=SENSORS)
        self.source = CanRangeSource(self.settings, bus_factory=bus_factory)
        self.t = 0.0
        self.tick = 0
        self.events: list = []
        self.obs: CanRangeObservation | None = None

    def run(self, until: float, x: float = 0.0) -> CanRangeObservation:
        while self.t < until - 1e-9:
            self.tick += 1
            self.t = self.tick * 0.01
            self.board.tick(self.t, x, 0.0, 0.0)
            if self.tick % 10 == 0:
                self.obs = self.source.observe(state(self.t, x))
                self.events += self.source.events()
        assert self.obs is not None
        return self.obs

    def kinds(self) -> list[str]:
        return [e.kind for e in self.events]

    def close(self) -> None:
        self.source.close()
        self.tx.shutdown()
