"""Read a YAML file safely and remember where every value came from.

Used by world files (firmware_mock) and mission files (navfusion) so that every validation
error can say ``file:line: message``. Only :class:`yaml.SafeLoader` is used: nothing in a file
is ever executed. YAML 1.1 traps that PyYAML silently converts (``on``/``off``/``yes``/``no``
as booleans, ``1:30`` as the sexagesimal integer 90, ``0755`` as octal) are refused with a
message that says how to write the value. Every trap and duplicate key of a file is reported at
once (:class:`YamlSourceErrors`); a syntax error stops the parse.

Hostile input is bounded (docs/missions.md, "Limits"): a file is read only if it is a regular
file of at most :data:`MAX_BYTES`; aliases (``*name``) are refused, so no alias bomb or
self-reference can expand; nesting deeper than :data:`MAX_DEPTH` is refused before Python's
recursion limit is near; control characters and bytes that are not UTF-8 are reported at
``file:line:column``. Every failure is a :class:`YamlSourceError`, never another exception.
"""

from __future__ import annotations

import os
import re
import stat
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

PathKey = tuple[Any, ...]
"""Where a value sits in the document: a tuple of mapping keys and list indices."""

_PLAIN_BOOLS = {"true", "false"}
_SEXAGESIMAL = re.compile(r"^[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?$")
_OCTAL = re.compile(r"^[-+]?0[0-7_]+$")

MAX_BYTES = 128 * 1024
"""Largest file read (bytes): a mission is ~1 KB, a generated world ~2 KB; a file this size
parses in about 2 s of CPU (pure-Python PyYAML)."""
MAX_DEPTH = 64
"""Deepest nesting of lists and mappings accepted (a mission needs 5)."""
MAX_NAME_CHARS = 4096
"""Longest file name accepted (PATH_MAX on Linux)."""


def shown_name(name: str, limit: int = 120) -> str:
    """``name`` as an error message may print it: control characters escaped, and a very long
    name cut in the middle (a 6 000-character path must not fill the terminal)."""
    out = "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in name)
    if len(out) > limit:
        out = f"{out[: limit // 2]}...({len(name)} characters)...{out[-limit // 4:]}"
    return out


def name_problem(name: str) -> str | None:
    """What makes ``name`` unusable as a file name (NUL byte, too long), or None."""
    if "\0" in name:
        return "the file name contains a NUL byte"
    if len(name) > MAX_NAME_CHARS:
        return f"the file name is too long ({len(name)} characters, at most {MAX_NAME_CHARS})"
    if any(len(part.encode("utf-8", "surrogateescape")) > 255 for part in name.split("/")):
        return "a part of the file name is longer than 255 bytes"
    return None


class YamlSourceError(ValueError):
    """A file could not be read or is not valid YAML; ``str()`` is ``file:line[:column]:
    message`` (``file: message`` when the file itself cannot be read). ``path`` is where the
    value sits in the document, if known; ``trap`` marks a YAML 1.1 trap (the value was read,
    but not as the writer meant), ``on_key`` one in a key (``on:``)."""

    def __init__(
        self, file: str, line: int | None, message: str, *, column: int | None = None,
        path: PathKey | None = None, trap: bool = False, on_key: bool = False,
    ) -> None:
        self.file = file
        self.line = line
        self.column = column
        self.message = message
        self.path = path
        self.trap = trap
        self.on_key = on_key
        where = f"{file}:{line}" if line is not None else file
        if line is not None and column is not None:
            where += f":{column}"
        super().__init__(f"{where}: {message}")
        self.errors: list[YamlSourceError] = [self]
        """Every problem found (this one alone, or several for :class:`YamlSourceErrors`)."""


class YamlSourceErrors(YamlSourceError):
    """Several problems in one file, in document order: ``errors`` lists them; ``str()`` is
    one ``file:line: message`` per line; ``file``/``line``/``message`` are the first one's."""

    def __init__(self, errors: Sequence[YamlSourceError]) -> None:
        first = errors[0]
        super().__init__(first.file, first.line, first.message)
        self.errors = list(errors)
        self.args = ("\n".join(str(e) for e in self.errors),)


@dataclass
class YamlDoc:
    """A parsed document: plain Python ``data`` plus the line (1-based) of every value."""

    data: Any
    file: str
    lines: dict[PathKey, int] = field(default_factory=dict)
    problems: list[YamlSourceError] = field(default_factory=list)
    """Traps and duplicate keys, when parsed with ``keep_going`` (else they are raised)."""

    def line_of(self, path: PathKey) -> int | None:
        """Line of the value at ``path``, or of its nearest located parent."""
        p = tuple(path)
        while p:
            if p in self.lines:
                return self.lines[p]
            p = p[:-1]
        return self.lines.get((), None)

    def error(self, path: PathKey, message: str) -> YamlSourceError:
        """An error located at ``path`` (raise it)."""
        return YamlSourceError(self.file, self.line_of(path), message)


def _check_scalar(node: yaml.ScalarNode) -> str | None:
    """What is wrong with a plain scalar that YAML 1.1 reads unexpectedly (None if nothing)."""
    if node.style is not None and node.style != "":
        return None  # quoted or block scalar: a string, whatever it looks like
    value = node.value
    if node.tag == "tag:yaml.org,2002:bool" and value.lower() not in _PLAIN_BOOLS:
        return (
            f"{value!r} is read by YAML 1.1 as a boolean; write true/false, or quote it "
            f'("{value}") if you mean text'
        )
    if node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float"):
        if _SEXAGESIMAL.match(value):
            return (
                f"{value!r} is read by YAML 1.1 as a base-60 number; write durations in "
                f"seconds, or quote it if you mean text"
            )
        if node.tag == "tag:yaml.org,2002:int" and _OCTAL.match(value) and value.strip("+-") != "0":
            return f"{value!r} is read by YAML 1.1 as an octal number; drop the leading 0"
    return None


class _Walker:
    """Builds the plain data and the line table, collecting every trap and duplicate key."""

    def __init__(self, doc: YamlDoc, loader: yaml.SafeLoader) -> None:
        self.doc, self.loader = doc, loader
        self.problems: list[YamlSourceError] = []

    def problem(
        self, node: yaml.Node, message: str, path: PathKey, trap: bool = False,
        on_key: bool = False,
    ) -> None:
        self.problems.append(YamlSourceError(
            self.doc.file, node.start_mark.line + 1, message, path=path, trap=trap,
            on_key=on_key))

    def scalar(self, node: yaml.ScalarNode, path: PathKey) -> Any:
        value = self.loader.construct_object(node, deep=True)
        trap = _check_scalar(node)
        if trap:
            self.problem(node, trap, path, trap=True)
        return value

    def walk(self, node: yaml.Node, path: PathKey) -> Any:
        self.doc.lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, path)
        if isinstance(node, yaml.SequenceNode):
            return [self.walk(item, (*path, i)) for i, item in enumerate(node.value)]
        if not isinstance(node, yaml.MappingNode):
            raise YamlSourceError(self.doc.file, node.start_mark.line + 1, "unsupported YAML node")
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self.problem(key_node, "keys must be plain text", path)
                continue
            key = self.loader.construct_object(key_node, deep=True)
            trap = _check_scalar(key_node)
            if trap:
                self.problem(key_node, trap, (*path, key), trap=True, on_key=True)
            try:
                seen = key in out
            except TypeError:  # an unhashable key (a timestamp is fine, a list never gets here)
                self.problem(key_node, "keys must be plain text", path)
                continue
            if seen:
                self.problem(key_node, f"duplicate key {key!r}", (*path, key))
                continue  # the first one stays
            out[key] = self.walk(value_node, (*path, key))
            self.doc.lines[(*path, key)] = key_node.start_mark.line + 1
        return out


class _BoundedLoader(yaml.SafeLoader):
    """:class:`yaml.SafeLoader` that refuses aliases and deep nesting while composing (the
    composer recurses once per level, and an alias would let a 300-byte file expand into
    gigabytes, or into itself)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise yaml.composer.ComposerError(
                None, None, f"aliases are not supported ('*{event.anchor}'): write the value out",
                event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"nested deeper than {MAX_DEPTH} levels", event.start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _flow_too_deep(text: str) -> int | None:
    """Where flow nesting (``[``, ``{``) first passes :data:`MAX_DEPTH`, or None.

    PyYAML's scanner looks up to 1 024 characters ahead for a possible key at every flow
    level, so 2 000 ``[`` cost it a second before the composer sees the depth: this scan says
    it in milliseconds. Quoted text and comments are skipped; a bracket inside plain text
    counts (65 unclosed ones in plain text are not a mission)."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return None
    depth, quote, i, n = 0, "", 0, len(text)
    while i < n:
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 1
            elif c == quote:
                quote = ""
        elif c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                return i
        elif c in "]}":
            depth = max(0, depth - 1)
        elif c in "'\"" and (i == 0 or text[i - 1] in " \t\n[{,:"):
            quote = c
        elif c == "#" and (i == 0 or text[i - 1] in " \t\n"):
            i = text.find("\n", i)
            if i < 0:
                break
        i += 1
    return None


def _line_col(text: str, position: int) -> tuple[int, int]:
    """1-based line and column of character ``position`` of ``text``."""
    line = text.count("\n", 0, position) + 1
    return line, position - (text.rfind("\n", 0, position) + 1) + 1


PARSED_CACHE_SIZE = 64
"""Most problem-free parses :func:`load_yaml_text` remembers (keyed by the text itself and the
file name, so an edited file is parsed again): a sweep worker loads each mission file and its
world 15 times (5 methods x 3 seeds), twice per run for the world, ~4 ms a parse."""

_parsed: dict[tuple[str, str], tuple[Any, dict[PathKey, int]]] = {}
_parsed_lock = threading.Lock()  # a Dask worker runs its tasks in threads


def _fresh(v: Any) -> Any:
    """A copy of parsed data with new containers: the walker builds only dicts and lists, and
    every scalar it constructs (str, int, float, bool, None, bytes, date) is immutable."""
    t = type(v)
    if t is dict:
        return {k: _fresh(x) for k, x in v.items()}
    if t is list:
        return [_fresh(x) for x in v]
    return v


def load_yaml_text(text: str, file: str = "<string>", *, keep_going: bool = False) -> YamlDoc:
    """Parse ``text`` (named ``file`` in errors) into a :class:`YamlDoc`.

    ``keep_going``: YAML 1.1 traps and duplicate keys go to ``doc.problems`` instead of being
    raised, so a caller can check the rest of the file too (a syntax error still raises).

    A text parsed before without any problem (the last :data:`PARSED_CACHE_SIZE` such) is not
    parsed again: the document is rebuilt from the remembered parse with new containers, so a
    caller that changes its ``data`` or ``lines`` changes nobody else's.

    Raises:
        YamlSourceError: syntax error, control character, alias, nesting deeper than
            :data:`MAX_DEPTH`, YAML 1.1 trap, duplicate key, tags that are not plain data;
            :class:`YamlSourceErrors` (a subclass) when there are several.
    """
    key = (text, file)
    hit = _parsed.get(key)
    if hit is not None:
        return YamlDoc(data=_fresh(hit[0]), file=file, lines=dict(hit[1]))
    doc = _parse(text, file, keep_going)
    if not doc.problems:
        kept = (_fresh(doc.data), dict(doc.lines))
        with _parsed_lock:
            while len(_parsed) >= PARSED_CACHE_SIZE:
                del _parsed[next(iter(_parsed))]  # the oldest
            _parsed[key] = kept
    return doc


def _parse(text: str, file: str, keep_going: bool) -> YamlDoc:
    doc = YamlDoc(data=None, file=file)
    deep = _flow_too_deep(text)
    if deep is not None:
        line, col = _line_col(text, deep)
        raise YamlSourceError(file, line, f"YAML syntax: nested deeper than {MAX_DEPTH} levels",
                              column=col)
    loader: _BoundedLoader | None = None
    try:
        loader = _BoundedLoader(text)
        root = loader.get_single_node()
        if root is None:
            doc.data = None
            return doc
        walker = _Walker(doc, loader)
        doc.data = walker.walk(root, ())
    except yaml.reader.ReaderError as exc:
        line, col = _line_col(text, exc.position)
        ch = chr(exc.character) if isinstance(exc.character, int) else str(exc.character)
        raise YamlSourceError(
            file, line, f"control character {ch!r} (U+{ord(ch[:1] or chr(0)):04X}) is not "
            "allowed in YAML; remove it, or write it as an escape in double quotes",
            column=col) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        col = mark.column + 1 if mark is not None else None
        raise YamlSourceError(file, line, f"YAML syntax: {exc.problem or exc.context}",
                              column=col) from None
    except yaml.YAMLError as exc:
        raise YamlSourceError(file, None, f"YAML: {exc}") from None
    except RecursionError:  # belt and braces: MAX_DEPTH keeps well below the limit
        raise YamlSourceError(file, None, f"nested deeper than {MAX_DEPTH} levels") from None
    finally:
        if loader is not None:
            loader.dispose()
    if keep_going:
        doc.problems = walker.problems
        return doc
    if len(walker.problems) == 1:
        raise walker.problems[0]
    if walker.problems:
        raise YamlSourceErrors(walker.problems)
    return doc


def read_text_file(path: str | Path, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of the regular file at ``path``, at most ``max_bytes`` long.

    Raises:
        YamlSourceError: the name is unusable, the file is missing, not a regular file (a FIFO,
            a device, a directory: never opened, so nothing hangs), too large, unreadable, or
            not UTF-8 (``file:line:column`` of the first bad byte).
    """
    name = str(path)
    shown = shown_name(name)
    bad = name_problem(name)
    if bad:
        raise YamlSourceError(shown, None, bad)
    try:
        st = os.stat(name)
    except FileNotFoundError:
        raise YamlSourceError(shown, None, "file not found") from None
    except (OSError, ValueError) as exc:
        raise YamlSourceError(shown, None, f"cannot read: {_os_reason(exc)}") from None
    if stat.S_ISDIR(st.st_mode):
        raise YamlSourceError(shown, None, "is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise YamlSourceError(shown, None, "is not a regular file (a FIFO, socket or device)")
    if st.st_size > max_bytes:
        raise YamlSourceError(shown, None, f"too large ({st.st_size} bytes; at most {max_bytes})")
    try:
        with open(name, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise YamlSourceError(shown, None, f"cannot read: {_os_reason(exc)}") from None
    if len(data) > max_bytes:
        raise YamlSourceError(shown, None, f"too large (more than {max_bytes} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise YamlSourceError(
            shown, line, f"byte 0x{data[exc.start]:02x} is not UTF-8 (save the file as UTF-8)",
            column=col) from None


def _os_reason(exc: BaseException) -> str:
    """An OS error as a sentence without the file name (the caller names the file)."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror[0].lower() + exc.strerror[1:]
    return str(exc)


def load_yaml(path: str | Path, *, keep_going: bool = False) -> YamlDoc:
    """Read and parse the YAML file at ``path`` (see :func:`read_text_file` for what is
    refused before parsing, :func:`load_yaml_text` for ``keep_going``).

    Raises:
        YamlSourceError: the file cannot be read, or see :func:`load_yaml_text`.
    """
    return load_yaml_text(read_text_file(path), shown_name(str(path)), keep_going=keep_going)
