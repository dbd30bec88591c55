"""``navfusion can-monitor`` on the virtual bus: decoded lines, bounded by --count."""

from __future__ import annotations

import json
import threading

import can
from click.testing import CliRunner

from cli.main import cli
from p2dx.can_range import RangeLayout, Status


def _feed(channel: str, done: threading.Event) -> None:
    """Send a range frame, a heartbeat and an error frame, over and over, until ``done``
    (the monitor opens its bus at some point: whatever it sees first, it sees these three in
    turn). Bounded: at most 20000 rounds."""
    lay = RangeLayout()
    frames = [lay.encode_range(2, 1234, 800, Status.VALID, 7), lay.encode_heartbeat(5, 0b11, 1)]
    with can.Bus(interface="virtual", channel=channel) as tx:
        for _ in range(20000):
            if done.is_set():
                return
            for cid, data in frames:
                tx.send(can.Message(arbitration_id=cid, data=data, is_extended_id=False))
            tx.send(can.Message(arbitration_id=0x040, is_error_frame=True, data=bytes(8)))
            done.wait(0.001)


def run_monitor(*args: str) -> list[str]:
    done = threading.Event()
    th = threading.Thread(target=_feed, args=("mon-test", done), daemon=True)
    th.start()
    try:
        res = CliRunner().invoke(cli, ["can-monitor", "--interface", "virtual", "--channel",
                                       "mon-test", "--count", "6", "--seconds", "20", *args])
    finally:
        done.set()
        th.join(5.0)
    assert res.exit_code == 0, res.output
    return [ln for ln in res.stdout.splitlines() if ln.strip()]


def test_it_prints_decoded_frames_and_stops_at_count():
    lines = run_monitor()
    assert len(lines) == 6
    assert any("RANGE_S2   1234 mm    800 kcps  valid" in ln for ln in lines)
    assert any("HEARTBEAT  operational  alive 0,1" in ln for ln in lines)
    assert any("ERROR FRAME  bus_off" in ln for ln in lines)


def test_json_lines_carry_the_decoded_values():
    recs = [json.loads(ln) for ln in run_monitor("--json")]
    rng = next(r for r in recs if r["kind"] == "range")
    assert rng["sensor"] == 2
    assert rng["range_mm"] == 1234
    assert rng["checksum_ok"] is True


def test_a_bus_that_cannot_be_opened_exits_3():
    res = CliRunner().invoke(cli, ["can-monitor", "--interface", "no-such-interface",
                                   "--channel", "x", "--count", "1"])
    assert res.exit_code == 3
    assert "cannot open CAN bus" in res.output


def test_validate_names_the_board():
    from pathlib import Path

    mission = Path(__file__).resolve().parents[1] / "data" / "can" / "kerb_can.yaml"
    res = CliRunner().invoke(cli, ["validate", str(mission)])
    assert res.exit_code == 0, res.output
    assert "CAN board (socketcan:can0) 5 sensors [inverse_distance]" in res.output
