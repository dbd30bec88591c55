"""Configuration of the fused controller, in one import: the plain types
(:mod:`navfusion.fields`, :mod:`navfusion.spec`), the registry records (:mod:`navfusion.registry`)
and the validation against the registries (:mod:`navfusion.validate`).

This module only gathers those names (the path ``navfusion.config`` predates the split); each
lives, and is documented, in its own module. Modules inside navfusion import from those modules
directly, so nothing below :mod:`navfusion.validate` depends on this one.
"""

from __future__ import annotations

from navfusion.fields import Field, Param, closest, describe, problem_text
from navfusion.fusers import FUSION_METHOD_DOCS, FUSION_METHODS
from navfusion.registry import ControllerInfo, LawInfo
from navfusion.spec import (
    CHANNEL_MODES,
    FUSION_FIELDS,
    LIMIT_FIELDS,
    PRIOR_KINDS,
    ControllerSpec,
    FusionSpec,
    LawSpec,
    LimitsSpec,
    resolved,
)
from navfusion.validate import Problem, check_spec, validate_spec

__all__ = [
    "CHANNEL_MODES",
    "FUSION_FIELDS",
    "FUSION_METHODS",
    "FUSION_METHOD_DOCS",
    "LIMIT_FIELDS",
    "PRIOR_KINDS",
    "ControllerInfo",
    "ControllerSpec",
    "Field",
    "FusionSpec",
    "LawInfo",
    "LawSpec",
    "LimitsSpec",
    "Param",
    "Problem",
    "check_spec",
    "closest",
    "describe",
    "problem_text",
    "resolved",
    "validate_spec",
]
