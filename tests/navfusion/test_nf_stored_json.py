"""CycleRecord.stored_json builds the cycle line's record as the log reads it back: the same
dict as ``json.loads`` of the line ``to_json()`` + the extra fields print to, the same line,
no container shared with the loop; None (the read-back path) where a value needs converting.
TelemetryWriter.write_read_back stores it itself and writes the same line as ``write``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from navfusion.records import ControllerRecord, CycleRecord, FusedRecord, LoopCounters, Twist
from navfusion.telemetry import TelemetryWriter, dumps, read_log


def _rec(**over):
    base = dict(
        t=1.25, clock_t=3.5, seq=12, pose=(1.0, -2.0, 0.5), vel=Twist(0.3, -0.1),
        sonar=(1.5, None, 0.25, 5.0),
        controllers={
            "goal": ControllerRecord((0.4, 0.2), (4.0, math.inf), {"rho": 2.0, "pts": (1, 2)}),
            "avoid": ControllerRecord((0.1, -0.3), (1.0, 2.0), None, (0.5, 1.0)),
        },
        fused=FusedRecord((0.3, 0.1), (5.0, 2.0), (0.0, 0.0), (math.inf, 0.5), (1.0, 0.5)),
        method="dif", cmd=Twist(0.3, 0.1), limits=("accel",), goal=(9.0, 1.0),
        goal_reached=False, stale_sonars=(1,), missed_sips=0, overrun=False, compute_s=4e-4,
        counters=LoopCounters(12, 1, 0, 0),
    )
    base.update(over)
    return CycleRecord(**base)


EXTRA = {"waypoint": 0, "true_pose": (1.01, -2.0, 0.49), "can": {"ranges": [0.5, None]}}


def _line(rec: CycleRecord, extra: dict) -> str:
    return dumps({**rec.to_json(), **extra})


def test_the_record_is_what_its_line_reads_back():
    rec = _rec()
    got = rec.stored_json(EXTRA)
    assert got == json.loads(_line(rec, EXTRA))
    assert dumps(got) == _line(rec, EXTRA)
    assert list(got) == list(json.loads(_line(rec, EXTRA)))  # the key order too
    assert got["controllers"]["goal"]["info"] == [4.0, None]
    assert got["controllers"]["goal"]["detail"]["pts"] == [1, 2]
    assert got["true_pose"] == [1.01, -2.0, 0.49]


def test_nothing_is_shared_with_the_loop():
    detail = {"rho": 2.0, "hist": [1.0, 2.0]}
    rec = _rec(controllers={"goal": ControllerRecord((0.4, 0.2), (4.0, 1.0), detail)})
    extra = {"true_pose": [1.0, 2.0, 3.0]}
    got = rec.stored_json(extra)
    detail["hist"].append(3.0)
    detail["rho"] = 9.0
    extra["true_pose"][0] = 7.0
    assert got["controllers"]["goal"]["detail"] == {"rho": 2.0, "hist": [1.0, 2.0]}
    assert got["true_pose"] == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("over", [
    {"cmd": Twist(math.inf, 0.0)}, {"t": math.nan}, {"pose": (np.float64(1.0), 0.0, 0.0)},
    {"sonar": (np.float32(1.5), None)}, {"seq": np.int64(3)}, {"goal_reached": np.bool_(True)},
    {"compute_s": 1}, {"limits": (np.str_("accel"),)},
])
def test_an_own_value_that_needs_converting_takes_the_read_back_path(over):
    assert _rec(**over).stored_json(EXTRA) is None


def test_foreign_parts_are_converted_as_the_line_reads_back():
    rec = _rec(controllers={"goal": ControllerRecord(
        (0.4, 0.2), (4.0, 1.0), {"x": math.inf, "y": np.float32(0.5), 3: (np.int64(2),)})})
    extra = {"true_pose": [math.nan, 1.0, 0.0], "k": np.float64(2.5)}
    got = rec.stored_json(extra)
    assert got == json.loads(_line(rec, extra))
    assert got["controllers"]["goal"]["detail"] == {"x": None, "y": 0.5, "3": [2]}


def test_the_writer_stores_it_itself_and_writes_the_same_line(tmp_path):
    rec = _rec()
    mem = TelemetryWriter(None)
    stored = rec.stored_json(EXTRA)
    assert mem.write_read_back(stored) is stored
    assert mem.records == [stored]
    a, b = TelemetryWriter(tmp_path / "a.jsonl"), TelemetryWriter(tmp_path / "b.jsonl")
    with a, b:
        a.cycle(rec.to_json(), **EXTRA)
        b.write_read_back(rec.stored_json(EXTRA))
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()
    assert a.records == b.records == read_log(tmp_path / "b.jsonl").cycles
    with pytest.raises(ValueError, match="closed"):
        b.write_read_back(stored)


def test_every_cycle_of_real_runs_takes_the_direct_path(tmp_path, monkeypatch):
    """The runner logs stored_json's record: every cycle of these runs is built directly
    and is what the JSON round trip of to_json() gives."""
    import navfusion.loop as loop_mod
    from navfusion.sim import simulate
    from navfusion.sweep import expand
    from navfusion.sweep.worker import load_run_mission

    seen: list = []
    step = loop_mod.FusedLoop.step

    def spy(self, state):
        rec = step(self, state)
        seen.append(rec)
        return rec

    monkeypatch.setattr(loop_mod.FusedLoop, "step", spy)
    specs = expand(["door", "corridor"], methods=["dif", "priority"], seeds=1,
                   worlds_dir=tmp_path, count=1)
    checked = 0
    for spec in specs:
        seen.clear()
        res = simulate(load_run_mission(spec, None))
        cycles = [r for r in res.records if r["type"] == "cycle"]
        assert len(cycles) == len(seen) > 50
        for rec, logged in zip(seen, cycles, strict=True):
            extra = {k: v for k, v in logged.items() if k not in rec.to_json()}
            assert rec.stored_json(extra) == logged == json.loads(_line(rec, extra))
            assert rec.safety.stored_json() == logged["safety"]  # its direct path too
            checked += 1
    assert checked > 400


def _safety(**over):
    from navfusion.safety.guard import SafetyRecord

    base = dict(fused=(0.4, -0.2), cmd=(0.3, -0.2), changed=True, delta=(-0.1, 0.0),
                admissible=True, clearance_m=0.25, binding=None, flags=("committed",),
                latency_s=0.2229, echoes=40, evaluated=7, recovery="idle", recovery_event=None)
    base.update(over)
    return SafetyRecord(**base)


@pytest.mark.parametrize("over", [
    {}, {"clearance_m": math.inf}, {"recovery": None, "flags": ()},
    {"binding": {"x": 1.0, "y": np.float64(2.0), "sonar": 3, "age_s": 0.1,
                 "clearance_m": math.inf}},
    {"recovery_event": "recovery", "recovery": "back_off"},
])
def test_the_safety_record_is_what_its_json_reads_back(over):
    from navfusion.telemetry import read_back

    rec = _safety(**over)
    got = rec.stored_json()
    assert got == read_back(rec.to_json()) == json.loads(dumps(rec.to_json()))
    assert list(got) == list(rec.to_json())
    assert got["fused"] is not rec.to_json()["fused"]


@pytest.mark.parametrize("over", [
    {"cmd": (math.nan, 0.0)}, {"fused": (np.float64(0.4), 0.0)}, {"latency_s": math.inf},
    {"echoes": np.int64(3)}, {"clearance_m": np.float32(0.5)}, {"changed": 1},
    {"flags": (np.str_("blind:1"),)}, {"recovery": np.str_("idle")}, {"delta": (0, 0.0)},
])
def test_a_safety_value_that_needs_converting_takes_the_read_back_path(over):
    from navfusion.telemetry import read_back

    rec = _safety(**over)
    assert rec.stored_json() is None
    cyc = _rec(safety=rec)
    assert cyc.stored_json(EXTRA)["safety"] == read_back(rec.to_json())


def test_a_sum_that_overflows_is_only_a_false_alarm():
    """Finite values whose sum overflows take the read-back way (the runner's other branch),
    which stores what the line reads back."""
    rec = _rec(pose=(1e308, 1e308, 0.0))
    assert rec.stored_json(EXTRA) is None
    mem = TelemetryWriter(None)
    assert mem.cycle(rec.to_json(), **EXTRA) == json.loads(_line(rec, EXTRA))
