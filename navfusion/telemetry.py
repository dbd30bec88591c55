"""Telemetry: the JSON-lines log of a run (docs/design.md, "Telemetry"), writer and reader.

One JSON object per line, SI units:

* ``{"type": "header", ...}`` first: mission, robot identity, model params, fusion, version,
  the merged mission and the command-line overrides, and in simulation the world geometry.
* ``{"type": "cycle", ...}`` once per control cycle (the loop's record, plus ``true_pose`` in
  simulation).
* ``{"type": "event", "t": ..., "kind": ...}`` for goal_reached, link_lost, reconnected,
  watchdog, estop, aborted, collision, with details.
* ``{"type": "summary", ...}`` last: the figures of :func:`navfusion.metrics.summarize`.

Every record is written and flushed as one line, so a crash or power cut loses at most the
record being written. Non-finite floats (inf, nan) are written as ``null``: the file is strict
JSON that any tool can read.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

RECORD_TYPES = ("header", "cycle", "event", "summary")
EVENT_KINDS = (
    "goal_reached", "waypoint", "link_lost", "reconnected", "watchdog", "estop", "aborted",
    "collision", "stall", "pose_reanchored", "link_errors",
)
"""Event kinds written by the runner (docs/design.md's list plus ``waypoint`` and ``stall``;
``pose_reanchored`` after a reconnect and ``link_errors`` for corruption: docs/reliability.md)."""


class TelemetryError(ValueError):
    """A log file cannot be read; ``str()`` is ``file:line: message``."""


class LogWriteError(OSError):
    """The log file could not be written (a full disk, a lost mount); ``str()`` names the file
    and says what happened in a sentence. Records after it are kept in memory only."""


def _write_failure(path: Path, exc: OSError) -> LogWriteError:
    import errno

    why = {errno.ENOSPC: "the disk is full (no space left on the device)",
           errno.EDQUOT: "the disk quota is exhausted"}.get(exc.errno or 0)
    err = LogWriteError(f"{path}: cannot write the log: "
                        f"{why or (exc.strerror or str(exc)).lower()}")
    err.errno = exc.errno  # kept for a program; the message has no bare errno
    return err


def _clean(v: Any) -> Any:
    """JSON-safe copy: non-finite floats -> None, tuples -> lists."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if hasattr(v, "item") and callable(v.item):  # numpy scalar
        return _clean(v.item())
    return v


_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))
"""What ``json.dumps(..., allow_nan=False, separators=(",", ":"))`` builds on every call."""


def dumps(record: dict[str, Any]) -> str:
    """One record as a line of strict JSON (no newline)."""
    try:
        return _ENCODER.encode(record)
    except (ValueError, TypeError):
        return _ENCODER.encode(_clean(record))


def _key(k: Any) -> str:
    """A dict key as the JSON encoder writes it (then read back: always a str)."""
    if isinstance(k, str):
        return str(k)
    if k is True or k is False or k is None:
        return {True: "true", False: "false", None: "null"}[k]
    if isinstance(k, int):
        return int.__repr__(k)
    if isinstance(k, float) and math.isfinite(k):
        return float.__repr__(k)
    raise TypeError(f"keys must be str, int, float, bool or None, not {type(k).__name__}")


def _back(v: Any) -> Any:
    """``json.loads(_ENCODER.encode(v))`` without the text: the same values (a finite float
    read back from its repr is the same float), lists for tuples, str keys; ValueError or
    TypeError where the encoder raises them (a non-finite float, a type it cannot write)."""
    t = type(v)
    if t is float:
        if v - v == 0.0:  # finite: inf - inf and nan - nan are nan
            return v
        raise ValueError("non-finite float")
    if t is str or t is int or t is bool or v is None:
        return v
    # the containers' plain scalars are taken in place: a cycle's ~130 values are mostly
    # floats, and a call per value was most of the cost
    if t is dict:
        out: dict[str, Any] = {}
        for k, x in v.items():
            tx = type(x)
            if tx is float:
                if x - x != 0.0:
                    raise ValueError("non-finite float")
            elif not (tx is str or tx is int or tx is bool or x is None):
                x = _back(x)
            out[k if type(k) is str else _key(k)] = x
        return out
    if t is list or t is tuple:
        seq: list[Any] = []
        for x in v:
            tx = type(x)
            if tx is float:
                if x - x != 0.0:
                    raise ValueError("non-finite float")
            elif not (tx is str or tx is int or tx is bool or x is None):
                x = _back(x)
            seq.append(x)
        return seq
    if isinstance(v, str):  # subclasses, as the encoder writes them
        return str(v)
    if isinstance(v, int):
        return int(int.__repr__(v))
    if isinstance(v, float):
        return _back(float(v))
    if isinstance(v, dict):
        return {_key(k): _back(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_back(x) for x in v]
    raise TypeError(f"Object of type {type(v).__name__} is not JSON serializable")


def read_back(record: Any) -> Any:
    """``json.loads(dumps(record))``, the record (or any value) as its log line holds it,
    computed without writing and parsing the text (a cycle's ~130 floats cost ~1 µs each to
    print and again to parse here). Raises what :func:`dumps` raises."""
    try:
        return _back(record)
    except (ValueError, TypeError):
        return _back(_clean(record))


class TelemetryWriter:
    """Write a run's records, one flushed line each.

    Args:
        path: the log file (created or truncated), or None to keep records in memory only.
        keep: keep every record (as read back from its JSON line) in :attr:`records`, so the
            summary can be computed from exactly what the file holds.
        fsync: also ``os.fsync`` after each line (slower; for power-cut safety on hardware).
    """

    def __init__(self, path: str | Path | None, *, keep: bool = True, fsync: bool = False) -> None:
        self.path = Path(path) if path is not None else None
        self._f: IO[str] | None = None
        if self.path is not None:
            if self.path.parent and not self.path.parent.exists():
                self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 (closed in close())
        self.keep = keep
        self.fsync = fsync
        self.records: list[dict[str, Any]] = []
        self.closed = False

    def write(self, record: dict[str, Any]) -> dict[str, Any]:
        """Write one record (it must have a ``type``); return it as stored (JSON round trip)."""
        return self._put(record, False)

    def write_read_back(self, record: dict[str, Any]) -> dict[str, Any]:
        """Write a record that is already as its line reads back (``read_back(record) ==
        record``, with no container shared with anything that changes later:
        :meth:`navfusion.records.CycleRecord.stored_json` builds one): the same line and the
        same stored record as :meth:`write`, without copying it again: it is stored itself."""
        return self._put(record, True)

    def _put(self, record: dict[str, Any], as_read_back: bool) -> dict[str, Any]:
        if self.closed:
            raise ValueError("telemetry log is closed")
        if record.get("type") not in RECORD_TYPES:
            raise ValueError(
                f"record type must be one of {RECORD_TYPES}, got {record.get('type')!r}"
            )
        if self._f is not None:
            line = dumps(record)
            try:
                self._f.write(line + "\n")
                self._f.flush()
                if self.fsync:
                    os.fsync(self._f.fileno())
            except OSError as exc:
                f, self._f = self._f, None  # later records (abort, summary) stay in memory
                try:
                    f.close()
                except OSError:
                    pass  # the buffered line fails again on close: already reported
                assert self.path is not None
                raise _write_failure(self.path, exc) from None
        # what is kept, file or not: the record as its line reads back
        if not self.keep:
            return record
        stored = record if as_read_back else read_back(record)
        self.records.append(stored)
        return stored

    def header(self, **fields: Any) -> dict[str, Any]:
        """Write the header record."""
        return self.write({"type": "header", **fields})

    def cycle(self, record: dict[str, Any], **extra: Any) -> dict[str, Any]:
        """Write a cycle record (the loop's ``CycleRecord.to_json()``) plus ``extra`` fields."""
        rec = dict(record)
        rec["type"] = "cycle"
        rec.update(extra)
        return self.write(rec)

    def event(self, t: float, kind: str, **details: Any) -> dict[str, Any]:
        """Write an event at time ``t`` (s since start)."""
        return self.write({"type": "event", "t": t, "kind": kind, **details})

    def summary(self, figures: dict[str, Any]) -> dict[str, Any]:
        """Write the summary record."""
        return self.write({"type": "summary", **figures})

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._f is not None and not self.closed:
            self._f.close()
        self.closed = True

    def __enter__(self) -> TelemetryWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Log:
    """A log read back: the header, the cycles, the events and the summary (if written)."""

    file: str
    header: dict[str, Any] | None = None
    cycles: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    records: list[dict[str, Any]] = field(default_factory=list)
    truncated: bool = False
    """True if the last line was cut off (a crash while writing it); that line is dropped."""


def iter_records(path: str | Path) -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield (line number, record) of a log; a cut-off last line is skipped silently.

    Raises:
        TelemetryError: ``file:line: message`` for a line that is not a JSON object with a
            known ``type``.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TelemetryError(f"{p}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TelemetryError(f"{p}: cannot read: {exc}") from None
    lines = text.split("\n")
    last = len(lines) - 1
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            if i == last:  # no newline after it: cut off mid-write
                return
            raise TelemetryError(f"{p}:{i + 1}: not a JSON line ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise TelemetryError(f"{p}:{i + 1}: a record must be a JSON object")
        kind = rec.get("type")
        if kind not in RECORD_TYPES:
            raise TelemetryError(
                f"{p}:{i + 1}: unknown record type {kind!r} (expected one of "
                f"{', '.join(RECORD_TYPES)})"
            )
        yield i + 1, rec


def read_log(path: str | Path) -> Log:
    """Read a whole log.

    Raises:
        TelemetryError: ``file:line: message`` for malformed lines, a header that is not the
            first record, or a cycle without ``t``.
    """
    p = Path(path)
    log = Log(str(p))
    n_lines = 0
    for lineno, rec in iter_records(p):
        n_lines = lineno
        kind = rec["type"]
        if kind == "header":
            if log.records:
                raise TelemetryError(f"{p}:{lineno}: header must be the first record")
            log.header = rec
        elif kind == "cycle":
            if not isinstance(rec.get("t"), (int, float)):
                raise TelemetryError(f"{p}:{lineno}: cycle record without a time 't'")
            log.cycles.append(rec)
        elif kind == "event":
            if not isinstance(rec.get("kind"), str):
                raise TelemetryError(f"{p}:{lineno}: event record without a 'kind'")
            log.events.append(rec)
        else:
            log.summary = rec
        log.records.append(rec)
    text_end = p.read_bytes()[-1:] if p.stat().st_size else b"\n"
    log.truncated = text_end != b"\n" and n_lines >= 0 and _last_line_bad(p)
    return log


def _last_line_bad(p: Path) -> bool:
    tail = p.read_text(encoding="utf-8").rsplit("\n", 1)[-1]
    if not tail.strip():
        return False
    try:
        json.loads(tail)
    except json.JSONDecodeError:
        return True
    return False


def write_records(path: str | Path, records: Iterable[dict[str, Any]]) -> None:
    """Write ``records`` to ``path`` (tests, conversions)."""
    with TelemetryWriter(path, keep=False) as w:
        for r in records:
            w.write(r)
