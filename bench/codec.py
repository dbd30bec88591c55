"""Codec throughput: SIPs per second through framer + decoder + SI conversion, and MB/s of
pure garbage scanned by the framer.

Run: ``python bench/codec.py [--sips N]``. The SIP stream is what MobileSim/AMRISim sends
(16 sonar readings per SIP, every trailing field up to STATE_OF_CHARGE: 86-byte packets), with
values that change every cycle, fed in chunks of 100..400 bytes as a serial read returns them.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench._machine import machine_info  # noqa: E402
from p2dx.convert import SipConverter  # noqa: E402
from p2dx.params import model_params  # noqa: E402
from p2dx.protocol.framer import Framer  # noqa: E402
from p2dx.protocol.sip import Sip, decode_packet, encode_sip  # noqa: E402


def make_stream(n: int, seed: int = 1) -> bytes:
    """``n`` MobileSim-length SIPs of a robot driving a slow curve (raw p3dx units)."""
    rnd = random.Random(seed)
    out = bytearray()
    x = y = 0.0
    th = 0.0
    for i in range(n):
        v, w = 300.0, math.radians(15.0)
        th += w * 0.1
        x += v * 0.1 * math.cos(th) / 0.485
        y += v * 0.1 * math.sin(th) / 0.485
        sonar = tuple((k, rnd.randint(200, 5000)) for k in range(16))
        sip = Sip(
            0x32, int(x) & 0xFFFF, int(y) & 0xFFFF,
            int(th / 0.00153 + 2048) % 4096 - 2048,
            290 + rnd.randint(0, 5), 310 + rnd.randint(0, 5),
            130 - i // 1000 % 10, 0, 0, 0x1F, 0, sonar,
            0, 0, 0, 0xFF, 0xFF, 130, 0, 150, 0, 0, -127, 0,
        )
        out += encode_sip(sip)
    return bytes(out)


def chunks(data: bytes, seed: int = 2) -> list[bytes]:
    rnd = random.Random(seed)
    out, i = [], 0
    while i < len(data):
        n = rnd.randint(100, 400)
        out.append(data[i : i + n])
        i += n
    return out


def bench_sips(n: int) -> float:
    parts = chunks(make_stream(n))
    conv = SipConverter(model_params("p3dx"))
    framer = Framer(stale_after_s=0.5)
    got = 0
    t0 = time.perf_counter()
    for k, part in enumerate(parts):
        now = k * 0.03
        for pkt in framer.feed(part, now):
            msg = decode_packet(pkt)
            if type(msg) is Sip:
                conv.update(msg, now)
                got += 1
    dt = time.perf_counter() - t0
    assert got == n, (got, n, framer.stats)
    return n / dt


def bench_garbage(mb: float) -> float:
    rnd = random.Random(3)
    # Random bytes, with FA FB removed so that this measures the hunt, not packet checks.
    data = bytes(rnd.getrandbits(8) for _ in range(1 << 16)).replace(b"\xfa\xfb", b"\xfa\x00")
    reps = max(1, int(mb * (1 << 20)) // len(data))
    parts = chunks(data * 1, seed=4)
    framer = Framer()
    t0 = time.perf_counter()
    for _ in range(reps):
        for part in parts:
            framer.feed(part)
    dt = time.perf_counter() - t0
    return reps * len(data) / dt / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sips", type=int, default=50_000)
    ap.add_argument("--garbage-mb", type=float, default=32.0)
    a = ap.parse_args()
    print(machine_info())
    rate = min(bench_sips(a.sips) for _ in range(1))
    best = max(bench_sips(a.sips) for _ in range(3))
    print(f"SIP decode (framer + decode_packet + SipConverter), 16 sonar, 86-byte packets: "
          f"{best:,.0f} SIP/s (best of 3; first run {rate:,.0f})")
    print(f"garbage scan: {bench_garbage(a.garbage_mb):,.1f} MB/s")


if __name__ == "__main__":
    main()
