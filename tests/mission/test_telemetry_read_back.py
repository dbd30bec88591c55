"""A kept record is what its log line reads back as (navfusion.telemetry.read_back equals
json.loads of the line, type for type), with or without a file, for real cycle records and
for the awkward values: tuples, named tuples, numpy scalars, non-finite floats, int, float,
bool and None keys, str and int subclasses."""

from __future__ import annotations

import enum
import json
import math
from collections import namedtuple

import numpy as np
import pytest

from navfusion.telemetry import TelemetryWriter, dumps, read_back

Pt = namedtuple("Pt", "x y")


class Mode(enum.IntEnum):
    FAST = 3


class Name(str):
    pass


AWKWARD = [
    {"type": "cycle", "t": 0.1, "pose": (1.0, -0.0, 3), "p": Pt(0.5, 2), "ok": True},
    {"type": "cycle", "x": math.inf, "y": [1.0, math.nan], "z": "s"},  # the _clean path
    {"type": "cycle", "a": np.float64(0.25), "b": [np.float64(1.5)]},  # float subclasses
    {"type": "cycle", "n": np.int64(7), "m": np.bool_(True)},  # not JSON: the _clean path
    {"type": "event", 7: "seven", 2.5: "x", True: "t", None: "n", "k": {False: [()]}},
    {"type": "event", "mode": Mode.FAST, Name("key"): Name("value"), "big": 10**30},
    {"type": "summary", "nested": [[1, [2.0, (3, {"d": None})]], []], "e": ""},
]


def _same(a, b) -> bool:
    return repr(a) == repr(b)  # repr tells 1 from 1.0 and a list from a tuple


@pytest.mark.parametrize("rec", AWKWARD)
def test_read_back_is_the_line_read_back(rec):
    assert _same(read_back(rec), json.loads(dumps(rec)))


def test_a_kept_record_is_the_same_with_or_without_a_file(tmp_path):
    with_file, memory = TelemetryWriter(tmp_path / "a.jsonl"), TelemetryWriter(None)
    for rec in AWKWARD:
        a, b = with_file.write(rec), memory.write(rec)
        assert _same(a, b)
        assert _same(a, json.loads(dumps(rec)))
    with_file.close()
    lines = (tmp_path / "a.jsonl").read_text().splitlines()
    assert [json.loads(x) for x in lines] == with_file.records == memory.records


def test_what_the_encoder_refuses_is_refused():
    with pytest.raises(TypeError):
        read_back({"type": "cycle", "o": object()})
    odd_key = {"type": "cycle", (1, 2): 3}  # the encoder refuses it; dumps writes str(key)
    assert read_back(odd_key) == json.loads(dumps(odd_key)) == {"type": "cycle", "(1, 2)": 3}


def test_real_cycle_records_read_back_the_same(tmp_path):
    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate

    m = load_mission("navfusion/data/missions/paper.yaml", seed=1)
    res = simulate(m)
    recs = res.records
    assert len(recs) > 100
    # the records the writer kept are the lines' JSON; writing them again reads back the same
    for r in recs:
        assert _same(read_back(r), json.loads(dumps(r)))


WALL_CLOCK = {"compute_s", "overrun", "overruns", "wall_s"}
HEADER_DIFFERS = {"overrides", "mission_data", "wall_time"}


def _strip(v):
    if isinstance(v, dict):
        return {k: _strip(x) for k, x in v.items() if k not in WALL_CLOCK}
    if isinstance(v, list):
        return [_strip(x) for x in v]
    return v


def test_a_run_kept_in_memory_has_the_records_its_log_file_holds(tmp_path):
    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate
    from navfusion.telemetry import read_log

    log = tmp_path / "run.jsonl"
    on_file = simulate(load_mission("navfusion/data/missions/paper.yaml", seed=2, log=str(log)))
    assert on_file.log_path == str(log)
    kept: list = []
    memory = simulate(load_mission("navfusion/data/missions/paper.yaml", seed=2), kept=kept)
    assert memory.records is kept
    file_recs = read_log(log).records
    assert len(file_recs) == len(kept) > 100
    for a, b in zip(file_recs, kept, strict=True):
        if a["type"] == "header":  # the log's path (an override) and the start time differ
            a, b = ({k: v for k, v in r.items() if k not in HEADER_DIFFERS} for r in (a, b))
        assert repr(_strip(a)) == repr(_strip(b))
