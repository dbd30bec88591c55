"""Context-aware covariance laws (docs/fusion.md §4.1, §4.2, §4.3): the context the loop builds,
``goal_bearing``, ``goal_aware``, the fuzzy engine and law, their validation in missions, and the
issue's off-centre corridor goal run in the mock."""

from __future__ import annotations

import math
import random
import textwrap
from pathlib import Path

import pytest

from navfusion.context import LawContext, context_inputs
from navfusion.context_laws import DEFAULT_RULES, bearing_share, corridor_share
from navfusion.context_tracker import PROGRESS_WINDOW_S, ContextTracker, sectors
from navfusion.fuzzy import (
    DEFAULT_TERMS,
    FuzzyError,
    compile_rule_base,
    infer,
    membership,
    parse_rule_base,
)
from navfusion.laws import LAWS, make_law
from navfusion.loop import build_loop
from navfusion.mission_loader import MissionError, load_mission
from navfusion.overrides import parse_law
from navfusion.presets import preset
from navfusion.registry import LawInfo
from navfusion.spec import ControllerSpec, FusionSpec, LawSpec
from navfusion.validate import validate_spec
from p2dx.params import model_params

from .nf_helpers import P2DX_RING, make_state, observe, ranges_with

P2DX = model_params("p2dx")
DEG = math.pi / 180.0


def ctx(rho=5.0, alpha=0.0, **kw) -> LawContext:
    return LawContext(rho, alpha, **kw)


# --------------------------------------------------------------------------- the interface


def test_every_law_takes_the_context_and_a_three_argument_law_still_works():
    def factory(p):
        return lambda d, var_v, var_omega: (2.0, 3.0)

    flat = LawInfo("flat3", "3-argument plug-in", (), factory=factory)
    LAWS.register(flat)
    try:
        assert make_law(LawSpec("flat3"))(1.0, None, None, ctx()) == (2.0, 3.0)
    finally:
        LAWS.unregister("flat3")
    for name in LAWS:
        law = make_law(LawSpec(name))
        iv, iw = law(1.0, None, 0.01, ctx())
        assert iv >= 0.0, name
        assert iw >= 0.0, name


def test_without_a_context_the_new_laws_are_the_laws_they_refine():
    const = make_law(LawSpec("constant"))
    est = make_law(LawSpec("estimator"))
    assert make_law(LawSpec("goal_bearing"))(3.0, None, None) == const(3.0, None, None)
    assert make_law(LawSpec("goal_aware"))(0.5, None, 0.02) == est(0.5, None, 0.02)
    assert make_law(LawSpec("goal_aware"))(0.5, None, None) == (0.0, 0.0)


def _spec(goal_law: str = "constant", corridor_law: str = "estimator") -> FusionSpec:
    base = preset("default")
    ctrls = tuple(
        ControllerSpec(c.name, LawSpec(goal_law)) if c.name == "goal" else
        ControllerSpec(c.name, LawSpec(corridor_law)) if c.name == "corridor" else c
        for c in base.controllers
    )
    return FusionSpec(controllers=ctrls)


def test_the_loop_builds_a_context_only_when_a_law_reads_it(monkeypatch):
    seen = []
    from navfusion.controllers import goal as goal_mod

    orig = goal_mod.GoalController.propose

    def spy(self, state, obs):
        seen.append(obs.context)
        return orig(self, state, obs)

    monkeypatch.setattr(goal_mod.GoalController, "propose", spy)
    st = make_state(x=1.0, y=0.0, theta=0.0)
    build_loop(_spec(), P2DX, (5.0, 3.0), 0.2).step(st)
    build_loop(_spec("goal_bearing"), P2DX, (5.0, 3.0), 0.2).step(st)
    assert seen[0] is None
    c = seen[1]
    assert c.goal_distance_m == pytest.approx(5.0)
    assert c.goal_bearing_rad == pytest.approx(math.atan2(3.0, 4.0))


# --------------------------------------------------------------------------- the tracker


def test_sectors_of_the_pioneer_ring():
    assert sectors(P2DX_RING) == ((2, 3, 4, 5), (0, 1), (6, 7))


def test_context_sector_ranges_offset_and_progress():
    tr = ContextTracker(P2DX_RING)
    # a 2.4 m corridor, robot on the centre line heading along it: side sonars read 1.2 - 0.136
    side = 1.2 - 0.136
    r = ranges_with(s0=side, s15=side, s7=side, s8=side, s3=0.8, s1=2.0, s6=0.6)
    st = make_state(x=0.0, y=0.0, ranges=r)
    c = tr.update(st, observe(st, r), (4.0, 0.5))
    assert (c.front_m, c.left_m, c.right_m) == (0.8, side, 0.6)
    assert c.goal_offset_m == pytest.approx(0.5, abs=0.01)
    assert math.isnan(c.progress_m_s)
    # approach the goal at 0.2 m/s along x: progress ~ 0.2 m/s once the window has filled
    for k in range(1, int(PROGRESS_WINDOW_S / 0.1) + 2):
        st = make_state(x=0.02 * k, y=0.0, t=0.1 * k, ranges=r)
        c = tr.update(st, observe(st, r), (4.0, 0.5))
    assert 0.15 < c.corridor <= 1.0
    assert c.progress_m_s == pytest.approx(0.2 * 4.0 / math.hypot(4.0, 0.5), rel=0.05)
    c = tr.update(st, observe(st, r), (9.0, 0.0))  # a new goal forgets the history
    assert math.isnan(c.progress_m_s)


# --------------------------------------------------------------------------- goal_bearing


def test_goal_bearing_gives_up_v_far_off_the_heading_and_keeps_omega():
    law = make_law(LawSpec("goal_bearing"))
    iv0, iw0 = law(5.0, None, None, ctx(alpha=0.0))
    assert iv0 == pytest.approx(400.0)
    assert iw0 == pytest.approx(1 / 0.09)
    vs = [law(5.0, None, None, ctx(alpha=a * DEG))[0] for a in range(0, 181, 5)]
    assert all(a >= b for a, b in zip(vs, vs[1:], strict=False))  # monotone
    assert law(5.0, None, None, ctx(alpha=-80 * DEG)) == (0.0, iw0)
    assert law(5.0, None, None, ctx(alpha=25 * DEG))[0] == iv0
    # near the goal the goal's v ~ 0 is braking: its information stays whole
    assert law(5.0, None, None, ctx(rho=0.8, alpha=170 * DEG))[0] == iv0
    assert 0.0 < law(5.0, None, None, ctx(rho=1.5, alpha=170 * DEG))[0] < iv0
    assert bearing_share(1.0, 0.5, 1.3, 0.2) == pytest.approx(0.2 + 0.8 * (1 - (
        0.5 - 0.5 * math.cos(math.pi * 0.5 / 0.8))))


# --------------------------------------------------------------------------- goal_aware

P_AWARE = {p.name: p.default for p in LAWS["goal_aware"].params}


def test_goal_aware_fades_near_the_goal_and_for_an_off_centre_goal():
    assert corridor_share(ctx(rho=5.0, goal_offset_m=0.0), P_AWARE) == 1.0
    assert corridor_share(ctx(rho=0.4, goal_offset_m=0.0), P_AWARE) == 0.0
    assert 0.0 < corridor_share(ctx(rho=1.0, goal_offset_m=0.0), P_AWARE) < 1.0
    # the issue's goal, 0.5 m off the line 4 m ahead: silent
    assert corridor_share(ctx(rho=4.0, goal_offset_m=0.5), P_AWARE) == 0.0
    # the same offset beyond twice the horizon does not count: centring goes on
    assert corridor_share(ctx(rho=8.0, goal_offset_m=-0.5), P_AWARE) == 1.0
    assert 0.0 < corridor_share(ctx(rho=6.0, goal_offset_m=-0.5), P_AWARE) < 1.0
    # no corridor estimate in the context: only nearness fades it
    assert corridor_share(ctx(rho=5.0), P_AWARE) == 1.0


def test_goal_aware_parameters_are_checked():
    bad = _spec(corridor_law="goal_aware")
    ctrls = tuple(ControllerSpec("corridor", LawSpec("goal_aware", {"near_zero": 2.0}))
                  if c.name == "corridor" else c for c in bad.controllers)
    probs = validate_spec(FusionSpec(controllers=ctrls))
    assert [p.path[-1] for p in probs] == ["near_zero"]
    assert "below near_full" in probs[0].message


# --------------------------------------------------------------------------- the fuzzy engine


def test_membership_trapezoids_triangles_and_shoulders():
    assert membership(0.75, 0.5, 1.0, 1.5, 2.5) == pytest.approx(0.5)
    assert membership(2.0, 0.5, 1.0, 1.5, 2.5) == pytest.approx(0.5)
    assert membership(1.2, 0.5, 1.0, 1.5, 2.5) == 1.0
    assert membership(3.0, 0.5, 1.0, 1.5, 2.5) == 0.0
    assert membership(-5.0, -math.inf, -math.inf, 0.5, 1.0) == 1.0
    assert membership(math.inf, 1.5, 2.5, math.inf, math.inf) == 1.0
    assert membership(1.0, 0.0, 1.0, 1.0, 2.0) == 1.0  # triangle peak


def test_sugeno_is_the_weighted_mean_of_the_fired_constants():
    rb = parse_rule_base([
        {"if": {"front": "near"}, "then": {"v": 0.0}},
        {"if": {"front": "far"}, "then": {"v": 1.0, "w": 2.0}, "weight": 0.5},
    ])
    # front = 0.75: near 0.5; far 0 -> v = 0
    assert infer(rb, {"front": 0.75}, {"v": 9.0, "w": 7.0}) == {"v": 0.0, "w": 7.0}
    # front = 2.0: near 0, mid..., far 0.5 -> only rule 2 fires with strength 0.25
    assert infer(rb, {"front": 2.0}, {"v": 9.0, "w": 7.0}) == {"v": 1.0, "w": 2.0}
    # front = 1.0 and 2.0 mix: near(1.0) = 0 -> still rule 2 alone; an overlap:
    rb2 = parse_rule_base([
        {"if": {"front": "mid"}, "then": {"v": 0.4}},
        {"if": {"front": "far"}, "then": {"v": 1.0}},
    ])
    # front = 2.0: mid 0.5, far 0.5 -> (0.5*0.4 + 0.5*1.0) / 1.0
    assert infer(rb2, {"front": 2.0}, {"v": 0.0, "w": 0.0})["v"] == pytest.approx(0.7)


def test_the_compiled_rule_base_equals_the_reference_inference():
    rng = random.Random(3)
    for rules in DEFAULT_RULES.values():
        rb = parse_rule_base(rules)
        f = compile_rule_base(rb, {"v": 0.7, "w": 0.9})
        for _ in range(500):
            x = {k: rng.choice([rng.uniform(-1, 200), math.inf]) for k in DEFAULT_TERMS}
            x["corridor"] = rng.random()
            ref = infer(rb, x, {"v": 0.7, "w": 0.9})
            assert f(x) == pytest.approx((ref["v"], ref["w"]), abs=1e-12)


def test_rule_base_problems_name_their_path():
    with pytest.raises(FuzzyError) as ei:
        parse_rule_base(
            [{"if": {"front": "nearish"}, "then": {"v": 1}},
             {"if": {"speed": "high"}, "then": {"x": 1, "w": -1}},
             {"if": {"front": "near"}, "then": {"v": 1}, "weight": 2, "else": 1}],
            {"front": {"close": [0, 1, 0.5, 2]}, "sound": {"loud": [0, 1, 2, 3]}},
        )
    paths = [p for p, _ in ei.value.problems]
    assert paths == [
        ("terms", "front", "close"), ("terms", "sound"), ("rules", 0, "if", "front"),
        ("rules", 1, "if", "speed"), ("rules", 1, "then", "x"), ("rules", 1, "then", "w"),
        ("rules", 2, "else"), ("rules", 2, "weight"),
    ]


def test_fuzzy_law_without_rules_uses_the_controllers_built_in_rule_base():
    goal = make_law(LawSpec("fuzzy"), "goal")
    corr = make_law(LawSpec("fuzzy", {"sigma_v": 0.2}), "corridor")
    assert goal(5.0, None, None, ctx(alpha=0.0))[0] == pytest.approx(400.0)
    assert goal(5.0, None, None, ctx(alpha=170 * DEG))[0] == 0.0
    assert goal(0.3, None, None, ctx(rho=0.3, alpha=170 * DEG))[0] == pytest.approx(400.0)
    # corridor: a centred far goal keeps the estimator's information, an off-centre near one
    # silences it
    assert corr(1.0, None, 0.01, ctx(rho=8.0, goal_offset_m=0.0)) == pytest.approx(
        (25.0, 1 / (0.01 + 0.0025)))
    assert corr(1.0, None, 0.01, ctx(rho=2.0, goal_offset_m=0.5)) == (0.0, 0.0)
    assert context_inputs(None, None)["goal_offset"] == math.inf


MISSION = """\
mission: fz
robot: {port: mock, model: p2dx}
world: empty
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 3, y: 0, tolerance: 0.2}
fusion:
  controllers:
    goal:
      covariance:
        law: fuzzy
        rules:
          - if: {goal_bearing_deg: ahead}
            then: {v: 1, w: 1}
          - if: {goal_bearing_deg: sideways}
            then: {v: 0.2}
    avoid: {covariance: {law: inverse_distance}}
"""


def test_a_bad_rule_in_a_mission_is_reported_at_its_line(tmp_path: Path):
    p = tmp_path / "m.yaml"
    p.write_text(MISSION, encoding="utf-8")
    with pytest.raises(MissionError) as ei:
        load_mission(p)
    (err,) = ei.value.errors
    assert err.startswith(f"{p}:14:")
    assert "unknown term 'sideways'" in err


def test_a_mission_rule_base_is_loaded_as_data_and_printed_back(tmp_path: Path):
    p = tmp_path / "m.yaml"
    p.write_text(MISSION.replace("sideways", "aside"), encoding="utf-8")
    m = load_mission(p)
    goal = next(c for c in m.fusion.controllers if c.name == "goal")
    assert goal.law.data["rules"][1] == {"if": {"goal_bearing_deg": "aside"}, "then": {"v": 0.2}}
    assert m.data["fusion"]["controllers"]["goal"]["covariance"]["rules"][1]["then"] == {"v": 0.2}
    law = make_law(goal.law, "goal")
    assert law(3.0, None, None, ctx(alpha=60 * DEG))[0] == pytest.approx(0.2 * 400.0)
    assert law(3.0, None, None, ctx(alpha=0.0))[0] == pytest.approx(400.0)


# --------------------------------------------------------------------------- in the mock

CORRIDOR_WORLD = textwrap.dedent("""\
    world: corridor24
    walls:
      - [[-1, -1.2], [12, -1.2]]
      - [[-1, 1.2], [12, 1.2]]
      - [[-1, -1.2], [-1, 1.2]]
      - [[12, -1.2], [12, 1.2]]
""")


def _off_centre_run(tmp_path: Path, corridor_law: str, timeout_s: float):
    from navfusion.sim import simulate
    from navfusion.telemetry import read_log

    (tmp_path / "c.world.yaml").write_text(CORRIDOR_WORLD, encoding="utf-8")
    (tmp_path / "c.yaml").write_text(textwrap.dedent(f"""\
        mission: off-centre corridor goal (issue 12)
        robot: {{port: mock, model: p2dx}}
        world: c.world.yaml
        start: {{x: 0, y: 0, heading_deg: 0}}
        goal: {{x: 4, y: 0.5, tolerance: 0.2}}
        limits: {{timeout_s: {timeout_s}}}
        """), encoding="utf-8")
    log = tmp_path / "run.jsonl"
    m = load_mission(tmp_path / "c.yaml", log=str(log), seed=0,
                     laws=[parse_law(f"corridor={corridor_law}")])
    result = simulate(m)
    return result, read_log(log).records


def test_off_centre_corridor_goal_is_reached_with_goal_aware(tmp_path: Path):
    result, records = _off_centre_run(tmp_path, "goal_aware", 40.0)
    assert result.outcome == "goal_reached"
    assert result.summary["collisions"] == 0
    assert result.summary["min_clearance_m"] > 0.1
    assert result.summary["safety"] == "on"


def test_off_centre_corridor_goal_is_reached_with_the_estimator_law_too(tmp_path: Path):
    # before the planner joined the default preset, the estimator law held the robot on the
    # centre line past this goal until it timed out; the plan now carries it there
    result, _ = _off_centre_run(tmp_path, "estimator", 40.0)
    assert result.outcome == "goal_reached"
    assert result.summary["collisions"] == 0


def test_the_fuzzy_mission_reaches_its_off_centre_goal(tmp_path: Path):
    from navfusion.sim import simulate

    root = Path(__file__).resolve().parents[2]
    m = load_mission(root / "missions" / "fuzzy.yaml", log=str(tmp_path / "fz.jsonl"), seed=0)
    assert {c.name: c.law.name for c in m.fusion.controllers}["corridor"] == "fuzzy"
    result = simulate(m)
    assert result.outcome == "goal_reached"
    assert result.summary["collisions"] == 0
