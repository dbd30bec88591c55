"""Codec throughput: SIPs per second through framer + decoder + SI conversion, and MB/s of
pure garbage scanned by the framer.

Run: ``python bench/codec.py [--sips N] [--runs R] [--compare DIR]``. The SIP stream is what
MobileSim/AMRISim sends (16 sonar readings per SIP, every trailing field up to
STATE_OF_CHARGE: 86-byte packets), with values that change every cycle, fed in chunks of
100..400 bytes as a serial read returns them. One process, one thread: one core.

Each figure is measured ``--runs`` times; the best and the median are printed, as wall time
and as CPU time of this process (the CPU figure is what to compare on a busy machine).
``--compare DIR`` runs the same measurement on another source tree (e.g. an older revision
unpacked with ``git archive REV | tar -x -C DIR``) in a subprocess and prints both side by
side, alternating the two so that load changes hit both alike.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import statistics
import struct
import subprocess
import sys
import time
from collections.abc import Callable

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _setup_path(root: str) -> None:
    sys.path.insert(0, root)


_HEAD = struct.Struct("<HHhhhBHhHBB")


def make_stream(n: int, frame: Callable[[bytes], bytes], seed: int = 1) -> bytes:
    """``n`` MobileSim-length SIPs of a robot driving a slow curve (raw p3dx units)."""
    rnd = random.Random(seed)
    out = bytearray()
    x = y = 0.0
    th = 0.0
    tail = struct.pack("<5BHBhHhbb", 0, 0, 0, 0xFF, 0xFF, 130, 0, 150, 0, 0, -127, 0)
    for i in range(n):
        v, w = 300.0, math.radians(15.0)
        th += w * 0.1
        x += v * 0.1 * math.cos(th) / 0.485
        y += v * 0.1 * math.sin(th) / 0.485
        head = _HEAD.pack(
            int(x) & 0xFFFF, int(y) & 0xFFFF, int(th / 0.00153 + 2048) % 4096 - 2048,
            290 + rnd.randint(0, 5), 310 + rnd.randint(0, 5), 130 - i // 1000 % 10,
            0, 0, 0x1F, 0, 16,
        )
        sonar = b"".join(struct.pack("<BH", k, rnd.randint(200, 5000)) for k in range(16))
        out += frame(b"\x32" + head + sonar + tail)
    return bytes(out)


def chunks(data: bytes, seed: int = 2) -> list[bytes]:
    rnd = random.Random(seed)
    out, i = [], 0
    while i < len(data):
        n = rnd.randint(100, 400)
        out.append(data[i : i + n])
        i += n
    return out


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def measure(n_sips: int, garbage_mb: float, runs: int) -> dict[str, list[float]]:
    """Per run: wall and CPU seconds for the SIP stream and for the garbage (lists)."""
    from p2dx.convert import SipConverter
    from p2dx.params import model_params
    from p2dx.protocol.framer import Framer
    from p2dx.protocol.packet import frame
    from p2dx.protocol.sip import Sip, decode_packet

    parts = chunks(make_stream(n_sips, frame))
    params = model_params("p3dx")

    def sips() -> None:
        conv = SipConverter(params)
        framer = Framer(stale_after_s=0.5)
        got = 0
        for k, part in enumerate(parts):
            now = k * 0.03
            for pkt in framer.feed(part, now):
                msg = decode_packet(pkt)
                if type(msg) is Sip:
                    conv.update(msg, now)
                    got += 1
        assert got == n_sips, (got, n_sips, framer.stats)

    rnd = random.Random(3)
    # Random bytes, with FA FB removed so that this measures the hunt, not packet checks.
    block = bytes(rnd.getrandbits(8) for _ in range(1 << 16)).replace(b"\xfa\xfb", b"\xfa\x00")
    reps = max(1, int(garbage_mb * (1 << 20)) // len(block))
    gparts = chunks(block, seed=4)

    def garbage() -> None:  # serial-read sized chunks: per-call overhead dominates
        framer = Framer()
        for _ in range(reps):
            for part in gparts:
                framer.feed(part)

    def garbage_64k() -> None:  # file-read sized chunks: the header hunt itself
        framer = Framer()
        for _ in range(reps):
            framer.feed(block)

    res: dict[str, list[float]] = {
        f"{k}_{c}": [] for k in ("sip", "mb", "mb64") for c in ("wall", "cpu")
    }
    sips()  # warm-up (struct caches, allocator)
    for _ in range(runs):
        w, c = _timed(sips)
        res["sip_wall"].append(w)
        res["sip_cpu"].append(c)
        w, c = _timed(garbage)
        res["mb_wall"].append(w)
        res["mb_cpu"].append(c)
        w, c = _timed(garbage_64k)
        res["mb64_wall"].append(w)
        res["mb64_cpu"].append(c)
    res["n_sips"] = [float(n_sips)]
    res["mb"] = [reps * len(block) / 1e6]
    return res


def _summary(res: dict[str, list[float]]) -> list[str]:
    n, mb = res["n_sips"][0], res["mb"][0]
    out = []
    for clock in ("cpu", "wall"):
        best = min(res[f"sip_{clock}"])
        med = statistics.median(res[f"sip_{clock}"])
        out.append(
            f"  SIP {clock:4s}: best {n / best:9,.0f} SIP/s ({best / n * 1e6:5.2f} µs/SIP), "
            f"median {n / med:9,.0f} SIP/s ({med / n * 1e6:5.2f} µs/SIP)"
        )
    for key, what in (("mb", "100..400 B chunks"), ("mb64", "64 KiB chunks")):
        for clock in ("cpu", "wall"):
            if f"{key}_{clock}" not in res:  # a --compare tree measured before mb64 existed
                continue
            best = min(res[f"{key}_{clock}"])
            med = statistics.median(res[f"{key}_{clock}"])
            out.append(
                f"  garbage, {what}, {clock:4s}: best {mb / best:7,.1f} MB/s, "
                f"median {mb / med:7,.1f} MB/s"
            )
    return out


def _run_tree(root: str, a: argparse.Namespace) -> dict[str, list[float]]:
    cmd = [sys.executable, os.path.abspath(__file__), "--root", root, "--json",
           "--sips", str(a.sips), "--garbage-mb", str(a.garbage_mb), "--runs", "1"]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sips", type=int, default=50_000)
    ap.add_argument("--garbage-mb", type=float, default=32.0)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--compare", metavar="DIR", help="also measure the source tree in DIR")
    ap.add_argument("--root", default=ROOT, help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.json:
        _setup_path(a.root)
        print(json.dumps(measure(a.sips, a.garbage_mb, a.runs)))
        return
    _setup_path(ROOT)
    from bench._machine import machine_info

    print(machine_info())
    print(f"framer + decode_packet + SipConverter, {a.sips:,} SIPs of 86 bytes (16 sonar), "
          f"chunks of 100..400 bytes; garbage {a.garbage_mb:g} MB; {a.runs} runs")
    if not a.compare:
        for line in _summary(measure(a.sips, a.garbage_mb, a.runs)):
            print(line)
        return
    trees = {"this tree": ROOT, f"compare {a.compare}": os.path.abspath(a.compare)}
    res: dict[str, dict[str, list[float]]] = {}
    for _ in range(a.runs):  # alternate the trees, one run each per round
        for name, root in trees.items():
            r = _run_tree(root, a)
            acc = res.setdefault(name, {k: [] for k in r})
            for k, v in r.items():
                acc[k] = v if k in ("n_sips", "mb") else acc[k] + v
    for name in trees:
        print(name)
        for line in _summary(res[name]):
            print(line)
    ratio = min(res[f"compare {a.compare}"]["sip_cpu"]) / min(res["this tree"]["sip_cpu"])
    print(f"SIP throughput, this tree / compared (best CPU): {ratio:.2f}x")


if __name__ == "__main__":
    main()
