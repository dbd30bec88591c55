"""Fuzz targets: each takes arbitrary bytes and checks a contract; a broken contract is an
``AssertionError`` (or any other exception escaping), which the fuzzers save to the corpus.

* ``framer``, ``stream``: framing and decoding robot bytes never raise, whatever arrives.
* ``capture``: reading a capture raises nothing but :class:`~p2dx.capture.CaptureError`.
* ``mission``, ``world``: loading a file raises nothing but the loader's error, and every
  problem it reports is ``file:line[:col]: message`` (``file: message`` only when the file as a
  whole is refused: too large, not UTF-8 at a place, empty), printed in bounded time.
* ``world-in-mission``: a mission naming a fuzzed world file never prints that file's content
  (the ``SECRET`` marker the generator plants).
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable
from pathlib import Path

FILE_LEVEL = ("file not found", "too large", "the mission file is empty",
              "is not a regular file", "is a directory")
"""Problems about a file as a whole: they carry no line."""
MARKER = "SECRET"
"""Planted in generated world files; never to appear in a mission's messages."""

_LOCATED = re.compile(r"^\d+(:\d+)?: \S")


def require(ok: bool, what: object) -> None:
    """A contract check that stays under ``python -O`` (an assert would not)."""
    if not ok:
        raise AssertionError(what)


def check_located(lines: list[str], file: str) -> None:
    """Every line is ``file:line[:col]: message`` or a file-level ``file: message``."""
    require(bool(lines), "a refusal without a message")
    for ln in lines:
        require(ln.startswith(f"{file}:"), ln)
        rest = ln[len(file) + 1:]
        if not _LOCATED.match(rest):
            require(rest.startswith(" ") and any(s in rest for s in FILE_LEVEL), ln)


def framer(data: bytes) -> None:
    from p2dx.protocol import Framer
    from p2dx.protocol.sip import decode_packet, packet_fields

    f = Framer()
    for chunk in (data[: len(data) // 2], data[len(data) // 2:]):
        for pkt in f.feed(chunk):
            packet_fields(decode_packet(pkt))


def stream(data: bytes) -> None:
    from p2dx.decode_stream import LinkDecoder

    d = LinkDecoder()
    half = len(data) // 2
    d.feed("r2c", data[:half], 0.0)
    d.feed("c2r", data[half:], 0.1)


def capture(data: bytes) -> None:
    from p2dx.capture import CaptureError, read_capture_bytes

    try:
        _, records = read_capture_bytes(data, "c.p2w")
        for _ in records:
            pass
    except CaptureError as exc:
        require(str(exc).startswith("c.p2w"), exc)


def _in_tmp(data: bytes, name: str, fn: Callable[[Path], None]) -> None:
    with tempfile.TemporaryDirectory(prefix="nf-fuzz-") as tmp:
        p = Path(tmp) / name
        p.write_bytes(data)
        fn(p)


def mission(data: bytes) -> None:
    from navfusion.mission_loader import MissionError, load_mission

    def one(p: Path) -> None:
        try:
            load_mission(p)
        except MissionError as exc:
            check_located(exc.errors, str(p))

    _in_tmp(data, "m.yaml", one)


def world(data: bytes) -> None:
    from firmware_mock.world import load_world
    from p2dx.yamlsource import YamlSourceError

    def one(p: Path) -> None:
        try:
            load_world(p)
        except YamlSourceError as exc:
            check_located([str(e) for e in exc.errors], str(p))

    _in_tmp(data, "w.yaml", one)


def world_in_mission(data: bytes) -> None:
    from navfusion.mission_loader import MissionError, load_mission

    def one(p: Path) -> None:
        m = p.parent / "m.yaml"
        m.write_text(f"mission: t\nworld: {p.name}\ngoal: {{x: 1, y: 0}}\n")
        try:
            load_mission(m)
        except MissionError as exc:
            check_located(exc.errors, str(m))
            require(MARKER not in "\n".join(exc.errors), exc.errors)

    _in_tmp(data, "w.yaml", one)


TARGETS: dict[str, Callable[[bytes], None]] = {
    "framer": framer, "stream": stream, "capture": capture, "mission": mission,
    "world": world, "world-in-mission": world_in_mission,
}
"""Target name (the corpus folder under ``tests/data/fuzz/``) -> its check."""
