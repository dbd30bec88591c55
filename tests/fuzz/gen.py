"""A seeded generator of hostile mission and world files: a valid file, then one to four
mutations drawn from what a probe (or a user) throws at a loader -- NaN and infinities, mm for
m, YAML 1.1 traps, wrong types, unknown and misspelt keys, control characters, bytes that are
not UTF-8, aliases and alias bombs, deep nesting, truncation, byte flips, unusable paths
(NUL, 6 000 characters, a device, a directory, /etc/passwd), huge numbers and long text.
World files carry the :data:`~tests.fuzz.targets.MARKER` in keys, values and tags, so a
mission that names one can be checked never to echo it.

``mission_case(rng)`` / ``world_case(rng)`` return bytes; the same seed gives the same bytes.
"""

from __future__ import annotations

import random

from tests.fuzz.targets import MARKER

MISSION = """mission: fuzz
robot: {port: mock, baud: 9600, model: p2dx}
world: paper
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 15, y: 5, tolerance: 0.2}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 240}
fusion:
  method: dif
  controllers:
    goal:     {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.3}}
    avoid:    {covariance: {law: inverse_distance, activation: 1.5}}
    corridor: {covariance: {law: estimator}}
log: null
seed: 0
"""

WORLD = """world: fuzz
walls:
  - [[-1, -1.5], [16, -1.5]]
  - [[-1, 1.5], [8, 1.5]]
boxes:
  - {center: [6, 0.3], size: [0.6, 0.6], heading_deg: 0}
circles:
  - {center: [11, 3], radius: 0.3}
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 15, y: 5}
"""

VALUES = [
    ".nan", ".NaN", ".inf", "-.inf", "1e400", "-1e309", "500", "-0", "0", "1e-320",
    "99999999999999999999999999", "yes", "no", "on", "off", "0755", "1:30", "0x1F", "0o17",
    "null", "~", "[]", "{}", "[1, 2, 3]", "{x: 1}", '""', "''", "true", "True", "FALSE",
    '"a\\0b"', '"\\x01"', "\"" + "x" * 6000 + "\"", "x" * 300, "2001-12-14", "!!binary aGk=",
    "!!python/object:os.system ls", "!custom 1", "&a 1", "*a", "<<: {x: 1}", "? complex key",
    "|\n  block", ">\n  folded", "'quote", "[unclosed", "{unclosed", "- item", "é☃\U0001f916",
    "DIF", "Kf", "papr", "/dev/zero", "/dev/full", "/etc/passwd", "/", ".", "..", "/tmp",
    "\"" + "d/" * 3000 + "w.yaml\"", "\"\\0\"", "-1", "1.5", "2.3", "1e6", "86401",
]
KEYS = ["mision", "robot", "world", "start", "goal", "waypoints", "limits", "fusion", "log",
        "capture", "seed", "meta", "max_speed", "Mission", "x", "y", "tolerance", "method",
        "controllers", "covariance", "law", "enabled", "priority", "weight", "strength",
        "walls", "boxes", "circles", "center", "size", "radius", "heading_deg", "on", "<<",
        "can", "dbc", "sensors", "map"]
WORLD_KEYS = ["walls", "boxes", "circles", "center", "size", "radius", "start", "goal",
              "world", "heading_deg", f"{MARKER}_key", f"wall{MARKER}"]


def _bomb(rng: random.Random) -> str:
    n = rng.randint(3, 9)
    lines = ["  a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"  a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, n)]
    return "meta:\n" + "\n".join(lines) + "\n"


def _deep(rng: random.Random) -> str:
    n = rng.choice([10, 63, 64, 65, 100, 500, 2000])
    kind = rng.randrange(3)
    if kind == 0:
        return "meta: " + "[" * n + "]" * n + "\n"
    if kind == 1:
        return "meta: " + "{a: " * n + "1" + "}" * n + "\n"
    return "meta:\n  " + "- " * n + "x\n"


def _mutate(rng: random.Random, text: str, world: bool) -> bytes:
    lines = text.splitlines(keepends=True)
    keys = WORLD_KEYS if world else KEYS
    values = VALUES + ([f'"{MARKER} text"', f"{MARKER}", f"!{MARKER} 1", f"&{MARKER} 1",
                        f"*{MARKER}", f"[{MARKER}, 2]"] if world else [])
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(14)
        i = rng.randrange(len(lines)) if lines else 0
        if op <= 3 and lines:  # replace a value
            ln = lines[i]
            if ":" in ln:
                head = ln.rsplit(":", 1)[0] if rng.random() < 0.5 else ln.split(":", 1)[0]
                lines[i] = f"{head}: {rng.choice(values)}\n"
        elif op == 4:  # a key of its own
            indent = rng.choice(["", "  ", "    "])
            lines.insert(i, f"{indent}{rng.choice(keys)}: {rng.choice(values)}\n")
        elif op == 5 and lines:
            del lines[i]
        elif op == 6 and lines:
            lines.insert(i, lines[i])
        elif op == 7:
            lines.append(_bomb(rng) if rng.random() < 0.5 else _deep(rng))
        elif op == 8 and lines:  # a control character
            ln = lines[i]
            j = rng.randrange(len(ln) + 1)
            lines[i] = ln[:j] + chr(rng.choice([0, 1, 7, 8, 0x1B, 0x7F, 0x85, 0xFFFE])) + ln[j:]
        elif op == 9 and lines:
            lines[i] = " " * rng.randint(1, 5) + lines[i]
        elif op == 10:
            paths = ['"a\\0b"', "x" * 6000, "/dev/zero", "/etc/passwd", "/tmp", "../" * 50,
                     "nowhere.yaml", '"\\x01"']
            key = rng.choice(["world", "map", "log", "capture", "can"]) if not world else "world"
            path = rng.choice(paths)
            lines.append(f"can: {{dbc: {path}, sensors: [{{id: 1, x: 0, y: 0}}]}}\n"
                         if key == "can" else f"{key}: {path}\n")
        elif op == 11 and world:
            lines.append(f"# {MARKER} in a comment\n{MARKER}: {MARKER}\n")
        elif op == 12:
            lines.append(f"{rng.choice(keys)}: {rng.choice(values)}\n")
        elif op == 13:
            lines.insert(i, "---\n" if rng.random() < 0.5 else "%YAML 1.1\n")
    data = "".join(lines).encode("utf-8", "surrogatepass")
    tail = rng.random()
    if tail < 0.08 and data:  # truncated mid-file
        data = data[: rng.randrange(len(data))]
    elif tail < 0.16 and data:  # flipped bytes (may not be UTF-8 any more)
        b = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        data = bytes(b)
    elif tail < 0.20:
        data += bytes([rng.choice([0x80, 0xC3, 0xFF, 0xFE])]) + b"\n"
    return data


def mission_case(rng: random.Random) -> bytes:
    """One hostile mission file."""
    return _mutate(rng, MISSION, world=False)


def world_case(rng: random.Random) -> bytes:
    """One hostile world file (with the marker somewhere, often)."""
    return _mutate(rng, WORLD, world=True)
