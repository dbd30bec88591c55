"""Inputs and outputs left over (issue 13's follow-up): `demo` never writes over an earlier demo
without --force, `worlds --out` / `sweep --out` say clearly when the folder cannot be used (an
existing folder is still resumed in), and `decode` reads a FIFO or stdin once, as a stream."""

from __future__ import annotations

import json
import os
import select
import subprocess
import threading

import pytest
from click.testing import CliRunner

from cli.main import cli
from navfusion.outputs import OutputRefused, check_out_dir
from tests.cli.pty_session import NAVFUSION, ROOT, env
from tests.protocol.proto_helpers import CAPTURES, SIP_A

SYNC0 = bytes.fromhex("FAFB03000000")


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args))


# ----------------------------------------------------------------------------- demo --force
def test_demo_refuses_an_earlier_demo_log_before_simulating(tmp_path, monkeypatch):
    import navfusion.sim

    earlier = '{"type":"header","mission":"paper-experiment"}\n'
    (tmp_path / "demo.jsonl").write_text(earlier)
    ran = []
    monkeypatch.setattr(navfusion.sim, "simulate", lambda *a, **k: ran.append(1))
    r = invoke("demo", "--out", str(tmp_path))
    assert r.exit_code == 2, r.output
    assert "demo.jsonl" in r.output
    assert "--force" in r.output
    assert ran == []  # refused before anything ran
    assert (tmp_path / "demo.jsonl").read_text() == earlier


def test_demo_force_goes_on_over_an_earlier_demo_log(tmp_path, monkeypatch):
    import navfusion.sim

    (tmp_path / "demo.jsonl").write_text('{"type":"header"}\n')

    class Reached(Exception):
        pass

    def simulate(m, **kw):
        assert str(m.log).endswith("demo.jsonl")
        raise Reached

    monkeypatch.setattr(navfusion.sim, "simulate", simulate)
    r = invoke("demo", "--out", str(tmp_path), "--force")
    assert isinstance(r.exception, Reached), r.output


# ----------------------------------------------------------------------------- --out folders
def test_an_out_folder_is_made_with_its_parents_and_an_existing_one_is_kept(tmp_path):
    made = check_out_dir(str(tmp_path / "a" / "b"))
    assert made.is_dir()
    (made / "results.csv").write_text("kept\n")
    assert check_out_dir(str(made)) == made  # an existing folder: sweep resumes in it
    assert (made / "results.csv").read_text() == "kept\n"
    with pytest.raises(OutputRefused, match="empty"):
        check_out_dir("  ")


@pytest.mark.parametrize("cmd", [
    ("worlds", "door", "--count", "1"),
    ("sweep", "door", "--seeds", "1", "--count", "1", "--methods", "dif"),
    ("demo",),
])
def test_out_under_a_file_or_on_a_fifo_is_a_clear_usage_error(tmp_path, cmd):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine\n")
    r = invoke(*cmd, "--out", str(a_file / "sub"))
    assert r.exit_code == 2, r.output
    assert f"--out {a_file / 'sub'}: cannot make the folder" in r.output
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    r = invoke(*cmd, "--out", str(fifo))
    assert r.exit_code == 2, r.output
    assert "FIFO" in r.output
    assert a_file.read_text() == "mine\n"


# ----------------------------------------------------------------------------- decode streams
def test_decode_reads_a_fifo_once(tmp_path):
    """The head is looked at and the rest decoded from the same open: a second open of a FIFO
    whose writer is gone would wait for ever."""
    fifo = tmp_path / "capture.fifo"
    os.mkfifo(fifo)
    data = (CAPTURES / "aria-amrisim-p3dx.jsonl").read_bytes()

    def write():
        with open(fifo, "wb") as f:
            f.write(data)

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    r = subprocess.run([*NAVFUSION, "decode", str(fifo)], cwd=ROOT, env=env(),
                       capture_output=True, text=True, timeout=60)
    writer.join(10)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert sum(x.get("record") == "packet" for x in lines) > 10


def test_decode_of_stdin_prints_each_packet_as_it_arrives():
    """Streamed, not read whole: the first packet is out while stdin is still open."""
    p = subprocess.Popen([*NAVFUSION, "decode", "-"], cwd=ROOT, env=env(),
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        p.stdin.write(SIP_A + SYNC0 * 20)
        p.stdin.flush()
        r, _, _ = select.select([p.stdout], [], [], 60)
        assert r, "no packet decoded while the stream stays open"
        first = json.loads(p.stdout.readline())
        assert first["name"] == "SIP"
        p.stdin.close()
        assert p.wait(30) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
