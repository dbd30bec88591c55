"""The .p2w wire-capture format (docs/wire-capture.md) and the JSON-lines reader."""

from __future__ import annotations

import json

import pytest

from p2dx.capture import (
    CaptureError,
    CaptureRecord,
    CaptureWriter,
    ReadReport,
    read_capture,
    read_capture_bytes,
    read_jsonl_capture,
)


def write_sample(path):
    with CaptureWriter(path, {"port": "/dev/ttyUSB0", "baud": 9600, "model": "p2dx"}) as w:
        w.write(1, b"\xfa\xfb\x03\x00\x00\x00", 0.0)
        w.write("r2c", b"\xfa\xfb\x03\x00\x00\x00", 0.03)
        w.event(0.5, kind="baud", baud=38400)
        w.write(2, b"", 0.6)
    return path


def test_round_trip_and_layout(tmp_path):
    p = write_sample(tmp_path / "run.p2w")
    raw = p.read_bytes()
    first, second, rest = raw.split(b"\n", 2)
    assert first == b"P2W 1"
    hdr = json.loads(second)
    assert hdr["version"] == 1
    assert hdr["port"] == "/dev/ttyUSB0"
    assert "created" in hdr
    assert rest[:13] == bytes(8) + b"\x01" + (6).to_bytes(4, "little")  # t 0.0, c2r, len 6
    header, recs = read_capture(p)
    assert header == hdr
    assert list(recs) == [
        CaptureRecord(0.0, 1, b"\xfa\xfb\x03\x00\x00\x00"),
        CaptureRecord(0.03, 2, b"\xfa\xfb\x03\x00\x00\x00"),
        CaptureRecord(0.5, 3, b'{"baud": 38400, "kind": "baud"}'),
        CaptureRecord(0.6, 2, b""),
    ]


def test_each_record_is_flushed(tmp_path):
    p = tmp_path / "live.p2w"
    w = CaptureWriter(p, {})
    w.write(2, b"abc", 1.0)
    _, recs = read_capture(p)  # while the writer is still open
    assert [r.data for r in recs] == [b"abc"]
    w.close()
    with pytest.raises(ValueError, match="closed"):
        w.write(2, b"x", 2.0)


def test_truncated_record_raises_with_offset_or_stops(tmp_path):
    p = write_sample(tmp_path / "cut.p2w")
    data = p.read_bytes()
    p.write_bytes(data[:-3 - 13])  # cut inside the 3rd record's data... and the 4th is gone
    _, recs = read_capture(p)
    with pytest.raises(CaptureError, match=r"cut\.p2w: byte \d+: truncated record"):
        list(recs)
    rep = ReadReport()
    _, recs = read_capture(p, stop_at_truncation=True, report=rep)
    assert [r.direction for r in recs] == [1, 2]
    assert rep.records == 2
    assert rep.truncated_at is not None
    assert "truncated" in rep.problem


def test_corrupt_header_and_record(tmp_path):
    p = tmp_path / "bad.p2w"
    p.write_bytes(b"P2W 9\n{}\n")
    with pytest.raises(CaptureError, match="byte 0: P2W version 9"):
        read_capture(p)
    p.write_bytes(b"P2W 1\nnot json\n")
    with pytest.raises(CaptureError, match="byte 6: header line is not JSON"):
        read_capture(p)
    p.write_bytes(b"P2W 1\n{}\n" + bytes(8) + b"\x07" + bytes(4))
    with pytest.raises(CaptureError, match="byte 9: corrupt record"):
        list(read_capture(p)[1])
    p.write_bytes(b"hello")
    with pytest.raises(CaptureError, match="neither"):
        read_capture(p)


def test_jsonl_reader_and_errors(tmp_path):
    p = tmp_path / "cap.txt"  # detected by content, not extension
    p.write_text('{"t": 0.1, "dir": "c2r", "hex": "fafb03000000"}\n\n'
                 '{"t": 0.2, "dir": "r2c", "hex": "FA"}\n')
    header, recs = read_capture(p)
    assert header == {"format": "jsonl"}
    assert list(recs) == [CaptureRecord(0.1, 1, bytes.fromhex("fafb03000000")),
                          CaptureRecord(0.2, 2, b"\xfa")]
    for bad, msg in [('{"t": 1, "dir": "up", "hex": ""}', "dir"),
                     ('{"t": "x", "dir": "c2r", "hex": ""}', "'t'"),
                     ('{"t": 1, "dir": "c2r", "hex": "zz"}', "hex"),
                     ("{oops", "not JSON")]:
        p.write_text('{"t": 0, "dir": "c2r", "hex": ""}\n' + bad + "\n")
        with pytest.raises(CaptureError, match=rf"cap\.txt:2: .*{msg}"):
            list(read_jsonl_capture(p)[1])
    rep = ReadReport()
    _, recs = read_capture_bytes(b'{"t": 0, "dir": "c2r", "hex": "00"}\n{"t": 1, "di',
                                 stop_at_truncation=True, report=rep)
    assert len(list(recs)) == 1
    assert rep.truncated_at == 2
