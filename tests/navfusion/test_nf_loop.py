"""FusedLoop: methods, limits, bookkeeping, telemetry record; closed loop on a unicycle."""

from __future__ import annotations

import dataclasses
import json
import math
import random

import pytest

from navfusion import ControllerSpec, FusionSpec, LawSpec, LimitsSpec, build_loop, preset
from navfusion.baselines import average, priority_resolve, switching
from navfusion.limits import apply_limits
from p2dx.params import model_params
from tests.navfusion.nf_helpers import (
    P2DX_RING,
    World,
    make_state,
    observe,
    ranges_with,
    run_closed_loop,
)

P = model_params("p2dx")


def _spec(**kw) -> FusionSpec:
    return dataclasses.replace(preset("default"), **kw)


def _random_states(n: int, seed: int = 1):
    rnd = random.Random(seed)
    out = []
    for k in range(n):
        r = [rnd.choice([5.0, rnd.uniform(0.2, 2.0)]) for _ in range(16)]
        out.append(make_state(x=rnd.uniform(-2, 2), y=rnd.uniform(-2, 2),
                              theta=rnd.uniform(-3, 3), v=0.2, t=0.1 * k, seq=k + 1, ranges=r))
    return out


@pytest.mark.parametrize("channels", ["independent", "joint"])
@pytest.mark.parametrize("prior", ["random_walk", "none"])
@pytest.mark.slow
def test_kf_gives_the_same_command_as_dif(channels, prior):
    dif = build_loop(_spec(channels=channels, prior=prior), P, (3.0, 1.0), 0.1)
    kf = build_loop(_spec(method="kf", channels=channels, prior=prior), P, (3.0, 1.0), 0.1)
    ref = build_loop(_spec(prior=prior), P, (3.0, 1.0), 0.1)
    for st in _random_states(50):  # 50 cycles: the random-walk prior carries over 49 times
        a, b, c = dif.step(st), kf.step(st), ref.step(st)
        assert a.cmd == pytest.approx(b.cmd, rel=1e-9, abs=1e-9)
        assert a.cmd == pytest.approx(c.cmd, rel=1e-9, abs=1e-9)  # joint == independent


def test_all_silent_gives_zero_command():
    spec = _spec(controllers=(
        ControllerSpec("avoid", LawSpec("inverse_distance", {})),
        ControllerSpec("corridor", LawSpec("estimator", {})),
    ))
    loop = build_loop(spec, P, (5.0, 0.0), 0.1)
    for k in range(5):
        rec = loop.step(make_state(t=0.1 * k, seq=k + 1, v=0.3))
        assert rec.cmd == (0.0, 0.0)
        assert rec.fused.u == (0.0, 0.0)
    for method in ("switching", "priority", "average"):
        loop = build_loop(dataclasses.replace(spec, method=method), P, (5.0, 0.0), 0.1)
        assert loop.step(make_state()).cmd == (0.0, 0.0)


def test_fusion_can_be_rechecked_from_the_log():
    spec = preset("default")
    loop = build_loop(spec, P, (4.0, 2.0), 0.1)
    step = spec.slew_w_rad_s2 * 0.1  # the states are one cycle apart; the prior mean is the
    bounded = 0                      # last command, omega moves at most step from it
    for st in _random_states(30, seed=4):
        d = json.loads(json.dumps(loop.step(st).to_json()))
        for c in (0, 1):
            pri_u, pri_Y = d["fused"]["prior"]["u"][c], d["fused"]["prior"]["info"][c]
            num = pri_Y * pri_u
            den = pri_Y
            s_info = 0.0
            for e in d["controllers"].values():
                num += e["info"][c] * e["u"][c]
                den += e["info"][c]
                s_info += e["info"][c]
            assert d["fused"]["info"][c] == pytest.approx(den, rel=1e-9)
            expect = num / den if s_info > 0 else 0.0
            if c == 1 and s_info > 0 and abs(expect - pri_u) > step:
                expect = pri_u + math.copysign(step, expect - pri_u)
                bounded += 1
            assert d["fused"]["u"][c] == pytest.approx(expect, rel=1e-9, abs=1e-12)
    assert bounded > 0  # random states ask for jumps in omega: the bound acted


def test_record_schema():
    loop = build_loop(preset("default"), P, (4.0, 2.0), 0.1)
    rec = loop.step(make_state(ranges=ranges_with(s3=0.9)))
    d = rec.to_json()
    json.dumps(d, allow_nan=False)
    assert d["type"] == "cycle"
    for k in ("t", "pose", "vel", "sonar", "controllers", "fused", "cmd", "limits"):
        assert k in d
    assert len(d["sonar"]) == 16
    assert len(d["pose"]) == 3
    assert set(d["controllers"]) == {"goal", "avoid", "corridor", "planner"}
    assert set(d["fused"]) >= {"u", "info", "prior"}
    assert set(d["fused"]["prior"]) == {"u", "info"}
    assert d["cmd"] == list(rec.cmd)


def test_wall_ahead_slows_and_turns():
    loop = build_loop(preset("default"), P, (10.0, 0.0), 0.1)
    free = build_loop(preset("default"), P, (10.0, 0.0), 0.1)
    world = World(segments=[((1.0, -3), (1.0, 3))])
    r = world.ranges(0.0, 0.0, 0.05)
    turn = 0.0
    for k in range(12):
        a = loop.step(make_state(theta=0.05, t=0.1 * k, seq=k + 1, v=0.3, ranges=r))
        b = free.step(make_state(theta=0.05, t=0.1 * k, seq=k + 1, v=0.3))
        turn = max(turn, abs(a.cmd.omega))
    assert a.cmd.v < 0.5 * b.cmd.v
    # omega grows by at most the slew bound per cycle (40 deg/s^2 x 0.1 s = 0.070 rad/s)
    assert turn > 0.35
    assert abs(b.cmd.omega) < 0.1
    # the avoid controller (v_i = 0.04 m/s for sonars 3, 4) slowed it, not only the limiter
    assert a.fused.u[0] < 0.5 * b.fused.u[0]


def test_limits():
    lim = LimitsSpec()

    def limit(v, w, ranges, **kw):
        return apply_limits(v, w, observe(make_state(), ranges), lim, **kw)

    v, w, act = limit(0.4, 3.0, ranges_with(s3=0.65))
    assert v == pytest.approx(0.5 * 0.5)
    assert w == pytest.approx(math.radians(100))
    assert act == ("slowdown", "max_turn_rate")
    assert limit(0.4, 0.0, ranges_with(s4=0.25))[:2] == (0.0, 0.0)
    assert limit(-0.2, 0.0, ranges_with())[0] == 0.0
    assert "reverse" in limit(-0.2, 0.0, ranges_with())[2]
    assert limit(0.9, 0.0, ranges_with())[0] == 0.5
    assert limit(0.4, 0.0, [None] * 16)[:3] == (0.1, 0.0, ("blind",))
    assert limit(0.3, 0.0, ranges_with(), bumpers_front=1)[0] == 0.0
    # sonars 1 and 6 (+-50 deg) do not slow the robot down
    assert limit(0.4, 0.0, ranges_with(s1=0.3, s6=0.3))[0] == 0.4


def test_stale_sonar_readings_are_counted_and_unused():
    loop = build_loop(preset("default"), P, (5.0, 0.0), 0.1)
    r = ranges_with(s3=0.3, s4=0.3)  # at the stop distance: the limiter acts once they count
    times = [10.0] * 16
    times[3] = times[4] = 8.5  # 1.5 s old
    rec = loop.step(make_state(t=10.0, ranges=r, sonar_time=times))
    assert rec.stale_sonars == (3, 4)
    assert rec.controllers["avoid"].info == (0.0, 0.0)
    assert "stop" not in rec.limits
    assert rec.counters.stale_readings == 2
    fresh = loop.step(make_state(t=10.1, seq=2, ranges=r))
    assert fresh.controllers["avoid"].info[1] > 0.0
    assert "stop" in fresh.limits or "slowdown" in fresh.limits


def test_missing_sips_by_seq_and_by_time():
    loop = build_loop(preset("default"), P, (5.0, 0.0), 0.1)
    assert loop.step(make_state(t=0.0, seq=1)).missed_sips == 0
    assert loop.step(make_state(t=0.1, seq=2)).missed_sips == 0
    assert loop.step(make_state(t=0.4, seq=5)).missed_sips == 2
    rec = loop.step(make_state(t=0.7, seq=6))  # seq contiguous but 0.3 s gap
    assert rec.missed_sips == 2
    assert rec.counters.missed_sips == 4


def test_overrun_with_injected_timer():
    ticks = iter([0.0, 0.001, 1.0, 1.5])
    loop = build_loop(preset("default"), P, (5.0, 0.0), 0.1, timer=lambda: next(ticks))
    a = loop.step(make_state(t=0.0, seq=1))
    b = loop.step(make_state(t=0.1, seq=2))
    assert not a.overrun
    assert a.compute_s == pytest.approx(0.001)
    assert b.overrun
    assert b.counters.overruns == 1


def test_goal_reached_stops_and_set_goal_moves_on():
    loop = build_loop(preset("default"), P, (1.0, 0.0), 0.2)
    st = make_state(x=0.9, y=0.05)
    assert loop.goal_reached(st)
    rec = loop.step(st)
    assert rec.cmd == (0.0, 0.0)
    assert rec.goal_reached
    loop.set_goal(3.0, 0.0)
    assert not loop.goal_reached(st)
    rec = loop.step(make_state(x=0.9, y=0.05, t=0.1, seq=2))
    assert rec.cmd.v > 0.0
    assert rec.goal == (3.0, 0.0)


def test_prior_smooths_the_command():
    """The random-walk prior limits the change of command per cycle (acceleration ramp)."""
    rw = build_loop(preset("default"), P, (10.0, 0.0), 0.1)
    memoryless = build_loop(_spec(prior="none"), P, (10.0, 0.0), 0.1)
    a = rw.step(make_state())
    b = memoryless.step(make_state())
    assert 0.0 < a.cmd.v < 0.5 * b.cmd.v
    vs = [rw.step(make_state(t=0.1 * k, seq=k + 2)).cmd.v for k in range(60)]
    assert vs[-1] == pytest.approx(b.cmd.v, rel=1e-3)
    assert all(y >= x - 1e-12 for x, y in zip(vs, vs[1:], strict=False))


def test_baselines():
    assert switching([(1.0, 5.0, 1), (2.0, 1.0, 3), (3.0, 0.0, 9)]) == 2.0
    assert switching([(1.0, 0.0, 1)]) == 0.0
    # ARIA overview.dox example: A -400@0.25 prio 4; B -100@1.0, C +200@0.5 prio 3; D prio 1
    u, s = priority_resolve([(-400, 1, 4, 0.25), (-100, 1, 3, 1.0), (200, 1, 3, 0.5),
                             (999, 1, 1, 1.0)])
    assert u == pytest.approx(-100.0)
    assert s == pytest.approx(1.0)
    assert average([(1.0, 1.0, 1.0), (3.0, 1e-9, 3.0), (9.0, 0.0, 5.0)]) == pytest.approx(2.5)


def test_switching_method_in_the_loop():
    loop = build_loop(_spec(method="switching"), P, (5.0, 0.0), 0.1)
    rec = loop.step(make_state(ranges=ranges_with(s1=0.8)))
    assert rec.cmd.omega == pytest.approx(rec.controllers["avoid"].u[1])  # avoid outranks goal
    rec = loop.step(make_state(t=0.1, seq=2))
    assert rec.cmd == pytest.approx(rec.controllers["goal"].u)


WALLS = [((-2, -2.5), (18, -2.5)), ((-2, 2.5), (18, 2.5)), ((-2, -2.5), (-2, 2.5)),
         ((18, -2.5), (18, 2.5))]


@pytest.mark.parametrize("method", ["dif", "kf", "switching", "priority", "average"])
def test_closed_loop_reaches_goal_past_an_obstacle(method):
    world = World(segments=WALLS, circles=[((4.0, 0.1), 0.4)])
    loop = build_loop(_spec(method=method), P, (8.0, 0.0), 0.2)
    poses, recs = run_closed_loop(loop, world, steps=1200)
    assert recs[-1].goal_reached, method
    assert min(world.clearance(x, y) for x, y, _ in poses) > 0.0


def test_closed_loop_head_on_obstacle_no_collision_with_tie_break():
    world = World(segments=WALLS, circles=[((5.0, 0.0), 1.0)])
    loop = build_loop(preset("default"), P, (10.0, 0.0), 0.2)
    # ~29 s with the tie-break; without it the limiter stops it dead ahead and it takes > 140 s
    poses, recs = run_closed_loop(loop, world, steps=600)
    assert recs[-1].goal_reached
    assert min(world.clearance(x, y) for x, y, _ in poses) > 0.05


def test_set_goal_with_tolerance_sets_loop_and_goal_controller():
    loop = build_loop(preset("default"), P, (1.0, 0.0), 0.2)
    st = make_state(x=2.6, y=0.0)
    loop.set_goal(3.0, 0.0, tolerance_m=0.5)
    assert loop.goal_tolerance_m == 0.5
    assert loop.goal_reached(st)
    rec = loop.step(st)
    assert rec.controllers["goal"].u == (0.0, 0.0)  # the controller's own radius follows
    loop.set_goal(5.0, 0.0)  # None keeps the tolerance
    assert loop.goal_tolerance_m == 0.5
    far = loop.step(make_state(x=4.6, t=0.1, seq=2))
    assert far.goal_reached
    assert far.controllers["goal"].u == (0.0, 0.0)
    with pytest.raises(ValueError, match="tolerance"):
        loop.set_goal(1.0, 1.0, tolerance_m=-0.1)


@pytest.mark.parametrize(("n_raw", "n_t"), [(16, 16), (16, 10), (10, 16), (20, 5), (16, 0),
                                            (0, 16)])
def test_sonar_fresh_and_stale_for_readings_and_times_of_any_length(n_raw, n_t):
    """Reading i is fresh when it has a range and no time stamp (a missing or short
    ``sonar_time`` counts as none) or one within the stale age; stale when older; only the
    ring's own transducers count."""
    from navfusion.sonar import SonarSource

    rnd = random.Random(n_raw * 31 + n_t)
    now, max_age = 5.0, 0.5
    raw = tuple(None if rnd.random() < 0.2 else rnd.uniform(0.2, 4.0) for _ in range(n_raw))
    times = tuple(None if rnd.random() < 0.2 else now - rnd.uniform(0.0, 1.0)
                  for _ in range(n_t))
    st = make_state(t=now, ranges=raw, sonar_time=times)
    o = SonarSource(P2DX_RING, max_age).observe(st)
    want_fresh, want_stale = [None] * 16, []
    for i in range(min(n_raw, 16)):
        ts = times[i] if i < n_t else None
        if raw[i] is None:
            continue
        if ts is not None and now - ts > max_age:
            want_stale.append(i)
        else:
            want_fresh[i] = raw[i]
    assert o.fresh == tuple(want_fresh)
    assert o.stale_indices == tuple(want_stale)
    assert o.stale == (not any(r is not None for r in want_fresh))
