"""p2dx.decode_stream, the library behind ``navfusion decode``, used directly."""

from __future__ import annotations

import json
import math

import pytest

from p2dx.capture import EVENT, HOST_TO_ROBOT, ROBOT_TO_HOST, CaptureRecord, read_capture
from p2dx.decode_stream import (
    C2R,
    R2C,
    LinkDecoder,
    StreamDecoder,
    decode_bytes,
    decode_records,
    parse_hex,
)
from tests.protocol.proto_helpers import CAPTURES, SIP_A, SIP_B, SYNC2_MOBILESIM_P2DE, h

VEL2 = h("FA FB 06 20 1B F6 09 16 24")  # VEL2 -10 / +10 (ARIA form)


def test_decode_bytes_sip_a_raw_and_si_fields():
    pkt, counters = decode_bytes(SIP_A)
    assert (pkt["record"], pkt["dir"], pkt["offset"], pkt["name"], pkt["model"]) == (
        "packet", "r2c", 0, "SIP", "p2dx")
    assert "t" not in pkt
    assert "problem" not in pkt
    assert pkt["raw"]["sonar"] == [[0, 1000], [7, 5000]]
    si = pkt["si"]
    assert (si["x"], si["y"], si["battery"], si["left_vel"]) == (0.84, 0.42, 12.5, 0.1)
    assert si["sonar"][:2] == [0.268, None]
    assert si["sonar_new"] == [0, 7]
    assert counters["record"] == "counters"
    assert (counters["packets"], counters["bytes_in"]) == (1, len(SIP_A))
    json.dumps([pkt, counters])  # JSON-ready


def test_same_dicts_whatever_the_chunking():
    stream = b"junk" + SYNC2_MOBILESIM_P2DE + SIP_A + b"\xfa" + SIP_B
    whole = decode_bytes(stream)
    for step in (1, 3, 7):
        d = StreamDecoder(R2C)
        got = []
        for i in range(0, len(stream), step):
            got += d.feed(stream[i : i + step])
        assert got + d.finish() == whole


def test_model_comes_from_the_sync2_reply_unless_given():
    auto = [x for x in decode_bytes(SYNC2_MOBILESIM_P2DE + SIP_A) if x.get("name") == "SIP"]
    forced = [x for x in decode_bytes(SYNC2_MOBILESIM_P2DE + SIP_A, model="p3dx")
              if x.get("name") == "SIP"]
    assert (auto[0]["model"], forced[0]["model"]) == ("p2de", "p3dx")
    assert auto[0]["si"]["x"] != forced[0]["si"]["x"]  # different distance factors


def test_link_shares_the_robot_model_with_the_command_stream():
    link = LinkDecoder()
    (vel2,) = link.feed(C2R, VEL2)
    p2dx_left = vel2["si"]["left_vel"]
    link.feed(R2C, SYNC2_MOBILESIM_P2DE)
    assert link.identity is not None
    assert link.identity.subclass == "p2de"
    (vel2,) = link.feed(C2R, VEL2)
    assert link.params().name == "p2de"
    assert vel2["si"]["left_vel"] == pytest.approx(-10 * link.params().vel2_divisor / 1000)
    assert p2dx_left == pytest.approx(-10 * LinkDecoder("p2dx").params().vel2_divisor / 1000)


def test_records_events_times_and_counters_order():
    recs = [
        CaptureRecord(0.5, HOST_TO_ROBOT, h("FA FB 03 00 00 00")),
        CaptureRecord(0.6, ROBOT_TO_HOST, SIP_A[:10]),
        CaptureRecord(0.7, EVENT, b'{"kind": "baud", "baud": 9600}'),
        CaptureRecord(0.8, EVENT, b"\xff"),
        CaptureRecord(0.9, ROBOT_TO_HOST, SIP_A[10:]),
        CaptureRecord(math.nan, ROBOT_TO_HOST, SIP_B),
    ]
    out = list(decode_records(recs))
    assert [(x["record"], x.get("name")) for x in out] == [
        ("packet", "SYNC0"), ("event", None), ("event", None), ("packet", "SIP"),
        ("packet", "SIP"), ("counters", None), ("counters", None)]
    assert out[1]["event"] == {"kind": "baud", "baud": 9600}
    assert out[2]["event"] == {"hex": "ff"}
    assert (out[0]["t"], out[3]["t"]) == (0.5, 0.9)
    assert "t" not in out[4]  # NaN = untimed
    assert [x["dir"] for x in out[-2:]] == ["r2c", "c2r"]


def test_command_stream_names_the_handshake_and_keeps_problems():
    d = StreamDecoder(C2R)
    stream = h("FA FB 03 00 00 00 FA FB 03 01 00 01 FA FB 03 02 00 02 FA FB 03 01 00 01")
    assert [x["name"] for x in d.feed(stream)] == ["SYNC0", "SYNC1", "SYNC2", "OPEN"]


def test_real_capture_through_the_library_agrees_with_aria():
    _, recs = read_capture(str(CAPTURES / "aria-amrisim-p3dx.jsonl"))
    out = list(decode_records(recs))
    sips = [x for x in out if x.get("name") == "SIP"]
    probe = [json.loads(x) for x in (CAPTURES / "aria-amrisim-p3dx.probe.jsonl").open()]
    checked = 0
    for pr in (p for p in probe if p["type"] == "sip"):
        si = sips[pr["sip"] - 1]["si"]
        assert si["x"] * 1000 == pytest.approx(pr["x"], abs=0.051)
        assert si["theta_deg"] == pytest.approx(pr["th"], abs=0.0051)
        assert [round(r * 1000) for r in si["sonar"]] == pr["sonar"]
        checked += 1
    assert checked > 10
    assert {x["dir"]: x["checksum_errors"] for x in out if x["record"] == "counters"} == {
        "r2c": 0, "c2r": 0}


def test_parse_hex_and_bad_arguments():
    assert parse_hex("FA FB 0x03, 00:00 00") == h("FA FB 03 00 00 00")
    with pytest.raises(ValueError, match="character 'G'"):
        parse_hex("FA FG")
    with pytest.raises(ValueError, match="odd number"):
        parse_hex("FA F")
    with pytest.raises(ValueError, match="direction"):
        StreamDecoder("up")
    with pytest.raises(ValueError, match="direction code"):
        LinkDecoder().record(CaptureRecord(0.0, 9, b""))
