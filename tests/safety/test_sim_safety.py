"""The filter in closed loop with the mock (navfusion sim): no collision, the seed still works."""

from __future__ import annotations

from pathlib import Path

import pytest

from navfusion.mission_loader import load_mission
from navfusion.sim import simulate
from navfusion.telemetry import read_log

DATA = Path(__file__).resolve().parents[1] / "data" / "safety"


def _mission(tmp_path: Path, method: str, safety: bool) -> Path:
    text = (
        "mission: facing-away\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        f"world: {DATA / 'facing_away.yaml'}\nstart: {{x: 0, y: 0, heading_deg: 181}}\n"
        "goal: {x: 2.25, y: -0.4, tolerance: 0.3}\n"
        f"limits: {{timeout_s: 40, safety: {str(safety).lower()}}}\n"
        f"fusion: {{method: {method}}}\n"
    )
    p = tmp_path / f"m_{method}_{safety}.yaml"
    p.write_text(text)
    return p


def test_turning_round_beside_a_wall_collides_without_the_filter(tmp_path):
    r = simulate(load_mission(_mission(tmp_path, "dif", False)))
    assert r.outcome == "collision", r.summary


@pytest.mark.parametrize("method", ["dif", "switching", "average"])
@pytest.mark.slow
def test_the_filter_turns_round_beside_a_wall_without_touching_it(tmp_path, method):
    log = tmp_path / "l.jsonl"
    r = simulate(load_mission(_mission(tmp_path, method, True), log=str(log)))
    assert r.summary["collisions"] == 0, r.summary
    assert r.outcome != "collision"
    assert r.summary["min_clearance_m"] > 0.0
    assert r.summary["safety_interventions"] > 0
    assert read_log(log).header["safety"]["state"] == "on"


@pytest.mark.slow
def test_the_seed_preset_still_reaches_the_paper_goal_under_the_filter(tmp_path):
    log = tmp_path / "seed.jsonl"
    m = load_mission("paper", preset="seed", log=str(log))
    r = simulate(m)
    assert r.outcome == "goal_reached", r.summary
    assert r.summary["collisions"] == 0
    assert r.summary["safety"] == "on"
    cycles = read_log(log).cycles
    assert all(c["safety"] is not None for c in cycles)
    assert all(c["cmd"] == c["safety"]["cmd"] for c in cycles[:-1])


@pytest.mark.slow
def test_standing_still_beside_a_wall_end_in_a_cone_gap_does_not_forget_it(tmp_path):
    p = tmp_path / "u.yaml"
    p.write_text(
        "mission: u-trap\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        f"world: {DATA / 'u_trap.yaml'}\n"
        "start: {x: -1.5, y: -0.1692530975940053, heading_deg: 13.315149360715694}\n"
        "goal: {x: 3.430756287489426, y: -0.49380601901064214, tolerance: 0.3}\n"
        "limits: {timeout_s: 60}\nfusion: {method: switching}\nseed: 2\n"
    )
    r = simulate(load_mission(p))
    assert r.summary["collisions"] == 0, r.summary
    assert r.outcome != "collision"


def _edge_on_wall_end(tmp_path: Path, method: str = "priority", seed: int = 2) -> Path:
    """bench/safety_worlds.py set B, corridor world 4: the robot starts 1.3 m before a
    corridor's wall end, edge-on to its sonars (the mock's rays miss the zero-width end until
    0.26 m), its right side 0.2 m outside the wall's line."""
    world = tmp_path / "corridor4.yaml"
    world.write_text(
        "world: corridor\nwalls:\n"
        "  - [[-5, -5], [7, -5]]\n  - [[7, -5], [7, 5]]\n  - [[7, 5], [-5, 5]]\n"
        "  - [[-5, 5], [-5, -5]]\n"
        "  - [[0, -0.505168850929734], [5, -0.505168850929734]]\n"
        "  - [[0, 0.505168850929734], [5, 0.505168850929734]]\n"
    )
    p = tmp_path / f"corridor4_{method}_{seed}.yaml"
    p.write_text(
        "mission: corridor-edge-on\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        f"world: {world}\n"
        "start: {x: -1.3182830609772722, y: -0.4914448938633321,"
        " heading_deg: 5.486084534033601}\n"
        "goal: {x: 4.223896965209821, y: 0.13646787094259982, tolerance: 0.3}\n"
        f"limits: {{timeout_s: 10}}\nfusion: {{method: {method}}}\nseed: {seed}\n"
    )
    return p


@pytest.mark.parametrize(
    ("method", "seed"), [("priority", 2), ("dif", 2), ("kf", 2), ("priority", 3)]
)
def test_an_edge_on_wall_end_the_sonars_see_late_is_not_hit(tmp_path, method, seed):
    # priority/2 collided while the mock's sonar heard only its five rays per cone (the
    # zero-width end fell between them); a transducer hears the whole cone
    # (firmware_mock.sonar, edge echoes), so the filter sees the end in time
    log = tmp_path / "c4.jsonl"
    r = simulate(load_mission(_edge_on_wall_end(tmp_path, method, seed), log=str(log)))
    assert r.summary["collisions"] == 0, r.summary
    assert r.outcome != "collision"
    assert r.summary["min_clearance_m"] > 0.0
