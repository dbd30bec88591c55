"""Fixtures for navfusion tests; the plain helpers live in nf_helpers.py (a unique module name,
so it cannot clash with other areas' conftest modules)."""

from __future__ import annotations

import pytest

from p2dx.params import ModelParams, model_params
from tests.navfusion.nf_helpers import World, make_state, ranges_with


@pytest.fixture
def p2dx_params() -> ModelParams:
    return model_params("p2dx")


@pytest.fixture
def state_factory():
    """make_state(x=..., ranges=...) -> RobotState (see nf_helpers.make_state)."""
    return make_state


@pytest.fixture
def ranges_factory():
    """ranges_with(s3=0.8) -> 16 ranges, free space elsewhere."""
    return ranges_with


@pytest.fixture
def world_factory():
    """World(segments, circles) with a single-ray sonar model."""
    return World
