"""Units and frames used everywhere outside the protocol codec (stated once, here).

* SI inside: metres, seconds, radians, m/s, rad/s, volts.
* Robot frame: x forward, y left; angles and angular velocity counter-clockwise positive.
* World frame: the odometry frame of the robot at OPEN (or at the mission start).
* Sonar numbering is ARIA's p2dx numbering: 0 = left side (+90 deg), 1..6 = the front obstacle
  sonars (+50 ... -50 deg), 7 = right side (-90 deg), 8..15 = the rear ring (8 = right side
  rear, clockwise round the back to 15 = left side rear).
* Raw robot units (mm, deg, 2*pi/4096 rad, 0.268 mm per sonar unit, ...) exist only inside
  :mod:`p2dx`; :mod:`p2dx.convert` is where they become SI.
"""

from __future__ import annotations

import math

SIP_CYCLE_S = 0.1
"""Default server information packet period (s)."""

FIRMWARE_WATCHDOG_S = 2.0
"""Default P2OS firmware watchdog (s): wheels stop after this long without a command."""

SONAR_COUNT = 16
LEFT_SIDE_SONAR = 0
RIGHT_SIDE_SONAR = 7
FRONT_SONARS = (1, 2, 3, 4, 5, 6)
"""The seed paper's obstacle sonars i = 1..6 at +50, +30, +10, -10, -30, -50 deg."""
LEFT_REAR_SONAR = 15
RIGHT_REAR_SONAR = 8

SONAR_MAX_RANGE_M = 5.0
SONAR_MIN_RANGE_M = 0.1


def wrap_angle(a: float) -> float:
    """Wrap an angle in radians to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi
