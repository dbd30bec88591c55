"""Streaming framer: garbage, chunking, recovery after bad checksums, stale partials, counters."""

from __future__ import annotations

from p2dx.protocol import Framer
from p2dx.protocol.checksum import checksum
from tests.protocol.proto_helpers import SIP_A, SIP_B, h

VEL = h("FA FB 06 0B 3B 2C 01 37 3C")
PULSE = h("FA FB 03 00 00 00")


def feed_all(f: Framer, data: bytes, step: int | None = None, now=None):
    out = []
    step = step or len(data) or 1
    for i in range(0, len(data), step):
        out += f.feed(data[i : i + step], now)
    return out


def accounted(f: Framer, pkts) -> bool:
    s = f.stats
    return s.bytes_in == sum(len(p.to_bytes()) for p in pkts) + s.garbage_bytes + f.pending


def test_garbage_before_between_and_after():
    junk1, junk2, junk3 = b"\x00\x01hello\xfa", b"\xfb\xfa\xfa\x00", b"\xfa"
    stream = junk1 + SIP_A + junk2 + VEL + junk3
    f = Framer()
    pkts = f.feed(stream)
    assert [p.to_bytes() for p in pkts] == [SIP_A, VEL]
    assert pkts[0].offset == len(junk1)
    assert pkts[1].offset == len(junk1) + len(SIP_A) + len(junk2)
    assert f.pending == 1  # the trailing FA may start a header
    assert f.stats.garbage_bytes == len(junk1) + len(junk2)
    assert accounted(f, pkts)
    assert f.finish() == []
    assert f.pending == 0
    assert f.stats.garbage_bytes == len(junk1) + len(junk2) + len(junk3)
    assert f.stats.partials_at_end == 1


def test_every_split_position_and_byte_by_byte():
    stream = b"\x13\x37" + SIP_A + VEL + SIP_B + PULSE
    want = [SIP_A, VEL, SIP_B, PULSE]
    for cut in range(len(stream) + 1):
        f = Framer()
        pkts = f.feed(stream[:cut]) + f.feed(stream[cut:])
        assert [p.to_bytes() for p in pkts] == want, cut
        assert [p.offset for p in pkts] == [2, 2 + 36, 2 + 36 + 9, 2 + 36 + 9 + 37]
    f = Framer()
    pkts = feed_all(f, stream, step=1)
    assert [p.to_bytes() for p in pkts] == want
    assert accounted(f, pkts)


def test_bad_checksum_rescan_recovers_a_packet_hidden_in_a_corrupt_candidate():
    # A corrupt header whose count (0x0C) swallows the real VEL packet that follows it.
    corrupt = h("FA FB 0B 99 99")  # count 11: the 14-byte candidate ends where VEL ends
    stream = corrupt + VEL + PULSE
    f = Framer()
    pkts = f.feed(stream)
    assert [p.to_bytes() for p in pkts] == [VEL, PULSE]
    assert f.stats.checksum_errors == 1
    assert f.stats.garbage_bytes == len(corrupt)
    assert accounted(f, pkts)
    # ARIA (§1.7) discards the whole 14-byte candidate and restarts after it: VEL is lost.
    assert aria_receive(stream) == [PULSE]


def aria_receive(stream: bytes) -> list[bytes]:
    """ArRobotPacketReceiver's rule: a bad candidate is skipped whole (no rescan inside)."""
    out, i = [], 0
    while True:
        i = stream.find(b"\xfa\xfb", i)
        if i < 0 or i + 3 > len(stream):
            return out
        n = stream[i + 2]
        cand = stream[i : i + 3 + n]
        if len(cand) < 3 + n:
            return out
        if n >= 3 and checksum(cand[3:-2]) == (cand[-2] << 8 | cand[-1]):
            out.append(cand)
        i += 3 + n


def test_bad_count_is_counted_and_rescanned():
    stream = h("FA FB 02") + h("FA FB 00") + VEL
    f = Framer()
    pkts = f.feed(stream)
    assert [p.to_bytes() for p in pkts] == [VEL]
    assert f.stats.bad_counts == 2
    assert f.stats.garbage_bytes == 6
    # the count bytes (02, 00) are rescanned as garbage: they cannot start a header
    assert accounted(f, pkts)


def test_count_byte_that_is_a_header_start():
    # corrupt candidate FA FB FA (count 250) whose count byte begins a real packet: the rest
    # arrives, the candidate can never complete, and the deadline drops its 2 header bytes.
    f = Framer(stale_after_s=0.5)
    assert f.feed(b"\xfa\xfb", now=0.0) == []
    assert f.feed(VEL, now=0.1) == []  # FA FB [FA FB 06 ...]: waiting for 250 bytes
    pkts = f.expire(now=1.0)
    assert [p.to_bytes() for p in pkts] == [VEL]
    assert f.stats.stale_partials == 1
    assert f.stats.garbage_bytes == 2


def test_stale_partial_dropped_after_deadline_not_before():
    f = Framer(stale_after_s=0.2)
    assert f.feed(SIP_A[:10], now=0.0) == []
    assert f.feed(b"", now=0.15) == []
    assert f.pending == 10
    assert f.stats.stale_partials == 0
    pkts = f.feed(VEL, now=0.5)  # too late: the SIP head is dropped, VEL still found
    assert [p.to_bytes() for p in pkts] == [VEL]
    assert f.stats.stale_partials == 1
    assert f.stats.garbage_bytes == 10
    assert accounted(f, pkts)
    assert pkts[0].t == 0.5


def test_packet_completed_in_time_is_kept():
    f = Framer(stale_after_s=0.2)
    f.feed(SIP_A[:20], now=0.0)
    pkts = f.feed(SIP_A[20:], now=0.1)
    assert [p.to_bytes() for p in pkts] == [SIP_A]
    assert pkts[0].t == 0.1


def test_finish_rescans_an_unfinished_candidate():
    f = Framer()
    assert f.feed(h("FA FB 40 01") + VEL) == []  # count 64 swallows VEL, stream ends
    pkts = f.finish()
    assert [p.to_bytes() for p in pkts] == [VEL]
    assert f.stats.partials_at_end == 1
    assert f.pending == 0
    assert accounted(f, pkts)


def test_counters_for_every_drop_kind():
    f = Framer(stale_after_s=0.1)
    bad_sum = bytearray(VEL)
    bad_sum[-1] ^= 1
    f.feed(b"junk" + bytes(bad_sum) + h("FA FB 01") + PULSE, now=0.0)
    f.feed(SIP_A[:5], now=0.0)
    f.feed(b"", now=1.0)
    f.feed(SIP_B[:7], now=1.0)
    f.finish()
    d = f.stats.as_dict()
    assert d["packets"] == 1
    assert d["checksum_errors"] == 1
    assert d["bad_counts"] == 1
    assert d["stale_partials"] == 1
    assert d["partials_at_end"] == 1
    assert d["bytes_in"] == d["garbage_bytes"] + len(PULSE)


def test_never_raises_on_odd_input_types():
    f = Framer(stale_after_s=0.0)
    for chunk in (b"", bytearray(b"\xfa"), memoryview(b"\xfb\x03\x00\x00\x00"), b"\xfa" * 300):
        f.feed(chunk, now=0.0)
    assert f.stats.packets == 1
