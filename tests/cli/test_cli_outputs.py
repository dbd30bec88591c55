"""Files a run writes (issue 13 items 5, 6, 9; issue 14 item 3): nothing overwritten without a
word, no output that hangs or fails half way, a default log for `run`, numbers that are
finite."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import cli
from navfusion.outputs import Output, OutputRefused, check_output, default_log_path
from navfusion.telemetry import LogWriteError, TelemetryWriter, read_log

QUICK = ("paper", "--port", "mock", "--goal", "0.3,0", "-q")
"""A real-time run on the in-process mock that ends in about a second."""


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args))


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _mission(folder: Path, extra: str = "") -> Path:
    p = folder / "m.yaml"
    p.write_text("mission: m\nworld: paper\ngoal: {x: 0.3, y: 0}\n" + extra)
    return p


@pytest.mark.slow
def test_run_logs_by_default_under_runs_and_never_over_an_earlier_log(here):
    first = invoke("run", *QUICK)
    assert first.exit_code == 0, first.output
    second = invoke("run", *QUICK)
    assert second.exit_code == 0, second.output
    logs = sorted((here / "runs").iterdir())
    assert len(logs) == 2
    for r in (first, second):
        said = [ln.split("log: ", 1)[1] for ln in r.output.splitlines() if ln.startswith("log: ")]
        assert len(said) == 1
        assert (here / said[0]) in logs
    for p in logs:
        assert read_log(p).records[0]["type"] == "header"
        assert p.name.startswith("paper-experiment-")
        assert p.suffix == ".jsonl"


@pytest.mark.slow
def test_no_log_writes_nothing_and_the_capture_is_named_in_the_summary(here):
    r = invoke("run", *QUICK, "--no-log", "--capture", "c.p2w")
    assert r.exit_code == 0, r.output
    assert not (here / "runs").exists()
    assert "capture: c.p2w" in r.output.splitlines()
    assert (here / "c.p2w").read_bytes().startswith(b"P2W ")
    again = invoke("run", *QUICK, "--no-log", "--capture", "c.p2w")
    assert again.exit_code == 2
    assert "--capture c.p2w: a wire capture from an earlier run is there; give --force" in \
        again.output


def test_an_existing_log_needs_force_and_a_foreign_file_is_named_as_such(here):
    log = here / "old.jsonl"
    log.write_text('{"type":"header","mission":"x"}\n')
    r = invoke("run", *QUICK, "--log", "old.jsonl")
    assert r.exit_code == 2
    assert "--log old.jsonl: a navfusion log from an earlier run is there; give --force" in r.output
    notes = here / "notes.txt"
    notes.write_text("my notes\n")
    for opt in ("--log", "--capture"):
        r = invoke("run", *QUICK, opt, "notes.txt")
        assert r.exit_code == 2
        assert "the file exists and is not" in r.output
        assert "refusing to overwrite it (--force overwrites it anyway)" in r.output
    assert notes.read_text() == "my notes\n"
    assert log.read_text() == '{"type":"header","mission":"x"}\n'


@pytest.mark.slow
def test_force_overwrites_an_earlier_log(here):
    (here / "old.jsonl").write_text('{"type":"header","mission":"x"}\n')
    r = invoke("run", *QUICK, "--log", "old.jsonl", "--force")
    assert r.exit_code == 0, r.output
    recs = read_log(here / "old.jsonl").records
    assert recs[0]["mission"] == "paper-experiment"
    assert recs[-1]["type"] == "summary"


def test_the_mission_file_is_never_overwritten_even_with_force(here):
    m = _mission(here)
    before = m.read_text()
    for extra in ((), ("--force",)):
        for opt in ("--log", "--capture"):
            r = invoke("run", str(m), "--port", "mock", opt, str(m), *extra)
            assert r.exit_code == 2
            assert f"{opt} {m}: is the mission file itself" in r.output
    assert m.read_text() == before


def test_the_same_path_twice_is_refused(here):
    r = invoke("run", *QUICK, "--log", "x.jsonl", "--capture", "./x.jsonl")
    assert r.exit_code == 2
    assert "--log and --capture name the same file x.jsonl" in r.output
    assert not (here / "x.jsonl").exists()
    r = invoke("sim", "paper", "--log", "y.png", "--plot", "y.png")
    assert r.exit_code == 2
    assert "--log and --plot name the same file" in r.output


@pytest.mark.timeout(30)
def test_links_fifos_devices_and_empty_names_are_refused_before_connecting(here):
    (here / "real.jsonl").write_text("")
    os.symlink(here / "real.jsonl", here / "link.jsonl")
    os.mkfifo(here / "pipe.jsonl")
    cases = {
        "link.jsonl": "is a symbolic link",
        "pipe.jsonl": "is a FIFO (named pipe), not a file",
        "/dev/full": "is a device, not a file",
        "/dev/null": "is a device, not a file",
    }
    for path, says in cases.items():
        for extra in ((), ("--force",)):
            r = invoke("run", *QUICK, "--log", path, *extra)
            assert r.exit_code == 2, (path, r.output)
            assert f"--log {path}: {says}" in r.output
    r = invoke("run", *QUICK, "--log", str(here))
    assert r.exit_code == 2
    assert "is a directory" in r.output
    r = invoke("run", *QUICK, "--log", "")
    assert r.exit_code == 2
    assert "--log: give a file name (the name is empty); --no-log records nothing" in r.output
    r = invoke("run", *QUICK, "--capture", " ")
    assert r.exit_code == 2
    assert "--capture: give a file name" in r.output


def test_mission_paths_are_relative_to_the_mission_and_shown_by_validate(here):
    folder = here / "missions"
    folder.mkdir()
    m = _mission(folder, "log: logs/m.jsonl\ncapture: m.p2w\n")
    r = invoke("validate", str(m))
    assert r.exit_code == 0, r.output
    assert f"; log {folder / 'logs' / 'm.jsonl'}; capture {folder / 'm.p2w'}" in r.output
    (folder / "m.p2w").write_text("not a capture")
    r = invoke("run", str(m), "--port", "mock")
    assert r.exit_code == 2
    assert f"capture (in the mission file) {folder / 'm.p2w'}: the file exists" in r.output


@pytest.mark.slow
def test_sim_plot_without_a_log_still_writes_the_plot(here):
    pytest.importorskip("matplotlib")
    r = invoke("sim", "paper", "--goal", "1,0", "-q", "--plot", "p.png")
    assert r.exit_code == 0, r.output
    assert (here / "p.png").read_bytes().startswith(b"\x89PNG")
    assert "plot: p.png" in r.output
    assert "log:" not in r.output
    assert sorted(x.name for x in here.iterdir()) == ["p.png"]


def test_a_full_disk_names_the_file_in_a_sentence():
    w = TelemetryWriter("/dev/full")
    with pytest.raises(LogWriteError) as ei:
        w.header(mission="x")
    assert str(ei.value) == (
        "/dev/full: cannot write the log: the disk is full (no space left on the device)")
    w.event(0.0, "aborted", reason="error")  # later records stay in memory, no second error
    w.close()
    assert [r["kind"] for r in w.records] == ["aborted"]


def test_a_full_disk_mid_run_stops_the_run_with_the_sentence(tmp_path):
    from dataclasses import replace

    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate

    m = replace(load_mission("paper", goals=()), log="/dev/full")
    with pytest.raises(LogWriteError, match=r"^/dev/full: cannot write the log: the disk is full"):
        simulate(m, progress=None, on_event=None)


def test_default_log_names_never_collide(tmp_path):
    t = 1_800_000_000.0
    a = default_log_path("paper experiment/../x", t, str(tmp_path))
    Path(a).write_text("")
    b = default_log_path("paper experiment/../x", t, str(tmp_path))
    assert a != b
    assert Path(a).parent == Path(b).parent == tmp_path
    assert "/" not in Path(a).name.removesuffix(".jsonl")


def test_a_redrawn_plot_needs_no_force_but_a_foreign_file_does(tmp_path):
    png = tmp_path / "p.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n....")
    assert check_output(Output("plot", str(png), "--plot")) == png
    txt = tmp_path / "p.txt"
    txt.write_text("x")
    with pytest.raises(OutputRefused, match="is not a PNG picture"):
        check_output(Output("plot", str(txt), "--plot"))


@pytest.mark.parametrize("args", [
    ("drive", "--port", "mock", "--for", "nan"),
    ("drive", "--port", "mock", "--for", "inf"),
    ("drive", "--port", "mock", "--for", "1", "--deadman", "nan"),
    ("drive", "--port", "mock", "--for", "1", "--speed", "nan"),
    ("drive", "--port", "mock", "--for", "1", "--turn-rate", "-inf"),
    ("sim", "paper", "--sonar-noise", "nan"),
    ("drive", "--port", "mock://?x=nan", "--for", "1"),
])
def test_every_numeric_option_is_finite_or_refused(args):
    r = invoke(*args)
    assert r.exit_code in (2, 3), r.output
    assert "finite" in r.output or "not in the range" in r.output
    assert "drove" not in r.output


def test_header_line_of_a_log_is_what_marks_it_ours(tmp_path):
    p = tmp_path / "a.jsonl"
    w = TelemetryWriter(p)
    w.header(mission="x")
    w.close()
    assert json.loads(p.read_text().splitlines()[0])["type"] == "header"
    with pytest.raises(OutputRefused, match="from an earlier run"):
        check_output(Output("log", str(p), "--log"))


@pytest.mark.parametrize("cmd", [("info",), ("drive", "--for", "0.1")])
def test_info_and_drive_never_overwrite_a_file_with_their_capture(here, cmd):
    notes = here / "notes.txt"
    notes.write_text("my notes\n")
    r = invoke(*cmd, "--port", "mock", "--capture", "notes.txt")
    assert r.exit_code == 2
    assert "--capture notes.txt: the file exists and is not a wire capture" in r.output
    assert notes.read_text() == "my notes\n"
    r = invoke(*cmd, "--port", "mock", "--capture", "/dev/null", "--force")
    assert r.exit_code == 2
    assert "is a device, not a file" in r.output


def test_plot_never_draws_over_its_log_or_a_foreign_file(here):
    log = here / "run.jsonl"
    log.write_text('{"type":"header","mission":"x"}\n')
    for extra in ((), ("--force",)):
        r = invoke("plot", "run.jsonl", "-o", "run.jsonl", *extra)
        assert r.exit_code == 2
        assert "-o run.jsonl: is the log to draw itself" in r.output
    (here / "notes.txt").write_text("keep\n")
    r = invoke("plot", "run.jsonl", "-o", "notes.txt")
    assert r.exit_code == 2
    assert "is not a PNG picture" in r.output
    assert log.read_text().startswith('{"type":"header"')
    assert (here / "notes.txt").read_text() == "keep\n"


def test_every_float_option_of_every_command_refuses_nan_and_infinity():
    import click

    from cli.params import FiniteFloat

    def commands(group: click.Group):
        for cmd in group.commands.values():
            yield from commands(cmd) if isinstance(cmd, click.Group) else (cmd,)

    floats = [(cmd.name, p.name) for cmd in commands(cli) for p in cmd.params
              if isinstance(p.type, click.types.FloatParamType)]
    assert ("drive", "duration") in floats
    assert ("can-monitor", "seconds") in floats
    plain = [f for f in floats if not isinstance(
        next(p for c in commands(cli) if c.name == f[0] for p in c.params if p.name == f[1]).type,
        FiniteFloat)]
    assert plain == [], "a float option click's own range would let nan through"
    r = invoke("can-monitor", "--interface", "virtual", "--channel", "x", "--seconds", "nan")
    assert r.exit_code == 2
    assert "'nan' is not a finite number" in r.output
