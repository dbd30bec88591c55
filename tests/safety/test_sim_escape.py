"""The safety escape in closed loop (navfusion sim): a robot the filter pins beside a post
backs off, turns toward the plan and reaches the goal, without touching anything."""

from __future__ import annotations

from pathlib import Path

import pytest

from navfusion.mission_loader import load_mission
from navfusion.sim import simulate
from navfusion.telemetry import read_log

DATA = Path(__file__).resolve().parents[1] / "data" / "safety"


def _pinned(tmp_path: Path, recovery: bool, preset: str = "default") -> Path:
    p = tmp_path / f"pinned_{recovery}_{preset}.yaml"
    p.write_text(
        "mission: pinned-beside-a-post\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        f"world: {DATA / 'post.yaml'}\nstart: {{x: 5.44, y: 1.66, heading_deg: 73}}\n"
        "goal: {x: 8.826, y: 1.0, tolerance: 0.3}\n"
        f"limits: {{timeout_s: 40, recovery: {str(recovery).lower()}}}\n"
        f"fusion: {{preset: {preset}, method: dif}}\nseed: 1\n"
    )
    return p


def test_a_robot_pinned_beside_a_post_escapes_and_reaches_the_goal(tmp_path):
    log = tmp_path / "l.jsonl"
    r = simulate(load_mission(_pinned(tmp_path, True), log=str(log)))
    assert r.outcome == "goal_reached", r.summary
    assert r.summary["collisions"] == 0
    assert r.summary["safety_recoveries"] >= 1
    rl = read_log(log)
    kinds = [e.get("kind") for e in rl.events]
    assert "recovery" in kinds
    assert "recovered" in kinds
    assert kinds.index("recovery") < kinds.index("recovered") < kinds.index("goal_reached")
    backing = [c for c in rl.cycles if c["safety"]["recovery"] == "back_off"]
    assert backing
    assert min(c["cmd"][0] for c in backing) < 0.0
    assert all("recovery" in c["limits"] for c in backing)


@pytest.mark.slow
def test_without_the_escape_the_filter_holds_it_there(tmp_path):
    # the same start with reversing allowed but no escape: standing is admissible, so it stands
    r = simulate(load_mission(_pinned(tmp_path, False)))
    assert r.outcome != "goal_reached"
    assert r.summary["failure"] == "safety_stop", r.summary
    assert r.summary["collisions"] == 0
