"""SIP-to-command latency over a real pty: last SIP byte in -> first command byte out.

The bench owns the pty master and plays the robot itself: it answers the handshake, then
writes SIPs (faster than the 10 Hz firmware cycle, to collect many cycles quickly) and times
from the write of each SIP's last byte to the arrival of the first byte of the VEL that a
trivial ``on_sip`` callback sends in reply. The callback runs on the Robot's callback thread
(not the reader), so the figure includes that hand-off. Measured twice: without the dead-man,
and with it (``deadman_s=0.5``: the safety-timer thread is running too).
Run: ``python bench/latency.py [cycles]``.
"""

from __future__ import annotations

import os
import pty
import select
import statistics
import sys
import threading
import time
import tty
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._machine import machine_info  # noqa: E402
from p2dx.protocol.framer import Framer  # noqa: E402
from p2dx.protocol.packet import frame  # noqa: E402
from p2dx.protocol.sip import Sip, encode_identity, encode_sip  # noqa: E402
from p2dx.robot import Robot  # noqa: E402

VEL = 11


def fake_robot(master: int, stop: threading.Event, sip: bytes) -> None:
    """Answer SYNC0/1/2; after OPEN send a SIP every 50 ms until ``stop``."""
    fr = Framer()
    is_open = False
    while not stop.is_set():
        r, _, _ = select.select([master], [], [], 0.05)
        if is_open:
            os.write(master, sip)
        if not r:
            continue
        for p in fr.feed(os.read(master, 4096)):
            if p.type in (0, 1) and not p.payload:
                os.write(master, frame(bytes((p.type,))))
            elif p.type == 2 and not p.payload:
                os.write(master, encode_identity("bench", "Pioneer", "p2dx"))
            elif p.type == 1 and p.payload:  # OPEN int 1
                is_open = True


def run(cycles: int, deadman_s: float | None) -> list[float]:
    """One connection; returns the latencies (s) of the cycles that got a VEL back."""
    master, slave = pty.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    sip_bytes = encode_sip(Sip(0x32, 1000, 500, 0, 0, 0, 125, 0, 0, 1, 0, (), 0, 5, 0, 0, 0))
    stop = threading.Event()
    th = threading.Thread(target=fake_robot, args=(master, stop, sip_bytes), daemon=True)
    th.start()
    # CONFIG is not answered: the handshake asks for ~1 s and carries on without it.
    robot = Robot.connect(path, deadman_s=deadman_s, preamble=False, sync_timeout_s=0.5)
    stop.set()
    th.join()
    robot.enable_motors()

    def on_sip(st) -> None:
        robot.set_velocity(0.1, 0.0)

    robot.on_sip(on_sip)
    fr = Framer()
    lat: list[float] = []
    buf = b""
    # drain what was sent so far
    while select.select([master], [], [], 0.05)[0]:
        os.read(master, 4096)
    for _ in range(cycles):
        os.write(master, sip_bytes)
        t0 = time.perf_counter()
        got = False
        deadline = t0 + 0.5
        while not got and time.perf_counter() < deadline:
            r, _, _ = select.select([master], [], [], 0.05)
            if not r:
                continue
            t1 = time.perf_counter()
            buf = os.read(master, 4096)
            for p in fr.feed(buf):
                if p.type == VEL and not got:
                    lat.append(t1 - t0)
                    got = True
        # pace faster than 10 Hz but let the reader settle
        time.sleep(0.0005)
    robot.close()
    os.close(master)
    os.close(slave)
    return lat


def main(cycles: int = 5000) -> None:
    print(f"machine: {machine_info()}")
    print(f"SIP last byte -> VEL first byte over a pty, on_sip callback, {cycles} cycles each")
    for deadman_s in (None, 0.5):
        lat = run(cycles, deadman_s)
        lat_ms = sorted(x * 1000.0 for x in lat)
        n = len(lat_ms)
        p50 = statistics.median(lat_ms)
        p99 = lat_ms[min(n - 1, int(0.99 * n))]
        print(
            f"deadman_s={deadman_s}: {n}/{cycles} answered  p50 {p50:.3f} ms  "
            f"p99 {p99:.3f} ms  max {lat_ms[-1]:.3f} ms  (goal p99 < 2 ms)"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5000)
