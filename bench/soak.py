"""Soak: the fused loop driving the mock over a real pty for a long time, faults at random times.

The mock (:class:`firmware_mock.PtyEndpoint`, real time) runs in a thread of this process; the
unmodified :class:`p2dx.robot.Robot` opens the pty like any serial port (reader thread, dead-man
timer, reconnection) and :class:`navfusion.loop.FusedLoop` steers it between two goals 3 m
apart, one per SIP, for ``--minutes`` (60 by default: an hour). At random times (one every
``--fault-every`` s on average) the mock's fault hook injects a stall of 0.3 to 3 s (nothing
either way; above 2 s the link is lost and the client reconnects) or a burst of 1 % byte
corruption both ways for 5 s.

Printed (and with ``--doc`` written into docs/reliability.md): the machine; the process's RSS at
the start (after a 30 s warm-up), at the end, its maximum and its slope (MB/h, least squares);
client and mock counters side by side (SIPs sent by the mock = SIPs the client decoded + SIPs
the faults destroyed + SIPs the handshakes consumed on reconnects, which must be few), commands,
checksum errors, reconnects, dead-man stops, faults injected. It fails (exit 1) if the RSS slope
is more than 5 MB/h or a counter is inconsistent.

Run: ``python bench/soak.py [--minutes 60] [--seed 1] [--doc]``.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._machine import machine_info  # noqa: E402
from firmware_mock import Faults, MockRobot, PtyEndpoint  # noqa: E402
from navfusion.loop import build_loop  # noqa: E402
from navfusion.mission_loader import load_mission  # noqa: E402
from navfusion.runner import to_world  # noqa: E402
from p2dx.errors import LinkLost, P2dxError  # noqa: E402
from p2dx.protocol.sip import SIP_TYPES  # noqa: E402
from p2dx.robot import Robot  # noqa: E402

DOC = Path(__file__).resolve().parent.parent / "docs" / "reliability.md"
BEGIN = "<!-- soak:begin (python bench/soak.py) -->"
END = "<!-- soak:end -->"
RSS_SLOPE_LIMIT_MB_H = 5.0


def rss_mb() -> float:
    """Resident set size of this process (MB), from /proc."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


class FaultPlan:
    """The fault hook: stalls and corruption bursts at random times, every hit counted.

    Runs on the mock's thread (``hook(direction, t, data)``, firmware time); the main thread
    only adds windows (a list append)."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.windows: list[tuple[str, float, float]] = []  # (kind, start, end) firmware s
        self.sips_dropped = 0
        self.sips_corrupted = 0
        self.chunks_dropped = 0
        self.bytes_flipped = 0
        self.stalls = 0
        self.long_stalls = 0
        self.bursts = 0

    def add_random(self, now: float) -> str:
        if self.rng.random() < 0.6:
            d = self.rng.uniform(0.3, 3.0)
            self.windows.append(("stall", now, now + d))
            self.stalls += 1
            self.long_stalls += d > 2.0
            return f"stall {d:.1f} s"
        self.windows.append(("noise", now, now + 5.0))
        self.bursts += 1
        return "1 % corruption for 5 s"

    def __call__(self, direction: str, t: float, data: bytes) -> bytes | None:
        kind = None
        for k, a, b in self.windows[-4:]:
            if a <= t < b:
                kind = k
        is_sip = direction == "r2c" and len(data) > 3 and data[3] in SIP_TYPES
        if kind == "stall":
            if is_sip:
                self.sips_dropped += 1
            elif direction == "c2r":
                self.chunks_dropped += 1
            return None
        if kind == "noise":
            b = bytearray(data)
            hit = False
            for i in range(len(b)):
                if self.rng.random() < 0.01:
                    b[i] ^= 1 << self.rng.randrange(8)
                    self.bytes_flipped += 1
                    hit = True
            if hit and is_sip:
                self.sips_corrupted += 1
            return bytes(b)
        return data


def soak(minutes: float, seed: int, fault_every_s: float) -> tuple[dict, bool]:
    """Run the soak; return (figures, ok)."""
    plan = FaultPlan(seed)
    mock = MockRobot("empty", profile="p2os", seed=seed, faults=Faults(hook=plan))
    ep = PtyEndpoint(mock)
    stop = threading.Event()
    server = threading.Thread(target=ep.serve, args=(stop,), name="soak-mock", daemon=True)
    server.start()
    mission = load_mission("paper")
    goals = ((3.0, 0.0), (0.0, 0.0))
    rng = random.Random(seed + 1)
    rss: list[tuple[float, float]] = []
    cycles = goals_reached = relinks = 0
    t_start = time.monotonic()
    t_end = t_start + minutes * 60.0
    next_fault = t_start + 30.0 + rng.expovariate(1.0 / fault_every_s)
    next_rss = t_start + 30.0
    robot = Robot.connect(ep.path, handle_sigterm=False, reconnect_attempts=None)
    try:
        loop = build_loop(mission.fusion, robot.params, goals[0], 0.2, baud=9600)
        g = 0
        x0 = y0 = th0 = 0.0
        last = None
        robot.enable_motors()
        while time.monotonic() < t_end:
            now = time.monotonic()
            if now >= next_fault:
                plan.add_random(mock.now)
                next_fault = now + rng.expovariate(1.0 / fault_every_s)
            if now >= next_rss:
                rss.append((now - t_start, rss_mb()))
                next_rss = now + 30.0
            try:
                raw = robot.wait_sip(1.0)
            except TimeoutError:
                continue
            except LinkLost:
                if robot.wait_connected(30.0):
                    relinks += 1
                    robot.enable_motors()
                    if last is not None:  # odometry restarted at OPEN: continue from here
                        from navfusion.continuity import reanchor

                        st = robot.wait_sip(2.0)
                        x0, y0, th0 = reanchor((last.x, last.y, last.theta),
                                               (st.x, st.y, st.theta))
                continue
            state = to_world(raw, x0, y0, th0)
            last = state
            rec = loop.step(state)
            try:
                robot.set_velocity(*rec.cmd)
            except P2dxError:
                continue
            cycles += 1
            if rec.goal_reached:
                goals_reached += 1
                g = 1 - g
                loop.set_goal(goals[g][0], goals[g][1], 0.2)
        rss.append((time.monotonic() - t_start, rss_mb()))
        stats = robot.stats()
    finally:
        robot.close()
        stop.set()
        server.join(5)
        ep.close()
    c = mock.counters
    fig = {
        "minutes": (time.monotonic() - t_start) / 60.0,
        "cycles": cycles, "goals_reached": goals_reached,
        "rss_start_mb": rss[0][1], "rss_end_mb": rss[-1][1],
        "rss_max_mb": max(r for _, r in rss), "rss_slope_mb_h": _slope(rss) * 3600.0,
        "mock_sips_sent": c.sips_sent, "client_sips": stats.sips,
        "sips_dropped_by_faults": plan.sips_dropped, "sips_corrupted_by_faults":
        plan.sips_corrupted,
        "client_checksum_errors": stats.checksum_errors,
        "client_commands_sent": stats.commands_sent, "mock_commands": c.commands,
        "mock_bad_packets": c.bad_packets, "mock_ignored_not_open": c.ignored_not_open,
        "c2r_chunks_dropped": plan.chunks_dropped,
        "reconnects": stats.reconnects, "relinks_seen_by_loop": relinks,
        "deadman_stops": stats.deadman_stops, "watchdog_trips": c.watchdog_trips,
        "stalls": plan.stalls, "stalls_over_2s": plan.long_stalls, "noise_bursts": plan.bursts,
        "pty_bytes_dropped": ep.bytes_dropped,
    }
    unexplained = c.sips_sent - stats.sips - plan.sips_dropped - plan.sips_corrupted
    fig["sips_unexplained"] = unexplained
    ok = (
        stats.sips <= c.sips_sent
        and 0 <= unexplained <= 20 * (stats.reconnects + 1) + plan.bursts
        and stats.checksum_errors >= 0
        and c.commands <= stats.commands_sent
        and fig["rss_slope_mb_h"] <= RSS_SLOPE_LIMIT_MB_H
    )
    return fig, ok


def _slope(pts: list[tuple[float, float]]) -> float:
    """Least-squares slope (MB/s) of RSS over time, ignoring the first two minutes (imports,
    caches and the echo memory filling up) when there is more than that."""
    later = [p for p in pts if p[0] >= 120.0]
    pts = later if len(later) >= 3 else pts
    n = len(pts)
    if n < 2:
        return 0.0
    mt = sum(t for t, _ in pts) / n
    mr = sum(r for _, r in pts) / n
    den = sum((t - mt) ** 2 for t, _ in pts)
    return sum((t - mt) * (r - mr) for t, r in pts) / den if den else 0.0


def report(fig: dict, ok: bool, seed: int) -> str:
    """The figures as markdown (also what --doc writes)."""
    lines = [
        f"Measured by `python bench/soak.py --minutes {fig['minutes']:.1f} --seed {seed}` on "
        f"{machine_info()} (2 cores shared with other work).",
        "",
        "| figure | value |",
        "|---|---|",
        f"| wall (= mission) time | {fig['minutes']:.1f} min, {fig['cycles']} control cycles, "
        f"{fig['goals_reached']} goals reached |",
        f"| faults injected | {fig['stalls']} stalls of 0.3 to 3 s ({fig['stalls_over_2s']} "
        f"over the 2 s link timeout), {fig['noise_bursts']} bursts of 1 % corruption (5 s) |",
        f"| RSS | {fig['rss_start_mb']:.1f} MB after warm-up, {fig['rss_end_mb']:.1f} MB at "
        f"the end, max {fig['rss_max_mb']:.1f} MB, slope {fig['rss_slope_mb_h']:+.2f} MB/h |",
        f"| SIPs | mock sent {fig['mock_sips_sent']}; client decoded {fig['client_sips']}; "
        f"faults dropped {fig['sips_dropped_by_faults']} and corrupted "
        f"{fig['sips_corrupted_by_faults']}; unexplained {fig['sips_unexplained']} (read by "
        "reconnect handshakes) |",
        f"| commands | client sent {fig['client_commands_sent']}; mock executed "
        f"{fig['mock_commands']}, ignored while not open {fig['mock_ignored_not_open']}, "
        f"bad {fig['mock_bad_packets']}; {fig['c2r_chunks_dropped']} writes lost in stalls |",
        f"| client checksum errors | {fig['client_checksum_errors']} |",
        f"| reconnects | {fig['reconnects']} (seen by the loop: {fig['relinks_seen_by_loop']});"
        f" dead-man stops {fig['deadman_stops']}; firmware watchdog trips "
        f"{fig['watchdog_trips']} |",
        f"| verdict | {'consistent, RSS flat' if ok else 'FAILED'} (limit "
        f"{RSS_SLOPE_LIMIT_MB_H:g} MB/h) |",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="how long (default: an hour)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fault-every", type=float, default=45.0,
                    help="mean time between faults (s)")
    ap.add_argument("--doc", action="store_true", help="write the figures into "
                    "docs/reliability.md")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        ap.error("--minutes must be a positive number")
    if not (math.isfinite(args.fault_every) and args.fault_every > 0):
        ap.error("--fault-every must be a positive number")
    fig, ok = soak(args.minutes, args.seed, args.fault_every)
    text = report(fig, ok, args.seed)
    print(text)
    if args.doc:
        doc = DOC.read_text(encoding="utf-8")
        pre, rest = doc.split(BEGIN, 1)
        _, post = rest.split(END, 1)
        DOC.write_text(f"{pre}{BEGIN}\n{text}\n{END}{post}", encoding="utf-8")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
