"""``navfusion decode``: a byte stream or wire capture -> one JSON line (or table row) per packet.

Thin click wrapper: the decoding itself is :mod:`p2dx.decode_stream`; this module only
reads the input (file, stdin or ``--hex``) into capture records and prints the dicts, as JSON
lines or through :mod:`cli.decode_table`. Input that holds no packet at all is an error.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterator
from typing import BinaryIO

import click

from cli.common import EXIT_USAGE, fail, handle_errors
from cli.decode_table import TableWriter
from p2dx.capture import (
    HOST_TO_ROBOT,
    ROBOT_TO_HOST,
    CaptureError,
    CaptureRecord,
    detect_format,
    read_capture_stream,
    read_head,
)
from p2dx.decode_stream import C2R, R2C, decode_records, parse_hex
from p2dx.params import known_models


def _parse_hex(text: str) -> bytes:
    try:
        return parse_hex(text)
    except ValueError as exc:
        raise click.UsageError(f"--hex: {exc}") from None


def _records_for(file: str | None, hex_text: str | None, direction: str) -> Iterator[CaptureRecord]:
    code = HOST_TO_ROBOT if direction == C2R else ROBOT_TO_HOST
    if hex_text is not None:
        yield _untimed(code, _parse_hex(hex_text))
        return
    assert file is not None
    if file == "-":
        yield from _stream_records(sys.stdin.buffer, "<stdin>", code)
        return
    with open(file, "rb") as f:
        yield from _stream_records(f, file, code)


def _stream_records(f: BinaryIO, name: str, code: int) -> Iterator[CaptureRecord]:
    """Records of a file, stdin or a FIFO, read once from the start and decoded as they come:
    memory is bounded (64 KiB raw chunks, one capture record at a time) however long the
    stream is. Time is not: like ``cat``, it reads until the writer closes (Ctrl-C ends it),
    since a stream that pauses is not a stream that has ended."""
    head = read_head(f)
    if detect_format(head) != "raw":
        yield from read_capture_stream(f, name, head)[1]
        return
    if head:
        yield _untimed(code, head)
    while chunk := f.read1(1 << 16):
        yield _untimed(code, chunk)


def _untimed(code: int, data: bytes) -> CaptureRecord:
    return CaptureRecord(math.nan, code, data)  # NaN: decode_stream reads it as "no time"


@click.command("decode")
@click.argument("file", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--hex", "hex_text", metavar="BYTES",
              help='Decode these bytes instead of a file, e.g. "FA FB 03 00 00 00".')
@click.option("--model", type=click.Choice(sorted(known_models()), case_sensitive=False),
              default=None,
              help="Conversion factors for SI fields (default: the SYNC2 reply's subclass "
                   "in the stream, else p2dx).")
@click.option("--direction", type=click.Choice([R2C, C2R]), default=R2C, show_default=True,
              help="Direction of raw bytes and --hex input: r2c robot->client packets, c2r "
                   "client->robot commands. Captures carry their own directions.")
@click.option("--format", "fmt", type=click.Choice(["json", "table"]), default="json",
              show_default=True,
              help="json: one JSON line per packet (for programs); table: one aligned row per "
                   "packet with the main SI fields (m, deg, m/s, deg/s, V) for people.")
@handle_errors
def decode(file: str | None, hex_text: str | None, model: str | None, direction: str,
           fmt: str) -> None:
    """Decode FILE (raw bytes, a .p2w wire capture or a JSON-lines capture; - = stdin).

    Prints one JSON line per packet: dir, stream byte offset, t (s, when known), type number
    and name, raw fields (robot units) and SI fields (m, rad, m/s, rad/s, V; sonar in m), then
    one line per direction with the framer's counters (bytes, packets, every kind of drop).
    --format table prints the same packets as aligned rows. Input with no packet at all exits
    2 naming it. Real captures to try: tests/data/captures/ in the source tree.

    \b
    Examples:
      navfusion decode run.p2w
      navfusion decode run.p2w --format table
      navfusion decode --hex "FA FB 03 00 00 00"
      navfusion decode --direction c2r --hex "FA FB 06 0B 3B 2C 01 37 3C"
    """
    if (file is None) == (hex_text is None):
        raise click.UsageError("give either FILE (or -) or --hex BYTES")
    where = "--hex" if hex_text is not None else file
    table = TableWriter(click.echo) if fmt == "table" else None
    try:
        packets = 0
        counters = []
        for line in decode_records(_records_for(file, hex_text, direction), model):
            if line.get("record") == "counters":
                counters.append(line)  # held back: no packet at all is an error, not a summary
                continue
            packets += line.get("record") == "packet"
            if table is not None:
                table.row(line)
            else:
                click.echo(json.dumps(line, separators=(", ", ": ")))
        if packets == 0:
            got = sum(c.get("bytes_in", 0) for c in counters)
            fail(f"{where}: no packet found ({got} byte{'s' if got != 1 else ''}, "
                 "none framed as FA FB ... with a valid checksum)", EXIT_USAGE)
        for line in counters:
            if table is not None:
                table.counters(line)
            else:
                click.echo(json.dumps(line, separators=(", ", ": ")))
    except BrokenPipeError:  # e.g. piped into head: not an error
        sys.stderr.close()
    except CaptureError as exc:
        fail(str(exc), EXIT_USAGE)
    except FileNotFoundError as exc:
        fail(f"{where}: {exc.strerror}", EXIT_USAGE)
    except IsADirectoryError as exc:
        fail(f"{where}: {exc.strerror}", EXIT_USAGE)
