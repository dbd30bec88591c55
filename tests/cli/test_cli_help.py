"""Every command's --help shows examples that parse, -V prints the version, and the progress
line speaks deg/s and fits the terminal (issue 14, item 4)."""

from __future__ import annotations

import math
import shlex

import click
import pytest
from click.testing import CliRunner

from cli.main import cli
from cli.progress import progress_line
from p2dx import __version__

COMMANDS = sorted(cli.commands)


def _examples(name: str) -> list[str]:
    res = CliRunner().invoke(cli, [name, "--help"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert any(ln.strip().startswith("Example") for ln in lines), f"{name} --help has no example"
    cmds = [ln.split("#", 1)[0].strip().removeprefix("Example:").strip() for ln in lines]
    return [c for c in cmds if c.startswith(f"navfusion {name}")]


@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_help_has_examples_that_parse(name, tmp_path, monkeypatch):
    examples = _examples(name)
    assert examples, f"{name}: no example command line"
    cmd = cli.commands[name]
    monkeypatch.chdir(tmp_path)
    for ex in examples:
        args = shlex.split(ex)[2:]
        for a in args:  # input files an example names exist (click checks some)
            if a.endswith((".jsonl", ".p2w", ".yaml")):
                (tmp_path / a).parent.mkdir(parents=True, exist_ok=True)
                (tmp_path / a).touch()
        try:
            cmd.make_context(name, args)  # parses options and arguments, runs nothing
        except click.UsageError as exc:
            pytest.fail(f"{name} --help example {ex!r} does not parse: {exc}")


def test_short_version_flag():
    for flag in ("-V", "--version"):
        res = CliRunner().invoke(cli, [flag])
        assert res.exit_code == 0
        assert res.output.strip() == f"navfusion, version {__version__}"


P = {"t": 12.34, "waypoint": 0, "waypoints": 2, "distance_m": 3.456, "v": 0.31,
     "omega": math.radians(-12.5), "shares": {"goal": 0.52, "avoid": 0.44, "corridor": 0.04}}


def test_progress_line_speaks_deg_per_s():
    line = progress_line(P)
    assert "w  -12.5 deg/s" in line
    assert "rad/s" not in line
    assert line.endswith("info(w): goal 52%, avoid 44%")  # under 5 %: not listed


@pytest.mark.parametrize("width", [40, 60, 80, 100, 200])
def test_progress_line_never_wraps_a_terminal(width):
    line = progress_line(P, width)
    assert len(line) <= width - 1
    if width >= 100:
        assert line == progress_line(P)  # room for everything: nothing dropped
    elif width >= 70:
        assert line.endswith("deg/s")  # the shares go first, the numbers stay


def test_progress_on_a_terminal_rewrites_one_line_that_fits(monkeypatch, capsys):
    from cli import mission_cmds

    monkeypatch.setattr(mission_cmds, "terminal_width", lambda: 60)
    prog = mission_cmds._Progress()
    prog.tty = True
    for k in range(3):
        prog({**P, "t": float(k)})
    prog.finish()
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # rewritten in place, one newline at the end
    assert all(len(seg) <= 59 for seg in out.strip("\n").split("\r") if seg)
