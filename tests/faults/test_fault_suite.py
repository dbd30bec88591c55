"""The fault-injection suite (issue 13, "keep them fixed"): `run`'s loop on the mock in
simulated time through stalls (0.3, 1, 3, 10 s), a one-way drop, a mock restart, corruption
both ways at 0.1/1/5 %, an echoing modem and a flooding robot (tests/faults/harness.py).

Each case asserts: the outcome is one the fault allows and the exit code follows from it; a
`goal_reached` is true (the real robot is at the goal); the robot stopped within its bound when
the link was lost, and is at rest with the link closed at the end; the log reads back to its
last line, ends with the summary, names the fault in an event, has one `aborted` (last, never
before another event) unless the goal was reached; the logged pose never jumps where the real
robot did not (no teleport at a reconnect)."""

from __future__ import annotations

import math

import pytest

from tests.faults.harness import CASES, Case, run_case


def _params():
    for c in CASES:
        marks = [pytest.mark.slow] if c.slow else []
        yield pytest.param(c, id=c.name.replace(" ", "-"), marks=marks)


@pytest.mark.parametrize("case", list(_params()))
def test_fault_case(case: Case, tmp_path):
    run = run_case(case, tmp_path)
    if "connect" in case.outcomes:  # the handshake must fail, bounded, and say why
        assert run.result is None
        assert run.exit_code == 3
        assert "the port echoes what we send (loopback?)" in (run.error or "")
        assert run.harness.clock.now() < 10.0  # simulated s: bounded, not an endless loop
        assert not run.harness.mock.is_open
        return
    assert run.result is not None, run.error
    res, log = run.result, run.log
    assert log is not None
    assert res.outcome in case.outcomes, res.reason
    assert run.exit_code == (0 if res.outcome == "goal_reached" else 5)

    # the log: valid to its last line, summary last, the fault named, aborted last
    assert log.records[-1]["type"] == "summary"
    assert log.summary["outcome"] == res.outcome
    kinds = [e["kind"] for e in log.events]
    if case.event:
        assert case.event in kinds, kinds
    else:
        assert not {"link_errors", "deadman", "link_lost", "pose_reanchored"} & set(kinds), kinds
    times = [e["t"] for e in log.events]
    assert times == sorted(times), "event times go backwards"
    if res.outcome == "goal_reached":
        assert "aborted" not in kinds
        (goal,) = [c for c in log.events if c["kind"] == "goal_reached" and c["final"]]
        wp = log.header["waypoints"][-1]
        true = log.cycles[-1]["true_pose"]
        assert math.hypot(true[0] - wp["x"], true[1] - wp["y"]) <= wp["tolerance"] + 0.05
        assert goal["t"] <= log.cycles[-1]["t"] + 1e-9
    else:
        assert kinds.count("aborted") == 1
        assert kinds[-1] == "aborted"
        assert log.events[-1]["reason"] == res.outcome
        assert res.reason

    # the robot: stopped within its bound after a link loss, at rest and closed at the end
    if case.stop_within_s is not None:
        t_stop = run.time_to_stop()
        assert t_stop is not None, "the robot did not stop after the link was lost"
        assert t_stop <= case.stop_within_s, t_stop
    t_last, v, w = run.harness.speeds[-1]
    assert abs(v) < 0.01
    assert abs(w) < 0.05
    assert not run.harness.mock.is_open
    assert not run.harness.mock.motors_enabled

    # the pose: continuous (a reconnect must not put the robot back at the start)
    assert run.max_pose_slip() < 0.1, run.max_pose_slip()
    if "reconnected" in kinds and res.outcome != "goal_reached":
        assert "pose_reanchored" in kinds


def test_the_reliability_table_has_a_row_for_every_case():
    """docs/reliability.md's table is generated (python -m tests.faults.table): when a case is
    added, the table must be generated again."""
    from tests.faults.table import BEGIN, DOC, END

    text = DOC.read_text(encoding="utf-8")
    block = text.split(BEGIN, 1)[1].split(END, 1)[0]
    for c in CASES:
        assert f"| {c.name} |" in block, c.name
