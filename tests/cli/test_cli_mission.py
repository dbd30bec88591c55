"""The mission commands through click: exit codes, option errors, laws, plot, demo."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from cli.main import cli
from navfusion.controllers import CONTROLLERS
from navfusion.laws import LAWS
from navfusion.plot import png_size

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "navfusion" / "data" / "missions" / "paper.yaml"  # the built-in `paper`


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_validate_a_good_mission_exits_0_with_a_summary():
    r = invoke("validate", str(ROOT / "missions" / "paper.yaml"))
    assert r.exit_code == 0, r.output
    assert "OK" in r.output
    assert "paper-experiment" in r.output
    assert "(15, 5)" in r.output


def test_validate_a_bad_mission_exits_2_with_every_problem(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("mission: x\nrobot: {baud: 1}\ngoal: {x: 1, y: 2, tol: 3}\n")
    r = invoke("validate", str(p))
    assert r.exit_code == 2
    assert f"{p}:2: robot.baud must be one of" in r.output
    assert f"{p}:3: unknown key 'tol' in goal; did you mean 'tolerance'" in r.output
    assert "mission invalid (2 problems)" in r.output
    r = invoke("validate", "--first", str(p))
    assert r.exit_code == 2
    assert "tol" not in r.output.split("mission invalid")[0]


def test_validate_yaml_trap_and_missing_file(tmp_path):
    p = tmp_path / "trap.yaml"
    p.write_text("mission: x\ngoal: {x: 1, y: 2}\nlimits: {timeout_s: 1:30}\n")
    r = invoke("validate", str(p))
    assert r.exit_code == 2
    assert f"{p}:3: '1:30' is read by YAML 1.1" in r.output
    r = invoke("validate", str(tmp_path / "nope.yaml"))
    assert r.exit_code == 2
    assert "file not found" in r.output


@pytest.mark.parametrize("cmd", ["run", "sim"])
@pytest.mark.parametrize(
    ("opt", "value"),
    [("--goal", "12"), ("--goal", "a,b"), ("--goal", "1,2,-1"), ("--law", "avoid"),
     ("--law", "avoid=distance:scale")],
)
def test_bad_goal_or_law_syntax_exits_2_naming_the_option(cmd, opt, value):
    r = invoke(cmd, "paper", opt, value)
    assert r.exit_code == 2
    assert f"Invalid value for '{opt}'" in r.output


@pytest.mark.parametrize("cmd", ["run", "sim"])
@pytest.mark.parametrize(
    ("value", "fragment"),
    [("avoid=distanse", "did you mean 'distance'"),
     ("avoid=inverse_distance:activation=50", "outside the valid range"),
     ("goal=inverse_distance", "does not apply to controller 'goal'"),
     ("nope=constant", "unknown controller 'nope'"),
     ("goal=constant:sigma=1", "unknown parameter 'sigma'")],
)
def test_bad_law_values_exit_2_naming_the_option(cmd, value, fragment):
    r = invoke(cmd, "paper", "--law", value)
    assert r.exit_code == 2
    line = next(ln for ln in r.output.splitlines() if fragment in ln)
    assert line.startswith(f"--law {value}: ")


def test_bad_fusion_method_and_seed_are_usage_errors():
    assert invoke("sim", "paper", "--fusion", "magic").exit_code == 2
    assert invoke("sim", "paper", "--seed", "-1").exit_code == 2


def test_print_mission_shows_the_merged_mission_and_runs_nothing(tmp_path):
    r = invoke("sim", "paper", "--goal", "12,4", "--goal", "13,4,0.5",
               "--law", "avoid=distance", "--print-mission")
    assert r.exit_code == 0, r.output
    data = yaml.safe_load(r.output)
    assert data["waypoints"] == [{"x": 12, "y": 4, "tolerance": 0.2},
                                 {"x": 13, "y": 4, "tolerance": 0.5}]
    assert data["fusion"]["controllers"]["avoid"]["covariance"]["law"] == "distance"
    assert "# command-line overrides: --goal 12,4 --goal 13,4,0.5 --law avoid=distance" in r.output
    p = tmp_path / "merged.yaml"
    p.write_text(r.output)
    assert invoke("validate", str(p)).exit_code == 0
    r = invoke("run", "paper", "--port", "/dev/nonexistent", "--print-mission")
    assert r.exit_code == 0
    assert "port: /dev/nonexistent" in r.output


def test_laws_lists_every_law_and_parameter_from_the_registry():
    r = invoke("laws")
    assert r.exit_code == 0
    for law in LAWS.values():
        assert law.name in r.output
        for p in law.params:
            assert p.name in r.output
            assert p.unit in r.output
    r = invoke("laws", "--json")
    data = json.loads(r.output)
    assert set(data) == set(LAWS)
    for name, law in LAWS.items():
        assert [p["name"] for p in data[name]["params"]] == [p.name for p in law.params]
        assert [p["default"] for p in data[name]["params"]] == [
            p.default for p in law.params
        ]
        users = {u.split(" ")[0] for u in data[name]["controllers"]}
        assert users == {c.name for c in CONTROLLERS.values() if name in c.allowed_laws}


@pytest.mark.slow
def test_sim_exit_codes_and_log(tmp_path):
    log = tmp_path / "s.jsonl"
    r = invoke("sim", "paper", "--goal", "4,0", "--log", str(log), "--seed", "3")
    assert r.exit_code == 0, r.output
    assert "outcome:          goal_reached" in r.output
    lines = log.read_text().splitlines()
    assert json.loads(lines[0])["type"] == "header"
    assert json.loads(lines[-1])["type"] == "summary"
    # the goal is behind the corridor wall: timeout, exit 5 with the reason (the paper
    # mission with a 30 s timeout: its 240 s would only simulate the same wait longer)
    short = tmp_path / "short.yaml"
    short.write_text(PAPER.read_text().replace("timeout_s: 240", "timeout_s: 30"))
    assert "timeout_s: 30" in short.read_text()
    r = invoke("sim", str(short), "--goal", "3,3")
    assert r.exit_code == 5
    assert "timeout" in r.output


@pytest.mark.slow
def test_plot_writes_a_png_of_the_expected_size(tmp_path):
    pytest.importorskip("matplotlib")
    log = tmp_path / "s.jsonl"
    assert invoke("sim", "paper", "--goal", "4,0", "--log", str(log), "-q").exit_code == 0
    png = tmp_path / "s.png"
    r = invoke("plot", str(log), "-o", str(png))
    assert r.exit_code == 0, r.output
    assert png_size(png) == (1000, 1100)
    r = invoke("plot", str(log), "-o", str(png), "--size", "640x480")
    assert png_size(png) == (640, 480)
    assert invoke("plot", str(log), "-o", str(png), "--size", "big").exit_code == 2


def test_plot_of_a_malformed_log_names_the_line(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text('{"type":"header"}\n{oops}\n{"type":"cycle","t":0}\n')
    r = invoke("plot", str(p), "-o", str(tmp_path / "x.png"))
    assert r.exit_code == 2
    assert f"{p}:2:" in r.output


@pytest.mark.slow
def test_demo_runs_in_an_empty_directory(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    r = invoke("demo")
    assert r.exit_code == 0, r.output
    assert "outcome:          goal_reached" in r.output
    assert (tmp_path / "demo.jsonl").is_file()
    assert png_size(tmp_path / "demo.png") == (1000, 1100)


@pytest.mark.slow
def test_demo_without_matplotlib_still_writes_the_log_and_says_how(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    r = invoke("demo")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "demo.jsonl").is_file()
    assert not (tmp_path / "demo.png").exists()
    assert "pip install '.[plot]'" in r.output


def test_preset_option_replaces_the_files_controllers_by_the_seed_laws():
    r = invoke("sim", "paper", "--preset", "seed", "--print-mission")
    assert r.exit_code == 0, r.output
    merged = yaml.safe_load(r.output)
    fusion = merged["fusion"]
    assert fusion["preset"] == "seed"
    assert fusion["prior"] == "none"
    assert fusion["controllers"]["avoid"]["covariance"]["law"] == "distance"
    # without --preset the file's own laws stay
    plain = yaml.safe_load(invoke("sim", "paper", "--print-mission").output)
    assert plain["fusion"]["controllers"]["avoid"]["covariance"]["law"] == "inverse_distance"
    # and a --law still applies on top of the preset
    r2 = invoke("sim", "paper", "--preset", "seed", "--law", "avoid=inverse_distance",
                "--print-mission")
    assert yaml.safe_load(r2.output)["fusion"]["controllers"]["avoid"]["covariance"]["law"] == (
        "inverse_distance"
    )
