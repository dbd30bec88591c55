"""The corrected odometry state (the localised pose in the loop's frame), fed as the p2os
firmware fires: one bank of 8 sonars per SIP, the other 8 stale."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from navfusion.localise.corrected import CorrectedOdometry
from p2dx.state import RobotState
from tests.localise.run import drive, localiser, office


def _state(k: int, odom, ranges) -> RobotState:
    bank = range(0, 8) if k % 2 == 0 else range(8, 16)
    return RobotState(t=0.1 * k, seq=k + 1, x=odom[0], y=odom[1], theta=odom[2], v=0.0,
                      omega=0.0, left_vel=0.0, right_vel=0.0, battery_v=13.0,
                      sonar_range=tuple(float(r) for r in ranges), sonar_new=frozenset(bank))


def test_corrected_state_stays_on_the_true_path_in_the_odometry_frame():
    w = office()
    start = (2.0, 7.0, math.radians(10.0))
    c = CorrectedOdometry(localiser(w, start), start)
    states: list[RobotState] = []
    cs, sn = math.cos(start[2]), math.sin(start[2])

    def cycle(_mcl, odom, ranges):
        st = c.correct(_state(len(states), odom, ranges))
        states.append(st)
        # the corrected odometry-frame pose back in the map frame, for the trace's comparison
        return SimpleNamespace(x=start[0] + cs * st.x - sn * st.y,
                               y=start[1] + sn * st.x + cs * st.y,
                               theta=math.remainder(start[2] + st.theta, math.tau),
                               lost=c.estimate.lost)

    tr = drive(w, c.mcl, start=start, on_cycle=cycle)
    pos, ang = tr.est_error()
    opos, _ = tr.odom_error()
    assert tr.travelled[-1] > 20.0
    assert opos.max() > 0.6
    assert pos.max() < 0.3
    assert np.degrees(ang.max()) < 10.0
    assert c.estimate is not None
    assert c.estimate.cov.shape == (3, 3)
    # everything but the pose is the SIP's
    assert states[5].seq == 6
    assert states[5].sonar_new == frozenset(range(8, 16))
