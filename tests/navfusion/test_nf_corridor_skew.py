"""The corridor estimator with time-skewed side sonars (the P2OS / mock firing order).

One transducer of each bank (0-7, 8-15) fires every 40 ms, in order, so 0 fires with 8 and 7
with 15: the pairs (0, 15) and (7, 8) are 40 ms or 280 ms apart. A SIP every 100 ms carries what
fired since the previous one, and the driver stamps each reading with the SIP's time
(RobotState.sonar_time). :func:`p2os_state` builds exactly that for a unicycle moving at
constant (v, w) in a straight 2 m corridor, with diffuse (single-ray) ranges taken at each
firing's pose.
"""

from __future__ import annotations

import math

import pytest

from navfusion.config import ControllerSpec, LawSpec
from navfusion.controllers.corridor import CorridorController, estimate_corridor
from p2dx.params import model_params
from tests.navfusion.nf_helpers import World, make_state, observe

P = model_params("p2dx")
WALLS = World(segments=[((-50, 1.0), (50, 1.0)), ((-50, -1.0), (50, -1.0))])
SLOT_S = 0.040
SIP_S = 0.100
PAIRS = (0, 15, 7, 8)  # left front, left rear, right front, right rear


def _pose_before(y: float, th: float, v: float, w: float, age: float):
    """Pose (x, y, th) ``age`` s before the robot is at (0, y, th), moving at constant v, w."""
    th0 = th - w * age
    if abs(w) < 1e-12:
        return -v * age * math.cos(th), y - v * age * math.sin(th), th
    return (-(v / w) * (math.sin(th) - math.sin(th0)),
            y + (v / w) * (math.cos(th) - math.cos(th0)), th0)


def _firings(t: float):
    """For each sonar, the time (s) of its last firing at or before ``t`` (slot k fires k % 8
    and 8 + k % 8 at k * 40 ms)."""
    k_last = math.floor(t / SLOT_S + 1e-9)
    return [SLOT_S * (k_last - ((k_last - i % 8) % 8)) for i in range(16)]


def p2os_state(t: float, y: float, th: float, v: float, w: float, exact_times: bool = False):
    """RobotState at SIP time ``t`` (robot at (0, y, th)): every sonar's last range, stamped
    with the time of the SIP that carried it (or its true firing time with ``exact_times``)."""
    fired = _firings(t)
    ranges, stamps = [], []
    for i, f in enumerate(fired):
        ranges.append(WALLS.ranges(*_pose_before(y, th, v, w, t - f))[i])
        stamps.append(f if exact_times else SIP_S * math.ceil(f / SIP_S - 1e-9))
    return make_state(t=t, y=y, theta=th, v=v, omega=w, ranges=ranges, sonar_time=stamps)


def _estimate(st, compensate: bool = True, **kw):
    r = [st.sonar_range[i] for i in PAIRS]
    if not compensate:
        return estimate_corridor(*r, **kw)
    ages = [st.t - st.sonar_time[i] for i in PAIRS]
    return estimate_corridor(*r, ages=ages, v=st.v, omega=st.omega, **kw)


# one full period of the SIP x ring phase: lcm(100 ms, 320 ms) = 1.6 s = 16 SIPs
PHASES = [10.0 + SIP_S * n for n in range(16)]


def test_the_schedule_skews_the_pairs_by_40_or_280_ms():
    gaps = set()
    for t in PHASES:
        f = _firings(t)
        gaps.add(round(abs(f[0] - f[15]), 3))
        gaps.add(round(abs(f[7] - f[8]), 3))
        assert f[0] == f[8]
        assert f[7] == f[15]
    assert gaps == {0.04, 0.28}


def test_reviewer_case_before_and_after():
    """0.5 m/s, 8 deg, 15 and 7 just fired, 0 and 8 280 ms earlier (exact times)."""
    st = p2os_state(10.2, 0.1, math.radians(8.0), 0.5, 0.0, exact_times=True)
    assert [round(st.t - st.sonar_time[i], 3) for i in PAIRS] == [0.28, 0.0, 0.0, 0.28]
    raw = _estimate(st, compensate=False, max_disagree=1.0)
    # the uncompensated estimator: what the review measured
    assert math.degrees(raw.th_left) == pytest.approx(3.1, abs=0.05)
    assert math.degrees(raw.th_right) == pytest.approx(12.8, abs=0.05)
    est = _estimate(st)
    assert math.degrees(est.th_left) == pytest.approx(8.0, abs=1e-6)
    assert math.degrees(est.th_right) == pytest.approx(8.0, abs=1e-6)
    assert est.x_t == pytest.approx(0.1, abs=1e-9)
    assert raw.x_t == pytest.approx(0.090, abs=0.001)  # 1 cm offset error before
    # at 10 deg the sides read 3.8 and 15.9 deg: the 10 deg gate silenced the corridor
    st10 = p2os_state(10.2, 0.1, math.radians(10.0), 0.5, 0.0, exact_times=True)
    assert _estimate(st10, compensate=False) is None
    assert _estimate(st10).th_t == pytest.approx(math.radians(10.0), abs=1e-9)


@pytest.mark.parametrize("w", [0.0, 0.3, -0.3])
@pytest.mark.parametrize("deg", [-15.0, 0.0, 10.0, 20.0])
def test_exact_firing_times_make_the_compensation_exact(deg, w):
    """With the true firing times the arc extrapolation is exact, whatever the phase."""
    for t in PHASES:
        st = p2os_state(t, 0.15, math.radians(deg), 0.4, w, exact_times=True)
        est = _estimate(st)
        assert est is not None
        assert est.th_t == pytest.approx(math.radians(deg), abs=1e-9)
        assert est.x_t == pytest.approx(0.15, abs=1e-9)


@pytest.mark.parametrize("v", [0.2, 0.35, 0.5])
def test_the_disagreement_gate_no_longer_silences_the_corridor_at_cruise(v):
    """The controller sees SIP-stamped readings (up to 100 ms stamp error): straight motion at
    headings up to 15 deg is never silenced, heading within 1 deg, offset within 1 cm. Without
    the compensation the gate silences 10 deg at 0.5 m/s in the 280 ms phases."""
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})), P)
    for deg in (-15.0, -8.0, 0.0, 5.0, 10.0, 15.0):
        for t in PHASES:
            st = p2os_state(t, 0.15, math.radians(deg), v, 0.0)
            p = ctrl.propose(st, observe(st))
            assert p.info_omega > 0.0, (deg, t)
            assert math.degrees(p.detail["th_t"]) == pytest.approx(deg, abs=1.0)
            assert p.detail["x_t"] == pytest.approx(0.15, abs=0.01)
    silenced = sum(
        _estimate(p2os_state(t, 0.15, math.radians(10.0), 0.5, 0.0), compensate=False) is None
        for t in PHASES
    )
    if v == 0.5:
        assert silenced >= 2  # the bug this fixes (3 of 16 phases)


@pytest.mark.parametrize("w", [0.3, -0.3])
@pytest.mark.parametrize("v", [0.2, 0.35])
def test_turning_with_stamped_readings_stays_within_tolerance(v, w):
    """Turning at 0.3 rad/s: heading within 3 deg, offset within 1 cm, never silent, and the
    mean heading error at least 3x smaller than without compensation."""
    errs, raw_errs = [], []
    for deg in (-15.0, -8.0, 0.0, 5.0, 10.0, 15.0):
        for t in PHASES:
            st = p2os_state(t, 0.15, math.radians(deg), v, w)
            est = _estimate(st, sigma_t=0.03)
            assert est is not None, (deg, t)
            errs.append(abs(math.degrees(est.th_t) - deg))
            assert est.x_t == pytest.approx(0.15, abs=0.01)
            raw = _estimate(st, compensate=False, max_disagree=1.0)
            raw_errs.append(abs(math.degrees(raw.th_t) - deg))
    assert max(errs) < 3.0
    assert sum(errs) * 3.0 < sum(raw_errs)


def test_timing_uncertainty_adds_variance_only_when_moving():
    st = p2os_state(10.2, 0.15, math.radians(10.0), 0.5, 0.0)
    with_t = _estimate(st, sigma_t=0.03)
    without = _estimate(st, sigma_t=0.0)
    assert with_t.var_th > without.var_th
    assert with_t.var_x > without.var_x
    still = p2os_state(10.2, 0.15, math.radians(10.0), 0.0, 0.0)
    assert _estimate(still, sigma_t=0.03).var_th == _estimate(still, sigma_t=0.0).var_th


def test_a_shortened_baseline_costs_information():
    """A front reading older than its rear one brings the two compensated echo points closer
    along the wall (the robot moved v * age towards the rear one): the heading from them is
    noisier, so var_th grows; an older rear reading lengthens the baseline."""
    r = WALLS.ranges(0.0, 0.1, 0.0)
    r4 = (r[0], r[15], r[7], r[8])
    same = estimate_corridor(*r4)
    front_old = estimate_corridor(*r4, ages=[0.28, 0.0, 0.28, 0.0], v=0.5)
    rear_old = estimate_corridor(*r4, ages=[0.0, 0.28, 0.0, 0.28], v=0.5)
    base, moved = 0.226, 0.5 * 0.28
    assert front_old.var_th == pytest.approx(same.var_th * (base / (base - moved)) ** 2)
    assert rear_old.var_th == pytest.approx(same.var_th * (base / (base + moved)) ** 2)


def test_old_readings_silence_the_corridor():
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})), P)
    st = p2os_state(10.0, 0.1, 0.05, 0.3, 0.0)
    assert ctrl.propose(st, observe(st)).info_omega > 0.0
    times = list(st.sonar_time)
    times[8] = st.t - 0.6  # beyond max_age (0.5 s)
    old = make_state(t=st.t, y=0.1, theta=0.05, v=0.3, ranges=st.sonar_range, sonar_time=times)
    assert ctrl.propose(old, observe(old)).info_omega == 0.0


def test_simultaneous_readings_are_unchanged():
    """Without ages (or all at the state's time) the estimator is the simultaneous one."""
    r = WALLS.ranges(0.0, 0.2, 0.1)
    a = estimate_corridor(r[0], r[15], r[7], r[8])
    b = estimate_corridor(r[0], r[15], r[7], r[8], ages=[0.0] * 4, v=0.5, omega=0.2)
    assert a == b
    assert a.th_t == pytest.approx(0.1, abs=1e-12)
    assert a.x_t == pytest.approx(0.2, abs=1e-12)
