"""`robot.model: auto` is the default (the SYNC2 subclass decides, as ARIA does); no shipped
mission forces a model; `--model` overrides the file and is recorded."""

from __future__ import annotations

import pytest

from navfusion.mission_loader import BUILTIN_MISSIONS, MissionError, load_mission, mission_yaml


@pytest.mark.parametrize("name", BUILTIN_MISSIONS)
def test_shipped_missions_let_the_robot_say_its_model(name):
    m = load_mission(name)
    assert m.robot.model == "auto"
    assert m.robot.forced_model is None


def test_model_option_overrides_the_file_and_is_recorded():
    m = load_mission("paper", model="p3dx")
    assert m.robot.forced_model == "p3dx"
    assert "--model p3dx" in m.overrides
    assert "model: p3dx" in mission_yaml(m)


def test_an_unknown_model_lists_auto_among_the_known_ones(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("robot: {model: p3xd}\ngoal: {x: 1, y: 0}\n")
    with pytest.raises(MissionError) as exc:
        load_mission(f)
    (line,) = exc.value.errors
    assert line.startswith(f"{f}:1:")
    assert "unknown robot model 'p3xd'; did you mean 'p3dx'?" in line
    assert "known: auto, p2de, p2dx" in line
