"""The DBC layout through cantools: known frames, checksums, bad payloads, bad files."""

from __future__ import annotations

from pathlib import Path

import pytest

from p2dx.can_range import (
    HeartbeatFrame,
    RangeFrame,
    RangeLayout,
    Status,
    crc8_j1850,
    default_dbc_path,
    error_classes,
)


@pytest.fixture(scope="module")
def layout() -> RangeLayout:
    return RangeLayout()


def test_the_shipped_layout_has_eight_sensors_and_a_canopen_style_heartbeat(layout):
    assert layout.sensors == tuple(range(8))
    assert [layout.range_id(n) for n in (0, 7)] == [0x510, 0x517]
    assert layout.heartbeat_id == 0x710


def test_crc8_is_sae_j1850():
    assert crc8_j1850(b"123456789") == 0x4B  # the published check value


def test_a_known_range_frame_decodes_to_its_values(layout):
    # sensor 3: 1234 mm (0x04D2), 800 kcps (0x0320), valid, counter 7, little-endian
    head = bytes([0xD2, 0x04, 0x20, 0x03, 0x00, 0x07, 0x00])
    f = layout.decode(0x513, head + bytes([crc8_j1850(head)]))
    assert f == RangeFrame(3, 1234, 800, Status.VALID, 7, True)


def test_encoding_gives_the_same_bytes_the_decoder_reads(layout):
    cid, data = layout.encode_range(3, 1234, 800, Status.VALID, 7)
    assert cid == 0x513
    assert data[:7] == bytes([0xD2, 0x04, 0x20, 0x03, 0x00, 0x07, 0x00])
    assert data[7] == crc8_j1850(data[:7])


def test_a_known_heartbeat_decodes(layout):
    head = bytes([5, 0b101, 9])
    f = layout.decode(0x710, head + bytes([crc8_j1850(head)]))
    assert f == HeartbeatFrame(5, 0b101, 9, True)
    assert f.alive(0)
    assert not f.alive(1)
    assert f.alive(2)


def test_a_flipped_bit_fails_the_checksum(layout):
    _, data = layout.encode_range(0, 500, 100, Status.VALID, 1)
    bad = bytes([data[0] ^ 0x10]) + data[1:]
    f = layout.decode(0x510, bad)
    assert isinstance(f, RangeFrame)
    assert not f.checksum_ok


def test_a_short_payload_is_an_error_and_a_foreign_id_is_none(layout):
    with pytest.raises(ValueError, match="RANGE_S0"):
        layout.decode(0x510, b"\x01\x02")
    assert layout.decode(0x123, bytes(8)) is None


def test_values_beyond_a_signal_saturate_instead_of_wrapping(layout):
    _, data = layout.encode_range(0, 70000, 10, Status.VALID, 300)
    f = layout.decode(0x510, data)
    assert f.range_mm == 65535
    assert f.counter == 300 % 256


def test_error_frame_classes_are_named():
    assert error_classes(0x040 | 0x008) == ("protocol", "bus_off")
    assert error_classes(0) == ()


def test_a_dbc_without_a_heartbeat_is_refused_naming_the_file(tmp_path: Path):
    text = default_dbc_path().read_text()
    cut = text[: text.index("BO_ 1808 HEARTBEAT")] + "\n"
    cut = "\n".join(ln for ln in cut.splitlines() if "1808" not in ln) + "\n"
    p = tmp_path / "no_hb.dbc"
    p.write_text(cut)
    with pytest.raises(ValueError, match=r"no_hb\.dbc: no HEARTBEAT"):
        RangeLayout(p)
