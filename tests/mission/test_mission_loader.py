"""Mission files: every malformed case is refused with its message (in the key's own unit) and
its line; every problem once; every YAML 1.1 trap of a file at once."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from navfusion.config import LIMIT_FIELDS
from navfusion.mission import (
    GOAL_FIELDS,
    MISSION_LIMIT_FIELDS,
    ROBOT_FIELDS,
    START_FIELDS,
    TOP_FIELDS,
)
from navfusion.mission_loader import (
    MissionError,
    load_mission,
    mission_yaml,
    parse_goal,
    parse_law,
    reference_rows,
)
from navfusion.presets import preset as preset_spec
from p2dx.yamlsource import YamlSourceError, YamlSourceErrors, load_yaml_text

GOOD = """\
mission: test
robot: {port: mock, baud: 9600, model: p2dx}
world: paper
start: {x: 0, y: 0, heading_deg: 0}
goal:  {x: 15, y: 5, tolerance: 0.2}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 240}
fusion:
  method: dif
  controllers:
    goal:     {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.3}}
    avoid:    {covariance: {law: inverse_distance, activation: 1.5}}
    corridor: {covariance: {law: estimator}}
"""


def write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def errors_of(path: Path, **kw) -> list[str]:
    with pytest.raises(MissionError) as ei:
        load_mission(path, **kw)
    return ei.value.errors


def replace_line(text: str, lineno: int, new: str) -> str:
    lines = text.splitlines()
    lines[lineno - 1] = new
    return "\n".join(lines) + "\n"


def test_good_mission_loads_in_si(tmp_path):
    m = load_mission(write(tmp_path, GOOD))
    assert m.name == "test"
    assert m.robot.is_mock
    assert m.robot.baud == 9600
    assert m.robot.model == "p2dx"
    assert m.world == "paper"
    assert (m.goal.x, m.goal.y, m.goal.tolerance_m) == (15.0, 5.0, 0.2)
    assert m.limits.timeout_s == 240
    assert m.fusion.limits.max_turn_rate_rad_s == pytest.approx(math.radians(100))
    names = [c.name for c in m.fusion.controllers]
    assert names == ["goal", "avoid", "corridor"]
    avoid = m.fusion.controllers[1]
    assert avoid.law.name == "inverse_distance"
    assert avoid.law.params["activation"] == 1.5


# (replacement for a line of GOOD, line number, expected fragment of the message)
CASES = [
    (2, "robot: {port: mock, baud: 9600, modle: p2dx}",
     "unknown key 'modle' in robot; did you mean 'model'"),
    (2, "robot: {port: mock, baud: 9601, model: p2dx}", "robot.baud must be one of 9600"),
    (2, "robot: {port: mock, baud: 9600, model: p9dx}", "unknown robot model 'p9dx'"),
    (2, "robot: {port: 7, baud: 9600}", "robot.port must be text"),
    (3, "world: nowhere.yaml", "no such world file 'nowhere.yaml'"),
    (4, "start: {x: 0, y: zero, heading_deg: 0}", "start.y must be a number (m)"),
    (4, "start: {x: 0, y: 0, heading: 0}",
     "unknown key 'heading' in start; did you mean 'heading_deg'"),
    (5, "goal:  {x: 15, y: 5, tolerance: -1}", "goal.tolerance: -1 m is outside the valid range"),
    (5, "goal:  {x: 15, tolerance: 0.2}", "goal needs 'y'"),
    (5, "goal:  {x: 15, y: 5, tol: 0.2}", "unknown key 'tol' in goal; did you mean 'tolerance'"),
    (5, "goal:  {x: 15, y: 5, tolerance: true}", "goal.tolerance must be a number"),
    (6, "limits: {max_speed: 5, max_turn_rate_deg: 100, timeout_s: 240}",
     "limits.max_speed: 5 m/s is outside the valid range [0, 2.2]"),
    (6, "limits: {max_speed: 0.5, max_turn_rate_deg: 1000, timeout_s: 240}",
     "limits.max_turn_rate_deg: 1000 deg/s is outside the valid range [0, 504.203] deg/s"),
    (6, "limits: {stall_abort_s: 61}", "limits.stall_abort_s: 61 s is outside the valid range"),
    (6, "limits: {allow_reverse: 1}", "limits.allow_reverse must be true or false, got int 1"),
    (8, "  accel_w_deg: 5000",
     "fusion.accel_w_deg: 5000 deg/s^2 is outside the valid range [0.0572958, 2864.79] deg/s^2"),
    (8, "  accel_v: slow", "fusion.accel_v must be a number (m/s^2), got the text 'slow'"),
    (8, "  prior: none_", "unknown prior 'none_'; did you mean 'none'"),
    (10, "    goal:     {weight: x}",
     "fusion.controllers.goal.weight must be a number, got the text 'x'"),
    (10, "    goal:     {priority: high}",
     "fusion.controllers.goal.priority must be an integer, got the text 'high'"),
    (10, "    goal:     {strength: 2}",
     "fusion.controllers.goal.strength: 2 is outside the valid range [0, 1]"),
    (6, "limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 0}", "limits.timeout_s: 0 s"),
    (6, "limits: {max_speed: fast, max_turn_rate_deg: 100, timeout_s: 240}",
     "limits.max_speed must be a number (m/s), got the text 'fast'"),
    (6, "limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout: 240}",
     "unknown key 'timeout' in limits; did you mean 'timeout_s'"),
    (6, "limits: {max_speed: 0.5, stop_distance: 1.5, slow_distance: 1.0}",
     "limits.slow_distance: 1 m must be above stop_distance"),
    (8, "  method: difff", "unknown fusion method 'difff'; did you mean 'dif'"),
    (8, "  methd: dif", "unknown key 'methd' in fusion; did you mean 'method'"),
    (10, "    goal:     {covariance: {law: constantt, sigma_v: 0.05}}",
     "unknown covariance law 'constantt'; did you mean 'constant'"),
    (10, "    goal:     {covariance: {law: constant, sigma_vv: 0.05}}",
     "unknown parameter 'sigma_vv' of law 'constant'; did you mean 'sigma_v'"),
    (10, "    goal:     {covariance: {law: constant, sigma_v: 0}}",
     "fusion.controllers.goal.covariance.sigma_v: 0 m/s must be >= 0.0001 m/s"),
    (10, "    goal:     {covariance: {law: constant, sigma_v: small}}",
     "fusion.controllers.goal.covariance.sigma_v must be a number (m/s), got the text 'small'"),
    (10, "    goal:     {covariance: {law: inverse_distance}}",
     "law 'inverse_distance' does not apply to controller 'goal'"),
    (10, "    goal:     {v_max: 9, covariance: {law: constant}}",
     "fusion.controllers.goal.v_max: 9 m/s is outside the valid range"),
    (10, "    goal:     {k_omega: 1, covariance: {law: constant}}",
     "fusion.controllers.goal.k_omega: unknown gain 'k_omega' of controller 'goal' (gains: "),
    (11, "    avoid:    {covariance: {law: inverse_distance, activation: 50}}",
     "fusion.controllers.avoid.covariance.activation: 50 m is outside the valid range [0.2, 10] m"),
    (11, "    avoid:    {enabled: yes}", "'yes' is read by YAML 1.1 as a boolean"),
    (11, "    avoid:    {enabled: 1}", "fusion.controllers.avoid.enabled must be true or false"),
    (12, "    corridorr: {covariance: {law: estimator}}",
     "unknown controller 'corridorr'; did you mean 'corridor'"),
    (12, "    flow: {covariance: {law: estimator}}",
     "fusion.controllers.flow: the flow controller needs a"),
    (1, "mision: test", "unknown key 'mision' in the mission; did you mean 'mission'"),
    (1, "on: test", "'on' is read by YAML 1.1 as a boolean"),
    (6, "limits: {max_speed: 0.5, timeout_s: 1:30}", "'1:30' is read by YAML 1.1 as a base-60"),
    (1, "mission: test\nmission: again", "duplicate key 'mission'"),
    (6, "limits: [0.5, 100]", "limits must be a mapping"),
    (5, "goal:  {x: 15, y: 5, tolerance: 0.2", "YAML syntax"),
]


@pytest.mark.parametrize(("lineno", "new", "fragment"), CASES)
def test_malformed_mission_gives_message_and_line(tmp_path, lineno, new, fragment):
    p = write(tmp_path, replace_line(GOOD, lineno, new))
    errs = errors_of(p)
    hits = [e for e in errs if fragment in e]
    assert hits, errs
    # the error is located at the edited line (syntax errors may point just after it)
    line = int(hits[0].split(":")[1])
    if "YAML syntax" in fragment or "duplicate" in fragment:
        assert lineno <= line <= lineno + 2
    else:
        assert line == lineno, hits[0]
    assert hits[0].startswith(f"{p}:")


def test_all_problems_are_reported_sorted_by_line(tmp_path):
    text = replace_line(GOOD, 2, "robot: {port: mock, baud: 1}")
    text = replace_line(
        text, 11, "    avoid:    {covariance: {law: inverse_distance, activation: 50}}"
    )
    text = replace_line(text, 5, "goal:  {x: 15, y: q}")
    errs = errors_of(write(tmp_path, text))
    assert [int(e.split(":")[1]) for e in errs] == [2, 5, 11]


def test_goal_and_waypoints_are_exclusive_and_one_is_required(tmp_path):
    both = GOOD + "waypoints: [{x: 1, y: 1}]\n"
    assert any("either goal or waypoints" in e for e in errors_of(write(tmp_path, both)))
    none = GOOD.replace("goal:  {x: 15, y: 5, tolerance: 0.2}\n", "")
    assert any("needs a goal" in e for e in errors_of(write(tmp_path, none, "n.yaml")))


def test_waypoints_list_with_line_numbers(tmp_path):
    text = GOOD.replace(
        "goal:  {x: 15, y: 5, tolerance: 0.2}\n",
        "waypoints:\n  - {x: 1, y: 2}\n  - [3, 4, 0.5]\n  - {x: 5, y: nope}\n",
    )
    errs = errors_of(write(tmp_path, text))
    assert len(errs) == 1
    assert ":8: waypoints.2.y must be a number" in errs[0]
    ok = load_mission(write(tmp_path, text.replace("nope", "6"), "ok.yaml"))
    assert [(w.x, w.y, w.tolerance_m) for w in ok.waypoints] == [
        (1, 2, 0.2), (3, 4, 0.5), (5, 6, 0.2)
    ]


def test_world_path_is_relative_to_the_mission_file(tmp_path):
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "w.yaml").write_text("walls: [[[0, 1], [5, 1]]]\n")
    (tmp_path / "missions").mkdir()
    p = write(tmp_path / "missions", GOOD.replace("world: paper", "world: ../worlds/w.yaml"))
    m = load_mission(p)
    assert m.world == str((tmp_path / "worlds" / "w.yaml").resolve())


def test_invalid_world_file_is_reported_with_its_own_line(tmp_path):
    (tmp_path / "w.yaml").write_text("walls: [[[0, 1], [5, 1]]]\ncircles: [{center: [1, 1]}]\n")
    p = write(tmp_path, GOOD.replace("world: paper", "world: w.yaml"))
    errs = errors_of(p)
    assert ":3: world file is invalid:" in errs[0]
    assert "w.yaml:2:" in errs[0]


def test_missing_file_and_empty_file(tmp_path):
    errs = errors_of(tmp_path / "none.yaml")
    assert "none.yaml: file not found" in errs[0]
    errs = errors_of(write(tmp_path, ""))
    assert "empty" in errs[0]
    errs = errors_of(write(tmp_path, "- 1\n- 2\n", "list.yaml"))
    assert "must be a mapping" in errs[0]


def test_controllers_listed_are_exactly_the_ones_run(tmp_path):
    text = GOOD.replace("    corridor: {covariance: {law: estimator}}\n", "")
    m = load_mission(write(tmp_path, text))
    assert [c.name for c in m.fusion.controllers] == ["goal", "avoid"]


def test_preset_supplies_the_controllers_when_none_are_listed(tmp_path):
    text = GOOD.split("fusion:")[0] + "fusion: {method: switching, preset: seed}\n"
    m = load_mission(write(tmp_path, text))
    assert m.fusion.method == "switching"
    assert m.preset == "seed"
    avoid = {c.name: c for c in m.fusion.controllers}["avoid"]
    assert avoid.law.name == "distance"
    errs = errors_of(write(tmp_path, text.replace("seed", "sed"), "b.yaml"))
    assert "unknown fusion preset 'sed'; did you mean 'seed'" in errs[0]


def test_law_params_merge_over_the_preset_only_for_the_same_law(tmp_path):
    m = load_mission(write(tmp_path, GOOD))
    avoid = m.fusion.controllers[1]
    # preset default: d_min 0.15 kept, activation overridden by the file
    assert avoid.law.params["d_min"] == 0.15
    assert avoid.law.params["activation"] == 1.5
    text = GOOD.replace("{law: inverse_distance, activation: 1.5}", "{law: distance}")
    avoid2 = load_mission(write(tmp_path, text, "d.yaml")).fusion.controllers[1]
    assert avoid2.law.name == "distance"
    assert dict(avoid2.law.params) == {}


# ------------------------------------------------------------------ command-line overrides


def test_cli_goals_replace_the_file_goal_and_keep_its_tolerance(tmp_path):
    p = write(tmp_path, GOOD)
    m = load_mission(p, goals=[parse_goal("12,4"), parse_goal("1,2,0.5")])
    assert [(w.x, w.y, w.tolerance_m) for w in m.waypoints] == [(12, 4, 0.2), (1, 2, 0.5)]
    assert m.overrides == ("--goal 12,4", "--goal 1,2,0.5")


def test_cli_law_sets_the_law_and_names_the_option_on_error(tmp_path):
    p = write(tmp_path, GOOD)
    m = load_mission(p, laws=[parse_law("avoid=distance"), parse_law("goal=constant:sigma_v=0.1")])
    ctr = {c.name: c for c in m.fusion.controllers}
    assert ctr["avoid"].law.name == "distance"
    # same law as the file: the option's values merge into the file's
    assert dict(ctr["goal"].law.params) == {"sigma_v": 0.1, "sigma_w": 0.3}
    errs = errors_of(p, laws=[parse_law("avoid=inverse_distance:activation=50")])
    assert errs[0].startswith("--law avoid=inverse_distance:activation=50: ")
    assert "outside the valid range" in errs[0]
    errs = errors_of(p, laws=[parse_law("avoid=distanse")])
    assert errs[0].startswith("--law avoid=distanse:")
    assert "did you mean 'distance'" in errs[0]
    errs = errors_of(p, laws=[parse_law("avod=distance")])
    assert errs[0].startswith("--law avod=distance:")
    assert "did you mean 'avoid'" in errs[0]


def test_cli_law_adds_a_controller_missing_from_the_file(tmp_path):
    text = GOOD.replace("    corridor: {covariance: {law: estimator}}\n", "")
    m = load_mission(write(tmp_path, text), laws=[parse_law("corridor=constant:sigma_w=0.5")])
    assert [c.name for c in m.fusion.controllers] == ["goal", "avoid", "corridor"]


def test_cli_port_and_fusion_override(tmp_path):
    m = load_mission(write(tmp_path, GOOD), port="/dev/ttyUSB0", fusion_method="average", seed=3)
    assert m.robot.port == "/dev/ttyUSB0"
    assert not m.robot.is_mock
    assert m.fusion.method == "average"
    assert m.seed == 3


@pytest.mark.parametrize(
    "bad", ["12", "12,", "a,4,1", ",4", "1,2,3,4", "1,2,0", "1,2,-1", "nan,1", "1,inf"]
)
def test_parse_goal_refuses(bad):
    with pytest.raises(ValueError, match="|".join(["expected", "must be", "must be >"])):
        parse_goal(bad)


@pytest.mark.parametrize(
    "bad", ["avoid", "avoid=", "=distance", "avoid=distance:", "avoid=distance:x",
            "avoid=distance:scale=a", "avoid=distance:scale=1,scale=2", "av oid=distance"]
)
def test_parse_law_refuses(bad):
    with pytest.raises(ValueError, match="expected|given twice|nothing after|must be"):
        parse_law(bad)


def test_parse_law_accepts_inf_for_no_opinion():
    lo = parse_law("goal=constant:sigma_v=inf,sigma_w=0.3")
    assert lo.params == {"sigma_v": math.inf, "sigma_w": 0.3}


def test_printed_mission_reloads_to_the_same_mission(tmp_path):
    p = write(tmp_path, GOOD)
    m = load_mission(p, goals=[parse_goal("12,4,0.3")], laws=[parse_law("avoid=distance")])
    text = mission_yaml(m)
    assert "--goal 12,4,0.3" in text
    m2 = load_mission(write(tmp_path, text, "printed.yaml"))
    assert m2.waypoints == m.waypoints
    assert m2.data == m.data  # same merged mission, every default filled in
    assert m2.limits == m.limits
    assert m2.robot == m.robot
    assert m2.start == m.start


@pytest.mark.parametrize("name", ["paper", "corridor", "obstacles"])
def test_shipped_missions_are_valid_by_name_and_by_path(name):
    m = load_mission(name)
    assert m.world == name
    root = Path(__file__).resolve().parents[2]
    assert load_mission(root / "missions" / f"{name}.yaml").waypoints == m.waypoints


def test_paper_mission_is_the_seed_experiment():
    m = load_mission("paper")
    assert (m.start.x, m.start.y) == (0, 0)
    assert (m.goal.x, m.goal.y) == (15, 5)


def test_each_problem_is_reported_once_in_the_keys_own_unit(tmp_path):
    # names, law parameters and priorities are checked once (by the registry), not twice
    text = replace_line(GOOD, 10, "    goal:     {priority: 1.5, covariance: {law: constantt}}")
    text = replace_line(text, 6, "limits: {max_turn_rate_deg: 1000, max_speed: 3}")
    errs = errors_of(write(tmp_path, text))
    assert [e.split(": ", 1)[1] for e in errs] == [
        "limits.max_speed: 3 m/s is outside the valid range [0, 2.2] m/s",
        "limits.max_turn_rate_deg: 1000 deg/s is outside the valid range [0, 504.203] deg/s",
        "fusion.controllers.goal.covariance.law: unknown covariance law 'constantt'; "
        "did you mean 'constant'? (known: constant, distance, inverse_distance, estimator, "
        "goal_bearing, goal_aware, fuzzy, flow_quality, plan)",
        "fusion.controllers.goal.priority must be an integer, got float 1.5",
    ]
    for e in errs:
        assert "rad" not in e
        assert "()" not in e


def test_hard_limits_are_checked_even_when_the_fusion_section_is_broken(tmp_path):
    text = replace_line(GOOD, 6, "limits: {max_speed: 9}")
    text = replace_line(text, 8, "  preset: nope")
    errs = errors_of(write(tmp_path, text))
    assert [int(e.split(":")[1]) for e in errs] == [6, 8]
    assert "limits.max_speed: 9 m/s" in errs[0]
    assert "unknown fusion preset 'nope'" in errs[1]


def test_every_yaml_trap_of_a_file_is_reported_at_once(tmp_path):
    text = replace_line(GOOD, 6, "limits: {timeout_s: 1:30, allow_reverse: no}")
    text = replace_line(text, 11, "    avoid:    {enabled: yes}")
    text = replace_line(text, 3, "world: paper\nseed: 0755\nworld: again")
    p = write(tmp_path, text)
    errs = errors_of(p)
    assert [e.split(": ", 1)[0] for e in errs] == [f"{p}:{n}" for n in (4, 5, 8, 8, 13)]
    assert "'0755' is read by YAML 1.1 as an octal number" in errs[0]
    assert "duplicate key 'world'" in errs[1]
    assert "'1:30' is read by YAML 1.1 as a base-60 number" in errs[2]
    assert "'no' is read by YAML 1.1 as a boolean" in errs[3]
    assert "'yes' is read by YAML 1.1 as a boolean" in errs[4]


def test_yamlsource_collects_traps_and_keeps_its_single_error_form():
    with pytest.raises(YamlSourceErrors) as ei:
        load_yaml_text("a: on\nb: 010\nc: ok\n", "f.yaml")
    assert [(e.line, e.message[:4]) for e in ei.value.errors] == [(1, "'on'"), (2, "'010")]
    assert str(ei.value).splitlines() == [str(e) for e in ei.value.errors]
    assert (ei.value.file, ei.value.line) == ("f.yaml", 1)
    with pytest.raises(YamlSourceError) as one:
        load_yaml_text("a: 1\nb: off\n", "g.yaml")
    assert type(one.value) is YamlSourceError
    assert one.value.errors == [one.value]
    assert str(one.value).startswith("g.yaml:2: 'off' is read by YAML 1.1 as a boolean")


def test_printed_mission_lists_every_field_of_the_tables(tmp_path):
    m = load_mission(write(tmp_path, GOOD))
    for section, fields in (("robot", ROBOT_FIELDS), ("start", START_FIELDS),
                            ("goal", GOAL_FIELDS), ("limits", LIMIT_FIELDS + MISSION_LIMIT_FIELDS)):
        assert list(m.data[section]) == [f.key for f in fields]
    assert m.data["limits"]["max_turn_rate_deg"] == 100
    assert m.data["fusion"]["accel_w_deg"] == pytest.approx(
        math.degrees(preset_spec("default").accel_w_rad_s2))
    assert m.limits.hard is m.fusion.limits
    assert m.limits.max_turn_rate_deg_s == pytest.approx(100)


def test_reference_table_in_the_docs_is_the_generated_one():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "missions.md").read_text()
    block = doc.split("<!-- begin generated: reference_rows() -->\n")[1].split("<!-- end")[0]
    assert block.splitlines()[2:] == reference_rows(), "regenerate: reference_rows()"
    for f in TOP_FIELDS:
        assert f"`{f.key}`" in doc.split("## File format")[1].split("## What")[0], f.key


def test_a_misspelt_controller_key_is_suggested_not_taken_for_a_gain(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(
        "mission: t\nworld: paper\ngoal: {x: 1, y: 0}\n"
        "fusion:\n  controllers:\n    goal: {enable: false}\n"
    )
    (err,) = errors_of(p)
    assert err.startswith(f"{p}:6: ")
    assert "unknown gain 'enable'" in err
    assert "did you mean 'enabled'?" in err
