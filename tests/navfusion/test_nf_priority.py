"""The ``priority`` method: an ARIA ArPriorityResolver with strengths that mean something
(avoid: activation ramp; corridor: estimator confidence; goal: configured, below 1)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from navfusion import ControllerSpec, LawSpec, build_loop, preset
from navfusion.baselines import MIN_STRENGTH, priority_resolve, switching
from navfusion.controllers.avoid import AvoidController
from navfusion.controllers.corridor import CorridorController
from navfusion.laws import make_law
from navfusion.presets import GOAL_STRENGTH
from p2dx.params import model_params
from tests.navfusion.nf_helpers import P2DX_RING, World, make_state, propose, ranges_with

P = model_params("p2dx")


def _g(d: float, activation: float) -> float:
    """The inverse_distance ramp g(d) = max(0, 1/max(d, 0.15) - 1/activation) (length 1 m)."""
    return max(0.0, 1.0 / max(d, 0.15) - 1.0 / activation)


THREE = (  # the paper's three controllers with the laws these tests were written for
    ControllerSpec("goal", LawSpec("constant", {"sigma_v": 0.05, "sigma_w": 0.3}),
                   strength=GOAL_STRENGTH),
    ControllerSpec("avoid", LawSpec("inverse_distance", {
        "sigma_v": 0.05, "sigma_w": 0.3, "activation": 1.5, "d_min": 0.15, "length": 1.0}),
        {"tie_break": 1.0, "hysteresis": 0.3}),
    ControllerSpec("corridor", LawSpec("estimator", {"sigma_v": 0.2, "sigma_w_floor": 0.05})),
)


def _spec(method: str = "priority", **kw):
    kw.setdefault("controllers", THREE)
    return dataclasses.replace(preset("default"), method=method, **kw)


# --------------------------------------------------------------------------- the resolver


def test_aria_overview_dox_example():
    """A -400 mm/s @0.25 p4; B -100 @1.0 and C +200 @0.5 p3 (average 0 @ strength 1);
    merged (0.25 * -400 + 0.75 * 0) / 1 = -100 mm/s; D at p1 has no effect."""
    abc = [(-400.0, 1.0, 4, 0.25), (-100.0, 1.0, 3, 1.0), (200.0, 1.0, 3, 0.5)]
    u, s = priority_resolve(abc)
    assert u == pytest.approx(-100.0)
    assert s == pytest.approx(1.0)
    for d in (-1000.0, 0.0, 999.0):
        for sd in (0.1, 1.0):
            assert priority_resolve([*abc, (d, 1.0, 1, sd)]) == pytest.approx((u, s))
    # the level average divides by the sum of strengths (1.5), not by the count (the doc's 2):
    u3, s3 = priority_resolve([(-100.0, 1.0, 3, 1.0), (300.0, 1.0, 3, 0.5)])
    assert u3 == pytest.approx((-100 + 150) / 1.5)
    assert s3 == 1.0


def test_partial_strength_lets_lower_levels_blend_in():
    # level 3 uses 0.25, level 2 adds 0.5, level 1 only the 0.25 left
    u, s = priority_resolve([(4.0, 1, 3, 0.25), (2.0, 1, 2, 0.5), (0.0, 1, 1, 1.0)])
    assert s == pytest.approx(1.0)
    assert u == pytest.approx(0.25 * 4 + 0.5 * 2 + 0.25 * 0)
    # a total below 1 does not scale the desired value (ARIA): weighted mean of what is there
    u, s = priority_resolve([(4.0, 1, 3, 0.25), (1.0, 1, 1, 0.5)])
    assert s == pytest.approx(0.75)
    assert u == pytest.approx((0.25 * 4 + 0.5 * 1) / 0.75)


def test_no_opinion_and_tiny_strength_are_ignored():
    assert priority_resolve([]) == (0.0, 0.0)
    assert priority_resolve([(5.0, 0.0, 9, 1.0), (1.0, 1.0, 1, 0.5)]) == (1.0, 0.5)
    assert priority_resolve([(5.0, 1.0, 9, MIN_STRENGTH / 2), (1.0, 1.0, 1, 0.5)]) == (1.0, 0.5)
    assert priority_resolve([(5.0, 1.0, 9, 3.0)]) == (5.0, 1.0)  # capped at MAX_STRENGTH 1


@given(st.lists(st.tuples(st.floats(-5, 5), st.sampled_from([0.0, 1.0, 1e6])),
                min_size=1, max_size=6))
def test_all_strengths_one_with_distinct_priorities_is_switching(entries):
    vals = [(u, i, k) for k, (u, i) in enumerate(entries)]
    u, _ = priority_resolve([(u, i, p, 1.0) for u, i, p in vals])
    assert u == pytest.approx(switching(vals))


# --------------------------------------------------------------------------- the strengths


def test_avoid_strength_is_its_activation__g():
    ctl = AvoidController(ControllerSpec("avoid", LawSpec("inverse_distance", {})), P2DX_RING)
    g_full = _g(0.5, 1.5)
    for d in (0.2, 0.5, 0.8, 1.0, 1.4, 1.6, 4.0):
        p = propose(ctl, make_state(), ranges_with(s2=d))
        expect = min(1.0, _g(d, 1.5) / g_full)
        assert p.strength_v == pytest.approx(expect)
        assert p.strength_omega == pytest.approx(expect)
    assert propose(ctl, make_state(), ranges_with(s2=1.6)).strength() == (0.0, 0.0)
    # nearest obstacle counts: a far one on another sonar does not dilute it
    a = propose(ctl, make_state(), ranges_with(s2=0.8)).strength_omega
    b = propose(ctl, make_state(), ranges_with(s2=0.8, s6=1.4)).strength_omega
    assert a == pytest.approx(b)


def test_avoid_strength_with_the_seed_distance_law_never_vanishes():
    spec = ControllerSpec("avoid", LawSpec("distance", {}), {"tie_break": 0.0})
    ctl = AvoidController(spec, P2DX_RING)
    p = propose(ctl, make_state(), ranges_with())  # free space: 5 m on every sonar
    assert p.strength_omega == pytest.approx(0.5 / 5.0)  # strength_full / d


def test_corridor_strength_is_the_estimator_confidence():
    ctl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})), P)
    r = ranges_with(s0=0.86, s15=0.86, s7=0.86, s8=0.86)
    p = propose(ctl, make_state(v=0.3), r)
    assert p.info_omega > 0
    assert p.strength_omega == pytest.approx(p.info_omega / (p.info_omega + 1 / 0.3**2))
    assert p.strength_v == pytest.approx(p.info_v / (p.info_v + 1 / 0.05**2))
    assert 0.8 < p.strength_omega < 1.0
    assert p.strength_v < 0.1
    # noisier sonars (larger range noise) -> less confident
    noisy = CorridorController(
        ControllerSpec("corridor", LawSpec("estimator", {}), {"sigma_r0": 0.05}), P)
    assert propose(noisy, make_state(v=0.3), r).strength_omega < p.strength_omega
    assert propose(ctl, make_state(), ranges_with()).strength() == (0.0, 0.0)  # no corridor


def test_goal_strength_is_configured_and_logged():
    loop = build_loop(_spec(), P, (5.0, 0.0), 0.1)
    d = loop.step(make_state()).to_json()
    assert d["controllers"]["goal"]["strength"] == [GOAL_STRENGTH, GOAL_STRENGTH]
    assert d["controllers"]["avoid"]["strength"] == [0.0, 0.0]
    assert d["fused"]["strength"] == [GOAL_STRENGTH, GOAL_STRENGTH]
    assert d["cmd"] == pytest.approx(d["controllers"]["goal"]["u"])  # alone: its own value
    dif = build_loop(preset("default"), P, (5.0, 0.0), 0.1).step(make_state()).to_json()
    assert "strength" not in dif["controllers"]["goal"]
    assert "strength" not in dif["fused"]


# --------------------------------------------------------------------------- in the loop


def test_priority_differs_from_switching_and_follows_the_strengths():
    """Obstacle 1 m ahead-left on sonar 2: switching hands omega to avoid outright; priority
    gives avoid its ramp strength 0.25 and lets the goal (0.5) fill the rest."""
    st_ = make_state(ranges=ranges_with(s2=1.0))
    pr = build_loop(_spec("priority"), P, (5.0, 1.0), 0.1).step(st_)
    sw = build_loop(_spec("switching"), P, (5.0, 1.0), 0.1).step(st_)
    a, g = pr.controllers["avoid"], pr.controllers["goal"]
    s_a = _g(1.0, 1.5) / _g(0.5, 1.5)
    assert a.strength[1] == pytest.approx(s_a) == pytest.approx(0.25)
    assert sw.fused.u[1] == pytest.approx(a.u[1])  # switching: avoid wins omega
    expect = (s_a * a.u[1] + GOAL_STRENGTH * g.u[1]) / (s_a + GOAL_STRENGTH)
    assert pr.fused.u[1] == pytest.approx(expect)
    assert abs(pr.fused.u[1] - sw.fused.u[1]) > 0.3  # rad/s: not switching
    assert pr.fused.strength[1] == pytest.approx(s_a + GOAL_STRENGTH)
    # very close the ramp saturates: avoid takes all the strength, as in switching
    close = make_state(ranges=ranges_with(s2=0.4))
    pr2 = build_loop(_spec("priority"), P, (5.0, 1.0), 0.1).step(close)
    sw2 = build_loop(_spec("switching"), P, (5.0, 1.0), 0.1).step(close)
    assert pr2.controllers["avoid"].strength[1] == 1.0
    assert pr2.fused.u[1] == pytest.approx(sw2.fused.u[1])


def test_priority_can_be_rechecked_from_the_log():
    loop = build_loop(_spec(), P, (4.0, 2.0), 0.1)
    world = World(segments=[((-3, -1.0), (9, -1.0)), ((-3, 1.0), (9, 1.0))],
                  circles=[((2.0, 0.3), 0.3)])
    prio = {"goal": 1, "corridor": 2, "avoid": 3}
    for k, (x, th) in enumerate([(0.0, 0.0), (0.5, 0.1), (1.0, -0.1), (1.3, 0.2)]):
        st_ = make_state(x=x, theta=th, v=0.3, t=0.1 * k, seq=k + 1,
                         ranges=world.ranges(x, 0.0, th))
        d = json.loads(json.dumps(loop.step(st_).to_json()))
        for c in (0, 1):
            vals = [(e["u"][c], e["info"][c], prio[n], e["strength"][c])
                    for n, e in d["controllers"].items()]
            u, s = priority_resolve(vals)
            assert d["fused"]["u"][c] == pytest.approx(u)
            assert d["fused"]["strength"][c] == pytest.approx(s)


def test_priority_strength_validation_and_default_preset():
    assert {c.name: c.strength for c in preset("default").controllers}["goal"] == 0.5
    bad = _spec(controllers=(ControllerSpec("goal", LawSpec("constant", {}), strength=1.5),))
    with pytest.raises(ValueError, match="strength"):
        build_loop(bad, P, (1.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="strength_full"):
        build_loop(_spec(controllers=(ControllerSpec(
            "avoid", LawSpec("inverse_distance", {}), {"strength_full": 0.0}),)), P, (1, 0), 0.1)


def test_tie_break_only_near_with_an_always_on_law():
    """With the seed's distance law every sonar has information at 5 m: the tie-break must not
    engage in free space (it would force a permanent turn), only for a near obstacle."""
    spec = ControllerSpec("avoid", LawSpec("distance", {}), {"tie_break": 1.0})
    ctl = AvoidController(spec, P2DX_RING)
    free = propose(ctl, make_state(), ranges_with())
    assert free.detail["turn"] == 0
    assert free.omega == pytest.approx(0.0, abs=1e-9)
    near = propose(ctl, make_state(), ranges_with(s3=0.8, s4=0.8))
    assert near.detail["turn"] != 0
    assert abs(near.omega) > 0.5
    law = make_law(LawSpec("distance", {}))
    assert law(5.0, None, None)[1] > 0.0
