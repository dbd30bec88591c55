"""``navfusion decode`` through click's CliRunner."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from cli.decode_cmd import decode
from p2dx.capture import CaptureWriter
from tests.protocol.proto_helpers import CAPTURES, SIP_A, SIP_B


def run(args, input=None):
    res = CliRunner().invoke(decode, args, input=input)
    lines = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")]
    return res, lines


def test_hex_sip_a_prints_exactly_the_documented_fields():
    res, lines = run(["--hex", SIP_A.hex(" ").upper()])
    assert res.exit_code == 0, res.output
    pkt, counters = lines
    assert pkt["name"] == "SIP"
    assert pkt["type"] == 0x32
    assert pkt["offset"] == 0
    assert "t" not in pkt
    assert pkt["model"] == "p2dx"
    assert pkt["raw"] == {
        "type": 50, "xpos": 1000, "ypos": 500, "thpos": 1024, "lvel": 100, "rvel": 120,
        "battery": 125, "stall_bumpers": 0, "control": 0, "flags": 0x1F, "compass": 0,
        "sonar": [[0, 1000], [7, 5000]], "grip_state": 0, "anport": 5, "analog": 128,
        "digin": 0xFF, "digout": 0,
    }
    si = pkt["si"]
    assert (si["x"], si["y"], si["battery"]) == (0.84, 0.42, 12.5)
    assert si["theta_deg"] == pytest.approx(89.77, abs=0.005)
    assert si["omega_deg"] == pytest.approx(3.21, abs=0.005)
    assert (si["left_vel"], si["right_vel"]) == (0.1, 0.12)
    assert si["sonar"][0] == 0.268
    assert si["sonar"][7] == 1.34
    assert si["sonar"][1] is None
    assert counters == {"record": "counters", "dir": "r2c", "bytes_in": 36, "packets": 1,
                        "checksum_errors": 0, "bad_counts": 0, "stale_partials": 0,
                        "partials_at_end": 0, "garbage_bytes": 0}


def test_hex_sip_b():
    res, (pkt, _) = run(["--hex", SIP_B.hex()])
    assert res.exit_code == 0
    raw = pkt["raw"]
    assert (raw["xpos"], raw["ypos"], raw["thpos"], raw["stall_bumpers"]) == (32752, 16, -512, 257)
    assert (raw["battery_x10"], raw["charge_state"], raw["rotvel"], raw["fault_flags"]) == (
        130, 0, -100, 0)
    assert pkt["si"]["omega_deg"] == pytest.approx(-10.0)
    assert pkt["si"]["stall_left"]
    assert pkt["si"]["stall_right"]
    assert pkt["si"]["battery"] == 13.0


def test_hex_commands_c2r_and_model_option():
    res, lines = run(["--direction", "c2r", "--model", "P2DE", "--hex",
                      "FA FB 03 00 00 00 FA FB 06 0B 1B 2C 01 37 1C FA FB 06 20 1B F6 09 16 24"])
    assert res.exit_code == 0, res.output
    assert [x.get("name") for x in lines] == ["SYNC0", "VEL", "VEL2", None]
    assert lines[1]["raw"] == {"arg_type": 0x1B, "value": -300}
    assert lines[1]["si"] == {"v": -0.3}
    assert lines[2]["si"] == {"left_vel": -0.2, "right_vel": 0.2}


def test_real_capture_agrees_with_aria():
    res, lines = run([str(CAPTURES / "aria-amrisim-p3dx.jsonl")])
    assert res.exit_code == 0, res.output
    sips = [x for x in lines if x.get("name") == "SIP"]
    assert sips[0]["model"] == "p3dx"  # from the SYNC2 reply
    probe = [json.loads(x) for x in (CAPTURES / "aria-amrisim-p3dx.probe.jsonl").open()]
    for pr in (p for p in probe if p["type"] == "sip"):
        si = sips[pr["sip"] - 1]["si"]
        assert si["x"] * 1000 == pytest.approx(pr["x"], abs=0.051)
        assert si["y"] * 1000 == pytest.approx(pr["y"], abs=0.051)
        assert si["theta_deg"] == pytest.approx(pr["th"], abs=0.0051)
        assert si["omega_deg"] == pytest.approx(pr["rotVel"], abs=0.0051)
        assert [round(r * 1000) for r in si["sonar"]] == pr["sonar"]
    counters = {x["dir"]: x for x in lines if x["record"] == "counters"}
    assert counters["r2c"]["checksum_errors"] == 0
    assert counters["r2c"]["garbage_bytes"] == 0
    cmds = [x["name"] for x in lines if x["dir"] == "c2r" and x["record"] == "packet"]
    assert cmds[:5] == ["SYNC0", "SYNC1", "SYNC2", "OPEN", "CONFIG"]
    assert cmds[-2:] == ["ENABLE", "CLOSE"]
    assert all("t" in x for x in lines if x["record"] == "packet")


def test_p2w_file_stdin_raw_and_event(tmp_path):
    p = tmp_path / "run.bin"
    with CaptureWriter(p, {"port": "x"}) as w:
        w.write(2, SIP_A[:10], 1.0)
        w.event(1.05, kind="baud", baud=38400)
        w.write(2, SIP_A[10:], 1.1)
        w.write(1, bytes.fromhex("fafb06043b0100053b"), 1.2)
    res, lines = run([str(p)])
    assert res.exit_code == 0, res.output
    assert lines[0] == {"record": "event", "t": 1.05, "event": {"baud": 38400, "kind": "baud"}}
    assert lines[1]["t"] == 1.1
    assert lines[1]["name"] == "SIP"
    assert lines[2]["name"] == "ENABLE"
    assert lines[2]["dir"] == "c2r"
    res, lines = run(["-"], input=p.read_bytes())
    assert res.exit_code == 0
    assert lines[1]["name"] == "SIP"
    res, lines = run(["-"], input=b"junk" + SIP_B)
    assert res.exit_code == 0
    assert lines[0]["offset"] == 4
    assert lines[-1]["garbage_bytes"] == 4
    raw = tmp_path / "raw.dat"
    raw.write_bytes(SIP_A + SIP_A[:5])
    res, lines = run([str(raw)])
    assert res.exit_code == 0
    assert lines[-1]["partials_at_end"] == 1


def test_bad_input_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "dir": "c2r", "hex": "00"}\n{"t": 0, "dir": "x", "hex": ""}\n')
    res, _ = run([str(bad)])
    assert res.exit_code == 2
    assert f"{bad}:2:" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res, _ = run([str(tmp_path / "missing.p2w")])
    assert res.exit_code == 2
    assert "missing.p2w" in res.stderr
    res, _ = run(["--hex", "FA FG"])
    assert res.exit_code == 2
    assert "--hex" in res.stderr
    res, _ = run([])
    assert res.exit_code == 2


def test_a_file_with_no_packet_is_an_error_naming_it(tmp_path):
    empty = tmp_path / "empty.p2w"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a robot\n" * 3)
    for f, n in ((empty, 0), (junk, 36)):
        res, lines = run([str(f)])
        assert res.exit_code == 2, res.output
        assert res.stderr.strip() == (f"Error: {f}: no packet found ({n} bytes, none framed as "
                                      "FA FB ... with a valid checksum)")
        assert lines == []  # not `packets 0` counters
    res, _ = run(["--hex", "01 02 03"])
    assert res.exit_code == 2
    assert "--hex: no packet found" in res.stderr


def test_table_format_shows_each_packet_in_human_units():
    res = CliRunner().invoke(decode, [str(CAPTURES / "aria-amrisim-p3dx.jsonl"), "--format",
                                      "table"])
    assert res.exit_code == 0, res.output
    out = res.stdout.splitlines()
    assert out[0].split() == ["t", "(s)", "dir", "offset", "packet", "fields"]
    ident = next(ln for ln in out if " IDENTITY " in ln)
    assert ident.split()[1:] == ["r2c", "12", "IDENTITY", "AMRISim", "/", "Pioneer", "/", "p3dx"]
    vel = next(ln for ln in out if " VEL " in ln)
    assert vel.split()[-2:] == ["v", "0.300"]  # VEL 300 mm/s, in m/s
    assert " SETRV " in "\n".join(out)
    assert "omega_max 150.0 deg/s" in "\n".join(out)
    sip = next(ln for ln in out if " SIP " in ln)
    assert "bat 13.0 V" in sip
    assert "sonar 16 new, nearest #12 0.53 m" in sip
    assert out[-2:] == ["r2c: 90 packets in 7817 bytes; nothing dropped",
                        "c2r: 53 packets in 468 bytes; nothing dropped"]
    json_res, lines = run([str(CAPTURES / "aria-amrisim-p3dx.jsonl")])
    packets = [x for x in lines if x["record"] == "packet"]
    assert len(out) == 1 + len(packets) + 2  # one row per packet the JSON lines have


def test_table_shows_a_simstat_true_pose():
    res = CliRunner().invoke(decode, ["--format", "table", "--hex",
                                      "FA FB 3B 62 00 00 00 00 00 00 64 00 64 00 64 00 DC 05 00 00"
                                      " 3C F6 FF FF 00 00 00 00 5A 00 00 00 00 00 00 00 00 00 00 00"
                                      " 00 00 00 00 FF FF FF FF 00 00 00 00 00 00 00 00 00 00 00 00"
                                      " 5F 9B"])
    assert res.exit_code == 0, res.output
    row = res.stdout.splitlines()[1]
    assert "SIMSTAT" in row
    assert "true x 1.500 m  y -2.500 m  th 90 deg (map frame)" in row
