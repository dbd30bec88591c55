"""Hostile mission and world files through `navfusion validate` (issue 13 item 4, issue 14
item 7): every input ends as `file:line[:col]: message` and exit 2, in bounded time, and a
world file's content is never echoed."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import cli
from p2dx.yamlsource import MAX_BYTES, MAX_DEPTH

GOOD = (
    "mission: t\n"
    "world: paper\n"
    "goal: {x: 1, y: 0}\n"
    "limits: {max_speed: 0.4}\n"
)
LOCATED = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+)(:(?P<col>\d+))?: \S")


def validate(path: Path | str):
    return CliRunner().invoke(cli, ["validate", str(path)])


def problems(r) -> list[str]:
    """The problem lines of a refused mission, each checked to be `file:line[:col]: ...`."""
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    lines = [ln for ln in r.output.splitlines() if not ln.startswith("Error: mission invalid")]
    assert lines, r.output
    for ln in lines:
        assert LOCATED.match(ln), ln
    return lines


def write(tmp_path: Path, text: str | bytes, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def test_a_control_character_is_reported_at_its_line_and_column(tmp_path):
    p = write(tmp_path, GOOD.replace("mission: t", "mission: t\x01x"))
    (line,) = problems(validate(p))
    assert line.startswith(f"{p}:1:11: control character '\\x01' (U+0001)"), line


def test_a_byte_that_is_not_utf8_is_reported_at_its_line_and_column(tmp_path):
    p = write(tmp_path, GOOD.encode().replace(b"goal:", b"go\xffal:"))
    (line,) = problems(validate(p))
    assert line.startswith(f"{p}:3:3: byte 0xff is not UTF-8"), line


@pytest.mark.timeout(20)
@pytest.mark.parametrize("text", [
    "a: &a [*a]\n",                                           # refers to itself
    "meta: &x {k: *x}\n",
    # an alias bomb under a key nobody reads: 9 levels of 9 (387 million strings expanded)
    "meta:\n  a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
        f"  {chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n"
        for i in range(8)),
])
def test_aliases_are_refused_so_nothing_expands_or_loops(tmp_path, text):
    p = write(tmp_path, GOOD + text)
    lines = problems(validate(p))
    assert any("aliases are not supported ('*" in ln for ln in lines), lines


@pytest.mark.timeout(20)
@pytest.mark.parametrize("text", ["meta: " + "[" * 2000 + "]" * 2000 + "\n",
                                  "meta:\n  " + "- " * 2000 + "x\n",
                                  "meta:\n" + "".join(" " * i + "k:\n" for i in range(1, 401))])
def test_deep_nesting_is_refused_before_the_recursion_limit(tmp_path, text):
    p = write(tmp_path, GOOD + text)
    (line,) = problems(validate(p))
    assert f"nested deeper than {MAX_DEPTH} levels" in line


def test_a_file_larger_than_the_limit_is_refused_unread(tmp_path):
    p = write(tmp_path, GOOD + "# " + "x" * MAX_BYTES + "\n")
    r = validate(p)
    assert r.exit_code == 2
    assert f"{p}: too large" in r.output


@pytest.mark.timeout(20)
def test_a_fifo_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    r = validate(fifo)
    assert r.exit_code == 2
    assert f"{fifo}: is not a regular file" in r.output
    w = write(tmp_path, GOOD.replace("world: paper", f"world: {fifo}"), "w.yaml")
    (line,) = problems(validate(w))
    assert "is not a regular file" in line


@pytest.mark.parametrize(("value", "says"), [
    ('"a\\0b.yaml"', "NUL byte"),
    ("x" * 6000 + ".yaml", "too long"),
    ("/tmp/" + "d" * 300 + "/w.yaml", "longer than 255 bytes"),
])
def test_unusable_world_paths_are_refused_at_their_line(tmp_path, value, says):
    p = write(tmp_path, GOOD.replace("world: paper", f"world: {value}"))
    (line,) = problems(validate(p))
    assert line.startswith(f"{p}:2: world: "), line
    assert says in line
    assert len(line) < 400


def test_unusable_log_paths_in_the_file_are_refused_at_their_line(tmp_path):
    p = write(tmp_path, GOOD + 'log: "a\\0b"\ncapture: ' + "c" * 6000 + "\n")
    lines = problems(validate(p))
    assert [ln.split(": ", 1)[0] for ln in lines] == [f"{p}:5", f"{p}:6"]


@pytest.mark.parametrize("secret", [
    "root:$6$SECRETHASH0123:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n",
    "password: SECRETHASH0123\n",
    "walls: SECRETHASH0123\n",
    "- SECRETHASH0123\n",
    "[SECRETHASH0123\n",
])
def test_a_bad_world_file_is_reported_without_echoing_its_content(tmp_path, secret):
    shadow = write(tmp_path, secret, "shadow")
    p = write(tmp_path, GOOD.replace("world: paper", f"world: {shadow}"))
    lines = problems(validate(p))
    assert "SECRETHASH" not in "".join(lines), lines
    assert lines[0].startswith(f"{p}:2: world file is invalid: {shadow}"), lines


def test_a_misspelt_builtin_mission_suggests_the_builtin():
    r = validate("papr")
    assert r.exit_code == 2
    assert "papr: file not found; did you mean the built-in mission 'paper'?" in r.output


def test_suggestions_ignore_case(tmp_path):
    p = write(tmp_path, GOOD + "fusion: {method: DIF}\n")
    (line,) = problems(validate(p))
    assert "unknown fusion method 'DIF'; did you mean 'dif'?" in line


def test_a_speed_in_mm_per_second_gets_a_hint(tmp_path):
    p = write(tmp_path, GOOD.replace("max_speed: 0.4", "max_speed: 500"))
    (line,) = problems(validate(p))
    assert line.endswith("500 m/s is outside the valid range [0, 2.2] m/s (mm/s? the unit is m/s)")


def test_a_yaml_trap_does_not_hide_the_other_problems(tmp_path):
    p = write(tmp_path, GOOD.replace("mission: t", "mission: t\nseed: 0755") +
              "robot: {baud: 9601}\nfusion: {method: difff}\nlimits2: on\n")
    lines = problems(validate(p))
    text = "\n".join(lines)
    assert "'0755' is read by YAML 1.1 as an octal" in text
    assert "robot.baud must be one of" in text
    assert "did you mean 'dif'?" in text
    assert "'on' is read by YAML 1.1 as a boolean" in text
    assert "unknown key 'limits2' in the mission; did you mean 'limits'?" in text
    assert [int(LOCATED.match(ln)["line"]) for ln in lines] == [2, 6, 7, 8, 8]


def test_a_trap_is_one_line_for_one_mistake(tmp_path):
    p = write(tmp_path, GOOD.replace("max_speed: 0.4", "max_speed: 0755") + "on: 1\n")
    lines = problems(validate(p))
    assert len(lines) == 2, lines  # not also "493 m/s is outside", nor "unknown key True"
    assert "'0755' is read by YAML 1.1 as an octal number" in lines[0]
    assert "'on' is read by YAML 1.1 as a boolean" in lines[1]


@pytest.mark.parametrize("key", [
    "start: {x: VALUE}", "start: {heading_deg: VALUE}", "goal: {x: VALUE, y: 0}",
    "goal: {x: 1, y: 0, tolerance: VALUE}", "limits: {max_speed: VALUE}",
    "limits: {timeout_s: VALUE}", "limits: {stop_distance: VALUE}", "seed: VALUE",
    "fusion: {accel_v: VALUE}", "fusion: {controllers: {goal: {v_max: VALUE}}}",
    "fusion: {controllers: {avoid: {covariance: {law: inverse_distance, activation: VALUE}}}}",
    "fusion: {controllers: {goal: {weight: VALUE}}}",
])
@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_nan_and_infinity_are_refused_in_every_numeric_field(tmp_path, key, value):
    section = key.split(":")[0]
    base = "".join(ln + "\n" for ln in GOOD.splitlines() if not ln.startswith(section + ":"))
    text = base + key.replace("VALUE", value) + "\n"
    lines = problems(validate(write(tmp_path, text)))
    assert any(("finite" in ln or "outside" in ln or "must be" in ln) for ln in lines), lines


@pytest.mark.parametrize("value", ['"a\\0b.map"', "m" * 6000 + ".map"])
def test_unusable_map_paths_are_refused_at_their_line(tmp_path, value):
    p = write(tmp_path, GOOD + f"map: {value}\n")
    (line,) = problems(validate(p))
    assert line.startswith(f"{p}:5: map: "), line


def test_a_map_that_is_not_a_map_is_reported_without_echoing_it(tmp_path):
    shadow = write(tmp_path, "root:$6$SECRETHASH0123:19000:0:99999:7:::\n", "shadow")
    p = write(tmp_path, GOOD + f"map: {shadow}\n")
    lines = problems(validate(p))
    assert "SECRETHASH" not in "".join(lines), lines
    assert f"{p}:5: map file is invalid: {shadow}:1: not an ARIA map" in lines[0]
