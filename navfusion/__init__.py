"""navfusion: navigation of a Pioneer 2 DX by fusion of control signals.

Public API of the fused controller (pure math, no I/O): configuration types and registries,
observation sources, presets, and :func:`build_loop` -> :class:`FusedLoop` whose
``step(state)`` is called once per SIP. Where each part lives: docs/architecture.md.
"""

from __future__ import annotations

from navfusion.controllers import CONTROLLERS, Proposal
from navfusion.fields import Param
from navfusion.fusers import FUSION_METHOD_DOCS, FUSION_METHODS, METHODS
from navfusion.laws import LAWS, describe_laws, make_law
from navfusion.loop import CycleRecord, FusedLoop, build_loop
from navfusion.observations import Observation, Observations, ObservationSource
from navfusion.presets import PRESETS, preset
from navfusion.records import Twist
from navfusion.registry import ControllerInfo, FusionMethodInfo, LawInfo
from navfusion.sonar import SonarObservation, SonarRing, SonarSource
from navfusion.spec import ControllerSpec, FusionSpec, LawSpec, LimitsSpec
from navfusion.validate import check_spec, validate_spec

__all__ = [
    "CONTROLLERS",
    "FUSION_METHODS",
    "FUSION_METHOD_DOCS",
    "LAWS",
    "METHODS",
    "PRESETS",
    "ControllerInfo",
    "ControllerSpec",
    "CycleRecord",
    "FusedLoop",
    "FusionMethodInfo",
    "FusionSpec",
    "LawInfo",
    "LawSpec",
    "LimitsSpec",
    "Observation",
    "ObservationSource",
    "Observations",
    "Param",
    "Proposal",
    "SonarObservation",
    "SonarRing",
    "SonarSource",
    "Twist",
    "build_loop",
    "check_spec",
    "describe_laws",
    "make_law",
    "preset",
    "validate_spec",
]
