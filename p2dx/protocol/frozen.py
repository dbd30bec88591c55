"""Fast construction of frozen, slotted dataclasses on the decode hot path.

A frozen dataclass's generated ``__init__`` sets every field through ``object.__setattr__``,
which costs about 0.05-0.1 µs per field: for the 28-field :class:`~p2dx.protocol.sip.Sip`
that is more than the decoding itself.

:func:`frozen_builder` returns a function that takes every field positionally and builds the
object in two steps: it fills an instance of a private *twin* class -- same ``__slots__`` in
the same order, so the same memory layout, but not frozen, so each field is one plain slot
store -- and then sets its ``__class__`` to the real class (CPython allows this exactly when
the two layouts are identical, and checks it). The result is an ordinary instance of the
real class: same type, same equality and hash, as immutable as one made by its constructor,
built about three times faster. Only for classes with ``slots=True``, no ``__post_init__``
and no field that needs a default: callers pass every field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def frozen_builder(cls: type[T]) -> Callable[..., T]:
    """A positional constructor ``build(f1, f2, ...)`` for the slotted dataclass ``cls``."""
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} has __post_init__; use its constructor")
    slots = cls.__dict__.get("__slots__")
    if slots is None or tuple(slots) != tuple(names) or cls.__bases__ != (object,):
        raise TypeError(f"{cls.__name__} is not a slotted dataclass with only its fields")
    twin = type(f"_{cls.__name__}Builder", (), {"__slots__": tuple(names)})
    ns: dict[str, Any] = {"_new": object.__new__, "_twin": twin, "_cls": cls}
    lines = [f"def build({', '.join(names)}):", "    o = _new(_twin)"]
    lines += [f"    o.{n} = {n}" for n in names]
    lines += ["    o.__class__ = _cls", "    return o"]
    exec("\n".join(lines), ns)  # the same technique dataclasses uses for __init__
    build = ns["build"]
    build.__doc__ = f"Build a {cls.__name__} from all {len(names)} fields, positionally."
    return build
