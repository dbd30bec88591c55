"""The three registries' record types and the one registry mechanism they share.

Controllers, covariance laws and fusion methods are each declared once, by a record that
carries what the documentation, the validator and the loop need: a name, a doc line, the
parameters with their units, and a factory. A :class:`Registry` is a plain ``dict`` name ->
record that refuses a second record under the same name; the registries themselves live next
to their implementations (:data:`navfusion.controllers.CONTROLLERS`, :data:`navfusion.laws.LAWS`,
:data:`navfusion.fusers.METHODS`), each filled by one line per entry.

Import order (bottom first): :mod:`navfusion.fields` -> :mod:`navfusion.spec` -> this module ->
the implementations -> :mod:`navfusion.validate`. Nothing here imports an implementation.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

from navfusion.fields import Param

if TYPE_CHECKING:
    from navfusion.controllers.base import Controller
    from navfusion.fusers import Fuser
    from navfusion.safety.echoes import EchoMemory
    from navfusion.sonar import SonarRing
    from navfusion.spec import ControllerSpec, FusionSpec
    from p2dx.params import ModelParams


class _Named(Protocol):
    name: str


R = TypeVar("R", bound=_Named)


class Registry(dict[str, R], Generic[R]):
    """name -> record; :meth:`register` refuses a name that is already taken."""

    def __init__(self, kind: str) -> None:
        super().__init__()
        self.kind = kind

    def register(self, record: R) -> R:
        """Add ``record`` under ``record.name`` (ValueError if the name is taken); returns it."""
        if record.name in self:
            raise ValueError(f"{self.kind} {record.name!r} is already registered")
        self[record.name] = record
        return record

    def unregister(self, name: str) -> None:
        """Remove ``name`` (KeyError if absent): for tests that register an example."""
        del self[name]


LawFn = Callable[..., tuple[float, float]]
"""A bound covariance law: ``(distance m | None, var_v (m/s)^2 | None, var_omega (rad/s)^2 | None
[, ctx: LawContext | None]) -> (Iv (m/s)^-2, Iw (rad/s)^-2)``; see :mod:`navfusion.laws`.
:func:`navfusion.laws.make_law` always returns one that takes the optional fourth argument."""


@dataclass(frozen=True, slots=True)
class LawInfo:
    """A covariance law in the registry.

    Attributes:
        name, doc: registry name and a doc paragraph (``navfusion laws`` prints it).
        params: its parameters (SI units, valid ranges).
        factory: resolved parameter values (every name of ``params``) -> the bound law.
        check: optional cross-parameter check on the resolved values: None if they are
            consistent, else (parameter name, message) for the validator to report.
        context: True if the law reads the cycle's :class:`~navfusion.context.LawContext` (its
            fourth argument): the loop then builds one every cycle.
        data_keys: the law's non-numeric settings in a mission file (the fuzzy law's
            ``rules`` and ``terms``), kept in :attr:`~navfusion.spec.LawSpec.data`.
        check_data: checks those settings: a list of (path below the law's ``covariance``
            key, message), empty when they are valid.
    """

    name: str
    doc: str
    params: tuple[Param, ...]
    factory: Callable[[Mapping[str, Any]], LawFn] | None = None
    check: Callable[[Mapping[str, float]], tuple[str, str] | None] | None = None
    context: bool = False
    data_keys: tuple[str, ...] = ()
    check_data: Callable[[Mapping[str, Any]], list[tuple[tuple[Any, ...], str]]] | None = None

    def param(self, name: str) -> Param:
        """The parameter called ``name`` (KeyError if unknown)."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class BuildContext:
    """What a controller factory may use besides its own spec.

    Attributes:
        params: the robot model (speed caps, sonar poses, sizes).
        ring: the sonar ring's geometry and roles, from ``params``.
        goal_xy: the first goal (m, odometry frame); goal_tolerance_m: its radius (m).
        echoes: the safety filter's sonar echo memory, when the loop has a filter (None
            otherwise); a controller that wants the echoes reads this one rather than
            folding the same readings into a copy (the filter and it then see the same points).
        echo_groups: the filter's memories of the other range-sensor groups (the CAN board),
            by group name, filled by whichever of them meets a group first (None with no
            filter).
    """

    params: ModelParams
    ring: SonarRing
    goal_xy: tuple[float, float]
    goal_tolerance_m: float
    echoes: EchoMemory | None = None
    echo_groups: dict[str, EchoMemory] | None = None


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """A controller in the registry.

    ``available`` is False for a controller that is documented but cannot run yet (the optical-
    flow corridor controller: no camera input); :func:`~navfusion.validate.validate_spec`
    refuses it when enabled, with ``unavailable_reason`` as the message. ``factory`` builds the
    controller from its spec and the :class:`BuildContext` (None for an unavailable one).
    """

    name: str
    doc: str
    gains: tuple[Param, ...]
    default_law: str
    allowed_laws: tuple[str, ...]
    default_priority: int = 0
    available: bool = True
    unavailable_reason: str = ""
    factory: Callable[[ControllerSpec, BuildContext], Controller] | None = None

    def gain(self, name: str) -> Param:
        """The gain called ``name`` (KeyError if unknown)."""
        for p in self.gains:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class Member:
    """One enabled controller as a fusion method sees it: its configured priority (higher
    wins), ``average`` weight (>= 0) and ARIA strength cap in [0, 1]."""

    name: str
    priority: int
    weight: float
    strength: float


@dataclass(frozen=True, slots=True)
class FusionMethodInfo:
    """A fusion method in the registry: name, doc line, and a factory
    ``(spec, members) -> Fuser`` (members in run order)."""

    name: str
    doc: str
    factory: Callable[[FusionSpec, tuple[Member, ...]], Fuser]

    def build(self, spec: FusionSpec, members: tuple[Member, ...]) -> Fuser:
        """A fresh fuser for ``spec``."""
        return self.factory(spec, members)


def describe_params(params: tuple[Param, ...], indent: str = "    ") -> list[str]:
    """One ``name = default unit  [min, max]  doc`` line per parameter."""
    return [
        f"{indent}{p.name} = {p.default:g} {p.unit}  [{p.min:g}, {p.max:g}]  {p.doc}"
        for p in params
    ]

