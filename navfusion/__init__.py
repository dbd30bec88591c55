"""navfusion: navigation of a Pioneer 2 DX by fusion of control signals.

Public API of the fused controller (pure math, no I/O): configuration types and registries,
presets, and :func:`build_loop` -> :class:`FusedLoop` whose ``step(state)`` is called once per SIP.
"""

from __future__ import annotations

from navfusion.config import (
    FUSION_METHOD_DOCS,
    FUSION_METHODS,
    ControllerInfo,
    ControllerSpec,
    FusionSpec,
    LawInfo,
    LawSpec,
    LimitsSpec,
    Param,
    check_spec,
    validate_spec,
)
from navfusion.controllers import CONTROLLERS, Proposal
from navfusion.laws import LAWS, describe_laws, make_law
from navfusion.loop import CycleRecord, FusedLoop, build_loop
from navfusion.presets import PRESETS, preset

__all__ = [
    "CONTROLLERS",
    "FUSION_METHODS",
    "FUSION_METHOD_DOCS",
    "LAWS",
    "PRESETS",
    "ControllerInfo",
    "ControllerSpec",
    "CycleRecord",
    "FusedLoop",
    "FusionSpec",
    "LawInfo",
    "LawSpec",
    "LimitsSpec",
    "Param",
    "Proposal",
    "build_loop",
    "check_spec",
    "describe_laws",
    "make_law",
    "preset",
    "validate_spec",
]
