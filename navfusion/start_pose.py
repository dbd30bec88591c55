"""Where the mission starts: put the robot at the mission's start pose, or say where it is.

A mission's world frame (goals, the world's walls) only means something if the robot really
stands at the mission's start pose when the run begins. :func:`place_at_start` is the hook the
runner calls once, after connecting and before the motors are enabled, with the mission's start
pose (whatever its source: the file's ``start:``, a map's home):

* a simulator that obeys SIM_SET_POSE (MobileSim, AMRISim, the navfusion mock:
  :attr:`p2dx.robot.Robot.simulator`) is moved there (SIM_SET_POSE, then SETO so odometry
  starts at zero there too) and asked for SIMSTAT before every SIP, so the log's ``true_pose``
  comes from the simulator itself, in its map frame (= the mission's world frame);
* a real robot cannot be moved: its odometry is reset (SETO) and the log header says that the
  world frame is where the robot stands now.

Units: m and rad (the start pose's ``theta``); SIM_SET_POSE travels in whole mm and degrees.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

log = logging.getLogger("navfusion.start_pose")

StartHook = Callable[[Any, Any], dict[str, Any]]
"""``hook(robot, start)`` -> header fields; ``start`` has ``x``, ``y`` (m) and ``theta`` (rad)."""

PLACE_WAIT_SIPS = 20
"""SIPs to wait for the simulator's SIMSTAT to show the robot at the start pose."""
STREAM_MIN_BAUD = 19200
"""Slowest serial line on which SIMSTAT is streamed before every SIP (bits/s): its 62 bytes
each cycle would nearly fill a 9600-baud line (960 bytes/s) next to the SIPs. Below it the
robot is still placed (SIMSTAT asked once at a time to confirm), and no true pose is logged."""
REQUEST_EVERY_SIPS = 5
"""While waiting for the placement to show, SIM_STAT 1 is re-sent this often (SIPs)."""
PLACE_TOLERANCE_M = 0.01
"""How close (m) the simulator's true position must be to the start to count as placed."""
PLACE_TOLERANCE_RAD = math.radians(1.0)
"""How close the true heading must be (rad): SIM_SET_POSE and SIMSTAT carry whole degrees."""

SIM_FRAME = "world = the simulator's map frame: the robot was placed at the start pose " \
    "(SIM_SET_POSE); true_pose from its SIMSTAT"
ROBOT_FRAME = "world: the mission start pose is where the robot stood at the start " \
    "(odometry reset with SETO); no true pose"


def _at(truth: dict[str, Any] | None, x: float, y: float, theta: float) -> bool:
    pose = (truth or {}).get("true_pose")
    if not pose:
        return False
    dth = abs(math.remainder(pose[2] - theta, math.tau))
    return math.hypot(pose[0] - x, pose[1] - y) <= PLACE_TOLERANCE_M and \
        dth <= PLACE_TOLERANCE_RAD


def place_at_start(robot: Any, start: Any) -> dict[str, Any]:
    """Put ``robot`` (a connected :class:`p2dx.robot.Robot`, motors disabled) at ``start``.

    Returns the log-header fields: ``frame`` (what the world frame means), ``placement``
    (``sim_set_pose`` or ``seto``), ``simulator`` (its name, or None) and, on a simulator,
    ``placed`` (True once a SIMSTAT showed the robot at the start pose, False if none did
    within :data:`PLACE_WAIT_SIPS` SIPs; the run goes on, the header says so) and ``simstat``
    (``every SIP`` when streamed for ``true_pose``, else why not).
    """
    x, y, th = float(start.x), float(start.y), float(start.theta)
    sim = getattr(robot, "simulator", None)
    if sim is None:
        robot.reset_odometry()
        return {"frame": ROBOT_FRAME, "placement": "seto", "simulator": None}
    link = robot.transport
    stream = not link.is_serial or robot.baud >= STREAM_MIN_BAUD
    robot.sim_set_pose(x, y, th)
    robot.reset_odometry()
    placed = False
    for i in range(PLACE_WAIT_SIPS):
        if i % REQUEST_EVERY_SIPS == 0:
            robot.request_sim_stat(1)
        try:
            robot.wait_sip()
        except TimeoutError:
            continue
        if _at(robot.sim_truth, x, y, th):
            placed = True
            break
    if not placed:
        log.warning("%s: no SIMSTAT showed the robot at the start pose within %d SIPs",
                    sim, PLACE_WAIT_SIPS)
    if stream:
        robot.request_sim_stat(2)
    out = {"frame": SIM_FRAME if stream else SIM_FRAME.split("; true_pose")[0],
           "placement": "sim_set_pose", "simulator": sim, "placed": placed,
           "simstat": "every SIP" if stream else
           f"off: a {robot.baud}-baud serial line is too slow to add it to every SIP"}
    return out


SIMSTAT_MAX_AGE_S = 0.3
"""A SIMSTAT older than this (s) before the latest SIP is not the robot's pose now: streamed
ones come just before each SIP (100 ms apart)."""


def simstat_truth(robot: Any) -> dict[str, Any] | None:
    """``{"true_pose": [x m, y m, theta rad]}`` from the robot's last SIMSTAT while they are
    streamed and fresh (at most :data:`SIMSTAT_MAX_AGE_S` before the last SIP), else None: a
    log has a true pose in every cycle or in none."""
    st, state = robot.sim_truth, robot.state
    if not getattr(robot, "sim_stat_streaming", False) or not st or "true_pose" not in st:
        return None
    if state is not None and state.t - st["t"] > SIMSTAT_MAX_AGE_S:
        return None
    return {"true_pose": list(st["true_pose"]), "truth_source": "simstat"}


__all__ = ["PLACE_WAIT_SIPS", "StartHook", "place_at_start", "simstat_truth"]
