"""Wire captures: every byte in both directions, with time and direction (docs/wire-capture.md).

Two formats are read, told apart by their content (not their file name):

* ``.p2w`` (written by :class:`CaptureWriter`): ASCII line ``P2W 1``, a JSON header line,
  then binary records ``<d B I`` (t in s, direction, length) followed by the bytes.
* JSON lines as in ``tests/data/captures/``: ``{"t": s, "dir": "c2r"|"r2c", "hex": "..."}``.

Errors name the file and the byte offset (``.p2w``) or line (JSON lines).
"""

from __future__ import annotations

import io
import json
import os
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

MAGIC = b"P2W"
VERSION = 1
HOST_TO_ROBOT = 1
"""Direction code: bytes the host (client) sent to the robot (``c2r``)."""
ROBOT_TO_HOST = 2
"""Direction code: bytes the robot sent to the host (``r2c``)."""
EVENT = 3
"""Direction code: a marker, data is UTF-8 JSON (e.g. ``{"kind": "baud", "baud": 38400}``)."""
DIRECTION_NAMES = {HOST_TO_ROBOT: "c2r", ROBOT_TO_HOST: "r2c", EVENT: "event"}
_CODES = {v: k for k, v in DIRECTION_NAMES.items()}
_REC = struct.Struct("<dBI")
MAX_RECORD = 1 << 24
"""Largest record payload accepted when reading (16 MiB); larger means a corrupt length."""


class CaptureError(ValueError):
    """A capture file is malformed; the message names the file and the offset or line."""


@dataclass(frozen=True, slots=True)
class CaptureRecord:
    """One read or write: ``t`` (s since the capture started), direction code, the bytes."""

    t: float
    direction: int
    data: bytes

    @property
    def dir_name(self) -> str:
        """``c2r``, ``r2c`` or ``event``."""
        return DIRECTION_NAMES.get(self.direction, str(self.direction))


class CaptureWriter:
    """Write a ``.p2w`` capture; each record is flushed, so a crash loses at most one record.

    Args:
        path: file to create (overwritten).
        header: JSON-ready dict (port, baud, model, note, ...); ``version`` and ``created``
            (wall-clock ISO time) are added when absent.
    """

    def __init__(self, path: str | os.PathLike[str], header: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        hdr = {"version": VERSION, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        hdr.update(header or {})
        hdr["version"] = VERSION
        self._f: BinaryIO | None = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._f.write(MAGIC + b" %d\n" % VERSION)
        self._f.write(json.dumps(hdr, sort_keys=True).encode("utf-8") + b"\n")
        self._f.flush()
        self.records = 0

    def write(self, direction: int | str, data: bytes, t: float) -> None:
        """Append one record: ``direction`` 1/2/3 or ``c2r``/``r2c``/``event``, ``t`` in s."""
        if self._f is None:
            raise ValueError(f"{self.path}: capture is closed")
        code = _CODES.get(direction, direction) if isinstance(direction, str) else direction
        if code not in DIRECTION_NAMES:
            raise ValueError(f"capture direction must be 1, 2 or 3, got {direction!r}")
        data = bytes(data)
        self._f.write(_REC.pack(float(t), code, len(data)) + data)
        self._f.flush()
        self.records += 1

    def event(self, t: float, **info: Any) -> None:
        """Append a marker record (e.g. ``event(t, kind="baud", baud=38400)``)."""
        self.write(EVENT, json.dumps(info, sort_keys=True).encode("utf-8"), t)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> CaptureWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(slots=True)
class ReadReport:
    """Filled in while a capture is read: where reading stopped and why (None = clean end)."""

    records: int = 0
    truncated_at: int | None = None
    """Byte offset (``.p2w``) or line number (JSON lines) of an incomplete last record."""
    problem: str | None = None


def _p2w_records(
    name: str, f: BinaryIO, start: int, stop_at_truncation: bool, report: ReadReport
) -> Iterator[CaptureRecord]:
    off = start
    try:
        while True:
            head = f.read(_REC.size)
            if not head:
                return
            if len(head) < _REC.size:
                msg = (
                    f"{name}: byte {off}: truncated record header "
                    f"({len(head)} of {_REC.size} bytes)"
                )
                if stop_at_truncation:
                    report.truncated_at, report.problem = off, msg
                    return
                raise CaptureError(msg)
            t, d, n = _REC.unpack(head)
            if d not in DIRECTION_NAMES or n > MAX_RECORD or t != t:
                raise CaptureError(
                    f"{name}: byte {off}: corrupt record (direction {d}, length {n}, t {t})"
                )
            data = f.read(n)
            if len(data) < n:
                msg = f"{name}: byte {off}: truncated record ({len(data)} of {n} data bytes)"
                if stop_at_truncation:
                    report.truncated_at, report.problem = off, msg
                    return
                raise CaptureError(msg)
            report.records += 1
            yield CaptureRecord(t, d, data)
            off += _REC.size + n
    finally:
        f.close()


def _jsonl_records(
    name: str, f: io.TextIOWrapper, stop_at_truncation: bool, report: ReadReport
) -> Iterator[CaptureRecord]:
    try:
        lineno = 0
        for lineno, line in enumerate(f, 1):  # noqa: B007 - used after the loop
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                if stop_at_truncation and not line.endswith("\n"):
                    report.truncated_at = lineno
                    report.problem = f"{name}:{lineno}: truncated last line"
                    return
                raise CaptureError(f"{name}:{lineno}: not JSON ({exc.msg})") from None
            if not isinstance(obj, dict):
                raise CaptureError(f"{name}:{lineno}: expected a JSON object")
            d = _CODES.get(obj.get("dir"))  # type: ignore[arg-type]
            if d not in (HOST_TO_ROBOT, ROBOT_TO_HOST):
                got = obj.get("dir")
                raise CaptureError(f"{name}:{lineno}: 'dir' must be c2r or r2c, got {got!r}")
            t = obj.get("t")
            if not isinstance(t, (int, float)) or isinstance(t, bool):
                raise CaptureError(f"{name}:{lineno}: 't' must be a number of seconds")
            hx = obj.get("hex")
            try:
                data = bytes.fromhex(hx)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise CaptureError(f"{name}:{lineno}: 'hex' is not a hex string") from None
            report.records += 1
            yield CaptureRecord(float(t), d, data)
    finally:
        f.close()


def detect_format(head: bytes) -> str:
    """``p2w``, ``jsonl`` or ``raw`` from the first bytes of a file."""
    if head.startswith(MAGIC + b" "):
        return "p2w"
    if head.lstrip(b" \t\r\n").startswith(b"{"):
        return "jsonl"
    return "raw"


def _open_p2w(
    name: str, f: BinaryIO, stop_at_truncation: bool, report: ReadReport
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    try:
        first = f.readline(64)
        parts = first.split()
        if len(parts) != 2 or parts[0] != MAGIC or not first.endswith(b"\n"):
            raise CaptureError(f"{name}: byte 0: not a P2W capture (first line {first[:20]!r})")
        try:
            version = int(parts[1])
        except ValueError:
            raise CaptureError(f"{name}: byte 0: bad P2W version {parts[1]!r}") from None
        if version != VERSION:
            raise CaptureError(f"{name}: byte 0: P2W version {version} (this reader: {VERSION})")
        off = len(first)
        line = f.readline(1 << 20)
        try:
            header = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise CaptureError(f"{name}: byte {off}: header line is not JSON") from None
        if not isinstance(header, dict) or not line.endswith(b"\n"):
            raise CaptureError(f"{name}: byte {off}: header line must be a JSON object")
    except BaseException:
        f.close()
        raise
    return header, _p2w_records(name, f, off + len(line), stop_at_truncation, report)


def read_capture(
    path: str | os.PathLike[str],
    *,
    stop_at_truncation: bool = False,
    report: ReadReport | None = None,
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    """Open a capture (``.p2w`` or JSON lines, detected by content).

    Returns ``(header, records)``; ``records`` is a lazy iterator. A JSON-lines capture has the
    header ``{"format": "jsonl"}``.

    Args:
        stop_at_truncation: end the iteration at an incomplete last record (a crash while
            writing) instead of raising; ``report.truncated_at`` then says where.
        report: receives the record count and the truncation point.

    Raises:
        CaptureError: malformed file (message: ``file: byte N: ...`` or ``file:line: ...``),
            raised on open for a bad header, or during iteration for a bad record.
        OSError: the file cannot be read.
    """
    with open(path, "rb") as f:
        head = f.read(64)
    name = os.fspath(path)
    fmt = detect_format(head)
    if fmt == "raw":
        raise CaptureError(f"{name}: byte 0: neither a P2W capture nor JSON lines")
    return _open(name, fmt, open(path, "rb"), stop_at_truncation, report)  # noqa: SIM115


def read_capture_bytes(
    data: bytes,
    name: str = "<stdin>",
    *,
    stop_at_truncation: bool = False,
    report: ReadReport | None = None,
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    """:func:`read_capture` for a capture already in memory (e.g. read from stdin)."""
    fmt = detect_format(data[:64])
    if fmt == "raw":
        raise CaptureError(f"{name}: byte 0: neither a P2W capture nor JSON lines")
    return _open(name, fmt, io.BytesIO(data), stop_at_truncation, report)


def read_head(f: BinaryIO, n: int = 64) -> bytes:
    """The first ``n`` bytes of a stream (fewer only at its end): a pipe or FIFO may deliver
    them in pieces, so this reads until it has them."""
    head = b""
    while len(head) < n:
        more = f.read1(n - len(head)) if hasattr(f, "read1") else f.read(n - len(head))
        if not more:
            break
        head += more
    return head


class _Prefixed(io.RawIOBase):
    """``head``, then the rest of ``f``: a stream that can be read only once (stdin, a FIFO)
    after its first bytes were looked at."""

    def __init__(self, head: bytes, f: BinaryIO) -> None:
        self._head = head
        self._f = f

    def readable(self) -> bool:
        return True

    def readinto(self, b: Any) -> int:
        if self._head:
            data, self._head = self._head[: len(b)], self._head[len(b):]
        else:
            data = self._f.read1(len(b)) if hasattr(self._f, "read1") else self._f.read(len(b))
        b[: len(data)] = data
        return len(data)


def read_capture_stream(
    f: BinaryIO,
    name: str = "<stdin>",
    head: bytes = b"",
    *,
    stop_at_truncation: bool = False,
    report: ReadReport | None = None,
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    """:func:`read_capture` for a stream read once, from the start (stdin, a FIFO), whose
    first bytes ``head`` were already taken (:func:`read_head`): records are decoded as they
    arrive, so memory stays bounded however long the stream runs."""
    head = head + read_head(f, max(0, 64 - len(head)))
    fmt = detect_format(head)
    if fmt == "raw":
        raise CaptureError(f"{name}: byte 0: neither a P2W capture nor JSON lines")
    return _open(name, fmt, io.BufferedReader(_Prefixed(head, f)), stop_at_truncation, report)


def _open(
    name: str, fmt: str, f: BinaryIO, stop_at_truncation: bool, report: ReadReport | None
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    report = report if report is not None else ReadReport()
    if fmt == "p2w":
        return _open_p2w(name, f, stop_at_truncation, report)
    text = io.TextIOWrapper(f, encoding="utf-8", errors="replace", newline="")
    return {"format": "jsonl"}, _jsonl_records(name, text, stop_at_truncation, report)


def read_jsonl_capture(
    path: str | os.PathLike[str],
    *,
    stop_at_truncation: bool = False,
    report: ReadReport | None = None,
) -> tuple[dict[str, Any], Iterator[CaptureRecord]]:
    """Open a JSON-lines capture (``t``, ``dir`` c2r/r2c, ``hex``); errors name file:line."""
    name = os.fspath(path)
    return _open(name, "jsonl", open(path, "rb"), stop_at_truncation, report)  # noqa: SIM115


__all__ = [
    "DIRECTION_NAMES",
    "EVENT",
    "HOST_TO_ROBOT",
    "ROBOT_TO_HOST",
    "CaptureError",
    "CaptureRecord",
    "CaptureWriter",
    "ReadReport",
    "detect_format",
    "read_capture",
    "read_capture_stream",
    "read_head",
    "read_capture_bytes",
    "read_jsonl_capture",
]
