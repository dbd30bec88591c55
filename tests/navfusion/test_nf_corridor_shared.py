"""The corridor estimate the context tracker and the corridor controller share per cycle
(navfusion.controllers.corridor.observed_corridor): computed once, equal to a fresh
computation, and never reused for another state, observation or gates."""

from __future__ import annotations

import dataclasses

import pytest

from navfusion.context_tracker import ContextTracker
from navfusion.controllers import corridor as corridor_mod
from navfusion.controllers.corridor import (
    GAINS,
    GATES,
    CorridorController,
    CorridorGeometry,
    estimate_corridor,
    observed_corridor,
)
from navfusion.loop import build_loop
from navfusion.presets import preset
from navfusion.spec import ControllerSpec, LawSpec, resolved
from p2dx.params import model_params

from .nf_helpers import P2DX_RING, make_state, observe, ranges_with

GEOM = CorridorGeometry.from_ring(P2DX_RING)
SIDES = P2DX_RING.side_pairs
DEFAULT = resolved(GAINS, {})
GATES_DEFAULT = tuple(DEFAULT[k] for k in GATES)


def _corridor_state(v: float = 0.4, omega: float = 0.05, t: float = 3.0, skew: float = 0.1):
    """A 2.4 m corridor, the robot a little left of centre and turned; side readings of
    different ages so that the motion compensation acts."""
    r = ranges_with(s0=1.0, s15=1.02, s7=1.15, s8=1.12)
    times = tuple(t - skew * (i % 3) for i in range(16))
    return make_state(x=1.0, y=0.1, theta=0.02, v=v, omega=omega, t=t, ranges=r,
                      sonar_time=times)


def _fresh(state, sonar, gates=GATES_DEFAULT):
    """The estimate computed from scratch, the way the two callers did before sharing."""
    ages = []
    for i in SIDES:
        ts = sonar.times[i]
        a = 0.0 if ts is None else sonar.now - ts
        if a > gates[0]:
            return None
        ages.append(max(a, 0.0))
    r = sonar.fresh
    return estimate_corridor(r[SIDES[0]], r[SIDES[1]], r[SIDES[2]], r[SIDES[3]], GEOM,
                             *gates[1:6], ages=ages, v=state.v, omega=state.omega,
                             sigma_t=gates[6])


def test_the_shared_estimate_equals_a_fresh_one_and_is_reused_only_for_the_same_inputs():
    st = _corridor_state()
    sonar = observe(st).sonar
    first = observed_corridor(st, sonar, SIDES, GEOM, GATES_DEFAULT)
    assert first is not None
    assert first == _fresh(st, sonar)
    assert observed_corridor(st, sonar, SIDES, GEOM, GATES_DEFAULT) is first
    # another state (other v): recomputed, not the stale estimate
    st2 = dataclasses.replace(st, v=0.1)
    second = observed_corridor(st2, sonar, SIDES, GEOM, GATES_DEFAULT)
    assert second == _fresh(st2, sonar)
    assert second != first
    # another observation of other ranges at the same state
    sonar3 = observe(st2, ranges_with(s0=0.9, s15=0.95, s7=1.25, s8=1.2)).sonar
    third = observed_corridor(st2, sonar3, SIDES, GEOM, GATES_DEFAULT)
    assert third == _fresh(st2, sonar3)
    assert third != second
    # other gates (a controller with its own gains): its own estimate
    tight = (*GATES_DEFAULT[:6], 0.5)  # sigma_t 0.5 s: larger variances
    fourth = observed_corridor(st2, sonar3, SIDES, GEOM, tight)
    assert fourth == _fresh(st2, sonar3, tight)
    assert fourth.var_th > third.var_th
    # max_age 0.05 s: the first observation's side readings (0.1 and 0.2 s old) are too old
    old = (0.05, *GATES_DEFAULT[1:])
    assert observed_corridor(st2, sonar, SIDES, GEOM, GATES_DEFAULT) is not None
    assert observed_corridor(st2, sonar, SIDES, GEOM, old) is None


def test_tracker_and_controller_get_one_estimate_per_cycle(monkeypatch):
    calls = []
    real = corridor_mod.estimate_corridor

    def counting(*a, **kw):
        calls.append(1)
        return real(*a, **kw)

    monkeypatch.setattr(corridor_mod, "estimate_corridor", counting)
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})),
                              model_params("p2dx"))
    tracker = ContextTracker(P2DX_RING)
    for k in range(3):
        st = _corridor_state(v=0.3 + 0.05 * k, t=3.0 + 0.1 * k)
        obs = observe(st)
        ctx = tracker.update(st, obs, (8.0, 0.0))
        p = ctrl.propose(st, obs._replace(context=ctx))
        assert len(calls) == k + 1  # one computation for both
        est = _fresh(st, obs.sonar)
        assert p.detail == {"x_t": est.x_t, "th_t": est.th_t}
        assert tracker._corridor(st, obs) == (True, est.x_t, est.th_t)


def test_a_controller_with_other_gains_computes_its_own(monkeypatch):
    calls = []
    real = corridor_mod.estimate_corridor
    monkeypatch.setattr(corridor_mod, "estimate_corridor",
                        lambda *a, **kw: calls.append(kw["sigma_t"]) or real(*a, **kw))
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {}),
                                             {"sigma_t": 0.2}), model_params("p2dx"))
    tracker = ContextTracker(P2DX_RING)
    st = _corridor_state()
    obs = observe(st)
    tracker.update(st, obs, (8.0, 0.0))
    ctrl.propose(st, obs)
    assert calls == [DEFAULT["sigma_t"], 0.2]


@pytest.mark.parametrize("skew", [0.0, 0.1])
def test_the_default_loop_computes_the_corridor_once_per_cycle(monkeypatch, skew):
    calls = []
    real = corridor_mod.estimate_corridor
    monkeypatch.setattr(corridor_mod, "estimate_corridor",
                        lambda *a, **kw: calls.append(1) or real(*a, **kw))
    loop = build_loop(preset("default"), model_params("p2dx"), (8.0, 0.0), 0.2)
    rec = None
    for k in range(3):
        rec = loop.step(_corridor_state(t=3.0 + 0.1 * k, skew=skew))
    assert len(calls) == 3
    assert rec is not None
    assert "x_t" in rec.controllers["corridor"].detail
