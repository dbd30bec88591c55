"""Fast construction of frozen, slotted dataclasses on the decode hot path.

A frozen dataclass's generated ``__init__`` sets every field through ``object.__setattr__``,
which costs about 0.1 µs per field: for the 28-field :class:`~p2dx.protocol.sip.Sip` that is
more than the decoding itself. :func:`frozen_builder` returns a function that takes every
field positionally and stores it through the slot descriptors instead (same object, same
immutability afterwards, about twice as fast). Only for classes with ``slots=True``, no
``__post_init__`` and no field that needs a default: callers pass every field.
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
    ns: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    lines = [f"def build({', '.join(names)}):", "    o = _new(_cls)"]
    for i, n in enumerate(names):
        ns[f"_set{i}"] = cls.__dict__[n].__set__  # the slot's member descriptor
        lines.append(f"    _set{i}(o, {n})")
    lines.append("    return o")
    exec("\n".join(lines), ns)  # the same technique dataclasses uses for __init__
    build = ns["build"]
    build.__doc__ = f"Build a {cls.__name__} from all {len(names)} fields, positionally."
    return build
